"""The lockstep engine (modelfree/lockstep.py) and the control blocks (modelfree/control_blocks.py)
against the books' boxes, bit for bit: the boxes are the reference."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

import rl_core
from rl_core.core.mdp import Sampler
from rl_core.core.protocol import ALGORITHMS, load, options
from rl_core.core.snapshot import units
from rl_core.envs.blackjack import blackjack
from rl_core.envs.maximization_bias import maximization_bias
from rl_core.envs.randomwalk import random_walk
from rl_core.modelfree import lockstep as engine
from rl_core.modelfree.runs import COMPILED_RUNS, LOCKSTEP_RUNS, lockstep_from, repeated

load()

CONSTANT = {"alpha_schedule": "constant"}
ENGINES = ["numpy"] + (["compiled"] if engine.COMPILED else [])


@pytest.fixture(params=ENGINES)
def kind(request, monkeypatch) -> str:
    """Each test of the lockstep engine runs with both: one numpy step across runs, and the
    compiled kernel (compiled.py) run by run."""
    monkeypatch.setattr(engine, "COMPILED", request.param == "compiled")
    return request.param


def same_run(a, b) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert (x.kind, x.iteration, x.step, x.status, x.note) == (
            y.kind, y.iteration, y.step, y.status, y.note)
        assert dict(x.metrics) == dict(y.metrics)
        assert dict(x.results).keys() == dict(y.results).keys()
        for key, value in x.results.items():
            if key == "per_run":
                assert value.keys() == y.results[key].keys()
                for k in value:
                    assert np.array_equal(value[k], y.results[key][k])
            else:
                assert value == y.results[key]
        assert np.array_equal(x.q, y.q) and np.array_equal(x.pi, y.pi)
        assert np.array_equal(x.v, y.v)
        if x.visits is not None:  # the compiled kernel counts the shown run's overlays
            assert np.array_equal(x.visits, y.visits)
            assert np.array_equal(x.td_error, y.td_error)


def box_and_update(name: str):
    module = importlib.import_module(f"rl_core.algorithms.{name}")
    closure = [c.cell_contents for c in ALGORITHMS[name].run.__closure__]
    update = next(c for c in closure if isinstance(c, engine.Update))
    return getattr(module, name), update


CASES = [
    # the terminal mask and ties at the start (every Q equal): the cliff's edge
    ("sarsa", lambda: rl_core.make_gridworld("cliff"), dict(alpha=0.5, episodes=40, **CONSTANT)),
    ("q_learning", lambda: rl_core.make_gridworld("cliff"),
     dict(alpha=0.5, episodes=40, **CONSTANT)),
    ("expected_sarsa", lambda: rl_core.make_gridworld("cliff"),
     dict(alpha=0.5, episodes=40, **CONSTANT)),
    ("double_q_learning", lambda: rl_core.make_gridworld("cliff"),
     dict(alpha=0.5, episodes=30, **CONSTANT)),
    # reward noise (normals drawn beside the uniforms) and the % left indicator
    ("q_learning", maximization_bias, dict(alpha=0.1, episodes=150, **CONSTANT)),
    ("double_q_learning", maximization_bias, dict(alpha=0.1, episodes=150, **CONSTANT)),
    ("sarsa", maximization_bias, dict(alpha=0.1, episodes=100, **CONSTANT)),
    ("expected_sarsa", maximization_bias, dict(alpha=0.1, episodes=100, **CONSTANT)),
    # 1/n step sizes (a visit counted once, before its update), an epsilon schedule
    ("q_learning", lambda: rl_core.make_gridworld("windy"),
     dict(episodes=15, alpha_schedule="1/n", epsilon_schedule="linear", epsilon=0.3,
          epsilon_min=0.01, epsilon_decay=0.5)),
    ("double_q_learning", lambda: rl_core.make_gridworld("windy"),
     dict(episodes=15, alpha_schedule="1/n")),
    ("sarsa", lambda: rl_core.make_gridworld("windy"),
     dict(episodes=15, alpha_schedule="1/n", epsilon_schedule="exponential",
          epsilon_decay=0.5)),
    # stochastic transitions and several start states; episodes cut at max_steps
    ("q_learning", blackjack, dict(episodes=300, epsilon=0.2, **CONSTANT)),
    ("sarsa", blackjack, dict(episodes=300, alpha_schedule="1/n")),
    ("expected_sarsa", lambda: rl_core.make_gridworld("cliff"),
     dict(alpha=0.5, episodes=20, max_steps=7, **CONSTANT)),
    ("sarsa", lambda: rl_core.make_gridworld("sb-4x4"),
     dict(alpha=0.1, episodes=20, max_steps=5, q0=1.0, **CONSTANT)),
]


@pytest.mark.parametrize("runs", [1, 4])
@pytest.mark.parametrize("name, make, given", CASES)
def test_lockstep_is_the_box_run_by_run(name, make, given, runs, kind):
    mdp = make()
    box, update = box_and_update(name)
    p = options(ALGORITHMS[name].params, runs=runs, **given)
    expected = list(repeated(lambda gen: box(mdp, p, gen), runs, 11))
    same_run(list(engine.lockstep(mdp, p, 11, update)), expected)


@pytest.mark.parametrize("name, make, given", [
    ("q_learning", maximization_bias, dict(alpha=0.1, episodes=400, **CONSTANT)),
    ("double_q_learning", maximization_bias, dict(alpha=0.1, episodes=400, **CONSTANT)),
    ("sarsa", blackjack, dict(episodes=400, alpha_schedule="1/n")),
    ("expected_sarsa", lambda: rl_core.make_gridworld("cliff"),
     dict(alpha=0.5, episodes=10, **CONSTANT)),
])
def test_lockstep_across_many_blocks_of_draws(monkeypatch, name, make, given, kind):
    """Blocks of 8 draws: every run refills its uniforms and normals in the middle of its
    steps again and again, as its Sampler does."""
    wheres = [Sampler, engine]
    if engine.COMPILED:
        from rl_core.modelfree import compiled

        wheres.append(compiled)
    for where in wheres:
        monkeypatch.setattr(where, "BLOCK", 8)
    mdp = make()
    box, update = box_and_update(name)
    p = options(ALGORITHMS[name].params, runs=3, **given)
    expected = list(repeated(lambda gen: box(mdp, p, gen), 3, 5))
    same_run(list(engine.lockstep(mdp, p, 5, update)), expected)


def test_lockstep_per_run_window_is_the_box_s(monkeypatch, kind):
    """A study's per-run means over a window, and run 0 held back while it is ahead."""
    monkeypatch.setattr(engine, "AHEAD", 2)
    mdp = rl_core.make_gridworld("cliff")
    box, update = box_and_update("q_learning")
    for runs in (1, 6):
        p = options(ALGORITHMS["q_learning"].params, runs=runs, alpha=0.5, episodes=25,
                    **CONSTANT)
        expected = list(repeated(lambda gen, p=p: box(mdp, p, gen), runs, 3, (5, 20)))
        got = list(engine.lockstep(mdp, p, 3, update, (5, 20)))
        assert "per_run" in got[-1].results
        same_run(got, expected)


def test_the_registry_runs_many_runs_in_lockstep_and_one_by_the_kernel_or_the_box(kind):
    """One run goes through the compiled kernel where numba is installed (its frames are
    the box's: tests/app/test_one_run_frames.py), many through the engine."""
    mdp = maximization_bias()
    alg = ALGORITHMS["double_q_learning"]
    box, update = box_and_update("double_q_learning")
    least = lockstep_from(update)
    assert least == (COMPILED_RUNS if kind == "compiled" else LOCKSTEP_RUNS)
    for runs in sorted({1, 2, max(1, least - 1), least}):
        p = options(alg.params, runs=runs, alpha=0.1, episodes=20, **CONSTANT)
        got = list(alg.run(mdp, p, 2))
        same_run(got, list(repeated(lambda gen, p=p: box(mdp, p, gen), runs, 2)))
        # every shown run has its overlays (the box's, or the kernel's counts of run 0)
        assert all(s.visits is not None and s.td_error is not None for s in got) or (
            kind == "numpy" and runs >= least)
    # the book's value: Q-learning goes left far more often than Double Q-learning early
    left = [np.mean([s.metrics["left_from_a"] for s in
                     list(ALGORITHMS[a].run(mdp, options(ALGORITHMS[a].params, runs=200,
                                                         alpha=0.1, episodes=20, **CONSTANT),
                                            0))])
            for a in ("q_learning", "double_q_learning")]
    assert left[0] > left[1] + 0.1


@pytest.mark.parametrize("make, given", [
    (random_walk, dict(alpha=0.1, q0=0.5, episodes=100, **CONSTANT)),
    # batch updating (S&B 6.3): each run's batch swept to its fixed point after each episode
    (random_walk, dict(alpha=0.001, q0=0.5, episodes=40, batch=True, **CONSTANT)),
    (random_walk, dict(q0=0.5, episodes=40, alpha_schedule="1/n")),  # 1/n step sizes
    (blackjack, dict(episodes=300, policy="stick_20")),  # pi's own draws, several starts
    (maximization_bias, dict(alpha=0.1, episodes=100, **CONSTANT)),  # noise, indicators
    (lambda: rl_core.make_gridworld("cliff"), dict(alpha=0.5, episodes=5, max_steps=30,
                                                   **CONSTANT)),  # cut at max_steps
])
@pytest.mark.parametrize("runs", [2, 5])
def test_td_prediction_in_lockstep_is_the_box_run_by_run(make, given, runs, monkeypatch):
    from rl_core.algorithms.td0 import td0

    monkeypatch.setattr(engine, "AHEAD", 3)  # run 0 held back while it is ahead
    mdp = make()
    p = options(ALGORITHMS["td0"].params, runs=runs, **given)
    expected = list(repeated(lambda gen: td0(mdp, p, gen), runs, 3, (2, 30)))
    same_run(list(engine.td_prediction(mdp, p, 3, (2, 30))), expected)


def test_td_prediction_goes_in_lockstep_from_lockstep_runs():
    from rl_core.algorithms.td0 import td0

    mdp, alg = random_walk(), ALGORITHMS["td0"]
    p = options(alg.params, runs=LOCKSTEP_RUNS, alpha=0.1, q0=0.5, episodes=10, **CONSTANT)
    got = list(alg.run(mdp, p, 1))
    same_run(got, list(repeated(lambda gen: td0(mdp, p, gen), LOCKSTEP_RUNS, 1)))
    # the book's value (Example 6.2): TD's RMS error falls from its start at alpha 0.1
    assert got[-1].metrics["rms_error"] < got[0].metrics["rms_error"]


def test_draws_are_each_run_s_sampler_uniforms_across_blocks():
    draws = engine.Draws([8, 9, 10])
    samplers = [Sampler(blackjack(), np.random.default_rng(seed)) for seed in (8, 9, 10)]
    for i in range(2 * engine.BLOCK + 50):
        rows = np.array([0, 2]) if i % 3 else np.array([1, 2])  # each run at its own pace
        assert draws.uniform(rows).tolist() == [samplers[r].uniform() for r in rows]


@pytest.mark.parametrize("make", [blackjack, maximization_bias])
def test_world_steps_as_the_sampler_steps(make):
    """Stochastic outcomes, several start states, reward noise drawn beside the uniforms."""
    mdp = make()
    world = engine.World(mdp, engine.Draws([5]), 1)
    sampler = Sampler(mdp, np.random.default_rng(5))
    rows = np.array([0])
    for _ in range(3000):
        s = int(world.reset(rows)[0])
        assert s == sampler.reset()
        for _ in range(10):
            a = int(np.random.default_rng(s).integers(mdp.n_actions))
            s_next, r, terminated = world.step(rows, np.array([s]), np.array([a]))
            assert (int(s_next[0]), float(r[0]), bool(terminated[0])) == sampler.step(s, a)
            if terminated[0]:
                break
            s = int(s_next[0])


def test_ties_pick_the_kth_best_as_the_box_does():
    ties = np.array([[True, False, True, True], [False, True, False, False]])
    count = ties.sum(axis=1)
    picks = [engine.Learners._pick(ties, count, np.array([u, u]))[0]
             for u in (0.0, 0.34, 0.67, 0.999)]
    assert picks == [0, 2, 3, 3]
    assert engine.Learners._pick(ties, count, np.array([0.5, 0.5]))[1] == 1


# -- control blocks: Monte Carlo ES and off-policy control ---------------------------------


@pytest.mark.parametrize("name, make, given", [
    ("mc_control_es", blackjack, {"episodes": 5000}),
    ("mc_control_es", blackjack, {"episodes": 3000, "alpha_schedule": "constant",
                                  "alpha": 0.05, "first_visit": False}),
    ("mc_control_es", lambda: rl_core.make_gridworld("sb-4x4"),
     {"episodes": 300, "max_steps": 12, "first_visit": False}),
    ("mc_off_policy_control", blackjack, {"episodes": 5000}),
    ("mc_off_policy_control", lambda: rl_core.make_gridworld("sb-4x4"),
     {"episodes": 200, "max_steps": 30, "epsilon": 0.3, "epsilon_schedule": "linear"}),
])
@pytest.mark.parametrize("compiled", [False] + ([True] if engine.COMPILED else []))
def test_control_blocks_are_the_box_episode_by_episode(name, make, given, compiled,
                                                       monkeypatch):
    """In Python, and (Monte Carlo ES) played by the compiled kernel."""
    monkeypatch.setattr(engine, "COMPILED", compiled)
    mdp, alg = make(), ALGORITHMS[name]
    p = options(alg.params, runs=1, **given)
    blocks = list(alg.blocks(mdp, p, 7))
    assert any(b.span > 1 for b in blocks) and blocks[0].span == 1  # the first frame at once
    assert sum(b.span for b in blocks) == given["episodes"]
    same_run(list(units(blocks)), list(alg.run(mdp, p, 7)))
    # the run's end is the box's end, read from the block itself
    assert blocks[-1].status == "budget_exhausted"


def test_control_blocks_with_indicators_are_the_box():
    """(What the blocks refuse, word for word: test_modelfree_pieces.py.)"""
    mdp = maximization_bias()
    alg = ALGORITHMS["mc_control_es"]
    p = options(alg.params, runs=1, episodes=50)
    same_run(list(alg.blocks(mdp, p, 1)), list(alg.run(mdp, p, 1)))


@pytest.mark.parametrize("name, sweep, values, given", [
    ("sarsa", "alpha", [0.2, 0.5, 0.9], dict(episodes=30, **CONSTANT)),
    ("expected_sarsa", "epsilon", [0.0, 0.1, 0.3], dict(alpha=0.5, episodes=30, **CONSTANT)),
    ("double_q_learning", "alpha", [0.1, 0.4], dict(episodes=12, max_steps=40, **CONSTANT)),
])
def test_a_study_side_by_side_is_each_value_s_own_run(monkeypatch, name, sweep, values, given,
                                                       kind):
    """Every value's per-run window means are those of its own run (the box's), also when
    the values go a few at a time (LANES)."""
    monkeypatch.setattr(engine, "LANES", 7)  # 3 runs a value: 2 values per engine
    mdp = rl_core.make_gridworld("cliff")
    box, update = box_and_update(name)
    p = options(ALGORITHMS[name].params, runs=3, **given)
    snaps = list(engine.study(mdp, p, 4, update, (3, 10), sweep, values))
    assert [s.status for s in snaps].count("budget_exhausted") == 1 == (
        snaps[-1].status == "budget_exhausted")
    per_value = snaps[-1].results["per_value"]
    assert len(per_value) == len(values)
    # the first value alone, its point at the end of its own episodes
    partial = [len(s.results.get("per_value", ())) for s in snaps]
    assert partial[given["episodes"] - 1] == 1 and partial[given["episodes"]] == 0
    for x, got in zip(values, per_value, strict=True):
        q = options(ALGORITHMS[name].params, runs=3, **{**given, sweep: x})
        want = list(repeated(lambda gen, q=q: box(mdp, q, gen), 3, 4, (3, 10)))
        want = want[-1].results["per_run"]
        assert got.keys() == want.keys()
        for key in want:
            assert np.array_equal(got[key], want[key]), (x, key)


def test_runs_do_not_wait_for_the_kernels_while_another_thread_loads_them(monkeypatch):
    """While the server's warm-up thread loads (or first compiles) the kernels, a run takes
    the box or the numpy engine (the same numbers); the loading thread itself, and every run
    once it is done, take the kernels where numba is installed."""
    import threading

    from rl_core.modelfree import runs

    _, update = box_and_update("sarsa")
    gate, seen = threading.Event(), {}
    loader = threading.Thread(target=lambda: (seen.update(own=engine.compiled_ready()),
                                              gate.wait(5)))
    monkeypatch.setattr(engine, "_LOADING", loader)
    loader.start()
    try:
        assert not engine.compiled_ready()
        assert runs.lockstep_from(update) == LOCKSTEP_RUNS
    finally:
        gate.set()
        loader.join()
    assert seen["own"] == engine.COMPILED
    monkeypatch.setattr(engine, "_LOADING", None)
    assert engine.compiled_ready() == engine.COMPILED
    assert runs.lockstep_from(update) == (COMPILED_RUNS if engine.COMPILED else LOCKSTEP_RUNS)


def test_the_warm_up_thread_marks_the_kernels_loading_until_it_is_done():
    thread = engine.warm_in_background()
    assert thread.name == "warm-kernel"
    thread.join(120)
    assert engine._LOADING is None and engine.compiled_ready() == engine.COMPILED


def test_warm_in_background_marks_its_thread_as_loading_before_it_starts(monkeypatch):
    """The mark is set before the thread runs (a request arriving at once must not wait for
    the compile), and only that thread counts as loading."""
    import threading

    gate, inside = threading.Event(), {}

    def slow_warm():
        inside["ready"] = engine.compiled_ready()  # the loader itself may use the kernels
        gate.wait(5)

    monkeypatch.setattr(engine, "warm", slow_warm)
    monkeypatch.setattr(engine, "_LOADING", None)
    thread = engine.warm_in_background()
    try:
        assert engine._LOADING is thread and thread.daemon
        assert not engine.compiled_ready()
    finally:
        gate.set()
        thread.join(5)
    assert inside["ready"] == engine.COMPILED
