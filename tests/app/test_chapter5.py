"""Chapter 5 through HTTP: Blackjack's states and start, named policies, off-policy runs,
the lessons, and clear 422s."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.main import app

client = TestClient(app)
RESULT = "/api/runs/result"


@pytest.mark.parametrize(("query", "param"), [
    ({"player_sum": 22, "dealer": 2, "usable_ace": "true"}, "player_sum"),
    ({"player_sum": 13, "dealer": 11, "usable_ace": "true"}, "dealer"),
    ({"player_sum": 13, "usable_ace": "true"}, "dealer"),
    ({"policy": "stick_17"}, "policy"),
])
def test_bad_blackjack_input_is_a_422_naming_the_parameter(query, param):
    r = client.get(RESULT, params={"env": "blackjack", "algorithm": "mc_prediction",
                                   "episodes": 10, **query})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["query", param]


def test_an_unknown_behaviour_is_a_422_naming_it():
    r = client.get(RESULT, params={"env": "one_state", "algorithm": "mc_off_policy_prediction",
                                   "behaviour": "greedy", "episodes": 10})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "behaviour"]


def test_blackjack_evaluates_stick_20_by_default_and_labels_its_states():
    r = client.get(RESULT, params={"env": "blackjack", "algorithm": "mc_prediction",
                                   "episodes": 200, "seed": 1})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["spec"].get("policy", "stick_20") == "stick_20"
    states = body["env"]["states"]
    s = states.index([13, 2, True])
    assert body["env"]["actions"] == ["stick", "hit"]
    assert body["policy"][s] == [0.0, 1.0]  # stick_20 hits on 13
    assert body["policy"][states.index([20, 2, True])] == [1.0, 0.0]
    assert body["env"]["view"] == "panels"
    cells = body["env"]["view_options"]["cells"]
    assert cells[s] == [0, 21 - 13, 1] and len(body["curves"]["rms_error"]) == 200


def test_a_random_policy_is_always_named():
    r = client.get(RESULT, params={"env": "blackjack", "algorithm": "td0", "policy": "random",
                                   "episodes": 50, "player_sum": 13, "dealer": 2,
                                   "usable_ace": "true"})
    assert r.status_code == 200, r.text
    assert r.json()["policy"][0] == [0.5, 0.5]


def test_figure_5_4_offers_each_runs_curve():
    r = client.get(RESULT, params={"env": "one_state", "algorithm": "mc_off_policy_prediction",
                                   "sampling": "ordinary", "episodes": 300, "runs": 10})
    assert r.status_code == 200, r.text
    body = r.json()
    assert len(body["estimate_runs"]) == 10 and len(body["estimate_runs"][0]) == 300
    assert body["exact_value"] == pytest.approx(1.0)
    assert len(body["curves"]["estimate"]) == 300 and "estimate_se" in body["curves"]


def test_the_chapter_5_lessons_are_on_the_front_page_and_run():
    page = client.get("/").text
    for figure in ("Figure 5.1", "Figure 5.2", "Figure 5.3", "Figure 5.4"):
        assert figure in page
    compare = client.get("/compare", params=[
        ("env", "blackjack"), ("player_sum", 13), ("dealer", 2), ("usable_ace", "true"),
        ("algorithm", "mc_off_policy_prediction"), ("sampling", "ordinary"),
        ("sampling", "weighted"), ("episodes", 100), ("runs", 10)])
    assert compare.status_code == 200
