"""The k-armed testbed of S&B chapter 2 (sections 2.3-2.8, Exercise 2.5).

A bandit is not an MDP: it has no states to step through, so it has no Gymnasium env; its runs
advance in lockstep (``rl_core.bandits``). The sections follow toy_text's all the same.

## Description
Each run faces its own k-armed bandit: ``k`` arms with true values q*(a), drawn per run from
the seed, and ``steps`` pulls. A pull of arm A pays a reward around q*(A); the learner should
find the best arm while it earns (Figures 2.2-2.6).

## Action Space
The ``k`` arms, labelled 1 .. k.

## Observation Space
None: every step is the same situation (one state); the learner sees only its rewards.

## Starting State
The one state; q*(a) drawn per run: ``gaussian`` N(mean, 1), ``bernoulli`` U(0, 1),
``nonstationary`` all equal to ``mean``.

## Rewards
``gaussian`` and ``nonstationary``: R ~ N(q*(A), 1); ``bernoulli``: R ~ Bernoulli(q*(A)). In
``nonstationary`` every q*(a) takes an independent N(0, ``walk_sd``) step after every step.

## Episode End
After ``steps`` steps (one episode a run).

## Arguments
``testbed`` (``gaussian``, ``bernoulli`` or ``nonstationary``), ``k`` (10), ``steps`` (1000),
``mean`` (0; Figure 2.5 uses +4), ``walk_sd`` (0.01).

## References
Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), sections 2.3-2.8,
Figures 2.2-2.6, Exercise 2.5.

## Version History
- The testbed of the book's chapter 2, with Bernoulli and non-stationary variants.
"""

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
