"""The gambler's problem of S&B Example 4.3: its model, its Gymnasium env (``GamblerEnv``, the
sections of toy_text's docstrings) and its entry in the registry."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Environment, Limits, Param, Values, register
from rl_core.envs._gym import RegistryEnv


@lru_cache(maxsize=16)
def gambler(p_h: float = 0.4, goal: int = 100) -> TabularMDP:
    """The gambler's problem with probability of heads ``p_h`` and target capital ``goal``."""
    if goal < 2:
        raise ValueError(f"goal must be at least 2 (a capital strictly between 0 and the goal "
                         f"to bet from), got {goal}")
    if not 0.0 <= p_h <= 1.0:
        raise ValueError(f"p_h is a probability, got {p_h}")
    n, n_actions = goal + 1, goal // 2
    s = np.arange(n)[:, None]
    stake = np.arange(1, n_actions + 1)[None, :]
    inside = (s > 0) & (s < goal)
    allowed = inside & (stake <= np.minimum(s, goal - s))
    allowed[~inside[:, 0], 0] = True  # a terminal capital: one absorbing action
    win = np.where(allowed & inside, s + stake, s)
    lose = np.where(allowed & inside, s - stake, s)
    ns = np.stack([win, lose], axis=2)
    prob = np.stack([np.full(win.shape, p_h), np.full(win.shape, 1.0 - p_h)], axis=2)
    reward = (ns == goal) & inside[:, :, None]
    reward = reward.astype(np.float64)
    terminated = (ns == 0) | (ns == goal)
    start = np.zeros(n)
    start[goal // 2] = 1.0
    return TabularMDP(
        ns, prob, reward, terminated, start, tuple(str(a) for a in range(1, n_actions + 1)),
        name=f"gambler:{goal}", state_labels=tuple(range(n)), allowed=allowed, view="line",
        view_options={"x_title": "capital", "value_title": "value estimates",
                      "action_title": "stake (final policy)", "overlay": [1, 2, 3],
                      "action_numbers": True, "optimal_actions": "optimal_actions"})


class GamblerEnv(RegistryEnv):
    """The gambler's problem of S&B Example 4.3: stake on coin flips to reach a goal.

    ## Description
    A gambler bets on coin flips. Heads (probability ``p_h``) wins as many dollars as were
    staked, tails loses them. The episode ends when the gambler reaches the goal or runs out of
    money. Undiscounted, the value of a capital is the probability of reaching the goal from it.

    ## Action Space
    ``Discrete(goal // 2)``: action ``a`` stakes ``a + 1`` dollars. A capital ``s`` allows the
    stakes 1 .. min(s, goal - s): ``info["action_mask"]`` marks them (as Gymnasium's Taxi
    does). A stake the capital does not allow is not clipped: the capital stays as it is,
    reward 0 (the model keeps a row for it, and policies never choose it). At 0 and at the goal
    only the stake 1 is allowed.

    ## Observation Space
    ``Discrete(goal + 1)``: the capital 0 .. goal.

    ## Starting State
    Half the goal, rounded down (DP sweeps every capital).

    ## Rewards
    +1 on reaching the goal, 0 otherwise.

    ## Episode End
    Terminated on reaching capital 0 or the goal. No time limit.

    ## Information
    ``{"prob": p, "action_mask": m}``: the model probability of the flip's outcome (1.0 on
    reset) and the stakes the new capital allows (int8, 1 allowed).

    ## Arguments
    ``p_h`` (0.4): the probability of heads; 0 or 1 runs honestly (every stake then loses or
    wins for sure, so all are optimal). ``goal`` (100): the capital that wins.

    ```python
    gym.make("rl_core/Gambler-v0", p_h=0.25)
    ```

    ## References
    Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), section 4.4,
    Example 4.3, Figure 4.3, Exercise 4.8.

    ## Version History
    - v0: the model of the registry's ``gambler``, ``info["action_mask"]``, ``ansi``
      rendering.
    """

    gym_id = "rl_core/Gambler-v0"
    environment = "gambler"


def build(v: Values, limits: Limits) -> TabularMDP:
    return gambler(float(v["p_h"]), int(v["goal"]))


register(Environment(
    "gambler", "Gambler's problem", "Example 4.3: stake on coin flips to reach a goal", "mdp",
    (Param("p_h", "float", 0.4, "probability that a flip comes up heads (the gambler wins "
           "the stake); 0 or 1 is degenerate but runs: every stake then loses or wins for sure, "
           "so all are optimal", lo=0.0, hi=1.0, symbol="pₕ"),
     Param("goal", "int", 100, "the capital that wins (states 0 .. goal, stakes 1 .. goal/2)",
           lo=2, hi=1000)),
    build, book="S&B Example 4.3", order=40, default_algorithm="value_iteration"))
