"""The random walk of S&B Example 6.2: its model, its Gymnasium env (``RandomWalkEnv``, the
sections of toy_text's docstrings) and its entry in the registry."""

from __future__ import annotations

import numpy as np

from rl_core.core.mdp import TabularMDP, from_model
from rl_core.core.protocol import Environment, Limits, Param, ParamError, Values, register
from rl_core.core.view import EMPTY, GOAL, START, TERMINAL
from rl_core.envs._gym import RegistryEnv


def random_walk(n_states: int = 5) -> TabularMDP:
    """States A, B, ... between two terminals; every episode starts in the middle.

    One action; each step goes left or right with probability 1/2. Reaching the right end gives
    +1, the left end 0, and ends the episode. True values are i / (n + 1).
    """
    if n_states < 1 or n_states % 2 == 0:
        raise ValueError(f"n_states must be odd (the walk starts in the middle), got {n_states}")
    n = n_states + 2  # two terminal ends
    model = {0: {0: [(1.0, 0, 0.0, True)]}, n - 1: {0: [(1.0, n - 1, 0.0, True)]}}
    for s in range(1, n - 1):
        model[s] = {0: [(0.5, s - 1, 0.0, s - 1 == 0),
                        (0.5, s + 1, 1.0 if s + 1 == n - 1 else 0.0, s + 1 == n - 1)]}
    start = np.zeros(n)
    start[n // 2] = 1.0
    letters = tuple(chr(ord("A") + i) if i < 26 else str(i + 1) for i in range(n_states))
    # The left end pays 0, the right end +1: drawn as what they pay, not both as goals.
    kinds = ("terminal",) + ("empty",) * n_states + ("goal",)
    kinds = kinds[: n // 2] + ("start",) + kinds[n // 2 + 1:]
    return from_model(model, start=start, action_labels=("walk",), name="randomwalk",
                      shape=(1, n), cell_kinds=kinds,
                      declared_kinds=(START, GOAL, TERMINAL, EMPTY),
                      cell_letters=("0",) + letters + ("1",),
                      state_labels=("left end",) + letters + ("right end",))


class RandomWalkEnv(RegistryEnv):
    """The random walk of S&B Example 6.2: a chain of states between two terminals.

    ## Description
    States A, B, C, ... in a row between two terminal ends. Every episode starts in the middle
    state; each step goes left or right with probability 1/2, whatever the agent does. It is a
    Markov reward process made to compare TD(0) with constant-alpha Monte Carlo (Figure 6.2):
    the true value of the i-th state (A is 1) is i / (n_states + 1).

    ## Action Space
    ``Discrete(1)``: 0 walk (``action_labels``).

    ## Observation Space
    ``Discrete(n_states + 2)``: 0 the left end, 1 .. n_states the states A, B, ..., and
    n_states + 1 the right end.

    ## Starting State
    The middle state (C of the book's five).

    ## Rewards
    +1 on entering the right end, 0 on every other step.

    ## Episode End
    Terminated on entering either end; the walk ends with probability 1 (no time limit).

    ## Information
    ``{"prob": p}``: the model probability of the transition taken (1/2; 1.0 on reset).

    ## Arguments
    ``n_states`` (5): the states between the ends, odd so that the walk starts in the middle.

    ```python
    gym.make("rl_core/RandomWalk-v0", n_states=19)  # Example 7.1's walk
    ```

    ## References
    Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), Example 6.2 and
    Figure 6.2; Example 7.1 (19 states).

    ## Version History
    - v0: the model of the registry's ``randomwalk``, ``ansi`` rendering.
    """

    gym_id = "rl_core/RandomWalk-v0"
    environment = "randomwalk"


def build(v: Values, limits: Limits) -> TabularMDP:
    try:
        return random_walk(v["n_states"])
    except ValueError as e:
        raise ParamError("n_states", str(e), v["n_states"]) from None


register(Environment(
    "randomwalk", "Random walk", "Example 6.2: a chain between two terminals", "mdp",
    (Param("n_states", "int", 5, "non-terminal states (odd: the walk starts in the middle)",
           lo=1, hi=99),), build, book="S&B Example 6.2", order=30, default_algorithm="td0"))
