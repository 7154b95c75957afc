"""The one-state MDP of S&B Example 5.5, where ordinary importance sampling has infinite
variance.

Description: one non-terminal state s. Actions: left, right. ``right`` ends the episode with
reward 0; ``left`` returns to s with probability 0.9 (reward 0) or ends the episode with reward
+1 with probability 0.1. Start: s. Episode end: the transition into the terminal state.

The target policy ``left`` always goes left, so v(s) = 1 (gamma 1); the behaviour policy is the
equiprobable random one. Arguments: none. References: S&B Example 5.5, Figure 5.4.
"""

from __future__ import annotations

import numpy as np

from rl_core.core.mdp import TabularMDP, from_model
from rl_core.core.protocol import Environment, Limits, Values, register
from rl_core.core.view import GOAL, START

LEFT, RIGHT = 0, 1


def one_state() -> TabularMDP:
    """States s (0) and the terminal state (1)."""
    model = {0: {LEFT: [(0.9, 0, 0.0, False), (0.1, 1, 1.0, True)],
                 RIGHT: [(1.0, 1, 0.0, True)]},
             1: {LEFT: [(1.0, 1, 0.0, True)], RIGHT: [(1.0, 1, 0.0, True)]}}
    left = np.array([[1.0, 0.0], [0.5, 0.5]])
    left.setflags(write=False)
    return from_model(model, start=np.array([1.0, 0.0]), action_labels=("left", "right"),
                      name="one_state", shape=(1, 2), cell_kinds=("start", "goal"),
                      declared_kinds=(START, GOAL),
                      cell_letters=("s", "T"), state_labels=("s", "terminal"),
                      policies={"left": left})


def build(v: Values, limits: Limits) -> TabularMDP:
    return one_state()


register(Environment(
    "one_state", "One state", "Example 5.5: left loops (0.9) or pays +1 (0.1); right ends",
    "mdp", (), build, book="S&B Example 5.5", order=45,
    default_algorithm="mc_off_policy_prediction",
    defaults={"policy": "left"}))
