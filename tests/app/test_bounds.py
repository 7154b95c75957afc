"""Issue 13's bounds that live in the protocol: exact values inside the run's budget, per-state
DP without a sweep in memory, defaults that follow the environment, numbers as typed."""

from __future__ import annotations

import time
import tracemalloc

import pytest
from fastapi.testclient import TestClient

from app.deps import get_settings
from app.main import app
from app.runner import Run
from app.settings import Settings
from app.spec import parse

client = TestClient(app)
# A start beside its goal (a world must let its start end an episode), and 2,400 open cells
# behind a wall with no terminal: v_pi has no value there.
OPEN_50 = "/".join(["SG" + "." * 48, "#" * 50] + ["." * 50] * 48)


def test_prediction_without_exact_values_is_quick_and_says_so():
    # 2,500 states and gamma 1 with nothing to end an episode: no exact v_pi exists, so no
    # error curve, and no 100,000-sweep evaluation behind the answer (44 s and 10 GB before).
    t0 = time.monotonic()
    r = client.get("/api/runs/result", params={"env": "gridworld", "map": OPEN_50,
                                               "algorithm": "td0", "episodes": 1,
                                               "max_steps": 1})
    assert r.status_code == 200 and time.monotonic() - t0 < 5
    assert "rms_error" not in r.json()["curves"]


def test_exact_values_are_computed_inside_the_run_and_counted_in_its_budget():
    # 20x20 with a goal: a linear solve, timed with the run (RLC_MAX_SECONDS covers it).
    lake = "/".join(["S" + "." * 19] + ["." * 20] * 18 + ["." * 19 + "G"])
    spec = parse({"env": "gridworld", "map": lake, "algorithm": "td0", "episodes": 1,
                  "gamma": 0.9}, Settings())
    run = Run(spec, Settings(max_seconds=0.000001))
    from app.runner import RunTimeout
    with pytest.raises(RunTimeout):
        for _ in run:
            pass
    ok = Run(spec, Settings())
    for _ in ok:
        pass
    assert ok.curves["rms_error"][0] > 0


def test_per_state_dp_holds_no_sweep_in_memory():
    # 30x30 at granularity state: each backup's snapshot carries one value. Held for a
    # whole sweep of 900 backups they take well under 2 MB (a copy of V each was 6.5 MB).
    big = "/".join(["S" + "." * 29] + ["." * 30] * 28 + ["." * 29 + "G"])
    spec = parse({"env": "gridworld", "map": big, "algorithm": "value_iteration",
                  "granularity": "state", "max_sweeps": 1}, Settings())
    run = Run(spec, Settings())
    tracemalloc.start()
    snaps = list(run)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert len(snaps) == 900 and peak < 2e6, peak
    assert sum(s.v is not None for s in snaps) <= 2  # the first backup and the sweep


def test_the_default_algorithm_follows_the_environment():
    body = client.get("/api/runs/result", params={"env": "bandit", "runs": 5,
                                                  "steps": 5}).json()
    assert body["spec"]["algorithm"] == "epsilon_greedy"
    page = client.get("/lab", params={"env": "bandit"})
    assert page.status_code == 200
    query = page.text.split('data-query="')[1].split('"')[0].replace("&amp;", "&")
    assert client.get("/api/runs/frames?" + query + "&steps=5&runs=5").status_code == 200


def test_compare_refuses_mixed_environments():
    r = client.get("/compare?env=gridworld&env=bandit")
    assert r.status_code == 422 and "share one environment" in r.text


@pytest.mark.parametrize("value", ["1_000", "\u0661\u0662", "0x10", "1e3.5", " "])
def test_numbers_are_plain_ascii_decimals(value):
    r = client.get("/api/runs/result", params={"seed": value, "max_sweeps": 2})
    if value.strip():
        assert r.status_code == 422, value
        assert r.json()["detail"][0]["loc"] == ["query", "seed"]
    else:
        assert r.status_code == 200  # empty: the default


def test_limits_are_named_where_they_bite():
    app.dependency_overrides[get_settings] = lambda: Settings(max_cells=100)
    try:
        r = client.get("/api/runs/result", params={"env": "frozenlake", "random_size": 11,
                                                   "algorithm": "value_iteration"})
    finally:
        app.dependency_overrides.clear()
    detail = r.json()["detail"][0]
    assert r.status_code == 422 and detail["loc"] == ["query", "random_size"]
    assert "RLC_MAX_CELLS" in detail["msg"]
    wide = client.get("/api/runs/result", params={"map": "S" + "." * 20_000})
    assert "RLC_MAX_CELLS" in wide.json()["detail"][0]["msg"]


def test_a_lower_sweep_limit_lowers_the_default_and_names_itself():
    app.dependency_overrides[get_settings] = lambda: Settings(max_sweeps=50)
    try:
        ok = client.get("/api/runs/result", params={"gamma": 1})
        assert ok.status_code == 200 and ok.json()["spec"]["max_sweeps"] == 50
        assert client.get("/lab").status_code == 200
        over = client.get("/api/runs/result", params={"max_sweeps": 60})
        assert over.status_code == 422 and "RLC_MAX_SWEEPS" in over.json()["detail"][0]["msg"]
    finally:
        app.dependency_overrides.clear()


def test_openapi_documents_the_422_and_503_of_every_run_and_study_operation():
    paths = client.get("/openapi.json").json()["paths"]
    for path, ops in paths.items():
        if path.startswith(("/api/runs/", "/api/studies/")):
            for method, op in ops.items():
                assert {"422", "503"} <= set(op["responses"]), (path, method)
                schema = op["responses"]["422"]["content"]["application/json"]["schema"]
                assert "detail" in schema["properties"]
                # a GET takes the parameters in its query, a POST as a JSON object
                if method == "get":
                    assert "requestBody" not in op
                    names = {p["name"] for p in op["parameters"] if p["in"] == "query"}
                else:
                    body = op["requestBody"]["content"]["application/json"]["schema"]
                    assert body["additionalProperties"] is False  # an unknown name is a 422
                    names = set(body["properties"])
                assert {"env", "algorithm", "seed"} <= names, (path, method)
        elif path in ("/api/environments", "/api/algorithms"):
            assert set(ops["get"]["responses"]) == {"200"}  # they refuse nothing, never full


def test_openapi_describes_the_streams_events_not_a_string():
    paths = client.get("/openapi.json").json()["paths"]
    for path in ("/api/runs/stream", "/api/studies/stream"):
        for method in ("get", "post"):
            content = paths[path][method]["responses"]["200"]["content"]
            assert list(content) == ["text/event-stream"], (path, method)
            item = content["text/event-stream"]["itemSchema"]
            assert item["properties"]["event"]["enum"] == ["meta", "frame", "done", "error"]
            assert item["properties"]["data"]["contentMediaType"] == "application/json"
    study = {p["name"]: p for p in paths["/api/studies/result"]["get"]["parameters"]}
    assert all(study[n]["required"] for n in ("sweep", "values", "metric"))
    assert "baseline" not in study["sweep"]["schema"]["enum"]  # a boolean is not swept
    body = paths["/api/studies/result"]["post"]["requestBody"]
    assert body["required"] and body["content"]["application/json"]["schema"]["required"] == [
        "sweep", "values", "metric"]
