"""The random walk of S&B Example 6.2: a chain of states between two terminals."""

from __future__ import annotations

import numpy as np

from rl_core.core.mdp import TabularMDP, from_model
from rl_core.core.protocol import Environment, Limits, Param, ParamError, Values, register
from rl_core.core.view import EMPTY, GOAL, START, TERMINAL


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


def build(v: Values, limits: Limits) -> TabularMDP:
    try:
        return random_walk(v["n_states"])
    except ValueError as e:
        raise ParamError("n_states", str(e), v["n_states"]) from None


register(Environment(
    "randomwalk", "Random walk", "Example 6.2: a chain between two terminals", "mdp",
    (Param("n_states", "int", 5, "non-terminal states (odd: the walk starts in the middle)",
           lo=1, hi=99),), build, book="S&B Example 6.2", order=30, default_algorithm="td0"))
