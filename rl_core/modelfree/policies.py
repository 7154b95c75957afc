"""How a model-free learner chooses: greedy and epsilon-greedy in Q (ties at random, as the
book does), the equiprobable random policy, and a given policy pi, each drawing on the run's
uniforms.

Closures, not methods: in a tabular learner call overhead is most of a step's cost.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable

import numpy as np

from rl_core.core.mdp import TabularMDP

Uniform = Callable[[], float]


def greedy_choices(q: list[list[float]], actions: list[list[int]], uniform: Uniform
                   ) -> tuple[Callable[[list[float]], int], Callable[[int, float], int]]:
    """``argmax(row)``, a greedy action, and ``epsilon_greedy(s, epsilon)`` in ``q``."""

    def tie_break(row: list[float], best: float) -> int:
        ties = [i for i, x in enumerate(row) if x == best]
        return ties[int(uniform() * len(ties))]

    def argmax(row: list[float]) -> int:
        """A greedy action, ties broken at random (as the book does)."""
        best = max(row)
        return row.index(best) if row.count(best) == 1 else tie_break(row, best)

    def epsilon_greedy(s: int, epsilon: float) -> int:
        """A random allowed action with probability epsilon, else a greedy one."""
        if uniform() < epsilon:
            mine = actions[s]
            return mine[int(uniform() * len(mine))]
        row = q[s]  # argmax(row), inlined: this runs every step
        best = max(row)
        return row.index(best) if row.count(best) == 1 else tie_break(row, best)

    return argmax, epsilon_greedy


def equiprobable(actions: list[list[int]], uniform: Uniform) -> Callable[[int], int]:
    """s -> an action of the equiprobable random policy (no draw where one is allowed)."""

    def random_action(s: int) -> int:
        mine = actions[s]
        return mine[int(uniform() * len(mine))] if len(mine) > 1 else mine[0]

    return random_action


def policy_sampler(pi: np.ndarray, uniform: Uniform) -> Callable[[int], int]:
    """A function s -> an action drawn from pi(.|s) with the run's uniforms (no draw where
    pi is deterministic)."""
    one: list[int | None] = []
    cums: list[tuple[float, ...]] = []
    acts: list[tuple[int, ...]] = []
    for row in np.asarray(pi):
        keep = np.flatnonzero(row > 0)
        one.append(int(keep[0]) if len(keep) == 1 else None)
        acts.append(tuple(int(a) for a in keep))
        cums.append(tuple(float(c) for c in np.cumsum(row[keep])[:-1]))

    def act(s: int) -> int:
        a = one[s]
        if a is not None:
            return a
        return acts[s][bisect.bisect_right(cums[s], uniform())]

    return act


def following(pi: np.ndarray, mdp: TabularMDP, actions: list[list[int]], uniform: Uniform
              ) -> Callable[[int], int]:
    """s -> the action of pi, the policy a prediction method evaluates: drawn as the
    equiprobable policy's where pi is that one, else from pi's own probabilities."""
    if np.array_equal(pi, mdp.policy("random")):
        return equiprobable(actions, uniform)
    return policy_sampler(pi, uniform)


def soft_behaviour(q: list[list[float]], actions: list[list[int]], uniform: Uniform
                   ) -> Callable[[int, float], tuple[int, float]]:
    """``behave(s, epsilon)``: an action of b, epsilon-greedy in Q now, and b(A|S), its
    probability under b (off-policy control's soft behaviour policy, S&B section 5.7)."""

    def behave(s: int, epsilon: float) -> tuple[int, float]:
        row, mine = q[s], actions[s]
        best = max(row)
        ties = [a for a in mine if row[a] == best]
        a = (mine[int(uniform() * len(mine))] if uniform() < epsilon
             else ties[int(uniform() * len(ties))])
        return a, epsilon / len(mine) + ((1 - epsilon) / len(ties) if a in ties else 0.0)

    return behave
