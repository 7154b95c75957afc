"""Chapter 4 over HTTP: the gambler and Jack's car rental, their 422s, labels and lessons."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.main import app

from .sse import parse_sse

client = TestClient(app)


@pytest.mark.parametrize("query, param", [
    ({"env": "gambler", "goal": 1}, "goal"),
    ({"env": "gambler", "p_h": 1.5}, "p_h"),
    ({"env": "car_rental", "max_cars": 30}, "max_cars"),
    ({"env": "car_rental", "requests": "3"}, "requests"),
    ({"env": "car_rental", "returns": "three,two"}, "returns"),
    ({"env": "car_rental", "max_cars": 3, "max_move": 5}, "max_move"),
])
def test_bad_input_is_a_422_naming_the_parameter(query, param):
    r = client.get("/api/runs/result", params=query)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"][0]
    assert detail["loc"][-1] == param
    if param == "max_cars":
        assert "RLC_MAX_CELLS" in detail["msg"]


def test_gambler_result_lists_every_optimal_stake_with_readable_labels():
    body = client.get("/api/runs/result", params={"env": "gambler", "theta": 1e-10}).json()
    assert body["status"] == "converged"
    assert body["env"]["states"][37] == 37 and body["env"]["actions"][:2] == ["1", "2"]
    assert body["env"]["view"] == "line" and body["env"]["view_options"]["overlay"] == [1, 2, 3]
    assert abs(body["V"][50] - 0.4) < 1e-9
    assert [body["env"]["actions"][a] for a in body["optimal_actions"][51]] == ["1", "49"]
    for s, row in enumerate(body["policy"]):
        assert all(p == 0 for p, ok in zip(row, body["env"]["allowed"][s], strict=True)
                   if not ok)


def test_the_last_frame_carries_the_optimal_actions_for_the_view():
    r = client.get("/api/runs/stream", params={"env": "gambler", "goal": 10})
    frames = [e["data"] for e in parse_sse(r.text) if e["event"] == "frame"]
    assert "results" in frames[-1] and frames[-1]["results"]["optimal_actions"][5] == [4]


def test_car_rental_defaults_to_policy_iteration_with_gamma_0_9():
    body = client.get("/api/runs/result", params={"env": "car_rental"}).json()
    assert body["spec"]["gamma"] == 0.9 and body["spec"]["algorithm"] == "policy_iteration"
    assert body["status"] == "policy_stable"
    assert body["env"]["states"][10 * 21 + 4] == [10, 4]
    assert body["env"]["view"] == "policy_panels"


def test_lessons_open_both_examples_and_the_views_are_loaded():
    page = client.get("/").text
    assert "Example 4.2" in page and "Example 4.3" in page
    assert "env=car_rental" in page and "env=gambler" in page
    # the page names every view module (view kind -> URL) and preloads its run's own
    for env, kind in (("gambler", "line"), ("car_rental", "policy_panels")):
        lab = client.get("/lab", params={"env": env}).text
        assert f'"{kind}": "/static/js/views/{kind}.' in lab
        assert f'<link rel="modulepreload" href="/static/js/views/{kind}.' in lab
