"""rl_core.api's calls as a script makes them: make's limits and the words of its refusals,
stream and snapshots one moment at a time unless blocks are asked for, a Result's repr
without curves, and a Result copied (its __getattr__ before its fields exist)."""

from __future__ import annotations

import copy

import pytest

import rl_core
from rl_core import api
from rl_core.core import protocol
from rl_core.core.protocol import Environment, Limits, Param, ParamError


@pytest.fixture
def capped_world():
    """An environment whose one parameter is capped by a limit (as an algorithm's sweeps
    are), registered for the test."""
    env = Environment("capped_test", "Capped", "", "mdp",
                      (Param("n", "int", 5, "", lo=1, limit="max_sweeps"),),
                      lambda v, limits: rl_core.make("randomwalk").problem)
    protocol.register(env)
    try:
        yield env
    finally:
        del protocol.ENVIRONMENTS["capped_test"]


def test_make_checks_a_worlds_values_within_its_limits(capped_world):
    assert rl_core.make("capped_test", n=3, limits=Limits(max_sweeps=3)).values["n"] == 3
    with pytest.raises(ParamError) as e:
        rl_core.make("capped_test", n=4, limits=Limits(max_sweeps=3))
    assert e.value.param == "n" and "<= 3" in e.value.message
    # the default above the cap is lowered to it
    assert rl_core.make("capped_test", limits=Limits(max_sweeps=2)).values["n"] == 2


def test_make_says_whose_a_name_is():
    with pytest.raises(TypeError) as e:
        rl_core.make("gridworld", alpha=0.5)
    assert str(e.value).startswith("'alpha' is not a parameter of gridworld; it is an "
                                   "algorithm's: give it to rl_core.run (its parameters: ")


def test_run_says_which_algorithm_on_which_world_a_name_is_not_a_parameter_of():
    with pytest.raises(TypeError) as e:
        rl_core.run("sarsa", rl_core.make("randomwalk"), epsilonn=0.1)
    assert str(e.value).startswith("'epsilonn' is not a parameter of sarsa on randomwalk; "
                                   "did you mean epsilon?")


def test_a_stream_and_the_snapshots_are_one_moment_each_unless_blocks_are_asked_for():
    world = rl_core.make("blackjack")
    plain = list(rl_core.stream("mc_prediction", world, episodes=300, runs=1))
    assert len(plain) == 300 and all(s.span == 1 for s in plain)
    blocks = list(rl_core.stream("mc_prediction", world, episodes=300, runs=1, blocks=True))
    assert any(s.span > 1 for s in blocks) and sum(s.span for s in blocks) == 300
    alg = protocol.algorithms()["mc_prediction"]
    options = protocol.options(alg.params, policy="stick_20", episodes=300, runs=1)
    snaps = list(api.snapshots(alg, world.problem, options, 0, Limits()))
    assert len(snaps) == 300 and all(s.span == 1 for s in snaps)


def test_a_result_without_curves_says_so_and_copies():
    result = rl_core.run("value_iteration", rl_core.make("gridworld"), max_sweeps=2)
    bare = api.Result(result.status, None, None, None, {}, {"iterations": 2}, {},
                      result.snapshot)
    assert repr(bare) == f"Result({result.status!r}, iterations=2, curves: none)"
    assert copy.copy(result).iterations == result.iterations
    empty = object.__new__(api.Result)  # before its fields are set (as copy does)
    with pytest.raises(AttributeError, match=r"a Result has no 'iterations' \(its counters: \)"):
        _ = empty.iterations


def test_a_result_carries_the_last_overlays_of_its_run():
    """The overlays as Result documents them: a model-free run's visits summing to its
    steps and a TD method's |last TD error| per state, an evaluation's greedy policy."""
    cliff = rl_core.make("gridworld", preset="cliff")
    q = rl_core.run("q_learning", cliff, episodes=3)
    assert q.visits.shape == (48, 4) and q.visits.sum() == q.steps
    assert q.td_error.shape == (48,) and (q.td_error >= 0).all() and q.td_error.any()
    assert q.greedy is None
    assert q.visits is q.snapshot.visits and q.td_error is q.snapshot.td_error
    ev = rl_core.run("policy_evaluation", cliff)
    assert ev.greedy.shape == (48, 4) and ev.visits is None and ev.td_error is None
    assert ev.greedy.sum(axis=1) == pytest.approx(1.0)


def test_a_limit_lowers_a_higher_maximum_never_a_lower_one_nor_a_default_within():
    p = Param("n", "int", 5, "", lo=1, hi=10, limit="max_sweeps")
    assert (api.capped(p, Limits(max_sweeps=100)).hi, api.capped(p, Limits(max_sweeps=100))
            .default) == (10, 5)
    assert (api.capped(p, Limits(max_sweeps=3)).hi, api.capped(p, Limits(max_sweeps=3))
            .default) == (3, 3)


def test_a_name_close_to_none_gets_no_hint_and_a_whole_number_is_an_int():
    with pytest.raises(TypeError) as e:
        rl_core.make("gridworld", zzz=1)
    assert str(e.value) == ("'zzz' is not a parameter of gridworld (its parameters: preset, "
                            "map, slip, step_reward, wind, goal_reward, hole_reward, "
                            "cliff_reward, penalty_reward, bump_reward, rewards, seed)")
    # the value given is the error's input, as a validation error shows it
    assert e.value.value == 1 and e.value.detail()[0]["input"] == 1
    import numpy as np

    got = api.settle((Param("n", "int", 1, ""), Param("x", "float", 0.5, "")),
                     {"n": np.int64(3), "x": np.float32(0.25)}, Limits(), whose="t")
    assert got == {"n": 3, "x": 0.25} and type(got["n"]) is int and type(got["x"]) is float


def test_an_algorithm_for_another_kind_of_problem_is_refused_with_the_ones_that_fit():
    with pytest.raises(ParamError) as e:
        rl_core.run("value_iteration", rl_core.make("bandit"))
    assert (e.value.param, e.value.value) == ("algorithm", "value_iteration")
    assert e.value.message == ("value_iteration does not apply to bandit; choose from "
                               "epsilon_greedy, ucb, gradient_bandit, thompson")
