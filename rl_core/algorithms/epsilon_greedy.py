"""epsilon-greedy action-value methods (S&B sections 2.2-2.6): sample averages, or a constant
step size; optimistic with a high Q1."""

from __future__ import annotations

import numpy as np

from rl_core import bandits
from rl_core.core.protocol import Algorithm, register


class EpsilonGreedy(bandits.ActionValues):
    """The book's box "A simple bandit algorithm", in every run at once: A is greedy in Q
    (ties at random) or, with probability epsilon, a random arm; R <- bandit(A); then
    N(A) <- N(A) + 1, Q(A) <- Q(A) + 1/N(A) [R - Q(A)] (``ActionValues.learn``; a constant
    alpha if given)."""

    columns = ("epsilon", "alpha", "q0")

    @property
    def label(self) -> str:
        p = self.p
        q0 = f", Q1 = {p.q0:g}" if p.q0 else ""
        step = "" if p.alpha is None else f", \u03b1 = {p.alpha:g}"
        return ("greedy" if p.epsilon == 0 else f"\u03b5 = {p.epsilon:g}") + q0 + step

    def act(self, t: int) -> np.ndarray:
        a = self.argmax(self.q)  # A <- argmax_a Q(a), ties at random, with probability 1 - eps
        explore, arm = self.uniform(2)  # drawn in every run (even with eps = 0)
        # ... or a uniformly random arm with probability eps (floor(k u) < k for u < 1).
        explore = explore < self.p.epsilon
        a[explore] = (arm[explore] * self.k).astype(np.intp)
        return a


register(Algorithm(
    "epsilon_greedy", "ε-greedy", "sample averages unless α is given", "S&B 2.3",
    "bandit", (bandits.EPSILON, bandits.ALPHA, bandits.Q0), bandits.bandit_run(EpsilonGreedy),
    curves=bandits.CURVES, counters=bandits.COUNTERS,
    runs=bandits.RUNS, hidden=bandits.HIDDEN, check=bandits.check_budget))
