"""What the Monte Carlo and TD methods (S&B chapters 5 and 6) share, one job per module:

- ``params``: their parameters, curves and rules, epsilon's schedule;
- ``learner``: a learner assembled from ``table`` (Q or V, step sizes), ``policies`` (greedy,
  epsilon-greedy, a given policy), ``episodes`` (the sampler, indicators) and ``snapshots``;
- ``mc``: generating an episode and the Monte Carlo backward pass; ``batch``: batch updating;
- ``blocks``, ``importance``: vectorised fast paths of MC prediction (on- and off-policy),
  each tested bit for bit against its box;
- ``runs``: repetitions over runs, RMS error; ``lockstep``: TD control over many runs at
  once, the same numbers; ``explain``: one update, term by term.

Each algorithm is its own file in ``rl_core/algorithms/``; this package has none.
"""

from rl_core.modelfree.batch import Batch
from rl_core.modelfree.learner import Learner
from rl_core.modelfree.lockstep import Update
from rl_core.modelfree.params import (
    ALPHA,
    ALPHA_SCHEDULE,
    BATCH,
    CONTROL,
    COUNTERS,
    DEFAULT_MAX_STEPS,
    EPISODES,
    EPSILON,
    EPSILON_DECAY,
    EPSILON_MIN,
    EPSILON_SCHEDULE,
    ERROR_CURVES,
    FIRST_VISIT,
    GAMMA,
    GRANULARITY,
    HIDDEN,
    MAX_STEPS,
    MC_ALPHA_SCHEDULE,
    MC_OVERLAYS,
    POLICY,
    PREDICTION,
    Q0,
    RETURN_CURVES,
    RUNS,
    TD_OVERLAYS,
    V0,
    check_budget,
    check_policy,
    check_prediction,
    epsilon_at,
)
from rl_core.modelfree.policies import policy_sampler, soft_behaviour
from rl_core.modelfree.runs import mean_and_se, repeat, repeated, rms_error
from rl_core.modelfree.snapshots import greedy_tables

__all__ = [
    "ALPHA", "ALPHA_SCHEDULE", "BATCH", "CONTROL", "COUNTERS", "DEFAULT_MAX_STEPS", "EPISODES",
    "EPSILON", "EPSILON_DECAY", "EPSILON_MIN", "EPSILON_SCHEDULE", "ERROR_CURVES", "FIRST_VISIT",
    "GAMMA", "GRANULARITY", "HIDDEN", "MAX_STEPS", "MC_ALPHA_SCHEDULE", "MC_OVERLAYS", "POLICY",
    "PREDICTION", "Q0", "RETURN_CURVES", "RUNS", "TD_OVERLAYS", "V0", "Batch", "Learner",
    "Update", "check_budget", "check_policy", "check_prediction", "epsilon_at", "greedy_tables",
    "mean_and_se", "policy_sampler", "repeat", "repeated", "rms_error", "soft_behaviour",
]
