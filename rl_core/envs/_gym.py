"""Every environment with a sampler as a Gymnasium env: one env over a TabularMDP.

:class:`TabularEnv` steps a :class:`~rl_core.core.mdp.TabularMDP` with the env's own
``np_random`` (one uniform a step, as Gymnasium's toy_text environments do), so a seed gives
the same episode on any machine and the env pickles with its generator's state.
:class:`RegistryEnv` builds that model with the registry's own ``build`` (the environment's
declared parameters, defaults and checks), so ``gymnasium.make(id)`` and the app run one model.
Each environment file holds a thin subclass carrying its ``gym_id`` and its docstring;
:func:`register_all` registers them all with Gymnasium (``rl_core/<Name>-v0``).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from types import SimpleNamespace
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rl_core.core.mdp import TabularMDP, Transition, _cumulative
from rl_core.core.protocol import ENVIRONMENTS, load

GYM_ENVS: dict[str, type[TabularEnv]] = {}  # Gymnasium id -> the env class


class TabularEnv(gym.Env):
    """A Gymnasium env that samples its steps from a TabularMDP (``to_mdp()``).

    Observations are the model's state indices (``Discrete(S)``), actions its action indices
    (``Discrete(A)``). ``step`` draws one outcome ``(s', r, terminated)`` of ``(s, a)`` with its
    probability (plus the model's Gaussian reward noise, where it has some) and returns
    ``info = {"prob": p}``, the model probability of the outcome taken; a model that allows only
    some actions in a state adds ``info["action_mask"]`` (1 for an allowed action), as
    Gymnasium's Taxi does. A subclass builds the model (``_make_mdp``).
    """

    metadata: ClassVar[dict] = {"render_modes": ["ansi"], "render_fps": 4}
    gym_id: ClassVar[str | None] = None
    environment: ClassVar[str]  # the registry's name (rl_core.core.protocol.ENVIRONMENTS)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("gym_id"):
            GYM_ENVS[cls.gym_id] = cls

    def _setup(self, render_mode: str | None) -> None:
        """Spaces and state from the model; called at the end of a subclass's ``__init__``."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        self.render_mode = render_mode
        mdp = self.to_mdp()
        self.observation_space = spaces.Discrete(mdp.n_states)
        self.action_space = spaces.Discrete(mdp.n_actions)
        self.s = int(np.flatnonzero(mdp.start)[0])
        self._started = False

    def _make_mdp(self) -> TabularMDP:
        raise NotImplementedError

    def to_mdp(self) -> TabularMDP:
        """This environment's model as a :class:`TabularMDP` (built once)."""
        if getattr(self, "_mdp", None) is None:
            self._mdp = self._make_mdp()
        return self._mdp

    def __getstate__(self) -> dict:
        # The model is rebuilt on unpickling, not copied: it can be large (car rental's is
        # tens of megabytes) and its builders are cached.
        state = self.__dict__.copy()
        state["_mdp"] = None
        return state

    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[int, dict]:
        super().reset(seed=seed)
        self.s = _draw(self.to_mdp().start, self.np_random)
        self._started = True
        return self.s, self._info(1.0)

    def step(self, a: int) -> tuple[int, float, bool, bool, dict]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        mdp, s, a = self.to_mdp(), self.s, int(a)
        j = _draw(mdp.prob[s, a], self.np_random)
        s_next, r = int(mdp.next_state[s, a, j]), float(mdp.reward[s, a, j])
        if mdp.reward_sd is not None and mdp.reward_sd[s, a] > 0:
            r += float(mdp.reward_sd[s, a]) * float(self.np_random.standard_normal())
        self.s = s_next
        return s_next, r, bool(mdp.terminated[s, a, j]), False, self._info(
            float(mdp.prob[s, a, j]))

    def _info(self, prob: float) -> dict:
        mdp = self.to_mdp()
        if mdp.allowed.all():
            return {"prob": prob}
        return {"prob": prob, "action_mask": mdp.allowed[self.s].astype(np.int8)}

    def render(self) -> str | None:
        """The state as text (``ansi``): a one-row or grid map with the agent as ``@``, else
        the state's name."""
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. You can "
                "specify the render_mode at initialization, e.g. "
                f'gym.make("{self.spec.id if self.spec else self.gym_id}", render_mode="ansi")')
            return None
        mdp = self.to_mdp()
        if mdp.shape is not None and mdp.cell_letters is not None:
            cells = list(mdp.cell_letters)
            cells[self.s] = "@"
            cols = mdp.shape[1]
            return "\n".join("".join(cells[i:i + cols]) for i in range(0, len(cells), cols))
        return f"state {mdp.state_name(self.s)}"


class RegistryEnv(TabularEnv):
    """A :class:`TabularEnv` whose model is the registry environment ``environment``'s build,
    from its declared parameters (each checked, the declared default where not given).

    ``P`` is the model in Gymnasium's convention, ``P[s][a] = [(p, s', r, terminated), ...]``
    (outcomes of probability 0 left out), read from the model's arrays when looked at, so a
    large model is not copied into Python lists.
    """

    def __init__(self, render_mode: str | None = None, **params: Any):
        self._values = _values(self.environment, params)
        self._setup(render_mode)

    def _make_mdp(self) -> TabularMDP:
        from rl_core.envs.gridworld import MAX_CELLS  # the default limit (RLC_MAX_CELLS)

        env = ENVIRONMENTS[self.environment]
        limits = SimpleNamespace(max_cells=MAX_CELLS)
        if env.check is not None:
            env.check(self._values, limits)
        return env.build(self._values, limits)

    @property
    def P(self) -> Mapping[int, Mapping[int, list[Transition]]]:  # noqa: N802 - Gymnasium's
        return _Model(self.to_mdp())

    @property
    def initial_state_distrib(self) -> np.ndarray:
        return self.to_mdp().start

    @property
    def action_labels(self) -> tuple[str, ...]:
        return self.to_mdp().action_labels


def _values(name: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """The registry environment ``name``'s parameter values: ``params`` over the declared
    defaults, each checked; an unknown one is a TypeError naming it and the valid ones."""
    declared = {p.name: p for p in ENVIRONMENTS[name].params}
    unknown = sorted(set(params) - set(declared))
    if unknown:
        valid = ", ".join(declared) or "none"
        raise TypeError(f"unknown parameter {unknown[0]!r} of {name}; its parameters: {valid}")
    return {key: p.check(params.get(key, p.default)) for key, p in declared.items()}


class _Model(Mapping):
    """``P`` of a TabularMDP: ``P[s][a]`` the list of (p, s', r, terminated) with p > 0."""

    def __init__(self, mdp: TabularMDP, s: int | None = None):
        self._mdp, self._s = mdp, s

    def __len__(self) -> int:
        return self._mdp.n_states if self._s is None else self._mdp.n_actions

    def __iter__(self) -> Iterator[int]:
        return iter(range(len(self)))

    def __getitem__(self, key: int) -> Any:
        if not isinstance(key, int | np.integer) or not 0 <= key < len(self):
            raise KeyError(key)
        mdp, key = self._mdp, int(key)
        if self._s is None:
            return _Model(mdp, key)
        s, a = self._s, key
        keep = np.flatnonzero(mdp.prob[s, a] > 0)
        return list(zip(mdp.prob[s, a, keep].tolist(), mdp.next_state[s, a, keep].tolist(),
                        mdp.reward[s, a, keep].tolist(), mdp.terminated[s, a, keep].tolist(),
                        strict=True))


def _draw(p: np.ndarray, rng: np.random.Generator) -> int:
    """An index drawn from the probabilities ``p`` with one uniform from ``rng`` (never one of
    probability 0, even when round-off leaves the sum just under 1)."""
    return int(np.searchsorted(_cumulative(p), rng.random(), side="right"))


def register_all() -> None:
    """Register every environment class of ``rl_core.envs`` with Gymnasium under its id."""
    load()  # imports every environment file, and so defines every class
    for env_id, cls in GYM_ENVS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=f"{cls.__module__}:{cls.__qualname__}")


__all__ = ["GYM_ENVS", "RegistryEnv", "TabularEnv", "register_all"]
