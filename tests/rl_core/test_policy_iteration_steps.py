"""Policy iteration's steps as a learner follows them (S&B section 4.3, Example 4.1 and
Figure 4.1): evaluation sweeps to theta, an improvement that names how many states changed,
and the stable policy at the end, each checked against values computed here."""

from __future__ import annotations

import numpy as np
import pytest

import rl_core
from rl_core.core.mdp import to_model
from rl_core.core.protocol import algorithms, options

PI = algorithms()["policy_iteration"]

# v of the equiprobable random policy on the 4x4 grid (Figure 4.1, k = infinity)
V_RANDOM = [0, -14, -20, -22, -14, -18, -20, -20, -20, -20, -18, -14, -22, -20, -14, 0]
# v*: minus the number of steps to the nearer corner
V_STAR = [0, -1, -2, -3, -1, -2, -3, -2, -2, -3, -2, -1, -3, -2, -1, 0]


def q_by_hand(mdp, v, gamma):
    """q(s, a) = sum p(s', r|s, a) [r + gamma V(s')], no bootstrap past a terminal."""
    model = to_model(mdp)
    return np.array([[sum(p * (r + (0.0 if done else gamma * v[s2]))
                          for p, s2, r, done in model[s][a]) for a in sorted(model[s])]
                     for s in range(mdp.n_states)])


def best(q):
    return q >= q.max(axis=1, keepdims=True) - 1e-9


def run(mdp, **given):
    return list(PI.run(mdp, options(PI.params, **given), 0))


def improvements(snaps):
    """(the sweeps before it, the improvement) for each improvement of the run."""
    out, sweeps = [], []
    for snap in snaps:
        if snap.kind == "sweep":
            sweeps.append(snap)
        else:
            out.append((sweeps, snap))
            sweeps = []
    assert not sweeps
    return out


def test_figure_4_1_evaluate_random_then_one_improvement_is_optimal():
    """From the random policy: sweeps 1..n evaluate it to theta (V = Figure 4.1's v_random);
    the improvement after sweep n makes every non-terminal state greedy (14 changed: none of
    them had all four actions tied); evaluating that policy, from v_random, gives v*, and the
    next improvement finds the policy stable, with the optimal actions in the result."""
    mdp = rl_core.make_gridworld("sb-4x4")
    snaps = run(mdp, gamma=1.0, theta=1e-9)
    steps = improvements(snaps)
    assert len(steps) == 2
    pi = np.full((16, 4), 0.25)
    n = 0
    for i, (sweeps, imp) in enumerate(steps):
        assert [s.iteration for s in sweeps] == list(range(n + 1, n + len(sweeps) + 1))
        n += len(sweeps)
        assert all(s.metrics["delta"] >= 1e-9 for s in sweeps[:-1])
        assert sweeps[-1].metrics["delta"] < 1e-9
        v = np.asarray(imp.v)
        assert v == pytest.approx(sweeps[-1].v, abs=0)
        assert v == pytest.approx(V_RANDOM if i == 0 else V_STAR, abs=1e-7)
        q = q_by_hand(mdp, v, 1.0)
        assert np.asarray(imp.q) == pytest.approx(q, abs=1e-9)
        top = best(q)
        assert np.asarray(imp.pi) == pytest.approx(top / top.sum(axis=1, keepdims=True))
        changed = [s for s in range(16) if np.abs(np.asarray(imp.pi)[s] - pi[s]).max() > 1e-9]
        assert imp.iteration == n and imp.updated == tuple(changed)
        pi = np.asarray(imp.pi)
        if i == 0:
            assert changed == list(range(1, 15))
            assert imp.note == f"Improvement after sweep {n}: policy changed in 14 states"
            assert imp.status is None
    last = snaps[-1]
    assert last.status == "policy_stable"
    assert last.note == (f"Improvement after sweep {n}: policy stable. "
                         "The greedy policy is optimal.")
    assert last.results["outcome"] == "The greedy policy is optimal."
    optimal = last.results["optimal_actions"]
    assert optimal[0] == optimal[15] == []  # terminal corners: nothing to choose
    assert optimal[1] == [3] and sorted(optimal[5]) == [0, 3]  # left; up or left
    for s in range(1, 15):  # every optimal action moves one step nearer a corner
        assert optimal[s] == np.flatnonzero(best(q_by_hand(mdp, V_STAR, 1.0))[s]).tolist()


def test_random_ties_keep_a_choice_that_is_still_best():
    """With ties broken at random each improvement picks one best action per state; at the
    end the stable policy is the one just evaluated (a state keeps its choice while it is
    still among the best), so the last improvement changes no state."""
    mdp = rl_core.make_gridworld("sb-4x4")
    for seed in range(3):
        snaps = list(PI.run(mdp, options(PI.params, gamma=1.0, theta=1e-9, ties="random"),
                            seed))
        steps = improvements(snaps)
        for _, imp in steps:
            pi = np.asarray(imp.pi)[1:15]  # (the corners keep their first, uniform, row)
            assert set(np.unique(pi)) == {0.0, 1.0} and (pi.sum(axis=1) == 1).all()
            q = q_by_hand(mdp, np.asarray(imp.v), 1.0)[1:15]
            assert best(q)[pi == 1].all()  # each choice is a best action
        (_, before), (_, last) = steps[-2], steps[-1]
        assert last.status == "policy_stable" and last.updated == ()
        assert np.array_equal(last.pi, before.pi)
        assert last.note.startswith(f"Improvement after sweep {last.iteration}: policy stable")


def test_the_sweep_budget_counts_the_sweeps_of_every_evaluation():
    """A budget that runs out during the second evaluation ends the run there, after the
    first improvement, at exactly that many sweeps in all."""
    mdp = rl_core.make_gridworld("sb-4x4")
    first = len(improvements(run(mdp, gamma=1.0, theta=1e-9))[0][0])
    snaps = run(mdp, gamma=1.0, theta=1e-9, max_sweeps=first + 1)
    assert [s.kind for s in snaps].count("improvement") == 1
    assert snaps[-1].status == "budget_exhausted" and snaps[-1].iteration == first + 1


def test_a_given_starting_policy_is_the_one_evaluated_first():
    """policy_iteration(..., pi=...) starts from that policy: "always left" (given as
    integers) on the 4x4 grid with gamma 0.9. Its evaluation is the hand evaluation of that
    policy (-1 in (0, 1), next to the corner; -10 = -1 / (1 - 0.9) in column 0 below the
    corner, bumping into the wall for ever), and policy iteration still ends at v*,
    -(1 - 0.9^d) / (1 - 0.9) at d steps from the nearer corner."""
    from rl_core.algorithms.policy_iteration import policy_iteration

    mdp = rl_core.make_gridworld("sb-4x4")
    assert mdp.action_labels[3] == "left"
    left = [[0, 0, 0, 1]] * 16
    snaps = list(policy_iteration(mdp, options(PI.params, gamma=0.9, theta=1e-10),
                                  np.random.default_rng(0), pi=left))
    (sweeps, _), *_ = improvements(snaps)
    model = to_model(mdp)
    expected = np.zeros(16)
    for _ in range(400):  # evaluate "left" by hand: 0.9^400 is far below the tolerance
        expected = np.array([sum(p * (r + (0.0 if done else 0.9 * expected[s2]))
                                 for p, s2, r, done in model[s][3]) for s in range(16)])
    v = np.asarray(sweeps[-1].v)
    assert v == pytest.approx(expected, abs=1e-8)
    assert v[1] == pytest.approx(-1.0) and v[4] == pytest.approx(-10.0, abs=1e-8)
    assert snaps[-1].status == "policy_stable"
    d = -np.asarray(V_STAR, dtype=float)
    assert np.asarray(snaps[-1].v) == pytest.approx(-(1 - 0.9 ** d) / 0.1, abs=1e-8)
