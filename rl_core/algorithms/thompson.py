"""Thompson sampling on Bernoulli arms, with Beta posteriors (beyond the book; section 2.10
mentions posterior sampling)."""

from __future__ import annotations

import numpy as np

from rl_core import bandits
from rl_core.core.protocol import Algorithm, ParamError, register


class Thompson(bandits.ArmAgent):
    """Draw theta(a) ~ Beta(successes + 1, failures + 1) for every arm, take the largest."""

    label = "Thompson sampling (beyond the book)"
    state = ("q", "n", "beta_a", "beta_b")

    def __init__(self, p, runs, k, gen, copies=1):
        super().__init__(p, runs, k, gen, copies)
        self.beta_a = np.ones((k, runs))  # Beta(1, 1) priors
        self.beta_b = np.ones((k, runs))

    def act(self, t: int) -> np.ndarray:
        return self.argmax(self.rng.beta(self.beta_a, self.beta_b))

    def learn(self, a: np.ndarray, r: np.ndarray) -> None:
        flat = self.count(a)
        wins, losses = self.beta_a.reshape(-1), self.beta_b.reshape(-1)
        wins[flat] += r
        losses[flat] += 1 - r
        self.q.reshape(-1)[flat] = wins[flat] / (wins[flat] + losses[flat])  # posterior mean


def needs_bernoulli(values, testbed, limits) -> None:
    bandits.check_budget(values, testbed, limits)
    if testbed is not None and testbed.kind != "bernoulli":
        raise ParamError("testbed", "thompson needs testbed=bernoulli (Beta posteriors)",
                         testbed.kind)


register(Algorithm(
    "thompson", "Thompson sampling", "Beta posteriors, Bernoulli testbed only (beyond the book)",
    "beyond the book", "bandit", (), bandits.bandit_run(Thompson), curves=bandits.CURVES,
    counters=bandits.COUNTERS, check=needs_bernoulli, runs=bandits.RUNS, hidden=bandits.HIDDEN))
