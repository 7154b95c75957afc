"""Dynamic programming (S&B chapter 4) as generators of snapshots.

Every backup is vectorised numpy over the (S, A, K) successor arrays; the per-state loop is
used only where the book's algorithm is itself sequential (in-place sweeps) or where a learner
asked to watch each backup (granularity ``state``).
"""

from __future__ import annotations

from collections.abc import Generator, Iterator
from dataclasses import dataclass, replace

import numpy as np

from rl_core.mdp import TabularMDP
from rl_core.params import check, param
from rl_core.snapshot import Snapshot, cell_name, frozen

DIVERGED = 1e12  # |V| past this is reported as divergence, not a value


@dataclass(frozen=True)
class DPParams:
    gamma: float = param(1.0, "discount factor", lo=0.0, hi=1.0)
    theta: float = param(1e-6, "stop when the largest change in a sweep is below theta",
                         lo=0.0, hi=1e3, lo_open=True)
    max_sweeps: int = param(1000, "budget: the most sweeps the run may make", lo=1, hi=100_000)
    in_place: bool = param(False, "update V in place (one array) instead of two arrays")
    granularity: str = param("sweep", "a snapshot per state backup or per sweep",
                             choices=("state", "sweep"))
    ties: str = param("split", "greedy ties: split probability evenly or break at random",
                      choices=("split", "random"))
    k: int = param(3, "evaluation sweeps between improvements (modified policy iteration)",
                   lo=1, hi=1000)

    def __post_init__(self) -> None:
        check(self)


class Backup:
    """Bellman backups over the padded successor arrays of one MDP and one gamma.

    The whole-sweep backup works on an (A, K, S) copy of the model, so each action's row is
    contiguous (K dropped when every action has one outcome): a 300x300 grid sweeps in about
    1 ms. Plain fancy indexing with a fresh array measured faster than ``take(out=...)``.
    """

    def __init__(self, mdp: TabularMDP, gamma: float):
        self.mdp = mdp
        self.gamma = gamma
        # Weight of V(s') in the backup: p(s'|s,a) * gamma, zero where the transition
        # terminates (terminal: no bootstrap).
        w = mdp.prob * gamma * (~mdp.terminated)
        self._ns, self._w, self._r = mdp.next_state, w, mdp.expected_reward
        self._ns_t = np.ascontiguousarray(mdp.next_state.transpose(1, 2, 0))
        self._w_t = np.ascontiguousarray(w.transpose(1, 2, 0))
        self._single = mdp.n_outcomes == 1
        if self._single:
            self._ns_t, self._w_t = self._ns_t[:, 0, :], self._w_t[:, 0, :]
        self._r_t = np.ascontiguousarray(mdp.expected_reward.T)

    def q_t(self, v: np.ndarray) -> np.ndarray:
        """q as a new (A, S) array:
        q(s, a) = sum_{s', r} p(s', r | s, a) [r + gamma v(s')]  (S&B eq. 4.6)."""
        g = v[self._ns_t]
        g *= self._w_t
        if not self._single:
            g = g.sum(axis=1)
        g += self._r_t
        return g

    def q(self, v: np.ndarray) -> np.ndarray:
        """q(s, a) for all states, as an (S, A) array."""
        return self.q_t(v).T

    def q_state(self, v: np.ndarray, s: int) -> np.ndarray:
        """The same backup for one state: q(s, .)."""
        return self._r[s] + (self._w[s] * v[self._ns[s]]).sum(axis=1)


def q_from_v(mdp: TabularMDP, v: np.ndarray, gamma: float) -> np.ndarray:
    """Action values of any policy from its state values (S&B eq. 4.6)."""
    return Backup(mdp, gamma).q(np.asarray(v, dtype=np.float64))


def uniform_policy(mdp: TabularMDP) -> np.ndarray:
    """The equiprobable random policy."""
    return np.full((mdp.n_states, mdp.n_actions), 1.0 / mdp.n_actions)


def tie_tolerance(q: np.ndarray) -> float:
    return 1e-9 * (1.0 + float(np.max(np.abs(q))) if q.size else 1.0)


def greedy(q: np.ndarray, *, ties: str = "split", rng: np.random.Generator | None = None,
           keep: np.ndarray | None = None) -> np.ndarray:
    """A greedy policy as probabilities (S, A).

    ``split`` spreads probability evenly over tied best actions; ``random`` picks one of them
    with ``rng``. With ``keep`` (a previous policy), a state whose previous choice is still
    among the best keeps it, so policy iteration never cycles between equally good policies.
    """
    best = q >= q.max(axis=1, keepdims=True) - tie_tolerance(q)
    if ties == "split":
        pi = best / best.sum(axis=1, keepdims=True)
    else:
        if rng is None:
            raise ValueError("ties='random' needs a generator")
        # A random tie-break: random keys, masked to the best actions.
        keys = np.where(best, rng.random(q.shape), -1.0)
        pi = np.zeros_like(q)
        pi[np.arange(q.shape[0]), keys.argmax(axis=1)] = 1.0
    if keep is not None:
        still_best = np.all(best | (keep == 0), axis=1)
        pi[still_best] = keep[still_best]
    return pi


def _is_greedy(pi: np.ndarray, q: np.ndarray) -> bool:
    """True when pi only chooses actions that are best under q (so pi is stable)."""
    best = q >= q.max(axis=1, keepdims=True) - tie_tolerance(q)
    return bool(np.all(best | (pi == 0)))


class _Sweeps:
    """Shared sweep machinery: one sweep of evaluation (pi given) or of value iteration."""

    def __init__(self, mdp: TabularMDP, p: DPParams, rng: np.random.Generator):
        self.mdp, self.p, self.rng = mdp, p, rng
        self.backup = Backup(mdp, p.gamma)
        self.active = np.flatnonzero(~mdp.absorbing)  # absorbing states keep V = 0
        self.sweeps = 0
        self.q_before: np.ndarray | None = None

    def sweep(self, v: np.ndarray, pi: np.ndarray | None, kind: str) -> Iterator[Snapshot]:
        """Back up every state once; ``pi=None`` means the max (value iteration).

        Updates ``v`` in place when done and yields per-state snapshots at granularity
        ``state``; the last snapshot yielded is the sweep's own, with its delta.
        """
        self.sweeps += 1
        n = self.sweeps
        mdp, p = self.mdp, self.p
        if p.granularity == "sweep" and not p.in_place:
            # Absorbing states need no special case: their backup is identically 0.
            q_t = self.backup.q_t(v)
            self.q_before = q_t.T  # q of the V this sweep started from
            new = q_t.max(axis=0) if pi is None else np.einsum("as,sa->s", q_t, pi)
            change = np.abs(new - v)
            v[:] = new
        else:
            self.q_before = None
            old = v.copy()
            source = v if p.in_place else old  # in place: later states see earlier updates
            target = v
            for s in self.active:
                q_s = self.backup.q_state(source, s)
                target[s] = q_s.max() if pi is None else float(pi[s] @ q_s)
                if p.granularity == "state":
                    yield Snapshot(
                        kind="backup", iteration=n, v=frozen(v), delta=abs(target[s] - old[s]),
                        updated=(int(s),),
                        note=f"Sweep {n}, state {cell_name(mdp, s)}: "
                             f"V {old[s]:.3g} \u2192 {target[s]:.3g}")
            change = np.abs(v - old)
        delta = float(change.max()) if change.size else 0.0
        note = (f"Sweep {n}: largest change {delta:.3g} at "
                f"{cell_name(mdp, int(change.argmax()))}" if delta > 0 else
                f"Sweep {n}: no value changed")
        yield Snapshot(kind=kind, iteration=n, v=frozen(v), delta=delta, note=note)


def _finish(snap: Snapshot, status: str, note: str, **fields) -> Snapshot:
    return replace(snap, status=status, note=f"{snap.note}. {note}", **fields)


def _diverged(v: np.ndarray) -> bool:
    return not np.all(np.isfinite(v)) or float(np.max(np.abs(v), initial=0.0)) > DIVERGED


def _no_convergence_note(p: DPParams) -> str:
    extra = (" With gamma = 1 a policy that never reaches a terminal state has no finite value."
             if p.gamma == 1.0 else "")
    return f"Did not converge within {p.max_sweeps} sweeps.{extra}"


def _evaluation_sweep(sweeps: _Sweeps, v: np.ndarray, pi: np.ndarray
                      ) -> Generator[Snapshot, None, Snapshot]:
    """One sweep evaluating ``pi``: yields its state backups (at granularity ``state``) and
    returns the sweep's snapshot. All of them share one read-only copy of ``pi``: a copy per
    backup would copy the whole policy once per state."""
    pi_f = frozen(pi)
    *backups, snap = sweeps.sweep(v, pi, "sweep")
    yield from (replace(b, pi=pi_f) for b in backups)
    return replace(snap, pi=pi_f)


def policy_evaluation(mdp: TabularMDP, p: DPParams, rng: np.random.Generator,
                      pi: np.ndarray | None = None) -> Iterator[Snapshot]:
    """Iterative policy evaluation (S&B 4.1), of the equiprobable random policy unless given."""
    pi = uniform_policy(mdp) if pi is None else np.asarray(pi, dtype=np.float64)
    sweeps = _Sweeps(mdp, p, rng)
    v = np.zeros(mdp.n_states)
    for _ in range(p.max_sweeps):
        snap = yield from _evaluation_sweep(sweeps, v, pi)
        if _diverged(v):
            yield _finish(snap, "diverged", "The values diverged.")
            return
        if snap.delta < p.theta:
            yield _finish(snap, "converged", f"Converged: change below theta = {p.theta:g}.",
                          q=frozen(sweeps.backup.q(v)))
            return
        if sweeps.sweeps == p.max_sweeps:
            yield _finish(snap, "budget_exhausted", _no_convergence_note(p),
                          q=frozen(sweeps.backup.q(v)))
            return
        yield snap


def value_iteration(mdp: TabularMDP, p: DPParams, rng: np.random.Generator
                    ) -> Iterator[Snapshot]:
    """Value iteration (S&B 4.4): V(s) <- max_a sum p(s', r|s, a)[r + gamma V(s')]."""
    sweeps = _Sweeps(mdp, p, rng)
    v = np.zeros(mdp.n_states)
    for _ in range(p.max_sweeps):
        *backups, snap = sweeps.sweep(v, None, "sweep")
        yield from backups
        done = snap.delta < p.theta or sweeps.sweeps == p.max_sweeps or _diverged(v)
        # While running, the arrows show the policy greedy in the V the sweep started from (the
        # argmax of the backup just made); the last snapshot's policy is greedy in the final V.
        q = sweeps.backup.q(v) if done or sweeps.q_before is None else sweeps.q_before
        snap = replace(snap, pi=frozen(greedy(q, ties=p.ties, rng=rng)))
        if _diverged(v):
            yield _finish(snap, "diverged", "The values diverged.")
            return
        if snap.delta < p.theta:
            yield _finish(snap, "converged", "Converged: the greedy policy is optimal.",
                          q=frozen(q))
            return
        if sweeps.sweeps == p.max_sweeps:
            yield _finish(snap, "budget_exhausted", _no_convergence_note(p), q=frozen(q))
            return
        yield snap


def _improvement(mdp: TabularMDP, p: DPParams, rng: np.random.Generator, sweeps: _Sweeps,
                 v: np.ndarray, pi: np.ndarray) -> tuple[Snapshot, np.ndarray, bool]:
    """Policy improvement (S&B 4.2): greedy in q_pi, keeping choices that are still best."""
    q = sweeps.backup.q(v)
    stable = _is_greedy(pi, q)
    new_pi = greedy(q, ties=p.ties, rng=rng, keep=pi if p.ties == "random" else None)
    changed = np.flatnonzero(np.any(np.abs(new_pi - pi) > 1e-12, axis=1))
    note = (f"Improvement after sweep {sweeps.sweeps}: policy stable" if stable else
            f"Improvement after sweep {sweeps.sweeps}: policy changed in {changed.size} states")
    snap = Snapshot(kind="improvement", iteration=sweeps.sweeps, v=frozen(v), q=frozen(q),
                    pi=frozen(new_pi), updated=tuple(int(s) for s in changed), note=note)
    return snap, new_pi, stable


def policy_iteration(mdp: TabularMDP, p: DPParams, rng: np.random.Generator,
                     pi: np.ndarray | None = None) -> Iterator[Snapshot]:
    """Policy iteration (S&B 4.3): evaluate to theta, improve, until the policy is stable.

    The sweep budget counts every evaluation sweep. Evaluation starts from the previous V.
    """
    pi = uniform_policy(mdp) if pi is None else np.asarray(pi, dtype=np.float64)
    sweeps = _Sweeps(mdp, p, rng)
    v = np.zeros(mdp.n_states)
    while True:
        # Evaluation: sweeps until the change is below theta.
        while True:
            snap = yield from _evaluation_sweep(sweeps, v, pi)
            if _diverged(v):
                yield _finish(snap, "diverged", "The values diverged.")
                return
            if snap.delta < p.theta:
                yield snap
                break
            if sweeps.sweeps == p.max_sweeps:
                yield _finish(snap, "budget_exhausted", _no_convergence_note(p))
                return
            yield snap
        snap, pi, stable = _improvement(mdp, p, rng, sweeps, v, pi)
        if stable:
            yield _finish(snap, "policy_stable", "The greedy policy is optimal.")
            return
        yield snap


def modified_policy_iteration(mdp: TabularMDP, p: DPParams, rng: np.random.Generator
                              ) -> Iterator[Snapshot]:
    """Truncated (modified) policy iteration: improve, then ``k`` evaluation sweeps.

    The first evaluation sweep after an improvement is a value-iteration sweep, so its change
    below theta means convergence.
    """
    sweeps = _Sweeps(mdp, p, rng)
    v = np.zeros(mdp.n_states)
    pi = greedy(sweeps.backup.q(v), ties=p.ties, rng=rng)
    while True:
        for i in range(p.k):
            snap = yield from _evaluation_sweep(sweeps, v, pi)
            if _diverged(v):
                yield _finish(snap, "diverged", "The values diverged.")
                return
            if i == 0 and snap.delta < p.theta:
                q = sweeps.backup.q(v)
                yield _finish(snap, "converged", "Converged: the greedy policy is optimal.",
                              q=frozen(q), pi=frozen(greedy(q, ties=p.ties, rng=rng)))
                return
            if sweeps.sweeps == p.max_sweeps:
                yield _finish(snap, "budget_exhausted", _no_convergence_note(p))
                return
            yield snap
        snap, pi, _ = _improvement(mdp, p, rng, sweeps, v, pi)
        yield snap


ALGORITHMS = {
    "policy_evaluation": policy_evaluation,
    "policy_iteration": policy_iteration,
    "value_iteration": value_iteration,
    "modified_policy_iteration": modified_policy_iteration,
}
