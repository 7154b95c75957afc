"""Challenges over HTTP: the list, and each challenge's check met by some setting and missed
by another (found by solving, not written down), bad parameters named, the lab's way in."""

from __future__ import annotations

import itertools
from urllib.parse import parse_qsl, urlencode

import numpy as np
import pytest
from fastapi.testclient import TestClient

import rl_core
from app.challenges_data import CHALLENGES
from app.main import app

client = TestClient(app)
# Candidate values of each free parameter: the search space of a student's first tries.
CANDIDATES = {"gamma": (0.3, 0.9, 0.99), "slip": (0.0, 0.2), "step_reward": (0.0, 2.0),
              "success_rate": (1 / 3, 0.9)}


def check(challenge_id: str, **params) -> dict:
    r = client.get(f"/api/challenges/{challenge_id}/check?" + urlencode(params))
    assert r.status_code == 200, r.text
    body = r.json()
    assert set(body) == {"met", "why"} and body["why"]
    return body


def test_the_list_has_five_or_more_over_two_worlds_each_one_click_from_the_lab():
    listed = client.get("/api/challenges").json()
    assert len(listed) >= 5 and [c["id"] for c in listed] == [c.id for c in CHALLENGES]
    worlds = {tuple(sorted((k, v) for k, v in parse_qsl(c["query"]) if k in ("env", "map")))
              for c in listed}
    assert len(worlds) >= 2
    for c in listed:
        assert {"id", "title", "goal", "query", "lab", "free"} <= set(c)
        assert c["lab"].startswith("/lab?" + c["query"]) and c["lab"].endswith(
            "#challenge=" + c["id"])
        assert client.get(c["lab"].split("#")[0]).status_code == 200
    page = client.get("/").text
    assert all(c["lab"].replace("&", "&amp;") in page for c in listed)


@pytest.mark.parametrize("challenge", CHALLENGES, ids=lambda c: c.id)
def test_each_challenge_is_met_by_some_setting_and_missed_by_another(challenge):
    free = [p for p in challenge.free if p in CANDIDATES]
    outcomes = {}
    for values in itertools.product(*(CANDIDATES[p] for p in free)):
        setting = dict(zip(free, values, strict=True))
        outcomes[tuple(values)] = check(challenge.id, **setting)
    met = [v for v, o in outcomes.items() if o["met"]]
    missed = [v for v, o in outcomes.items() if not o["met"]]
    assert met and missed, outcomes
    assert all(o["why"].startswith("Met") for o in outcomes.values() if o["met"])
    assert all(o["why"].startswith(("Not yet", "The values")) for o in outcomes.values()
               if not o["met"])
    assert not check(challenge.id)["met"]  # the starting run leaves the work to the student


def optimal_policy(world, gamma: float) -> np.ndarray:
    """Policy iteration with exact linear solves (not rl_core's algorithms): a deterministic
    optimal policy, the lowest action on ties."""
    m = world.problem
    pi = np.zeros((m.n_states, m.n_actions))
    pi[:, 0] = 1.0
    while True:
        gp, r_pi = m.transition_matrix(pi, gamma)
        v = np.linalg.solve(np.eye(m.n_states) - gp, r_pi)
        q = m.expected_reward + gamma * np.einsum("sak,sak->sa", m.prob * ~m.terminated,
                                                  v[m.next_state])
        best = q.argmax(axis=1)
        keep = q[np.arange(m.n_states), pi.argmax(axis=1)] >= q.max(axis=1) - 1e-9
        best = np.where(keep, pi.argmax(axis=1), best)
        new = np.zeros_like(pi)
        new[np.arange(m.n_states), best] = 1.0
        if np.array_equal(new, pi):
            return pi
        pi = new


def walk(world, pi: np.ndarray) -> list[int]:
    """The deterministic path (no slip) of ``pi`` from the start."""
    m = world.problem
    s, path = int(np.argmax(m.start)), []
    while s not in path:
        path.append(s)
        a = int(pi[s].argmax())
        if m.terminated[s, a, 0]:
            return path + [int(m.next_state[s, a, 0])]
        s = int(m.next_state[s, a, 0])
    return path + [s]


def test_the_exits_checks_agree_with_an_independent_solution_without_slip():
    start = dict(CHALLENGES[0].query)
    world_args = {k: v for k, v in start.items() if k not in ("env", "algorithm", "gamma")}
    for gamma in (0.3, 0.9):
        world = rl_core.make("gridworld", **world_args)
        path = walk(world, optimal_policy(world, gamma))
        near = path[-1] == 2 * 5 + 2
        assert check("near-exit-cliff", gamma=gamma)["met"] == near
        assert check("far-exit-cliff", gamma=gamma, slip=0)["met"] == (path[-1] == 2 * 5 + 4)
        assert len(path) <= 6  # along the bottom row: the shortest way to either exit


@pytest.mark.parametrize("query, name", [
    ({"map": "S..G"}, "map"),  # fixed in the challenge
    ({"algorithm": "policy_iteration"}, "algorithm"),
    ({"gamma": 5}, "gamma"),
    ({"colour": "red"}, "colour"),
])
def test_a_parameter_that_is_fixed_or_wrong_is_a_422_naming_it(query, name):
    r = client.get("/api/challenges/near-exit-cliff/check?" + urlencode(query))
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", name]
    assert client.get("/api/challenges/near-exit-cliff/check?env=gridworld").status_code == 200


def test_an_unknown_challenge_is_a_404_and_values_that_never_settle_are_not_met():
    assert client.get("/api/challenges/nothing/check").status_code == 404
    body = check("near-exit-cliff", gamma=1, step_reward=1)
    assert not body["met"] and "did not settle" in body["why"]


def test_the_reference_says_how_to_check_a_challenge():
    page = client.get("/reference").text
    assert "/api/challenges/{id}/check" in page and "#challenge=&lt;id&gt;" in page
