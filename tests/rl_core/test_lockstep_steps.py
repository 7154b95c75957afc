"""The lockstep engine (modelfree/lockstep.py) and the control blocks (control_blocks.py) over a
few episodes, fast enough for mutation testing (benchmarks/mutation.py runs these for each
mutant): every case of test_lockstep.py cut to a few episodes, the engine's pieces one step at a
time against numbers worked out by hand."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import rl_core
from rl_core.core.mdp import Sampler
from rl_core.core.protocol import ALGORITHMS, options
from rl_core.core.snapshot import units
from rl_core.envs.blackjack import blackjack
from rl_core.envs.maximization_bias import maximization_bias
from rl_core.envs.randomwalk import random_walk
from rl_core.modelfree import lockstep as engine
from rl_core.modelfree.runs import repeated
from tests.rl_core.test_lockstep import CASES, CONSTANT, box_and_update, same_run
from tests.rl_core.test_modelfree_pieces import chain

SHORT = {"episodes": 3}  # each case cut short: 3 episodes of at most 120 steps


@pytest.mark.parametrize("runs", [1, 2])
@pytest.mark.parametrize("name, make, given", CASES)
def test_lockstep_is_the_box_over_a_few_episodes(name, make, given, runs):
    """Run 0's tables, its overlays (the kernel counts them) and the metrics, as the box's."""
    mdp = make()
    box, update = box_and_update(name)
    short = {**given, **SHORT, "max_steps": min(given.get("max_steps") or 120, 120)}
    p = options(ALGORITHMS[name].params, runs=runs, **short)
    expected = list(repeated(lambda gen: box(mdp, p, gen), runs, 11))
    same_run(list(engine.lockstep(mdp, p, 11, update)), expected)


@pytest.mark.parametrize("name, make, given", [c for c in CASES if "max_steps" in c[2]])
def test_the_numpy_engine_cuts_episodes_at_max_steps_as_the_box_does(monkeypatch, name, make,
                                                                    given):
    """The numpy steps (the engine where no kernel serves: numba missing or loading) over
    episodes cut at max_steps. Kills: a step budget off by one, an episode of max_steps + 1."""
    monkeypatch.setattr(engine, "COMPILED", False)
    mdp = make()
    box, update = box_and_update(name)
    p = options(ALGORITHMS[name].params, runs=2, **{**given, **SHORT})
    expected = list(repeated(lambda gen: box(mdp, p, gen), 2, 11))
    assert max(s.metrics["episode_length"] for s in expected if s.kind == "episode") \
        == given["max_steps"]  # the cut is reached
    same_run(list(engine.lockstep(mdp, p, 11, update)), expected)


@pytest.mark.parametrize("name, sweep, values", [
    ("sarsa", "alpha", [0.2, 0.5, 0.9]), ("expected_sarsa", "epsilon", [0.0, 0.3])])
def test_a_short_study_side_by_side_is_each_value_s_own_run(monkeypatch, name, sweep, values):
    monkeypatch.setattr(engine, "LANES", 4)  # 2 runs a value: 2 values per engine
    mdp = rl_core.make_gridworld("cliff")
    box, update = box_and_update(name)
    given = dict(alpha=0.5, episodes=5, max_steps=60, **CONSTANT)
    p = options(ALGORITHMS[name].params, runs=2, **given)
    snaps = list(engine.study(mdp, p, 4, update, (2, 4), sweep, values))
    # compute: the first value alone, then the others two at a time; each group's last
    # snapshot lists the values finished so far
    groups = [values[:1]] + [values[at:at + 2] for at in range(1, len(values), 2)]
    assert [s.iteration for s in snaps] == [e for _ in groups for e in range(1, 6)]
    done = [len(g) for g in groups]
    assert [(s.status, len(s.results.get("per_value", ()))) for s in snaps[:-1]] == [
        (None, sum(done[:i + 1]) if e == 5 else 0)
        for i in range(len(groups)) for e in range(1, 6)][:-1]
    assert all(set(s.results) <= {"per_value"} for s in snaps[:-1])
    assert [s.note for s in snaps[4::5]] == [
        f"Episode 5 at {sweep} = " + ", ".join(f"{x:g}" for x in g) for g in groups]
    last = snaps[-1]
    assert last.status == "budget_exhausted" and last.kind == "step" and last.step == 5
    assert last.results["outcome"] == f"finished: 5 episodes at each of {len(values)} values"
    assert snaps[0].note == f"Episode 1 at {sweep} = {values[0]:g}"
    per_value = last.results["per_value"]
    assert len(per_value) == len(values)
    for x, got in zip(values, per_value, strict=True):
        q = options(ALGORITHMS[name].params, runs=2, **{**given, sweep: x})
        want = list(repeated(lambda gen, q=q: box(mdp, q, gen), 2, 4, (2, 4)))[-1]
        assert got.keys() == want.results["per_run"].keys()
        for key, value in want.results["per_run"].items():
            assert np.array_equal(got[key], value), (x, key)
    p = options(ALGORITHMS[name].params, runs=3, **given)  # 3 runs a value: one per engine
    notes = {s.note for s in engine.study(mdp, p, 4, update, (2, 4), sweep, values[:2])}
    assert notes == {f"Episode {e} at {sweep} = {x:g}" for e in range(1, 6) for x in values[:2]}


@pytest.mark.parametrize("make", [blackjack, maximization_bias])
def test_world_steps_as_the_sampler_steps_for_a_few_episodes(make):
    """Stochastic outcomes, several start states, reward noise drawn beside the uniforms, two
    runs at their own pace (run 1 steps twice as often)."""
    mdp = make()
    world = engine.World(mdp, engine.Draws([5, 6]), 2)
    samplers = [Sampler(mdp, np.random.default_rng(seed)) for seed in (5, 6)]
    pick = np.random.default_rng(0)
    s = world.reset(np.array([0, 1]))
    assert s.tolist() == [samplers[0].reset(), samplers[1].reset()]
    for i in range(300):
        rows = np.array([0, 1]) if i % 2 else np.array([1])
        a = pick.integers(mdp.n_actions, size=len(rows))
        s_next, r, terminated = world.step(rows, s[rows], a)
        for j, run in enumerate(rows.tolist()):
            want = samplers[run].step(int(s[run]), int(a[j]))
            assert (int(s_next[j]), float(r[j]), bool(terminated[j])) == want
        s[rows] = s_next
        ends = rows[terminated]
        if ends.size:
            s[ends] = world.reset(ends)
            assert s[ends].tolist() == [samplers[run].reset() for run in ends.tolist()]


def learners(runs: int = 2, **given) -> engine.Learners:
    mdp = chain()
    p = options(ALGORITHMS["q_learning"].params, **{**CONSTANT, **given})
    return engine.Learners(mdp, p, runs, engine.Draws(list(range(runs))))


def test_learners_start_at_q0_absorbing_at_zero_and_forbidden_at_minus_infinity():
    L = learners(q0=2.0)
    assert L.q.shape == (2, 3, 3)
    assert L.q[1].tolist() == [[2.0, 2.0, -np.inf], [2.0, 2.0, 2.0], [0.0, 0.0, 0.0]]
    assert L.actions[0, :2].tolist() == [0, 1] and L.n_allowed.tolist() == [2, 3, 3]
    assert L.n is None and L.alphas.tolist() == [0.1, 0.1]


def test_a_one_over_n_step_size_counts_this_visit_per_run():
    L = learners(alpha_schedule="1/n")
    assert L.alphas is None and L.n.shape == (2, 3, 3)
    rows, s, a = np.array([0, 1]), np.array([0, 0]), np.array([1, 1])
    assert L.alpha(rows, s, a).tolist() == [1.0, 1.0]  # the first visit: 1/1, not 1/0
    assert L.alpha(np.array([1]), np.array([0]), np.array([1])).tolist() == [0.5]
    assert L.alpha(rows, s, a).tolist() == [0.5, 1 / 3]  # each run counts its own visits
    assert L.n[:, 0, 1].tolist() == [2, 3] and L.n.sum() == 5


def test_each_runs_own_constant_alpha():
    L = learners(runs=3)
    L.alphas = np.array([0.1, 0.2, 0.3])
    assert L.alpha(np.array([2, 0]), np.array([0, 1]), np.array([0, 0])).tolist() == [0.3, 0.1]


def test_update_moves_only_the_pair_of_each_given_run():
    L = learners(runs=3)
    L.q[:] = 0.0
    L.update(L.q, np.array([2, 0]), np.array([1, 0]), np.array([2, 1]), np.array([4.0, -2.0]),
             np.array([0.5, 0.25]))
    changed = {tuple(x) for x in np.argwhere(L.q != 0.0)}
    assert changed == {(2, 1, 2), (0, 0, 1)}
    assert L.q[2, 1, 2] == 2.0 and L.q[0, 0, 1] == -0.5
    L.update(L.q, np.array([2]), np.array([1]), np.array([2]), np.array([4.0]), np.array([0.5]))
    assert L.q[2, 1, 2] == 3.0  # old + alpha (target - old), from the new old


def test_rows_of_gathers_each_runs_row():
    L = learners(runs=3)
    L.q = np.arange(27.0).reshape(3, 3, 3)
    got = L.rows_of(L.q, np.array([2, 0, 1]), np.array([1, 2, 0]))
    assert got.tolist() == [L.q[2, 1].tolist(), L.q[0, 2].tolist(), L.q[1, 0].tolist()]


def test_expected_is_the_epsilon_greedy_mean_over_allowed_actions():
    L = learners(runs=2)
    L.q[0, 0, :2] = [1.0, 3.0]  # state 0 allows two actions; the third is -inf
    L.q[1, 1] = [1.0, 2.0, 6.0]
    got = L.expected(np.array([0, 1]), np.array([0, 1]), np.array([0.2, 0.5]))
    assert got[0] == pytest.approx(0.8 * 3.0 + 0.2 * (1.0 + 3.0) / 2, abs=1e-12)
    assert got[1] == pytest.approx(0.5 * 6.0 + 0.5 * 9.0 / 3, abs=1e-12)


def test_argmax_draws_only_among_the_tied_best():
    L = learners(runs=3)
    values = np.array([[0.0, 2.0, 2.0], [5.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    rows = np.array([0, 1, 2])
    seen = [set(), set(), set()]
    for _ in range(200):
        for i, x in enumerate(L.argmax(rows, values).tolist()):
            seen[i].add(x)
    assert seen == [{1, 2}, {0}, {0, 1, 2}]  # the only best takes no draw


def test_argmax_uses_the_tied_runs_own_uniforms():
    L = learners(runs=2)
    values = np.array([[0.0, 1.0, 1.0], [3.0, 1.0, 1.0]])
    mirror = engine.Draws([0, 1])
    picks = L.argmax(np.array([0, 1]), values)
    u = mirror.uniform(np.array([0]))  # run 0 is tied and draws; run 1 draws nothing
    assert picks.tolist() == [1 + int(u[0] * 2), 0]
    assert mirror.uniform(np.array([1])) == L.uniform(np.array([1]))  # run 1's stream intact


def test_epsilon_greedy_explores_with_probability_epsilon_among_allowed_actions():
    L = learners(runs=1000)
    L.q[:, 1] = [0.0, 1.0, 0.0]  # the only best in state 1: action 1
    rows, s = np.arange(1000), np.ones(1000, dtype=np.intp)
    a = L.epsilon_greedy(rows, s, np.full(1000, 0.3))
    # action 1 with probability 0.7 + 0.3 / 3, each other one 0.1: 1000 draws, SE <= 0.015
    share = np.bincount(a, minlength=3) / 1000
    assert abs(share[1] - 0.8) < 0.05 and abs(share[0] - 0.1) < 0.04
    assert abs(share[2] - 0.1) < 0.04
    a = L.epsilon_greedy(rows, np.zeros(1000, dtype=np.intp), np.ones(1000))
    assert set(a.tolist()) == {0, 1}  # state 0 allows two actions only
    a = L.epsilon_greedy(rows, s, np.zeros(1000))
    assert set(a.tolist()) == {1}  # epsilon 0: greedy, its only best


def test_epsilon_greedy_draws_as_the_box_draws():
    """One uniform to explore, then a second only to explore or to break a tie."""
    L = learners(runs=4)
    L.q[:, 1] = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0]]
    mirror = engine.Draws([0, 1, 2, 3])
    rows, s = np.arange(4), np.ones(4, dtype=np.intp)
    eps = np.array([0.0, 0.0, 1.0, 0.0])
    a = L.epsilon_greedy(rows, s, eps)
    u1 = mirror.uniform(rows)
    u2 = mirror.uniform(np.array([1, 2, 3]))
    assert u1[2] < 1.0
    assert a.tolist() == [1, int(u2[0] * 2), int(u2[1] * 3), int(u2[2] * 3)]
    assert L.uniform(rows).tolist() == mirror.uniform(rows).tolist()  # no draw more, no less


def test_draws_keep_each_runs_stream_and_normals_apart():
    draws = engine.Draws([3, 4])
    rng = [np.random.default_rng(3), np.random.default_rng(4)]
    u = [rng[0].random(engine.BLOCK), rng[1].random(engine.BLOCK)]
    assert draws.uniform(np.array([1])).tolist() == [u[1][0]]
    assert draws.uniform(np.array([0, 1])).tolist() == [u[0][0], u[1][1]]
    z = rng[0].standard_normal(engine.BLOCK)  # the normals' block comes after the uniforms'
    assert draws.normal(np.array([0])).tolist() == [z[0]]
    assert draws.uniform(np.array([0])).tolist() == [u[0][1]]


def test_world_resets_to_the_only_start_without_a_draw_and_marks_first_actions():
    mdp = maximization_bias()
    world = engine.World(mdp, engine.Draws([1, 2]), 2)
    (name, (ws, wanted)), = mdp.indicators.items()
    rows = np.array([0, 1])
    s = world.reset(rows)
    assert s.tolist() == [ws, ws] == [int(np.flatnonzero(mdp.start)[0])] * 2
    assert world.draws._u[1].tolist() == [engine.BLOCK, engine.BLOCK]  # no uniform drawn
    other = 1 - wanted
    world.step(rows, s, np.array([wanted, other]))
    assert world.marks[name].tolist() == [1.0, 0.0]
    world.step(rows, s, np.array([other, wanted]))  # not the first action any more
    assert world.marks[name].tolist() == [1.0, 0.0]
    world.reset(np.array([0]))
    assert world.marks[name].tolist() == [0.0, 0.0] and world.seen[ws].tolist() == [False, True]


def test_the_deterministic_chain_steps_as_its_model_says():
    mdp = chain()
    world = engine.World(mdp, engine.Draws([0]), 3)
    rows = np.array([0, 1, 2])
    s_next, r, terminated = world.step(rows, np.array([0, 0, 1]), np.array([0, 1, 2]))
    assert s_next.tolist() == [1, 2, 2] and r.tolist() == [1.0, 5.0, -1.0]
    assert terminated.tolist() == [False, True, True]
    assert world.sd is None and not world.stochastic.any()


def test_a_lockstep_episode_by_hand_on_the_chain():
    """Greedy Q-learning (epsilon 0) from Q = 0, alpha 0.5, gamma 0.9: each step draws one
    uniform to explore and one to break the tie among the equal actions; the terminal step
    does not bootstrap."""
    mdp = chain()
    _, update = box_and_update("q_learning")
    p = options(ALGORITHMS["q_learning"].params, runs=1, episodes=1, epsilon=0.0, alpha=0.5,
                gamma=0.9, **CONSTANT)
    u = np.random.default_rng(0).random(8)
    q = np.zeros((3, 3))
    q[0, 2] = -np.inf
    s, g, t, i = 0, 0.0, 0, 0
    while True:
        best = np.flatnonzero(q[s] == q[s].max())
        i += 1  # the uniform compared with epsilon
        a = int(best[int(u[i] * len(best))]) if len(best) > 1 else int(best[0])
        i += len(best) > 1
        (_, s_next, r, terminated), = [x for x in rl_core.core.mdp.to_model(mdp)[s][a]]
        bootstrap = 0.0 if terminated else q[s_next].max()
        q[s, a] += 0.5 * (r + 0.9 * bootstrap - q[s, a])
        s, g, t = s_next, g + r, t + 1
        if terminated:
            break
    snap, = engine.lockstep(mdp, p, 0, update)
    assert snap.q.tolist() == q.tolist()
    assert (snap.metrics["episode_return"], snap.metrics["episode_length"]) == (g, t)
    assert set(snap.metrics) == {"episode_return", "episode_length", "epsilon"}  # no SE
    assert type(snap.metrics["episode_length"]) is int  # as the box's (a frame says 2, not 2.0)
    assert snap.status == "budget_exhausted"


def test_lockstep_metrics_are_the_mean_and_standard_error_over_the_runs():
    mdp = chain()
    _, update = box_and_update("sarsa")
    p = options(ALGORITHMS["sarsa"].params, runs=3, episodes=3, epsilon=0.5, alpha=0.5,
                **CONSTANT)
    one = [list(engine.lockstep(mdp, SimpleNamespace(**{**vars(p), "runs": 1}), 7 + i,
                                update)) for i in range(3)]
    snaps = list(engine.lockstep(mdp, p, 7, update))
    for e, snap in enumerate(snaps):
        returns = [run[e].metrics["episode_return"] for run in one]
        assert snap.metrics["episode_return"] == pytest.approx(np.mean(returns), abs=1e-12)
        assert snap.metrics["episode_return_se"] == pytest.approx(
            np.std(returns, ddof=1) / np.sqrt(3), abs=1e-12)
        assert isinstance(snap.metrics["episode_length"], float)
        assert snap.metrics["episode_length"] == np.mean(
            [run[e].metrics["episode_length"] for run in one])
        assert snap.q.tolist() == one[0][e].q.tolist()  # run 0's table


def test_control_blocks_are_the_box_over_a_few_episodes():
    for name, given in (("mc_control_es", {"episodes": 40}),
                        ("mc_off_policy_control", {"episodes": 40, "epsilon": 0.3,
                                                   "epsilon_schedule": "linear"})):
        mdp, alg = blackjack(), ALGORITHMS[name]
        p = options(alg.params, runs=1, **given)
        blocks = list(alg.blocks(mdp, p, 7))
        assert [b.span for b in blocks] == [1, 2, 4, 8, 16, 9]
        same_run(list(units(blocks)), list(alg.run(mdp, p, 7)))
        assert blocks[-1].status == "budget_exhausted"


@pytest.mark.parametrize("name", ["mc_control_es", "mc_off_policy_control"])
def test_control_blocks_with_indicators_are_the_box_episode_by_episode(name):
    mdp, alg = maximization_bias(), ALGORITHMS[name]
    p = options(alg.params, runs=1, episodes=12)
    blocks = list(alg.blocks(mdp, p, 1))
    assert [b.span for b in blocks] == [1] * 12
    same_run(blocks, list(alg.run(mdp, p, 1)))


def test_the_kernel_s_greedy_tables_are_the_reference_s():
    """Run 0's Q, greedy policy and V from the compiled twin of snapshots.greedy_tables:
    the same numbers (ties within 1e-12 sharing, forbidden actions at -inf), read-only."""
    if not engine.COMPILED:
        pytest.skip("numba is not installed")
    from rl_core.modelfree import compiled
    from rl_core.modelfree.snapshots import greedy_tables

    mdp = rl_core.make_gridworld("cliff")
    rng = np.random.default_rng(4)
    for trial in range(200):
        q = rng.integers(-2, 3, size=(mdp.n_states, 4)) * [1.0, 0.5, 1e-13][trial % 3]
        q = q + (rng.normal(size=q.shape) * 1e-13 if trial % 4 == 0 else 0.0)
        if trial % 5 == 0:
            q[rng.random(q.shape) < 0.2] = -np.inf
            q[:, 0] = 0.0
        want = greedy_tables(q.ravel().tolist(), mdp)
        got = compiled.greedy_tables(q.ravel().copy(), 4)
        for x, y in zip(got, want, strict=True):
            assert np.array_equal(x, y) and x.shape == y.shape and not x.flags.writeable


def test_repeat_gives_many_runs_to_the_method_s_own_engine_and_the_rest_to_the_box():
    """TD(0)'s ``repeat(td0, many=td_prediction)``, made here (not at the registry's import)
    so that mutation testing sees this test reach it: from LOCKSTEP_RUNS runs shown by episode
    the method's engine gets the world, the options, the seed and the window; fewer runs, and
    steps, go to the box (with the window's per-run means)."""
    from rl_core.algorithms.td0 import td0
    from rl_core.modelfree.runs import LOCKSTEP_RUNS, repeat

    calls = []

    def many(mdp, p, seed, window):
        calls.append((mdp, p, seed, window))
        yield from engine.td_prediction(mdp, p, seed, window)

    mdp, params = random_walk(), ALGORITHMS["td0"].params + ALGORITHMS["td0"].hidden
    run = repeat(td0, many=many)
    for runs, granularity in ((LOCKSTEP_RUNS, "episode"), (3, "episode"),
                              (LOCKSTEP_RUNS, "step")):
        p = options(params, runs=runs, episodes=1, alpha=0.1, q0=0.5, granularity=granularity,
                    per_run_window="1:1", **CONSTANT)
        calls.clear()
        got = list(run(mdp, p, 4))
        assert len(got[-1].results["per_run"]["episode_return"]) == runs
        if granularity == "step":
            assert not calls and {s.kind for s in got} == {"step", "episode"}
        elif runs == LOCKSTEP_RUNS:
            assert calls == [(mdp, p, 4, (1, 1))]
        else:
            assert not calls
            same_run(got, list(repeated(lambda gen, p=p: td0(mdp, p, gen), runs, 4, (1, 1))))


@pytest.mark.parametrize("compiled", [False, True])
def test_repeat_goes_to_the_engine_from_exactly_lockstep_from_runs(monkeypatch, compiled):
    """At the threshold itself (lockstep_from), the engine's frames and a study side by side
    (half the threshold's runs of each of 2 values); one run fewer, the box's. The numpy
    engine (from LOCKSTEP_RUNS) shows no overlays, the box its visits; the compiled kernel
    (from 1 run) shows run 0's, the box's own: there the engine's frames are told from the
    box's by the kernel's Lanes alone."""
    from rl_core.modelfree import compiled as kernels
    from rl_core.modelfree.runs import lockstep_from, repeat

    if compiled and not engine.COMPILED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(engine, "COMPILED", compiled)
    made = []
    if compiled:
        lanes = kernels.Lanes
        monkeypatch.setattr(kernels, "Lanes", lambda *a: made.append(1) or lanes(*a))
    box, update = box_and_update("q_learning")
    run = repeat(box, lockstep=update)
    least = lockstep_from(update)
    params = ALGORITHMS["q_learning"].params + ALGORITHMS["q_learning"].hidden
    for runs in (least, least - 1):
        if runs < 1:
            continue
        made.clear()
        p = options(params, runs=runs, episodes=1, alpha=0.5, **CONSTANT)
        last = list(run(chain(), p, 0))[-1]
        if compiled:
            assert bool(made) == (runs == least) and last.visits is not None
        else:
            assert (last.visits is None) == (runs == least)
    if least % 2 == 0:
        p = options(params, runs=least // 2, episodes=1, per_run_window="1:1", **CONSTANT)
        p.per_value = ("alpha", [0.1, 0.9])
        assert "per_value" in list(run(chain(), p, 0))[-1].results


def test_following_draws_a_policy_s_own_outcomes_as_the_box_s_sampler_does():
    """TD prediction's Following for a policy that is neither equiprobable nor deterministic,
    with zeros before and between its outcomes (a cumulative sum must skip them): each run's
    action is the one policies.policy_sampler draws from the same generator."""
    from rl_core.modelfree import policies

    mdp, runs = chain(), 4
    pi = np.array([[0.0, 0.3, 0.7], [0.5, 0.0, 0.5], [0.0, 0.0, 1.0]])
    follow = engine.Following(mdp, pi, engine.Draws(list(range(runs))))
    boxes = [policies.policy_sampler(pi, Sampler(mdp, np.random.default_rng(r)).uniform)
             for r in range(runs)]
    rows, taken = np.arange(runs), set()
    for step in range(60):
        s = np.array([(step + r) % 3 for r in range(runs)])
        got = follow(rows, s).tolist()
        assert got == [boxes[r](int(s[r])) for r in range(runs)]
        taken.update(zip(s.tolist(), got, strict=True))
    assert taken == {(0, 1), (0, 2), (1, 0), (1, 2), (2, 2)}  # every outcome, only those


def wide():
    """One state of 20 actions, every third forbidden, each ending the episode with reward a."""
    from rl_core.core.mdp import from_model

    n_a = 20
    model = {0: {a: [(1.0, 1, float(a), True)] for a in range(n_a)},
             1: {a: [(1.0, 1, 0.0, True)] for a in range(n_a)}}
    allowed = np.ones((2, n_a), dtype=bool)
    allowed[0, ::3] = False
    return from_model(model, start=[1.0, 0.0], action_labels=[f"a{a}" for a in range(n_a)],
                      allowed=allowed)


def test_following_keeps_the_allowed_actions_in_order_in_a_wide_row():
    """20 actions, every third one forbidden (a sort that is not stable reorders the allowed
    ones of a row this long, numpy's quicksort from 17): the equiprobable policy's k-th
    allowed action, and a policy's own outcomes, are the box's."""
    from rl_core.modelfree import policies
    from rl_core.modelfree.table import Table

    mdp = wide()
    n_a, allowed = mdp.n_actions, mdp.allowed
    skewed = mdp.policy("random").copy()
    skewed[0] = np.where(allowed[0], np.arange(n_a) + 1.0, 0.0)
    skewed[0] /= skewed[0].sum()
    actions = Table(mdp, 0.0, None).actions
    for pi in (mdp.policy("random"), skewed):
        follow = engine.Following(mdp, pi, engine.Draws([0, 1]))
        boxes = [policies.following(pi, mdp, actions,
                                    Sampler(mdp, np.random.default_rng(r)).uniform)
                 for r in (0, 1)]
        got = [follow(np.arange(2), np.zeros(2, dtype=np.intp)).tolist() for _ in range(200)]
        assert got == [[boxes[0](0), boxes[1](0)] for _ in range(200)]
        assert {a for pair in got for a in pair} == set(actions[0])


def test_a_study_of_more_runs_than_half_the_lanes_runs_one_value_at_a_time():
    """LANES // runs is 1 from LANES // 2 + 1 runs: each value is then an engine of its own,
    so a study of three values shows three groups, each value's point as it finishes."""
    from rl_core.modelfree.runs import repeat

    box, update = box_and_update("sarsa")
    params = ALGORITHMS["sarsa"].params + ALGORITHMS["sarsa"].hidden
    p = options(params, runs=engine.LANES // 2 + 1, episodes=1, per_run_window="1:1",
                **CONSTANT)
    p.per_value = ("alpha", [0.1, 0.5, 0.9])
    snaps = list(repeat(box, lockstep=update)(chain(), p, 0))
    assert [len(s.results["per_value"]) for s in snaps] == [1, 2, 3]


def test_td_prediction_in_lockstep_with_1_over_n_a_wall_and_no_exact_values_is_the_box():
    """TD(0) in lockstep against its box on worlds the book cases miss: 1/n step sizes (the
    engine's own visit counts), a wall (absorbing, never entered: not a live state of the RMS
    error), a policy that never ends (no v_pi: no RMS error at all), and a terminal state that
    is also a start state (its V moves: no bootstrap from it, step by step or in a batch)."""
    from rl_core.algorithms.td0 import td0
    from rl_core.core.mdp import from_model

    end = [(1.0, 2, 0.0, True)]
    wall = [(1.0, 3, 0.0, True)]
    walled = from_model({0: {0: [(0.5, 1, 1.0, False), (0.5, 2, 0.0, True)]},
                         1: {0: [(0.5, 0, 0.0, False), (0.5, 2, 2.0, True)]},
                         2: {0: end}, 3: {0: wall}},
                        start=[1.0, 0.0, 0.0, 0.0], action_labels=("go",))
    assert walled.absorbing.tolist() == [False, False, True, True]
    assert walled.terminal.tolist() == [False, False, True, False]
    loop = from_model({0: {0: [(1.0, 1, 1.0, False)]}, 1: {0: [(1.0, 0, 2.0, False)]}},
                      start=[1.0, 0.0], action_labels=("go",))
    # an episode ends on entering state 1, where others start: a terminal state whose V
    # moves, which the update must not bootstrap from (nor a batch's)
    ends_in_a_start = from_model({0: {0: [(1.0, 1, 1.0, True)]},
                                  1: {0: [(0.5, 0, 0.0, False), (0.5, 2, 3.0, True)]},
                                  2: {0: end}},
                                 start=[0.5, 0.5, 0.0], action_labels=("go",))
    assert ends_in_a_start.terminal[1] and not ends_in_a_start.absorbing[1]
    params = ALGORITHMS["td0"].params + ALGORITHMS["td0"].hidden
    for mdp, given in ((walled, {"alpha_schedule": "1/n", "gamma": 0.9}),
                       (walled, {"alpha": 0.3, **CONSTANT}),
                       (loop, {"alpha": 0.3, "max_steps": 5, "gamma": 1.0, **CONSTANT}),
                       (ends_in_a_start, {"alpha": 0.5, **CONSTANT}),
                       (ends_in_a_start, {"alpha": 0.01, "batch": True, **CONSTANT})):
        for runs in (3, 1):  # one run: its own metrics, no standard errors
            p = options(params, runs=runs, episodes=4, **given)
            got = list(engine.td_prediction(mdp, p, 2))
            same_run(got, list(repeated(lambda gen, p=p, mdp=mdp: td0(mdp, p, gen), runs, 2)))
            assert ("rms_error" in got[-1].metrics) == (mdp is not loop)
            assert ("episode_return_se" in got[-1].metrics) == (runs > 1)


def test_exploring_starts_blocks_start_only_in_live_states_and_allowed_actions():
    """Monte Carlo ES by the compiled kernel against its box on a maze (walls: absorbing,
    never entered, no exploring start there), on the chain (state 0 forbids a2: the
    kernel's actions of a state are its allowed ones, in order) and on a row of 20 actions
    (in order there too: a stable sort)."""
    alg = ALGORITHMS["mc_control_es"]
    for mdp in (rl_core.make_gridworld("maze"), chain(), wide()):
        p = options(alg.params, runs=1, episodes=12, max_steps=30)
        same_run(list(units(alg.blocks(mdp, p, 3))), list(alg.run(mdp, p, 3)))


def test_exploring_starts_blocks_draw_reward_noise_and_grow_their_journal():
    """Monte Carlo ES's compiled blocks against the box where the kernel must ask for more:
    normals for reward noise (the chain with sd 0.5 on every reward: a block of them drawn
    when the run first needs one), and room for a block's visits (16 episodes of up to 150
    steps on the maze: more than the journal's first 1024 entries)."""
    from dataclasses import replace

    alg = ALGORITHMS["mc_control_es"]
    base = chain()
    noisy = replace(base, reward_sd=np.full(base.prob.shape[:2], 0.5))
    for mdp, given in ((noisy, {"episodes": 40, "max_steps": 30}),
                       (rl_core.make_gridworld("maze"), {"episodes": 31, "max_steps": 150})):
        p = options(alg.params, runs=1, **given)
        same_run(list(units(alg.blocks(mdp, p, 3))), list(alg.run(mdp, p, 3)))


@pytest.mark.parametrize("compiled", [False, True])
def test_exploring_starts_blocks_played_by_python_or_the_kernel_are_the_box(monkeypatch,
                                                                           compiled):
    """Monte Carlo ES's blocks with the compiled player (numba) and with the Python one
    (exploring_starts, unwatched: what runs without numba): both the box's episodes."""
    if compiled and not engine.COMPILED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(engine, "COMPILED", compiled)
    mdp, alg = blackjack(), ALGORITHMS["mc_control_es"]
    p = options(alg.params, runs=1, episodes=30)
    blocks = list(alg.blocks(mdp, p, 5))
    assert len(blocks) < 30  # blocks, not one snapshot an episode
    same_run(list(units(blocks)), list(alg.run(mdp, p, 5)))


def test_exploring_starts_blocks_step_by_step_are_the_box_s_steps():
    """Asked for steps, Monte Carlo ES's blocks are the box's step snapshots themselves."""
    mdp, alg = rl_core.make_gridworld("sb-4x4"), ALGORITHMS["mc_control_es"]
    p = options(alg.params, runs=1, episodes=3, max_steps=20, granularity="step")
    blocks = list(alg.blocks(mdp, p, 2))
    assert {b.kind for b in blocks} == {"step", "episode"} and all(b.span == 1 for b in blocks)
    same_run(blocks, list(alg.run(mdp, p, 2)))
