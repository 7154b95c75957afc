"""The environment's side of a model-free learner: the sampler's start and step, the step limit
of an episode, and the indicator curves an environment declares (the episode's first action in
a watched state: Example 6.7's % left from A)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import SimpleNamespace

import numpy as np

from rl_core.core.mdp import Sampler, TabularMDP
from rl_core.modelfree.params import DEFAULT_MAX_STEPS


class Indicators:
    """Per episode, 1.0 for each named (s, a) whose state's first action was a, else 0.0."""

    def __init__(self, indicators: Mapping[str, tuple[int, int]]):
        self.watched: dict[int, list[tuple[str, int]]] = {}
        for name, (s, a) in indicators.items():
            self.watched.setdefault(s, []).append((name, a))
        self.names = tuple(indicators)
        self.reset()

    def reset(self) -> None:
        """A new episode: nothing seen yet."""
        self.marks = dict.fromkeys(self.names, 0.0)
        self.seen: set[int] = set()

    def mark(self, s: int, a: int) -> None:
        """Action ``a`` taken in ``s``: counted if it is the episode's first there."""
        if s in self.watched and s not in self.seen:
            self.seen.add(s)
            for name, wanted in self.watched[s]:
                self.marks[name] = 1.0 if a == wanted else 0.0

    def take(self) -> dict[str, float]:
        """The episode's marks; the next episode watches its own first actions."""
        marks = self.marks
        self.reset()
        return marks


class Episodes:
    """``start()`` and ``env_step(s, a) -> (s', r, terminated)`` of the environment's sampler,
    its uniforms, and ``limit``, the most steps an episode may take (a cut is truncation).
    Where the environment declares indicators, start and step also watch the actions."""

    def __init__(self, mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator):
        self.sampler = Sampler(mdp, gen)
        self.uniform = self.sampler.uniform
        self.start: Callable[[], int] = self.sampler.reset
        self.env_step: Callable[[int, int], tuple[int, float, bool]] = self.sampler.step
        self.limit = p.max_steps or mdp.time_limit or DEFAULT_MAX_STEPS
        self.indicators = Indicators(mdp.indicators) if mdp.indicators else None
        if self.indicators is not None:  # wrapped only for environments that declare some
            self._watch(self.indicators)

    def _watch(self, indicators: Indicators) -> None:
        reset, step, mark = self.start, self.env_step, indicators.mark

        def start() -> int:
            indicators.reset()
            return reset()

        def env_step(s: int, a: int) -> tuple[int, float, bool]:
            mark(s, a)
            return step(s, a)

        self.start, self.env_step = start, env_step
