"""rl_core as a library: make, run and stream, for every algorithm, with the declared
parameters' defaults and checks; a name nobody declares is an error naming it."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import rl_core
from rl_core.api import UnknownParam
from rl_core.core import protocol
from rl_core.core.protocol import ParamError


@pytest.fixture(scope="module")
def cliff():
    return rl_core.make("gridworld", preset="cliff")


def test_value_iteration_on_the_5x5_gives_figure_3_5():
    result = rl_core.run("value_iteration", rl_core.make("gridworld", preset="sb-5x5"),
                         gamma=0.9)
    assert result.status == "converged" and result.iterations > 1
    v = result.V.reshape(5, 5)
    # v* of Figure 3.5 (S&B, 2nd ed.), printed to one decimal.
    assert v[0].round(1).tolist() == [22.0, 24.4, 22.0, 19.4, 17.5]
    assert v[4].round(1).tolist() == [14.4, 16.0, 14.4, 13.0, 11.7]
    assert result.policy.shape == (25, 4) and result.Q.shape == (25, 4)
    assert result.curves["delta"][-1] < 1e-6


def test_every_algorithm_runs_through_the_same_three_calls():
    worlds = {"mdp": rl_core.make("gridworld"),
              "bandit": rl_core.make("bandit", testbed="bernoulli", steps=20)}
    small = {"iterations": {"max_sweeps": 5}, "episodes": {"episodes": 3, "max_steps": 30},
             "steps": {"runs": 2}}
    for name, alg in protocol.algorithms().items():
        world, params = worlds[alg.problem], small[next(iter(alg.counters))]
        result = rl_core.run(name, world, seed=1, **params)
        assert result.status in ("converged", "policy_stable", "budget_exhausted", "diverged")
        assert set(result.counters) >= set(alg.counters), name
        assert result.snapshot.status == result.status
        snaps = list(rl_core.stream(name, world, seed=1, **params))
        assert snaps[-1].status == result.status, name
        for curve, points in result.curves.items():
            assert points == [s.metrics[curve] for s in snaps if curve in s.metrics], name


@pytest.mark.parametrize("call, name", [
    (lambda w: rl_core.run("sarsa", w, alpah=0.5), "alpah"),
    (lambda w: rl_core.stream("sarsa", w, episodez=3), "episodez"),
    (lambda w: rl_core.run("value_iteration", w, alpha=0.5), "alpha"),
    (lambda w: rl_core.run("sarsa", w, preset="cliff"), "preset"),
    (lambda w: rl_core.make("gridworld", prest="cliff"), "prest"),
    (lambda w: rl_core.make("gridworld", gamma=0.9), "gamma"),
])
def test_an_unknown_keyword_is_an_error_naming_it_and_the_valid_ones(cliff, call, name):
    with pytest.raises(TypeError) as caught:
        call(cliff)
    err = caught.value
    assert isinstance(err, UnknownParam) and isinstance(err, ValueError)
    assert err.param == name and repr(name) in str(err)
    assert "its parameters: " in str(err)


def test_an_unknown_keywords_message_lists_the_names_and_guesses_the_misspelt_one(cliff):
    with pytest.raises(TypeError, match=r"did you mean alpha\?") as caught:
        rl_core.run("sarsa", cliff, alpah=0.5)
    listed = str(caught.value).split("its parameters: ")[1]
    sarsa = protocol.algorithms()["sarsa"]
    assert {p.name for p in (*sarsa.params, *sarsa.hidden)} | {"runs"} == set(
        listed.rstrip(")").split(", "))
    with pytest.raises(TypeError, match="give it to rl_core.make"):
        rl_core.run("sarsa", cliff, preset="cliff")
    with pytest.raises(TypeError, match="give it to rl_core.run"):
        rl_core.make("gridworld", gamma=0.9)


@pytest.mark.parametrize("call, name", [
    (lambda w: rl_core.run("sarsa", w, alpha=2.0), "alpha"),
    (lambda w: rl_core.run("sarsa", w, episodes=2.5), "episodes"),
    (lambda w: rl_core.run("sarsa", w, episodes="10"), "episodes"),
    (lambda w: rl_core.run("sarsa", w, gamma=float("nan")), "gamma"),
    (lambda w: rl_core.run("sarsa", w, seed=-1), "seed"),
    (lambda w: rl_core.run("value_iteration", w, in_place=1), "in_place"),
    (lambda w: rl_core.make("gridworld", preset="5x5"), "preset"),
    (lambda w: rl_core.make("gridworld", map=3), "map"),
    (lambda w: rl_core.make("gridworld", map="S.G/#"), "map"),  # ragged rows: the build's
    (lambda w: rl_core.make("nowhere"), "env"),
    (lambda w: rl_core.run("ucb", w), "algorithm"),  # does not apply to a grid
    (lambda w: rl_core.run("nothing", w), "algorithm"),
])
def test_a_wrong_value_is_a_value_error_naming_its_parameter(cliff, call, name):
    with pytest.raises(ParamError) as caught:
        call(cliff)
    assert caught.value.param == name and isinstance(caught.value, ValueError)


def test_the_limits_are_the_apps_defaults_and_apply():
    assert rl_core.Limits() == rl_core.Limits(max_cells=10_000, max_episodes=1_000_000,
                                              max_runs_x_steps=20_000_000, max_sweeps=100_000)
    with pytest.raises(ParamError, match="RLC_MAX_CELLS") as caught:
        rl_core.make("gridworld", map="/".join(["S" + "." * 100] * 100))
    assert caught.value.param == "map"
    small = rl_core.make("gridworld", limits=rl_core.Limits(max_episodes=100))
    with pytest.raises(ParamError, match="RLC_MAX_EPISODES"):
        rl_core.run("sarsa", small, episodes=60, runs=2)  # the algorithm's check
    low = rl_core.make("gridworld", limits=rl_core.Limits(max_sweeps=3))
    assert rl_core.run("value_iteration", low, gamma=1.0).iterations == 3  # default capped
    with pytest.raises(ParamError):
        rl_core.run("value_iteration", low, max_sweeps=4)


def test_the_environments_defaults_for_an_algorithm_apply():
    world = rl_core.make("car_rental", max_cars=4, max_move=1)
    assert rl_core.run("value_iteration", world).snapshot.note == rl_core.run(
        "value_iteration", world, gamma=0.9).snapshot.note
    assert not np.array_equal(rl_core.run("value_iteration", world).V,
                              rl_core.run("value_iteration", world, gamma=1.0,
                                          max_sweeps=30).V)


def test_a_run_is_a_function_of_its_seed(cliff):
    one = rl_core.run("sarsa", cliff, seed=4, episodes=20)
    assert one.curves == rl_core.run("sarsa", cliff, seed=4, episodes=20).curves
    assert one.curves != rl_core.run("sarsa", cliff, seed=5, episodes=20).curves


def test_a_run_keeps_its_last_snapshot_not_every_one(cliff):
    def peak(work) -> int:
        tracemalloc.start()
        try:
            work()
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    kept = peak(lambda: list(rl_core.stream("q_learning", cliff, episodes=2000)))
    ran = peak(lambda: rl_core.run("q_learning", cliff, episodes=2000))
    assert ran * 5 < kept


def test_a_result_says_what_it_has(cliff):
    result = rl_core.run("q_learning", cliff, episodes=5, runs=2)
    assert (result.episodes, result.runs) == (5, 2) and result.steps > 0
    assert "episodes=5" in repr(result) and "GridWorld cliff" in repr(cliff)
    with pytest.raises(AttributeError, match="its counters: episodes, steps, runs"):
        _ = result.iterations
    assert result.results["outcome"]


def test_a_gymnasium_env_is_the_world_make_builds():
    import gymnasium as gym

    mdp = gym.make("rl_core/Gambler-v0", p_h=0.25, goal=20).unwrapped.to_mdp()
    made = rl_core.make("gambler", p_h=0.25, goal=20).problem
    for field in ("next_state", "prob", "reward", "terminated", "start"):
        assert np.array_equal(getattr(mdp, field), getattr(made, field)), field
    with pytest.raises(TypeError, match=r"'goa'.*did you mean goal"):
        gym.make("rl_core/Gambler-v0", goa=10)


def test_a_studys_window_is_a_parameter_a_script_may_pass(cliff):
    # per_run_window is declared (hidden from forms): a script asks for per-run means as a
    # study does, and gets them
    plain = rl_core.run("sarsa", cliff, episodes=20, runs=3)
    windowed = rl_core.run("sarsa", cliff, episodes=20, runs=3, per_run_window="10:20")
    assert "per_run" not in plain.results and "per_run" in windowed.results
