"""rl_core.dp's shared parts against the book's equations written out with loops: the backup
q(s, a) = sum p(s', r | s, a) [r + gamma V(s')] (S&B eq. 4.6, no bootstrap past a terminated
transition) on each of its three paths, greedy policies and their ties, the allowed actions,
and what a sweep tells a learner (its notes, its largest change, the state it was at).

Each test names in its docstring the learner's errors it catches; the small MDPs are drawn
at random from fixed seeds so that every path meets terminated and live outcomes, masked
actions and ties.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import rl_core
from rl_core import dp
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import options
from rl_core.dp import Backup


def random_mdp(seed: int, n: int = 5, actions: int = 3, k: int = 3, *, dense: bool = False,
               masked: bool = False, absorbing: bool = True) -> TabularMDP:
    """A small MDP: ``k`` outcomes per (s, a) (``dense``: slot k goes to state k, as car
    rental's), some transitions terminated, state 0 absorbing, rewards in [-2, 2]."""
    rng = np.random.default_rng(seed)
    k = n if dense else k
    ns = (np.broadcast_to(np.arange(n), (n, actions, n)).copy() if dense
          else rng.integers(0, n, (n, actions, k)))
    prob = rng.random((n, actions, k)) * (rng.random((n, actions, k)) < 0.7)
    prob[..., 0] += 0.1
    prob /= prob.sum(axis=2, keepdims=True)
    reward = np.round(rng.uniform(-2, 2, (n, actions, k)), 2)
    term = rng.random((n, actions, k)) < 0.3
    if absorbing:
        if not dense:  # (dense: slot 0 is state 0 already)
            ns[0] = 0
        prob[0], reward[0], term[0] = 0.0, 0.0, True
        prob[0, :, 0] = 1.0
    allowed = None
    if masked:
        allowed = rng.random((n, actions)) < 0.6
        allowed[:, 0] = True
    return TabularMDP(ns, prob, reward, term, np.full(n, 1.0 / n),
                      tuple("abcdefg"[:actions]), allowed=allowed)


def q_by_loops(mdp: TabularMDP, v: np.ndarray, gamma: float) -> np.ndarray:
    q = np.zeros((mdp.n_states, mdp.n_actions))
    for s in range(mdp.n_states):
        for a in range(mdp.n_actions):
            for j in range(mdp.n_outcomes):
                future = 0.0 if mdp.terminated[s, a, j] else gamma * v[mdp.next_state[s, a, j]]
                q[s, a] += mdp.prob[s, a, j] * (mdp.reward[s, a, j] + future)
    return q


@pytest.mark.parametrize("shape", [
    {}, {"k": 1}, {"dense": True}, {"dense": True, "n": 4, "actions": 2}, {"masked": True},
])
@pytest.mark.parametrize("gamma", [0.9, 1.0])
def test_the_backup_is_equation_4_6_on_every_path(shape, gamma):
    """Kills: a backup that bootstraps past a terminated transition, drops gamma, reads V of
    the wrong slot or state, sums over the wrong axis, forgets the expected reward, or (the
    dense path) merges rows that differ or maps a row to another (s, a)."""
    for seed in range(3):
        mdp = random_mdp(seed, **shape)
        v = np.random.default_rng(seed + 10).normal(0, 3, mdp.n_states)
        backup = Backup(mdp, gamma)
        want = q_by_loops(mdp, v, gamma)
        np.testing.assert_allclose(backup.q(v), want, rtol=0, atol=1e-12)
        rows = backup.q_states(v)
        for s in range(mdp.n_states):
            np.testing.assert_allclose(backup.q_state(v, s), want[s], rtol=0, atol=1e-12)
            assert np.array_equal(rows[s], backup.q_state(v, s))  # bit for bit
    assert ("dense" in shape) == (backup._dense is not None)


def test_the_dense_backup_shares_only_rows_that_are_equal():
    """Kills: the fingerprint trusted without the exact check, rows of equal weights not
    shared (the matrix as tall as the model), the expected reward shared with the weights."""
    n = 4
    ns = np.broadcast_to(np.arange(n), (n, 2, n)).copy()
    prob = np.zeros((n, 2, n))
    prob[:, 0] = [0.5, 0.5, 0, 0]  # action 0: the same weights from every state
    prob[:, 1] = np.eye(n)[[1, 2, 3, 3]]
    reward = np.arange(n * 2 * n, dtype=float).reshape(n, 2, n) / 10
    mdp = TabularMDP(ns, prob, reward, np.zeros((n, 2, n), bool), np.ones(n) / n, ("x", "y"))
    backup = Backup(mdp, 0.5)
    assert backup._dense.shape == (4, n)  # one row for action 0, three for action 1
    v = np.array([1.0, -2.0, 4.0, 8.0])
    np.testing.assert_allclose(backup.q(v), q_by_loops(mdp, v, 0.5), rtol=0, atol=1e-12)


def test_q_states_is_none_past_its_size_and_then_state_by_state(monkeypatch):
    """Kills: the size test reversed (every model read at once, or none)."""
    mdp = random_mdp(1)
    backup = Backup(mdp, 0.9)
    monkeypatch.setattr(Backup, "STATES_AT_ONCE", mdp.prob.size)
    assert backup.q_states(np.zeros(5)) is not None
    monkeypatch.setattr(Backup, "STATES_AT_ONCE", mdp.prob.size - 1)
    assert backup.q_states(np.zeros(5)) is None
    p = options(dp.PARAMS, gamma=0.9, granularity="state", max_sweeps=2)
    v = np.zeros(5)
    backups = [s for s in sweep_snaps(mdp, p, v) if s.kind == "backup"]
    v2 = np.zeros(5)
    want = dp.uniform_policy(mdp)
    for _ in range(2):
        v2 = np.where(mdp.absorbing, 0.0, np.einsum("sa,sa->s", want, q_by_loops(mdp, v2, 0.9)))
    np.testing.assert_allclose(v, v2, rtol=0, atol=1e-12)
    assert len(backups) == 2 * 4


def sweep_snaps(mdp, p, v):
    pi = dp.uniform_policy(mdp)
    out = []
    for n in (1, 2):
        snap = yield_all(dp.evaluation_sweep(mdp, p, v, pi, n), out)
        out.append(snap)
    return out


def yield_all(gen, out):
    """Run a sweep generator, keeping what it yields in ``out``; its return value."""
    while True:
        try:
            out.append(next(gen))
        except StopIteration as stop:
            return stop.value


def test_the_best_value_is_over_the_allowed_actions_only():
    """Kills: a disallowed action's value taken in a max (the mask dropped or inverted)."""
    mdp = random_mdp(4, masked=True)
    backup = Backup(mdp, 1.0)
    q = np.random.default_rng(0).normal(0, 1, (5, 3))
    q[~mdp.allowed] = 100.0  # a disallowed action would win every max
    want = [max(q[s, a] for a in range(3) if mdp.allowed[s, a]) for s in range(5)]
    assert backup.best(q).tolist() == want
    assert [backup.best_state(s, q[s]) for s in range(5)] == want
    free = Backup(random_mdp(4), 1.0)
    assert free.masked is None and free.best(q).tolist() == q.max(axis=1).tolist()
    assert free.best_state(2, q[2]) == q[2].max()


def test_a_sweep_backs_up_the_states_that_are_not_absorbing_in_order():
    """Kills: an absorbing state backed up (or a live one skipped), the states out of order
    (in place, the order is what later backups read)."""
    mdp = rl_core.make_gridworld("sb-4x4")
    assert Backup(mdp, 1.0).live == list(range(1, 15))
    assert Backup(mdp, 1.0).names[:5] == ["(0, 0)", "(0, 1)", "(0, 2)", "(0, 3)", "(1, 0)"]


def test_a_notes_number_text_is_fmt_and_kept_for_the_values_met(monkeypatch):
    """Kills: a kept text of another number, zero kept under -0.0's text, the store never
    emptied (it would grow with every value of a long run)."""
    backup = Backup(random_mdp(0), 1.0)
    assert backup.text(-1.75) == "−1.75" and backup.text(-1.75) == "−1.75"
    assert backup.text(0.0) == "0" and backup.text(-0.0) == "−0"
    assert backup._texts == {-1.75: "−1.75"}
    monkeypatch.setattr(Backup, "TEXTS", 2)
    backup.text(1.5)
    assert backup._texts == {-1.75: "−1.75", 1.5: "1.5"}
    assert backup.text(2.5) == "2.5" and backup._texts == {2.5: "2.5"}


def test_policies_start_uniform_over_the_allowed_actions_or_from_the_models_own():
    """Kills: a uniform policy over every action (masked ones included), pi_0 ignored or
    shared (changed by the run)."""
    mdp = random_mdp(4, masked=True)
    pi = dp.uniform_policy(mdp)
    for s in range(5):
        allowed = np.flatnonzero(mdp.allowed[s])
        assert pi[s, allowed].tolist() == [1 / len(allowed)] * len(allowed)
        assert pi[s, ~mdp.allowed[s]].sum() == 0
    assert np.array_equal(dp.initial_policy(mdp), pi)
    pi0 = np.eye(3)[[0, 0, 0, 0, 0]]
    own = TabularMDP(mdp.next_state, mdp.prob, mdp.reward, mdp.terminated, mdp.start,
                     mdp.action_labels, initial_policy=pi0)
    start = dp.initial_policy(own)
    assert np.array_equal(start, pi0) and start.flags.writeable
    start[0] = 0.5
    assert own.initial_policy[0, 0] == 1.0


def test_ties_are_within_a_round_off_tolerance_of_the_best():
    """Kills: an action one round-off below the best not tied, one 1e-6 below tied, the
    tolerance not relative to the values' size, an infinite value making every action tie."""
    assert dp.tie_tolerance(np.array([[-3.0, 1.0]])) == pytest.approx(4e-9, rel=1e-12)
    assert dp.tie_tolerance(np.array([[-np.inf, 2.0]])) == pytest.approx(3e-9, rel=1e-12)
    assert dp.tie_tolerance(np.array([[-np.inf, -np.inf]])) == 1e-9
    assert dp.tie_tolerance(np.zeros((0, 2))) == 1e-9
    mdp = random_mdp(0, n=2, actions=3, absorbing=False)
    q = np.array([[1.0, 1.0 - 1e-10, 1.0 - 1e-6], [5.0, -np.inf, 5.0 + 1e-8]])
    assert dp.best_actions(mdp, q).tolist() == [[True, True, False], [False, False, True]]
    assert dp.best_actions(mdp, q, 0.0).tolist() == [[True, False, False],
                                                     [False, False, True]]
    assert dp.best_actions(mdp, q, 1e-7).tolist() == [[True, True, False], [True, False, True]]


def test_a_disallowed_action_is_never_best():
    """Kills: the mask dropped from the best actions (a disallowed action of the best value
    kept, or a state whose allowed actions are worse left with none)."""
    mdp = random_mdp(4, masked=True)
    q = np.zeros((5, 3))
    q[~mdp.allowed] = 1.0
    best = dp.best_actions(mdp, q)
    assert np.array_equal(best, mdp.allowed)
    pi = dp.greedy(mdp, q)
    assert np.all(pi[~mdp.allowed] == 0) and np.allclose(pi.sum(axis=1), 1.0)


def test_every_optimal_action_is_listed_with_its_tolerance():
    """Kills: the tolerance absolute (or of the wrong size), an absorbing state given actions,
    an action 1e-7 below the best left out (or 1e-5 below it let in)."""
    mdp = random_mdp(0, n=3, actions=3)  # state 0 absorbing
    q = np.array([[0.0, 0.0, 0.0], [10.0, 10.0 - 1e-6, 10.0 - 2e-5], [-np.inf, 1.0, 1.0]])
    out = dp.optimal_actions(mdp, q)
    assert out["optimal_tolerance"] == pytest.approx(1e-6 * 11.0, rel=1e-12)
    assert out["optimal_actions"] == [[], [0, 1], [1, 2]]
    assert dp.optimal_actions(mdp, np.full((3, 3), -np.inf))["optimal_tolerance"] == 1e-6


def test_greedy_splits_ties_or_breaks_them_at_random_and_keeps_a_choice_still_best():
    """Kills: split ties weighted unevenly, a random tie-break that can pick a worse action
    or always the first tied one, a kept choice that is no longer best."""
    mdp = random_mdp(0, n=3, actions=3, absorbing=False)
    q = np.array([[1.0, 1.0, 0.0], [0.0, 2.0, 2.0], [3.0, 0.0, 0.0]])
    assert dp.greedy(mdp, q).tolist() == [[0.5, 0.5, 0], [0, 0.5, 0.5], [1, 0, 0]]
    picks = np.array([dp.greedy(mdp, q, ties="random", rng=np.random.default_rng(i))
                      for i in range(200)])
    assert np.all(picks.sum(axis=2) == 1) and np.all(picks[:, :, :] <= (q == q.max(1)[:, None]))
    assert 60 < picks[:, 0, 0].sum() < 140 and 60 < picks[:, 1, 1].sum() < 140  # 100 +- 4.2 SE
    keep = np.eye(3)[[1, 0, 0]]  # state 0 keeps action 1 (still best), state 1's 0 is not
    pi = dp.greedy(mdp, q, ties="random", rng=np.random.default_rng(0), keep=keep)
    assert pi[0].tolist() == [0, 1, 0] and pi[1, 0] == 0 and pi[2].tolist() == [1, 0, 0]
    assert dp.is_greedy(mdp, np.eye(3)[[1, 2, 0]], q)
    assert not dp.is_greedy(mdp, np.eye(3)[[1, 0, 0]], q)


def test_divergence_is_a_value_past_the_bound_or_not_finite():
    """Kills: the bound read as >= or on the signed value, a NaN or an infinity missed."""
    assert not dp.diverged(np.array([1e12, -1e12]))
    assert dp.diverged(np.array([0.0, -1.0000001e12]))
    assert dp.diverged(np.array([np.nan])) and dp.diverged(np.array([np.inf]))
    assert not dp.diverged(np.zeros(0))


def test_a_run_out_of_sweeps_says_why_it_may_never_converge():
    """Kills: the note's budget, plural or gamma = 1 explanation wrong."""
    note = dp.no_convergence_note(SimpleNamespace(max_sweeps=1, gamma=1.0))
    assert note == ("Did not converge within 1 sweep. With gamma = 1 a policy that never "
                    "reaches a terminal state has no finite value.")
    assert dp.no_convergence_note(SimpleNamespace(max_sweeps=2000, gamma=0.9)) == (
        "Did not converge within 2,000 sweeps.")


@pytest.mark.parametrize("granularity, in_place", [("sweep", False), ("state", False),
                                                   ("state", True), ("sweep", True)])
def test_a_sweep_is_equation_4_5_and_says_where_it_changed_most(granularity, in_place):
    """Kills: a sweep that reads the new V where it should read the old one (or the reverse in
    place), its largest change or its state wrong, the notes of a backup off by a state, the
    whole V missing from the run's first snapshot or repeated after it."""
    mdp = rl_core.make_gridworld("sb-4x4")
    p = options(dp.PARAMS, gamma=1.0, granularity=granularity, in_place=in_place)
    pi = dp.uniform_policy(mdp)
    v = np.zeros(16)
    want = np.zeros(16)
    for n in (1, 2, 3):
        old = want.copy()
        for s in range(1, 15):
            q_s = q_by_loops(mdp, want if in_place else old, 1.0)[s]
            want[s] = sum(pi[s, a] * q_s[a] for a in range(4))
        out = []
        snap = yield_all(dp.evaluation_sweep(mdp, p, v, pi, n), out)
        np.testing.assert_allclose(v, want, rtol=0, atol=1e-12)
        change = np.abs(want - old)
        assert snap.kind == "sweep" and snap.iteration == n and np.array_equal(snap.v, v)
        assert snap.metrics["delta"] == pytest.approx(change.max(), abs=1e-12)
        assert np.array_equal(snap.pi, pi)
        where = mdp.state_name(int(np.argmax(change)))
        assert snap.note == f"Sweep {n}: largest change {dp.fmt(change.max(), 3)} at {where}"
        if granularity == "sweep":
            assert out == []
            continue
        assert [b.updated for b in out] == [(s,) for s in range(1, 15)]
        assert [b.iteration for b in out] == [n] * 14
        for b in out:
            s = b.updated[0]
            assert b.note == (f"Sweep {n}, state {mdp.state_name(s)}: V {dp.fmt(old[s])} "
                              f"\u2192 {dp.fmt(want[s])}")
        assert (out[0].v is not None) == (n == 1) and all(b.v is None for b in out[1:])


def test_a_sweep_that_changes_nothing_says_so():
    """Kills: "no value changed" said of a sweep that changed one, or never said."""
    mdp = TabularMDP(np.zeros((2, 1, 1), int), np.ones((2, 1, 1)), np.zeros((2, 1, 1)),
                     np.zeros((2, 1, 1), bool), np.array([1.0, 0.0]), ("stay",))
    p = options(dp.PARAMS, gamma=0.5)
    snap = yield_all(dp.evaluation_sweep(mdp, p, np.zeros(2), np.ones((2, 1)), 4), [])
    assert snap.note == "Sweep 4: no value changed" and snap.metrics["delta"] == 0.0


def test_an_improvement_says_how_many_states_changed():
    """Kills: the improvement's count of changed states, its note or its policy wrong, q of
    another V."""
    mdp = rl_core.make_gridworld("sb-4x4")
    p = options(dp.PARAMS + (dp.TIES,), gamma=1.0)
    v = np.full(16, -1.0)
    v[[0, 15]] = 0.0
    pi = dp.uniform_policy(mdp)
    snap, new_pi, stable = dp.improvement(mdp, p, np.random.default_rng(0), v, pi, 3)
    q = q_by_loops(mdp, v, 1.0)
    assert np.array_equal(new_pi, dp.greedy(mdp, q)) and not stable
    changed = [s for s in range(16) if not np.allclose(new_pi[s], pi[s])]
    assert snap.updated == tuple(changed) and len(changed) == 4
    assert snap.note == "Improvement after sweep 3: policy changed in 4 states"
    np.testing.assert_allclose(snap.q, q, atol=1e-12)
    assert snap.kind == "improvement" and snap.iteration == 3
    again, _, stable = dp.improvement(mdp, p, np.random.default_rng(0), v, new_pi, 4)
    assert stable and again.note == "Improvement after sweep 4: policy stable"


def test_exact_values_only_where_the_policy_surely_ends(monkeypatch):
    """Kills: a chain that never ends taken as ending (a live state whose only way out loops
    back), absorbing states given values, the state limit ignored."""
    # 0 absorbing; 1 ends (terminated); 2 -> 1; 3 <-> 4 loop unless action 1 from 4 ends.
    ns = np.array([[[0], [0]], [[0], [0]], [[1], [1]], [[4], [4]], [[3], [0]]])
    term = np.array([[[True], [True]], [[True], [True]], [[False], [False]],
                     [[False], [False]], [[False], [True]]])
    reward = np.array([[[0.0], [0.0]], [[1.0], [1.0]], [[2.0], [2.0]], [[0.0], [0.0]],
                       [[0.0], [5.0]]])
    mdp = TabularMDP(ns, np.ones((5, 2, 1)), reward, term, np.ones(5) / 5, ("x", "y"))
    loop = np.eye(2)[[0, 0, 0, 0, 0]]
    assert not dp.ends_surely(mdp, loop, 1.0) and dp.exact_values(mdp, loop, 1.0) is None
    assert dp.ends_surely(mdp, loop, 0.99)
    out = np.eye(2)[[0, 0, 0, 0, 1]]
    assert dp.ends_surely(mdp, out, 1.0)
    assert dp.exact_values(mdp, out, 1.0).tolist() == [0.0, 1.0, 3.0, 5.0, 5.0]
    half = np.array([[1, 0], [1, 0], [1, 0], [1, 0], [0.5, 0.5]])
    assert dp.ends_surely(mdp, half, 1.0)
    np.testing.assert_allclose(dp.exact_values(mdp, half, 1.0), [0, 1, 3, 5, 5], atol=1e-12)
    big = rl_core.make_gridworld(map=["S" + "." * 59] * 51)  # 3060 states
    assert dp.exact_values(big, dp.uniform_policy(big), 0.5) is None
    monkeypatch.setattr(dp, "EXACT_MAX_STATES", 5)  # up to and including the limit: solved
    assert dp.exact_values(mdp, out, 1.0) is not None
    monkeypatch.setattr(dp, "EXACT_MAX_STATES", 4)
    assert dp.exact_values(mdp, out, 1.0) is None


def test_an_episode_ends_surely_by_any_terminated_transition_of_positive_probability():
    """Kills: an outcome of probability 0 taken as a way out, a terminated transition into a
    state that is not absorbing not counted as an end."""
    # 0 -> 1 and 1 -> 0, each terminated and paying 2 (so neither state is absorbing).
    both = TabularMDP(np.array([[[1]], [[0]]]), np.ones((2, 1, 1)), np.full((2, 1, 1), 2.0),
                      np.ones((2, 1, 1), bool), np.array([1.0, 0.0]), ("go",))
    assert not both.absorbing.any() and dp.ends_surely(both, np.ones((2, 1)), 1.0)
    # 0 loops for ever; its terminated way out has probability 0.
    stuck = TabularMDP(np.array([[[0, 0]]]), np.array([[[1.0, 0.0]]]), np.zeros((1, 1, 2)),
                       np.array([[[False, True]]]), np.ones(1), ("stay",))
    assert not dp.ends_surely(stuck, np.ones((1, 1)), 1.0)
