"""What the dynamic-programming algorithms (S&B chapter 4) share: their parameters, the
Bellman backup over the (S, A, K) arrays, greedy policies, and one sweep over the states.

Each algorithm is its own file in ``rl_core/algorithms/``; this module has no algorithm.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from functools import lru_cache, partial
from types import SimpleNamespace

import numpy as np

from rl_core.core import rollout
from rl_core.core.explain import count, fmt
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Curve, Overlay, Param
from rl_core.core.snapshot import Snapshot, readonly

DIVERGED = 1e12  # |V| past this is reported as divergence, not a value

GAMMA = Param("gamma", "float", 1.0, "discount factor", lo=0.0, hi=1.0, symbol="γ")
THETA = Param("theta", "float", 1e-6, "stop when the largest change in a sweep is below θ",
              lo=0.0, hi=1e3, lo_open=True, symbol="θ")
MAX_SWEEPS = Param("max_sweeps", "int", 1000, "budget: the most sweeps the run may make",
                   lo=1, hi=100_000, limit="max_sweeps")
IN_PLACE = Param("in_place", "bool", False, "update V in place (one array) instead of two")
GRANULARITY = Param("granularity", "choice", "sweep", "a snapshot per state backup or per sweep",
                    choices=("state", "sweep"))
TIES = Param("ties", "choice", "split", "greedy ties: split probability evenly or break at "
             "random", choices=("split", "random"))
K = Param("k", "int", 3, "evaluation sweeps between improvements", lo=1, hi=1000)

PARAMS = (GAMMA, THETA, MAX_SWEEPS, IN_PLACE, GRANULARITY)
# A state-by-state sweep shows its Δ so far as a partial point until the sweep ends.
CURVES = (Curve("delta", "largest change in V (Δ)", "sweep", log=True, live="max_abs_change"),)
COUNTERS = {"iterations": "iteration"}
ROLLOUT = Overlay("rollout", "greedy roll-out", "the path the greedy policy takes from the "
                  "start, and where it ends, exactly from the model")
GREEDY = Overlay("greedy", "greedy policy", "the greedy policy with respect to this sweep's "
                 "values (S&B Figure 4.1's right column), in place of the policy evaluated")
OVERLAYS = (ROLLOUT,)
MASKED = -np.inf  # the value of an action a state does not allow, in a max


class Backup:
    """Bellman backups of one MDP and one gamma:
    q(s, a) = sum_{s', r} p(s', r | s, a) [r + gamma v(s')]  (S&B eq. 4.6)."""

    def __init__(self, mdp: TabularMDP, gamma: float):
        self.mdp, self.gamma = mdp, gamma
        # The weight of V(s') in the backup: zero where the transition ends the episode
        # (terminal: no bootstrap).
        self.w = mdp.prob * gamma * (~mdp.terminated)
        self.masked = None if mdp.allowed.all() else ~mdp.allowed
        # Speed: where every next state is an outcome of every (s, a), slot k being state k
        # (car rental), the backup is a matrix-vector product over the distinct rows of
        # weights (car rental's depend only on the morning's cars). Otherwise the whole-sweep
        # backup reads an (A, K, S) copy of the model, so each action's row is contiguous (K
        # dropped when every action has one outcome); that is several times faster than
        # indexing the (S, A, K) arrays.
        ns = mdp.next_state
        self._dense = None
        if ns.shape[2] == ns.shape[0] and bool((ns == np.arange(ns.shape[0])).all()):
            w = self.w.reshape(-1, ns.shape[2])
            # Distinct rows by a fingerprint (one product), checked exactly.
            fingerprint = w @ np.random.default_rng(0).random(w.shape[1])
            _, first, row = np.unique(fingerprint, return_index=True, return_inverse=True)
            if not np.array_equal(w[first][row], w):
                first, row = np.arange(w.shape[0]), np.arange(w.shape[0])
            self._dense = np.ascontiguousarray(w[first])
            self._row = row.reshape(mdp.n_states, mdp.n_actions)
            return
        self._ns_t = np.ascontiguousarray(ns.transpose(1, 2, 0))
        self._w_t = np.ascontiguousarray(self.w.transpose(1, 2, 0))
        self._single = mdp.n_outcomes == 1
        if self._single:
            self._ns_t, self._w_t = self._ns_t[:, 0, :], self._w_t[:, 0, :]
        self._r_t = np.ascontiguousarray(mdp.expected_reward.T)

    @property
    def live(self) -> list[int]:
        """The states a sweep backs up (those not absorbing), in order."""
        live = self.__dict__.get("_live")
        if live is None:
            live = self.__dict__["_live"] = np.flatnonzero(~self.mdp.absorbing).tolist()
        return live

    TEXTS = 20_000  # values whose text text() keeps, at most

    def text(self, x: float) -> str:
        """``fmt(x)`` for a note, kept for the values met (a sweep's old values are the
        previous sweep's new ones, and a state's note says both). A pure function of ``x``,
        so runs sharing this backup share it; zero is not kept (0.0 and -0.0 are one key)."""
        texts = self.__dict__.setdefault("_texts", {})
        found = texts.get(x) if x else None
        if found is None:
            found = fmt(x)
            if x:
                if len(texts) >= self.TEXTS:
                    texts.clear()
                texts[x] = found
        return found

    @property
    def names(self) -> list[str]:
        """Each state's name for a note (``TabularMDP.state_name``)."""
        names = self.__dict__.get("_names")
        if names is None:
            names = self.__dict__["_names"] = [self.mdp.state_name(s)
                                               for s in range(self.mdp.n_states)]
        return names

    def q(self, v: np.ndarray) -> np.ndarray:
        """q(s, a) for every state and action, as an (S, A) array (a transposed view)."""
        if self._dense is not None:
            return (self._dense @ v)[self._row] + self.mdp.expected_reward
        g = v[self._ns_t]  # V(s') per (a, k, s)
        g *= self._w_t  # p(s', r | s, a) gamma V(s')
        if not self._single:
            g = g.sum(axis=1)
        g += self._r_t  # + the expected reward
        return g.T

    def q_state(self, v: np.ndarray, s: int) -> np.ndarray:
        """The same backup for one state: q(s, .)."""
        return self.mdp.expected_reward[s] + (self.w[s] * v[self.mdp.next_state[s]]).sum(axis=1)

    STATES_AT_ONCE = 2_000_000  # q_states for every state at once up to this many outcomes

    def q_states(self, v: np.ndarray) -> np.ndarray | None:
        """q_state(v, s) for every state s as rows of one (S, A) array, bit for bit (the same
        products summed over the same axis in the same order), or None where the model is
        too large to read at once (then state by state)."""
        if self.w.size > self.STATES_AT_ONCE:
            return None
        return self.mdp.expected_reward + (self.w * v[self.mdp.next_state]).sum(axis=2)

    def best_state(self, s: int, q_s: np.ndarray) -> float:
        """max_a q(s, a) over the actions state ``s`` allows."""
        if self.masked is None:
            return float(q_s.max())
        return float(np.max(q_s, where=self.mdp.allowed[s], initial=MASKED))

    def best(self, q: np.ndarray) -> np.ndarray:
        """max_a q(s, a) over the actions each state allows."""
        if self.masked is not None:
            q = np.where(self.masked, MASKED, q)
        return q.max(axis=-1)


@lru_cache(maxsize=8)
def backup_for(mdp: TabularMDP, gamma: float) -> Backup:
    """The backup of ``mdp`` and ``gamma``, built once for all the sweeps of a run."""
    return Backup(mdp, gamma)


def initial_policy(mdp: TabularMDP) -> np.ndarray:
    """The policy policy iteration starts from: the MDP's own (the book's pi_0), else the
    equiprobable random policy."""
    return uniform_policy(mdp) if mdp.initial_policy is None else mdp.initial_policy.copy()


def uniform_policy(mdp: TabularMDP) -> np.ndarray:
    """The equiprobable random policy over the actions each state allows."""
    allowed = mdp.allowed.astype(np.float64)
    return allowed / allowed.sum(axis=1, keepdims=True)


def tie_tolerance(q: np.ndarray) -> float:
    """How close to the best an action value must be to tie with it (round-off)."""
    top = float(np.max(np.abs(q))) if q.size else 0.0
    if not np.isfinite(top):
        finite = q[np.isfinite(q)]
        top = float(np.max(np.abs(finite))) if finite.size else 0.0
    return 1e-9 * (1.0 + top)


def best_actions(mdp: TabularMDP, q: np.ndarray, tolerance: float | None = None) -> np.ndarray:
    """(S, A) bool: the allowed actions whose value is within ``tolerance`` of the best."""
    masked = not mdp.allowed.all()
    if masked:
        q = np.where(mdp.allowed, q, MASKED)
    tol = tie_tolerance(q) if tolerance is None else tolerance
    best = q >= q.max(axis=1, keepdims=True) - tol
    return best & mdp.allowed if masked else best


OPTIMAL_TOLERANCE = 1e-6  # relative: how close to the best an action value counts as optimal


def optimal_actions(mdp: TabularMDP, q: np.ndarray) -> dict:
    """Result fields of a DP run's last snapshot: per state, every allowed action whose value
    is within a small tolerance of the best (``optimal_actions``, lists of action indices;
    empty for absorbing states), and that tolerance (``optimal_tolerance``).

    A greedy policy shows one way to act; an optimal policy is often not unique (the gambler's
    stakes, S&B Exercise 4.8), and this lists every way.
    """
    finite = q[np.isfinite(q)]
    tol = OPTIMAL_TOLERANCE * (1.0 + (float(np.max(np.abs(finite))) if finite.size else 0.0))
    best = best_actions(mdp, q, tol)
    best[mdp.absorbing] = False
    return {"optimal_actions": [np.flatnonzero(row).tolist() for row in best],
            "optimal_tolerance": tol, **rollout_of(mdp, q)}


def rollout_of(mdp: TabularMDP, q: np.ndarray) -> dict:
    """The result field ``rollout`` of a DP snapshot that ends a run, a sweep or an
    improvement: where the
    policy greedy in ``q`` (ties split evenly) goes from the start, exactly
    (rl_core.core.rollout); nothing where ``q`` is not finite (the values diverged)."""
    if not np.all(np.isfinite(q[mdp.allowed])):
        return {}
    return {"rollout": rollout.kept(mdp, greedy(mdp, q))}


def greedy(mdp: TabularMDP, q: np.ndarray, *, ties: str = "split",
           rng: np.random.Generator | None = None, keep: np.ndarray | None = None
           ) -> np.ndarray:
    """A greedy policy as probabilities (S, A).

    ``split`` spreads probability evenly over tied best actions; ``random`` picks one of them
    with ``rng``. With ``keep`` (a previous policy), a state whose previous choice is still
    among the best keeps it, so policy iteration never cycles between equally good policies.
    """
    best = best_actions(mdp, q)
    if ties == "split":
        pi = best / best.sum(axis=1, keepdims=True)
    else:
        keys = np.where(best, rng.random(q.shape), -1.0)  # a random tie-break
        pi = np.zeros_like(q)
        pi[np.arange(q.shape[0]), keys.argmax(axis=1)] = 1.0
    if keep is not None:
        still_best = np.all(best | (keep == 0), axis=1)
        pi[still_best] = keep[still_best]
    return pi


def greedy_of(mdp: TabularMDP, gamma: float, v: np.ndarray) -> Callable[[], np.ndarray]:
    """The greedy policy with respect to (a copy of) ``v``, ties sharing evenly, as a
    function made to be called when read (a snapshot's lazy ``greedy``): what acting
    greedily on these values would do (S&B Figure 4.1's right column)."""
    frozen = v.copy()
    return lambda: readonly(greedy(mdp, backup_for(mdp, gamma).q(frozen)), copy=False)


def is_greedy(mdp: TabularMDP, pi: np.ndarray, q: np.ndarray) -> bool:
    """True when pi only chooses actions that are best under q (so pi is stable)."""
    return bool(np.all(best_actions(mdp, q) | (pi == 0)))


def diverged(v: np.ndarray) -> bool:
    return not np.all(np.isfinite(v)) or float(np.max(np.abs(v), initial=0.0)) > DIVERGED


def no_convergence_note(p: SimpleNamespace) -> str:
    extra = (" With gamma = 1 a policy that never reaches a terminal state has no finite value."
             if p.gamma == 1.0 else "")
    return f"Did not converge within {count(p.max_sweeps, 'sweep')}.{extra}"


def sweep(mdp: TabularMDP, p: SimpleNamespace, v: np.ndarray, n: int,
          backup_of: Callable[[int, np.ndarray], float], whole: Callable[[np.ndarray], np.ndarray],
          pi: np.ndarray | None = None
          ) -> Generator[Snapshot, None, tuple[Snapshot, np.ndarray | None]]:
    """Sweep ``n``: back up every state once, updating ``v`` (when the sweep ends, or state by
    state with ``in_place``).

    ``backup_of(s, q_s)`` is the new value of ``s`` from its action values; ``whole(q)`` the
    same for every state at once (a vectorised sweep). At granularity ``state`` every backup
    is yielded as a snapshot carrying only the value it changed. Returns the sweep's own
    snapshot, with the whole V (and ``pi``) and its largest change, and the action values of
    every state the sweep backed up from, where it made them at once (None state by state).
    """
    backup = backup_for(mdp, p.gamma)
    q = None
    if p.granularity == "sweep" and not p.in_place:
        q = backup.q(v)
        new = whole(q)  # absorbing states back up to 0: no special case
        change = np.abs(new - v)
        v[:] = new
    else:
        old = v.copy()
        # In place, later states read earlier updates; else every backup reads the old V,
        # so the sweep's action values are made at once (the same numbers as state by state).
        q_rows = None if p.in_place else backup.q_states(old)
        source = v if p.in_place else old
        source_q = partial(backup.q_state, source)
        names, olds, text = backup.names, old.tolist(), backup.text
        state = p.granularity == "state"
        first = n == 1
        # The best of action values made at once, at once too (a max is exact: the same
        # numbers as state by state).
        best = (backup.best(q_rows).tolist()
                if q_rows is not None and backup_of == backup.best_state else None)
        for s in backup.live:
            if best is None:
                v[s] = backup_of(s, source_q(s) if q_rows is None else q_rows[s])
            else:
                v[s] = best[s]
            if state:
                # Only the value that changed; the run's first snapshot has the whole V.
                value = float(v[s])
                yield Snapshot.backup(
                    n, s, value, readonly(v) if first else None,
                    f"Sweep {n:,}, state {names[s]}: V {text(olds[s])} \u2192 {text(value)}")
                first = False
        change = np.abs(v - old)
    delta = float(change.max()) if change.size else 0.0
    note = (f"Sweep {n:,}: largest change {fmt(delta, 3)} at "
            f"{mdp.state_name(int(change.argmax()))}"
            if delta > 0 else f"Sweep {n:,}: no value changed")
    v = readonly(v)
    return Snapshot(kind="sweep", iteration=n, v=v, pi=pi, metrics={"delta": delta}, note=note,
                    results=partial(_sweep_rollout, mdp, backup, v)), q


def _sweep_rollout(mdp: TabularMDP, backup: Backup, v: np.ndarray) -> dict:
    """A sweep's result fields (made when read: only for a frame that is sent): its roll-out,
    up to rollout.EVERY_SWEEP outcomes (a larger model's greedy policy changes at most
    sweeps, and each roll-out solves a chain of its size; its run's last snapshot has one)."""
    return rollout_of(mdp, backup.q(v)) if mdp.prob.size <= rollout.EVERY_SWEEP else {}


def evaluation_sweep(mdp: TabularMDP, p: SimpleNamespace, v: np.ndarray, pi: np.ndarray,
                     n: int) -> Generator[Snapshot, None, Snapshot]:
    """One sweep of iterative policy evaluation (S&B eq. 4.5):
    V(s) <- sum_a pi(a|s) sum_{s', r} p(s', r | s, a) [r + gamma V(s')]."""
    snap, _ = yield from sweep(mdp, p, v, n, lambda s, q_s: float(pi[s] @ q_s),
                               lambda q: np.einsum("sa,sa->s", pi, q), pi=pi)
    return snap


def improvement(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator, v: np.ndarray,
                pi: np.ndarray, n: int) -> tuple[Snapshot, np.ndarray, bool]:
    """Policy improvement (S&B eq. 4.9): pi'(s) = argmax_a q_pi(s, a), keeping a choice that
    is still among the best, so that equally good policies do not alternate forever."""
    q = readonly(backup_for(mdp, p.gamma).q(v), copy=False)
    stable = is_greedy(mdp, pi, q)
    new_pi = greedy(mdp, q, ties=p.ties, rng=gen, keep=pi if p.ties == "random" else None)
    changed = np.flatnonzero(np.any(np.abs(new_pi - pi) > 1e-12, axis=1))
    note = (f"Improvement after sweep {n:,}: policy stable" if stable else
            f"Improvement after sweep {n:,}: policy changed in {changed.size:,} states")
    snap = Snapshot(kind="improvement", iteration=n, v=readonly(v), q=readonly(q, copy=False),
                    pi=readonly(new_pi), updated=tuple(int(s) for s in changed), note=note,
                    results=partial(rollout_of, mdp, q))
    return snap, new_pi, stable


EXACT_MAX_STATES = 3000  # a dense linear solve up to this many states (about a second)


def exact_values(mdp: TabularMDP, pi: np.ndarray, gamma: float) -> np.ndarray | None:
    """v_pi by a linear solve of (I - gamma P_pi) v = r_pi (S&B eq. 4.4), or None where it has
    no finite value (gamma = 1 and some state cannot reach the end of an episode under pi)
    or the MDP is too large for a dense solve."""
    n = mdp.n_states
    if n > EXACT_MAX_STATES or not ends_surely(mdp, pi, gamma):
        return None
    gp, r_pi = mdp.transition_matrix(pi, gamma)
    v = np.linalg.solve(np.eye(n) - gp, r_pi)
    v[mdp.absorbing] = 0.0
    return readonly(v, copy=False)


def ends_surely(mdp: TabularMDP, pi: np.ndarray, gamma: float) -> bool:
    """Whether v_pi is finite: gamma < 1, or from every state that is not absorbing pi reaches
    a transition that ends the episode (then the chain is absorbing and I - P_pi invertible)."""
    if gamma < 1.0:
        return True
    live = (pi[:, :, None] > 0) & (mdp.prob > 0)  # (S, A, K) transitions pi can take
    ending = np.any(live & mdp.terminated, axis=(1, 2)) | mdp.absorbing
    reaches = ending.copy()
    while True:  # grow the set of states that reach an ending, one step back at a time
        grown = reaches | np.any(live & reaches[mdp.next_state], axis=(1, 2))
        if np.array_equal(grown, reaches):
            return bool(reaches.all())
        reaches = grown
