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
        states not visited keep their values."""
        seen = np.flatnonzero(self.n > 0)
        rest = np.flatnonzero(self.n == 0)
        vv = np.asarray(v, dtype=np.float64)
        p = self.next[seen] / self.n[seen, None]
        r = self.total[seen] / self.n[seen] + self.gamma * p[:, rest] @ vv[rest]
        a = np.eye(len(seen)) - self.gamma * p[:, seen]
        x = np.linalg.lstsq(a, r, rcond=None)[0]
        for s, value in zip(seen.tolist(), x.tolist(), strict=True):
            v[s] = value

    def mc_values(self, v: list[float]) -> None:
        for s in np.flatnonzero(self.n > 0).tolist():
            v[s] = self.total[s] / self.n[s]
