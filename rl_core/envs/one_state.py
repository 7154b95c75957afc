"""The one-state MDP of S&B Example 5.5: its model, its Gymnasium env (``OneStateEnv``, the
sections of toy_text's docstrings) and its entry in the registry."""

from __future__ import annotations

import numpy as np

from rl_core.core.mdp import TabularMDP, from_model
from rl_core.core.protocol import Environment, Limits, Values, register
from rl_core.core.view import GOAL, START
from rl_core.envs._gym import RegistryEnv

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


class OneStateEnv(RegistryEnv):
    """The one-state MDP of S&B Example 5.5, where ordinary importance sampling has infinite
    variance.

    ## Description
    One non-terminal state s. ``right`` ends the episode with reward 0; ``left`` returns to s
    with probability 0.9 (reward 0) or ends the episode with reward +1 with probability 0.1.
    The target policy ``left`` always goes left, so v(s) = 1 (gamma 1); the behaviour policy is
    the equiprobable random one (``TabularMDP.policies``).

    ## Action Space
    ``Discrete(2)``: 0 left, 1 right.

    ## Observation Space
    ``Discrete(2)``: 0 the state s, 1 the terminal state.

    ## Starting State
    s.

    ## Rewards
    +1 when left ends the episode, 0 otherwise.

    ## Episode End
    Terminated on the transition into the terminal state. No time limit.

    ## Information
    ``{"prob": p}``: the model probability of the transition taken (1.0 on reset).

    ## Arguments
    None.

    ```python
    gym.make("rl_core/OneState-v0")
    ```

    ## References
    Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), Example 5.5 and
    Figure 5.4.

    ## Version History
    - v0: the model of the registry's ``one_state``, ``ansi`` rendering.
    """

    gym_id = "rl_core/OneState-v0"
    environment = "one_state"


def build(v: Values, limits: Limits) -> TabularMDP:
    return one_state()


register(Environment(
    "one_state", "One state", "Example 5.5: left loops (0.9) or pays +1 (0.1); right ends",
    "mdp", (), build, book="S&B Example 5.5", order=45,
    default_algorithm="mc_off_policy_prediction",
    defaults={"policy": "left"}))
