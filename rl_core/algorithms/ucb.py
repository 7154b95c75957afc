"""Upper-confidence-bound action selection (S&B section 2.7)."""

from __future__ import annotations

import numpy as np

from rl_core import bandits
from rl_core.core.protocol import Algorithm, Param, register

C = Param("c", "float", 2.0, "degree of exploration", lo=0.0, hi=100.0, symbol="c")


class UCB(bandits.ActionValues):
    """A_t = argmax_a [Q_t(a) + c sqrt(ln t / N_t(a))] (S&B eq. 2.10); it learns as
    epsilon-greedy does (sample averages unless alpha is given)."""

    bonus: np.ndarray | None = None
    columns = ("c", "alpha", "q0")

    @property
    def label(self) -> str:
        return f"UCB, c = {self.p.c:g}"

    def act(self, t: int) -> np.ndarray:
        # An arm never tried (N = 0) counts as maximising. t counts this run's steps (of its
        # task, when each task keeps its own estimates): 1 + the pulls so far.
        t = self.n.sum(axis=0) + 1
        scale = self.p.c * np.sqrt(np.log(t))
        if self.bonus is None:  # scratch arrays, kept from step to step
            self.bonus, self._score = np.empty_like(self.q), np.empty_like(self.q)
        bonus = np.sqrt(self.n, out=self.bonus)
        with np.errstate(divide="ignore", invalid="ignore"):
            np.divide(scale, bonus, out=bonus)  # N = 0: infinite, but 0 / 0 where scale = 0
        zero = np.flatnonzero(scale == 0)  # t = 1 or c = 0: mend 0 / 0
        if zero.size:
            part = bonus[:, zero]
            part[self.n[:, zero] == 0] = np.inf
            bonus[:, zero] = part
        return self.argmax(np.add(self.q, bonus, out=self._score))

    def arms(self) -> dict:
        bonus = None if self.bonus is None else [
            None if not np.isfinite(b) else float(b) for b in self.bonus[:, 0]]
        return {**super().arms(), "bonus": bonus}


register(Algorithm(
    "ucb", "UCB", "upper-confidence-bound action selection", "S&B 2.7", "bandit",
    (C, bandits.ALPHA, bandits.Q0), bandits.bandit_run(UCB), curves=bandits.CURVES,
    counters=bandits.COUNTERS, runs=bandits.RUNS,
    hidden=bandits.HIDDEN, check=bandits.check_budget))
