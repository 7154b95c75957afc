"""The k-armed testbed of S&B chapter 2 (sections 2.3-2.8, Exercise 2.5)."""

from __future__ import annotations

from rl_core.bandits import Testbed
from rl_core.core.protocol import Environment, Limits, Param, Values, register


def build(v: Values, limits: Limits) -> Testbed:
    return Testbed(v["testbed"], v["k"], v["steps"], v["mean"], v["walk_sd"])


register(Environment(
    "bandit", "k-armed bandit", "The k-armed testbed of chapter 2", "bandit", (
        Param("testbed", "choice", "gaussian", "gaussian: q*(a) ~ N(mean, 1), R ~ N(q*(A), 1); "
              "bernoulli: R ~ Bernoulli(q*(A)), q* ~ U(0, 1); nonstationary: q* walks (Ex. 2.5)",
              choices=("gaussian", "bernoulli", "nonstationary")),
        Param("k", "int", 10, "number of arms", lo=2, hi=100),
        Param("steps", "int", 1000, "time steps per run", lo=1, hi=100_000),
        Param("mean", "float", 0.0, "mean of the true values q*(a) (Figure 2.5 uses +4)",
              lo=-100, hi=100),
        Param("walk_sd", "float", 0.01, "non-stationary: sd of each q*(a)'s random-walk step",
              lo=0.0, hi=10.0),
    ), build, book="S&B chapter 2", order=90, default_algorithm="epsilon_greedy"))
