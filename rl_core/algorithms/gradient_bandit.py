"""Gradient bandit algorithms: soft-max action preferences (S&B section 2.8)."""

from __future__ import annotations

import numpy as np

from rl_core import bandits
from rl_core.protocol import Algorithm, Param, register

ALPHA = Param("alpha", "float", 0.1, "step size of the preferences", lo=0.0, hi=4.0,
              lo_open=True)
BASELINE = Param("baseline", "bool", True, "use the average reward as the baseline")


class GradientBandit(bandits.ArmAgent):
    """Preferences H(a), pi = soft-max(H) (S&B eq. 2.11), moved by the reward against the
    average reward so far (the baseline, eq. 2.12)."""

    state = ("q", "n", "h", "r_bar", "t", "pi")

    def __init__(self, p, runs, k, gen):
        super().__init__(p, runs, k, gen)
        self.h = np.zeros((k, runs))
        self.r_bar = np.zeros(runs)
        self.t = np.zeros(runs)  # steps so far, per run (per task with several)
        self.pi = np.full((k, runs), 1.0 / k)

    @property
    def label(self) -> str:
        return f"gradient, \u03b1 = {self.p.alpha:g}" + ("" if self.p.baseline else
                                                          ", no baseline")

    def act(self, t: int) -> np.ndarray:
        z = np.exp(self.h - self.h.max(axis=0))
        self.pi = z / z.sum(axis=0)  # soft-max, S&B eq. 2.11
        u = self.rng.random(self.runs)
        # An inverse-CDF draw: A is the number of arms whose cumulative probability is below u.
        return np.count_nonzero(np.cumsum(self.pi[:-1], axis=0) < u, axis=0)

    def learn(self, a: np.ndarray, r: np.ndarray) -> None:
        flat = self.count(a)
        alpha = self.p.alpha
        self.t += 1
        if self.p.baseline:
            self.r_bar += (r - self.r_bar) / self.t  # the average reward up to and including t
        advantage = r - self.r_bar  # the baseline is 0 without it
        # S&B eq. 2.12: H(a) -= alpha (R - baseline) pi(a) for every arm, then
        # H(A) += alpha (R - baseline) for the arm taken (completing 1 - pi(A)).
        self.h -= alpha * advantage * self.pi
        self.h.reshape(-1)[flat] += alpha * advantage

    def arms(self) -> dict:
        return {"N": self.n[:, 0].tolist(), "H": self.h[:, 0].tolist(),
                "pi": self.pi[:, 0].tolist()}


register(Algorithm(
    "gradient_bandit", "Gradient bandit", "soft-max preferences", "S&B 2.8", "bandit",
    (ALPHA, BASELINE), bandits.bandit_run(GradientBandit), curves=bandits.CURVES,
    counters=bandits.COUNTERS, runs=bandits.RUNS, check=bandits.check_budget))
