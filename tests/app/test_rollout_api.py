"""The greedy roll-out over HTTP: a DP result carries it, and so do the frames that end a
sweep and the last frame; a state backup's frame does not."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

import rl_core
from app.main import app
from rl_core.core.rollout import rollout

client = TestClient(app)
WORLD = {"env": "gridworld", "map": "S.G/HHH", "slip": 0.2, "step_reward": -0.1,
         "gamma": 0.9}


def test_a_dp_result_carries_the_roll_out_of_its_greedy_policy():
    r = client.get("/api/runs/result", params={**WORLD, "algorithm": "value_iteration"})
    assert r.status_code == 200
    body = r.json()
    world = rl_core.make("gridworld", map="S.G/HHH", slip=0.2, step_reward=-0.1)
    exact = rollout(world.problem, np.asarray(body["policy"]))
    assert body["rollout"]["path"] == exact["path"] == [0, 1, 2]
    assert body["rollout"]["reach"] == [[j, pytest.approx(p, rel=1e-12)]
                                        for j, p in exact["reach"]]
    assert body["rollout"]["expected_steps"] == pytest.approx(exact["expected_steps"])
    assert set(body["rollout"]) == {"path", "reach", "expected_steps", "note"}


def test_sweep_frames_carry_it_and_state_backups_do_not():
    r = client.get("/api/runs/frames", params={**WORLD, "algorithm": "value_iteration",
                                               "granularity": "state"})
    frames = [f for f in map(json.loads, r.text.splitlines()) if "kind" in f]
    backups = [f for f in frames if f["kind"] == "backup"]
    sweeps = [f for f in frames if f["kind"] == "sweep"]
    assert backups and sweeps
    assert all("results" not in f for f in backups)
    assert all("rollout" in f["results"] for f in sweeps)
    assert frames[-1]["results"]["rollout"]["path"] == [0, 1, 2]
    assert frames[-1]["results"]["rollout"]["expected_steps"] is not None


def test_a_policy_that_never_ends_says_so():
    # +5 for landing in (0, 1), bumps that keep the agent there included (as a penalty
    # cell's): with gamma 0.9 bumping there for ever beats the goal
    query = {"env": "gridworld", "map": "S.G", "rewards": "0,1:5", "step_reward": 0,
             "gamma": 0.9, "algorithm": "value_iteration"}
    body = client.get("/api/runs/result", params=query).json()
    assert body["rollout"]["expected_steps"] is None and body["rollout"]["reach"] == []
    assert body["rollout"]["path"] == [0, 1, 1]
    assert "can run forever" in body["rollout"]["note"]
