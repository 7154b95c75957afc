"""The overlays a run carries (issue 20): a model-free run's visits N(s, a) and a TD method's
|last TD error| per state, on every family's single-run path (boxes and fast paths alike), and
an evaluation's greedy policy with respect to V_k (S&B Figure 4.1's right column)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import rl_core
from rl_core import dp
from rl_core.core.protocol import ALGORITHMS, load, options
from rl_core.core.snapshot import units
from rl_core.envs.blackjack import blackjack
from rl_core.envs.randomwalk import random_walk
from rl_core.modelfree import importance
from rl_core.modelfree.learner import Learner

load()
TD = ("td0", "sarsa", "q_learning", "expected_sarsa", "double_q_learning")
MC = ("mc_prediction", "mc_control", "mc_control_es", "mc_off_policy_prediction",
      "mc_off_policy_control")


def cliff():
    return rl_core.make_gridworld("cliff")


def run(name, mdp, seed=3, blocks=False, **given):
    alg = ALGORITHMS[name]
    p = options(alg.params, **{**({"runs": 1} if alg.runs else {}), **given})
    return list((alg.blocks if blocks else alg.run)(mdp, p, seed))


def counted(steps, mdp) -> np.ndarray:
    """N(s, a) recounted from a trajectory's (s, a) pairs."""
    n = np.zeros((mdp.n_states, mdp.n_actions), dtype=np.int64)
    for s, a in steps:
        n[s, a] += 1
    return n


def taken(snaps) -> list[list[tuple[int, int]]]:
    """Each episode's (S_t, A_t), from a step-by-step run's snapshots of steps taken (not a
    Monte Carlo backward pass's updates, which carry the return g)."""
    out: dict[int, list] = {}
    for snap in snaps:
        t = snap.terms
        if snap.kind == "step" and t is not None and "g" not in t:
            out.setdefault(snap.iteration, []).append((t["s"], t["a"]))
    return [out.get(e, []) for e in range(1, max(out) + 1)]


def episodes_of(snaps):
    return [s for s in units(snaps) if s.kind == "episode"]


STEPPED = [("td0", random_walk(5), {"episodes": 30}),
           ("td0", random_walk(5), {"episodes": 30, "batch": True}),
           ("sarsa", cliff(), {"episodes": 20}),
           ("q_learning", cliff(), {"episodes": 20, "alpha_schedule": "1/n"}),
           ("expected_sarsa", cliff(), {"episodes": 20}),
           ("double_q_learning", cliff(), {"episodes": 20}),
           ("mc_prediction", random_walk(5), {"episodes": 40}),
           ("mc_prediction", random_walk(5), {"episodes": 40, "batch": True}),
           ("mc_prediction", blackjack(), {"episodes": 30, "policy": "stick_20"}),  # 2 actions
           ("mc_control", rl_core.make_gridworld("sb-4x4"), {"episodes": 30, "max_steps": 200}),
           ("mc_control_es", rl_core.make_gridworld("sb-4x4"), {"episodes": 30,
                                                                 "max_steps": 200})]


@pytest.mark.parametrize("name, mdp, given", STEPPED)
def test_visits_sum_to_the_steps_and_are_the_trajectories_counted(name, mdp, given):
    """Kills: a step not counted (or twice), an action counted in another's column, counts
    carried from another episode, a run shown by episodes that counts otherwise, a step's row
    of visits that is not its state's whole row."""
    stepped = run(name, mdp, granularity="step", **given)
    shown = episodes_of(run(name, mdp, blocks=True, **given))  # the fast path where there is one
    trajectories = taken(stepped)
    assert len(shown) == len(trajectories) == given["episodes"]
    so_far = []
    for snap, steps in zip(shown, trajectories, strict=True):
        so_far += steps
        assert snap.visits.dtype == np.int64 and not snap.visits.flags.writeable
        assert snap.visits.sum() == snap.step == len(so_far)
        assert np.array_equal(snap.visits, counted(so_far, mdp))
    # step by step, each step adds one to the action it took, and the first has them whole
    first = next(s for s in stepped if s.kind == "step")
    assert first.visits is not None and first.visits.sum() == 1
    n = np.zeros((mdp.n_states, mdp.n_actions), dtype=np.int64)
    for snap in stepped:
        if snap.kind == "step" and "g" not in snap.terms:
            s, a = snap.terms["s"], snap.terms["a"]
            n[s, a] += 1
            if snap is not first:  # the row of S_t as it is after this step, all of it
                assert list(snap.visits_rows) == [s]
                assert snap.visits_rows[s] == tuple(n[s])


@pytest.mark.parametrize("make, given", [
    (blackjack, {"policy": "stick_20", "episodes": 3000}),
    (lambda: random_walk(5), {"episodes": 300, "first_visit": False}),
    (lambda: rl_core.make_gridworld("sb-4x4"), {"episodes": 40, "max_steps": 400}),
])
def test_mc_prediction_blocks_count_the_box_s_visits(make, given):
    """Kills: a block's visits off by one episode, steps of episodes past the run's end
    counted, the block's first episode's counts lost."""
    mdp = make()
    blocks = run("mc_prediction", mdp, blocks=True, **given)
    assert any(b.span > 1 for b in blocks)
    box = episodes_of(run("mc_prediction", mdp, granularity="step", **given))
    fast = episodes_of(blocks)
    for x, y in zip(fast, box, strict=True):
        assert np.array_equal(x.visits, y.visits), x.iteration
    assert fast[-1].visits.sum() == fast[-1].step


@pytest.mark.parametrize("name, mdp, given", [
    ("mc_control_es", rl_core.make_gridworld("sb-4x4"), {"episodes": 300, "max_steps": 100}),
    ("mc_off_policy_control", rl_core.make_gridworld("sb-4x4"), {"episodes": 300,
                                                                 "max_steps": 100}),
    ("mc_off_policy_control", cliff(), {"episodes": 60}),
])
def test_control_blocks_count_the_box_s_visits(name, mdp, given):
    blocks = run(name, mdp, blocks=True, **given)
    assert any(b.span > 1 for b in blocks)
    box, fast = run(name, mdp, **given), episodes_of(blocks)
    assert len(box) == len(fast)
    for x, y in zip(fast, box, strict=True):
        assert np.array_equal(x.visits, y.visits), x.iteration
        assert x.visits.sum() == x.step


def test_off_policy_control_counts_the_steps_its_episodes_took():
    mdp, given = cliff(), {"episodes": 25}
    shown = run("mc_off_policy_control", mdp, **given)
    p = options(ALGORITHMS["mc_off_policy_control"].params, runs=1, **given)
    from rl_core.algorithms.mc_off_policy_control import weighted_episodes
    play = weighted_episodes(Learner(mdp, p, np.random.default_rng(3)))
    so_far = []
    for e, snap in enumerate(shown, 1):
        so_far += [(s, a) for s, a, _, _ in play(e)[0]]
        assert np.array_equal(snap.visits, counted(so_far, mdp))


@pytest.mark.parametrize("runs", [1, 3])
def test_off_policy_prediction_counts_run_0_s_episodes(runs):
    mdp = blackjack(player_sum=13, dealer=2, usable_ace=True)
    alg = ALGORITHMS["mc_off_policy_prediction"]
    p = options(alg.params, runs=runs, episodes=200)
    shown = list(alg.run(mdp, p, 4))
    pi, b = mdp.policy(p.policy), mdp.policy(p.behaviour)
    replay = importance.Runs(mdp, p, pi, b, importance.ratios(pi, b), np.random.default_rng(4))
    so_far = []
    for snap, (episode, steps, _) in zip(shown, replay.episodes(), strict=True):
        so_far += [(s, a) for s, a, _ in steps]
        assert snap.iteration == episode
        assert np.array_equal(snap.visits, counted(so_far, mdp))
    assert shown[-1].visits.sum() == len(so_far) > 200


# -- TD error -------------------------------------------------------------------------------

def recomputed_td_errors(name, mdp, p, snaps):
    """Each step's TD error recomputed from the book's update, tracking the tables from the
    steps' transitions alone (the step's own terms supply only the transition, A' for Sarsa
    and the estimate Double Q updated)."""
    v = [0.0] * mdp.n_states
    q = [[0.0] * mdp.n_actions for _ in range(mdp.n_states)]
    q1, q2 = [r[:] for r in q], [r[:] for r in q]
    n = [[0] * mdp.n_actions for _ in range(mdp.n_states)]
    last = np.zeros(mdp.n_states)
    eps = p.epsilon if hasattr(p, "epsilon") else 0.0
    for snap in snaps:
        if snap.kind != "step":
            continue
        t = snap.terms
        s, a, r, s2, end = t["s"], t["a"], t["r"], t["s_next"], t["terminated"]
        n[s][a if name != "td0" else 0] += 1
        alpha = p.alpha if p.alpha_schedule == "constant" else 1 / n[s][a if name != "td0" else 0]
        if name == "td0":
            delta = r + (0.0 if end else p.gamma * v[s2]) - v[s]
            v[s] += alpha * delta
        elif name == "double_q_learning":
            qa, qb = (q1, q2) if t["updated_estimate"] == 1 else (q2, q1)
            best = max(qa[s2])
            a_star = t.get("a_star", qa[s2].index(best))
            follow = 0.0 if end else qb[s2][a_star]
            if not end and qa[s2].count(best) > 1:  # a tie: the run broke it at random
                follow = t["bootstrap"]
                assert follow in [qb[s2][i] for i, x in enumerate(qa[s2]) if x == best]
            delta = r + p.gamma * follow - qa[s][a]
            qa[s][a] += alpha * delta
        else:
            if end:
                follow = 0.0
            elif name == "sarsa":
                follow = q[s2][t["a_next"]]
            elif name == "q_learning":
                follow = max(q[s2])
            else:
                row = q[s2]
                follow = (1 - eps) * max(row) + eps * sum(row) / len(row)
            delta = r + p.gamma * follow - q[s][a]
            q[s][a] += alpha * delta
        last[s] = abs(delta)
        got = snap.td_error if snap.td_error is not None else None
        if got is not None:
            assert np.allclose(got, last, rtol=0, atol=1e-12), (snap.iteration, snap.step)
        else:
            assert dict(snap.td_error_rows) == pytest.approx({s: abs(delta)}, abs=1e-12)
    return last


@pytest.mark.parametrize("name, mdp, given", [
    ("td0", random_walk(5), {"episodes": 20, "alpha": 0.1}),
    ("sarsa", cliff(), {"episodes": 15, "alpha": 0.5}),
    ("q_learning", cliff(), {"episodes": 15, "alpha_schedule": "1/n"}),
    ("expected_sarsa", cliff(), {"episodes": 15, "epsilon": 0.2}),
    ("double_q_learning", cliff(), {"episodes": 15}),
])
def test_td_error_is_each_state_s_last_update_s_error(name, mdp, given):
    """Kills: the error before the update kept as the target, its sign kept, a state's error
    overwritten by another's, the last error lost at an episode's end."""
    alg = ALGORITHMS[name]
    p = options(alg.params, runs=1, granularity="step", **given)
    stepped = list(alg.run(mdp, p, 5))
    last = recomputed_td_errors(name, mdp, p, stepped)
    assert last.max() > 0
    shown = run(name, mdp, seed=5, **given)
    assert np.allclose(shown[-1].td_error, last, rtol=0, atol=1e-12)
    assert not shown[-1].td_error.flags.writeable


def test_td_error_by_hand_on_the_cliff():
    """Q-learning's first step from the start of the cliff: Q is 0 everywhere, so
    delta = R + gamma max Q(S', .) - Q(S, A) = -1 (up) or -100 (right, into the cliff)."""
    mdp = cliff()
    first = run("q_learning", mdp, granularity="step", episodes=1)[0]
    s, a = first.terms["s"], first.terms["a"]
    expected = 100.0 if mdp.action_labels[a] == "right" else 1.0
    assert first.td_error[s] == expected
    assert first.td_error.sum() == expected  # no other state updated yet
    assert first.visits[s, a] == 1 == first.visits.sum()


def test_monte_carlo_methods_have_no_td_error_and_lockstep_runs_run_0_s_overlays():
    """Runs in lockstep show run 0's overlays where the compiled kernel counts them (numba),
    as a run of one shows its own, and none from the numpy engine."""
    from rl_core.modelfree import lockstep

    for name in MC:
        mdp = random_walk(5) if "prediction" in name else rl_core.make_gridworld("sb-4x4")
        last = run(name, mdp, episodes=5, **({} if "off_policy" in name else {"max_steps": 50}))
        assert last[-1].td_error is None and last[-1].visits is not None
    many = run("q_learning", cliff(), episodes=3, runs=100)
    one = run("q_learning", cliff(), episodes=3, runs=1)
    if lockstep.COMPILED:  # run 0 of the many is the run of one, overlays and all
        assert np.array_equal(many[-1].visits, one[-1].visits)
        assert np.array_equal(many[-1].td_error, one[-1].td_error)
    else:
        assert many[-1].visits is None and many[-1].td_error is None


def test_the_library_result_carries_the_overlays():
    world = rl_core.make("gridworld", preset="cliff")
    result = rl_core.run("sarsa", world, seed=2, episodes=30)
    assert result.visits.sum() == result.steps
    assert result.td_error.shape == (48,) and result.td_error.max() > 0
    assert result.greedy is None
    assert np.array_equal(result.visits, result.snapshot.visits)
    ev = rl_core.run("policy_evaluation", rl_core.make("gridworld", preset="sb-4x4"), gamma=1)
    assert ev.visits is None and ev.greedy is not None


# -- the greedy policy of an evaluation: S&B Figure 4.1's right column ------------------------

ARROWS = {"↑": "up", "→": "right", "↓": "down", "←": "left"}
ALL = "↑→↓←"
# Figure 4.1 (S&B 2nd ed., p. 77), right column: the greedy policy w.r.t. v_k, row by row;
# T a terminal corner, several arrows a tie.
FIGURE_4_1 = {
    0: ["T", ALL, ALL, ALL, ALL, ALL, ALL, ALL, ALL, ALL, ALL, ALL, ALL, ALL, ALL, "T"],
    1: ["T", "←", ALL, ALL, "↑", ALL, ALL, ALL, ALL, ALL, ALL, "↓", ALL, ALL, "→", "T"],
    2: ["T", "←", "←", ALL, "↑", "↑←", ALL, "↓", "↑", ALL, "→↓", "↓", ALL, "→", "→", "T"],
    3: ["T", "←", "←", "↓←", "↑", "↑←", "↓←", "↓", "↑", "↑→", "→↓", "↓", "↑→", "→", "→",
        "T"],
}
FIGURE_4_1[10] = FIGURE_4_1[3]  # "k = 10" and "k = ∞": the same, optimal, policy


def as_policy(cells, mdp):
    pi = np.zeros((mdp.n_states, mdp.n_actions))
    for s, cell in enumerate(cells):
        if cell == "T":
            continue
        for arrow in cell:
            pi[s, mdp.action_labels.index(ARROWS[arrow])] = 1 / len(cell)
    return pi


def test_the_greedy_policies_of_example_4_1_are_figure_4_1_s():
    """Kills: the greedy policy of the values before the sweep (one sweep late), ties broken
    instead of shared, no k = 0 snapshot, the evaluated policy in place of the greedy one."""
    mdp = rl_core.make_gridworld("sb-4x4")
    snaps = run("policy_evaluation", mdp, gamma=1.0, theta=1e-6)
    by_k = {s.iteration: s for s in snaps}
    assert snaps[0].kind == "start" and snaps[0].iteration == 0 and not snaps[0].v.any()
    for k, cells in FIGURE_4_1.items():
        live = ~mdp.absorbing
        assert np.allclose(by_k[k].greedy[live], as_policy(cells, mdp)[live]), k
    final = snaps[-1]
    assert final.status == "converged"
    assert np.allclose(final.greedy[~mdp.absorbing], as_policy(FIGURE_4_1[3], mdp)[
        ~mdp.absorbing])
    # the evaluated policy is still the random one: greedy is an overlay, not the policy
    assert np.allclose(final.pi, dp.uniform_policy(mdp))


def test_state_by_state_evaluation_shows_greedy_at_each_sweep_s_end_only():
    mdp = rl_core.make_gridworld("sb-4x4")
    snaps = run("policy_evaluation", mdp, gamma=1.0, granularity="state", max_sweeps=3)
    assert snaps[0].kind == "start" and snaps[0].greedy is not None
    assert all(s.greedy is None for s in snaps if s.kind == "backup")
    sweeps = [s for s in snaps if s.kind == "sweep"]
    assert [s.iteration for s in sweeps] == [1, 2, 3]
    for s in sweeps:
        assert np.allclose(s.greedy[~mdp.absorbing], as_policy(FIGURE_4_1[s.iteration], mdp)[
            ~mdp.absorbing])


def test_greedy_of_copies_the_values_it_is_given():
    mdp = rl_core.make_gridworld("sb-4x4")
    v = np.zeros(16)
    later = dp.greedy_of(mdp, 1.0, v)
    v[1] = 5.0  # a later sweep changes V in place: the snapshot keeps its own
    assert np.allclose(later()[~mdp.absorbing], as_policy(FIGURE_4_1[0], mdp)[~mdp.absorbing])
    assert not later().flags.writeable


def test_a_box_given_no_td_flag_keeps_no_td_error():
    mdp = random_walk(5)
    p = SimpleNamespace(**vars(options(ALGORITHMS["td0"].params, runs=1)))
    agent = Learner(mdp, p, np.random.default_rng(0))
    assert "td_error" not in agent.snapshots.overlays()
    assert "td_error" in Learner(mdp, p, np.random.default_rng(0), td=True).snapshots.overlays()
