"""Gradient bandit algorithms: soft-max action preferences (S&B section 2.8)."""

from __future__ import annotations

import numpy as np

from rl_core import bandits
from rl_core.core.protocol import Algorithm, Param, register

ALPHA = Param("alpha", "float", 0.1, "step size of the preferences", lo=0.0, hi=4.0,
              lo_open=True, symbol="α")
BASELINE = Param("baseline", "bool", True, "use the average reward as the baseline")


class GradientBandit(bandits.ArmAgent):
    """Preferences H(a), pi = soft-max(H) (S&B eq. 2.11), moved by the reward against the
    average reward so far (the baseline, eq. 2.12)."""

    state = ("q", "n", "h", "r_bar", "t")
    columns = ("alpha",)

    def __init__(self, p, runs, k, gen, copies=1):
        super().__init__(p, runs, k, gen, copies)
        self.h = np.zeros((k, runs))
        self.r_bar = np.zeros(runs)
        self.t = np.zeros(runs)  # steps so far, per run (per task with several)
        self.z = self.s = None  # this step's exp(H) (shifted) and its sum: pi = z / s
        self._z = np.empty((k, runs))  # scratch array, kept from step to step

    @property
    def label(self) -> str:
        return f"gradient, \u03b1 = {self.p.alpha:g}" + ("" if self.p.baseline else
                                                          ", no baseline")

    def act(self, t: int) -> np.ndarray:
        # Soft-max, S&B eq. 2.11: pi = z / s, z = exp(H - max H). An arm far below the best
        # (H 600 lower: pi < 1e-260) counts as exactly that far: exp of a number below -708
        # (a subnormal or zero result) is some fifty times slower than of any other.
        z = np.subtract(self.h, self.h.max(axis=0), out=self._z)
        if z.min() < -600.0:
            z[z < -600.0] = -600.0
        np.exp(z, out=z)
        s = z.sum(axis=0)
        self.z, self.s = z, s
        return self.draw(z, s)  # A ~ pi, one uniform per run

    def learn(self, a: np.ndarray, r: np.ndarray) -> None:
        flat = self.count(a)
        alpha = self.p.alpha
        self.t += 1
        if self.p.baseline:
            self.r_bar += (r - self.r_bar) / self.t  # the average reward up to and including t
        step = alpha * (r - self.r_bar)  # the baseline is 0 without it
        # S&B eq. 2.12: H(a) -= alpha (R - baseline) pi(a) for every arm, then
        # H(A) += alpha (R - baseline) for the arm taken (completing 1 - pi(A)).
        self.h -= np.multiply(self.z, step / self.s, out=self.z)  # (z is this step's own)
        self.h.reshape(-1)[flat] += step

    def arms(self) -> dict:
        """Run 0's preferences and its policy now (the soft-max of H)."""
        h = self.h[:, 0]
        z = np.exp(h - h.max())
        return {"N": self.n[:, 0].tolist(), "H": h.tolist(), "pi": (z / z.sum()).tolist()}


register(Algorithm(
    "gradient_bandit", "Gradient bandit", "soft-max preferences", "S&B 2.8", "bandit",
    (ALPHA, BASELINE), bandits.bandit_run(GradientBandit), curves=bandits.CURVES,
    counters=bandits.COUNTERS, runs=bandits.RUNS,
    hidden=bandits.HIDDEN, check=bandits.check_budget))
