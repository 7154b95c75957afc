"""A script and the API agree: ``rl_core.run(algorithm, rl_core.make(env, ...), ...)`` gives
exactly the numbers of ``/api/runs/result`` for the same parameters, for every algorithm."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

import rl_core
from app.catalog import ALGORITHMS, ENVIRONMENTS
from app.main import app

client = TestClient(app)

# A small run of each algorithm on a small environment it applies to (world, then run).
WORLD = {"mdp": ("gridworld", {"preset": "sb-4x4"}),
         "bandit": ("bandit", {"testbed": "bernoulli", "steps": 30})}
SMALL = {"iterations": {"gamma": 0.9, "max_sweeps": 20},
         "episodes": {"episodes": 4, "max_steps": 40, "runs": 2},
         "steps": {"runs": 3}}


def small(algorithm: str) -> tuple[str, dict, dict]:
    alg = ALGORITHMS[algorithm]
    env, world = WORLD[alg.problem]
    return env, world, SMALL[next(iter(alg.counters))]


def api_result(env: str, algorithm: str, world: dict, run: dict, seed: int) -> dict:
    r = client.get("/api/runs/result", params={"env": env, "algorithm": algorithm, **world,
                                               **run, "seed": seed})
    assert r.status_code == 200, r.text
    return r.json()


def as_api(result: rl_core.Result) -> dict:
    """The library's result in the API's JSON terms (a masked action's -inf is null)."""
    out = {"status": result.status, **result.counters, "curves": result.curves,
           **result.results}  # a bandit's arms, the outcome in words, ...
    for key, table in (("V", result.V), ("Q", result.Q), ("policy", result.policy),
                       ("td_error", result.td_error), ("greedy", result.greedy)):
        if table is not None:
            a = np.asarray(table, dtype=np.float64)
            out[key] = np.where(np.isfinite(a), a, None).tolist()
    if result.visits is not None:  # the overlays' counts, as ints
        out["visits"] = result.visits.tolist()
    return json.loads(json.dumps(out))  # floats as JSON carries them: repr, exact


def same(library: dict, api: dict) -> None:
    assert set(library) == set(api) - {"spec", "env"}
    for key, value in library.items():
        assert api[key] == value, key  # exact: full precision on both sides


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
def test_a_library_run_gives_the_apis_numbers(algorithm):
    env, world, run = small(algorithm)
    seed = 7
    result = rl_core.run(algorithm, rl_core.make(env, **world), seed=seed, **run)
    library = as_api(result)
    same(library, api_result(env, algorithm, world, run, seed))
    assert library["curves"] and all(library["curves"].values())
    assert ({"V", "policy"} if result.snapshot.v is not None else {"N"}) <= set(library)


@pytest.mark.parametrize("algorithm, env, world, run", [
    ("value_iteration", "gridworld", {"preset": "sb-5x5"}, {"gamma": 0.9}),
    ("sarsa", "gridworld", {"preset": "cliff"}, {}),
    ("sarsa", "gridworld", {"preset": "cliff"}, {"alpha": 0.5, "episodes": 100, "runs": 5}),
    # The environment's defaults for an algorithm's parameters: car rental's gamma 0.9,
    # Blackjack's evaluated policy.
    ("policy_iteration", "car_rental", {"max_cars": 6, "max_move": 2}, {}),
    ("mc_prediction", "blackjack", {}, {"episodes": 300}),
])
def test_the_issues_runs_give_the_apis_numbers(algorithm, env, world, run):
    result = rl_core.run(algorithm, rl_core.make(env, **world), **run)
    same(as_api(result), api_result(env, algorithm, world, run, 0))


def test_the_environments_defaults_apply_in_the_library():
    world = rl_core.make("car_rental", max_cars=4, max_move=1)
    api = api_result("car_rental", "value_iteration", {"max_cars": 4, "max_move": 1}, {}, 0)
    assert api["spec"]["gamma"] == 0.9
    default = rl_core.run("value_iteration", world)
    assert default.V.tolist() == rl_core.run("value_iteration", world, gamma=0.9).V.tolist()
    assert default.V.tolist() != rl_core.run("value_iteration", world, gamma=0.8).V.tolist()


def test_a_stream_is_the_runs_snapshots_and_its_last_is_the_results():
    world = rl_core.make("gridworld", preset="cliff")
    snaps = list(rl_core.stream("q_learning", world, seed=3, episodes=30))
    result = rl_core.run("q_learning", world, seed=3, episodes=30)
    assert len(snaps) == result.episodes == 30
    assert [s.metrics["episode_return"] for s in snaps] == result.curves["episode_return"]
    assert np.array_equal(snaps[-1].q, result.Q) and snaps[-1].status == result.status
    assert result.snapshot.iteration == 30 and result.snapshot.span == 1


def test_every_environment_makes_with_its_defaults_alone():
    for name, environment in ENVIRONMENTS.items():
        world = rl_core.make(name)
        assert world.environment is environment
        assert world.describe() == world.problem.describe()
