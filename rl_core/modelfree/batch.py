"""Batch updating (S&B section 6.3): the episodes seen so far, and the values sweeping them
converges to."""

from __future__ import annotations

import numpy as np


class Batch:
    """Batch updating (S&B section 6.3, Figure 6.2): the episodes seen so far, kept as counts,
    and the values that sweeping them all again and again converges to, for any alpha small
    enough to converge (the book uses 0.001); computed here at that fixed point directly.

    Batch TD(0) sums alpha (R + gamma V(S') - V(S)) over the batch's transitions from each
    state until the sums vanish: V(s) = mean over visits of R + gamma V(S'), the
    certainty-equivalence estimate of the batch's own model (a linear solve). Batch constant-
    alpha MC sums alpha (G - V(S)) over the visits: V(s) = the mean of their returns.
    """

    def __init__(self, n_states: int, gamma: float):
        self.gamma = gamma
        self.n = np.zeros(n_states)  # visits (transitions from s, or returns of s)
        self.total = np.zeros(n_states)  # their rewards (TD) or returns (MC)
        self.next = np.zeros((n_states, n_states))  # TD: non-terminal transitions s -> s'

    def transition(self, s: int, r: float, s_next: int, terminated: bool) -> None:
        self.n[s] += 1
        self.total[s] += r
        if not terminated:
            self.next[s, s_next] += 1

    def visit(self, s: int, g: float) -> None:
        self.n[s] += 1
        self.total[s] += g

    def td_values(self, v: list[float]) -> None:
        """V(s) for the visited states: (I - gamma P) V = r, P and r the batch's means;
        states not visited keep their values. Solved by ``solve`` (elementwise operations only),
        so that a run's values are the same bits on every machine."""
        seen = np.flatnonzero(self.n > 0)
        rest = np.flatnonzero(self.n == 0)
        p = self.next[seen] / self.n[seen, None]
        r = self.total[seen] / self.n[seen]
        for s in rest[p[:, rest].any(axis=0)].tolist():  # into states whose value is kept
            r = r + self.gamma * p[:, s] * v[s]
        x = solve(np.eye(len(seen)) - self.gamma * p[:, seen], r)
        for s, value in zip(seen.tolist(), x.tolist(), strict=True):
            v[s] = value

    def mc_values(self, v: list[float]) -> None:
        for s in np.flatnonzero(self.n > 0).tolist():
            v[s] = self.total[s] / self.n[s]


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b: Gaussian elimination with partial pivoting in elementwise numpy
    operations (each multiply and subtract rounded once, in a fixed order), not LAPACK, whose
    kernels (chosen by the CPU: AVX2, AVX-512) round differently: a batch run's values, and so
    which rows a frame shows as changed, were not the same bits on another machine. A batch of
    finished episodes makes ``a`` non-singular (every visited state reaches a terminal or a
    state whose value is kept); a singular ``a`` (episodes cut off in a loop, gamma = 1) takes
    the least-squares solution, as before."""
    a = np.array(a, dtype=np.float64)
    b = np.array(b, dtype=np.float64)
    n = len(b)
    for k in range(n):
        p = k + int(np.argmax(np.abs(a[k:, k])))
        if abs(a[p, k]) < 1e-12:
            return np.linalg.lstsq(a, b, rcond=None)[0]  # not reached by finished episodes
        if p != k:
            a[[k, p]] = a[[p, k]]
            b[[k, p]] = b[[p, k]]
        f = a[k + 1:, k] / a[k, k]
        a[k + 1:, k:] -= f[:, None] * a[k, k:]
        b[k + 1:] -= f * b[k]
    x = np.empty(n)
    for k in range(n - 1, -1, -1):
        x[k] = b[k] / a[k, k]
        b[:k] -= a[:k, k] * x[k]
    return x
