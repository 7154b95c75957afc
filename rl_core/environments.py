"""The environments the app can run, each as a :class:`TabularMDP`."""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium.envs.toy_text.frozen_lake import MAPS, generate_random_map

from rl_core.gridworld import MAX_CELLS, parse_map
from rl_core.mdp import TabularMDP, from_gymnasium, from_model

FROZENLAKE_ACTIONS = ("left", "down", "right", "up")  # Gymnasium's FrozenLake order
FROZENLAKE_KINDS = {"S": "start", "F": "empty", "H": "hole", "G": "goal"}
FROZENLAKE_TIME_LIMIT = {"4x4": 100, "8x8": 200}


def frozenlake(
    preset: str | None = "4x4",
    map: Sequence[str] | str | None = None,  # noqa: A002
    *,
    slippery: bool = True,
    success_rate: float = 1.0 / 3.0,
    reward_schedule: tuple[float, float, float] = (1, 0, 0),
    random_size: int | None = None,
    random_p: float = 0.8,
    seed: int | None = None,
    max_cells: int = MAX_CELLS,
) -> TabularMDP:
    """Gymnasium's own FrozenLake-v1 as a :class:`TabularMDP`.

    ``preset`` is ``4x4`` or ``8x8``; ``map`` gives custom rows (S, F, H, G); ``random_size``
    asks Gymnasium for a random valid map made from ``seed``.
    """
    if map is not None:
        rows = map.split("/") if isinstance(map, str) else list(map)
        rows = [r.strip() for r in rows]
        parse_frozenlake_map(rows, max_cells=max_cells)
        kwargs = {"desc": rows}
    elif random_size is not None:
        rows = generate_random_map(size=random_size, p=random_p, seed=seed)
        kwargs = {"desc": rows}
    else:
        if preset not in MAPS:
            raise ValueError(f"unknown FrozenLake preset {preset!r}; choose from 4x4, 8x8")
        rows = MAPS[preset]
        kwargs = {"map_name": preset}
    env = gym.make("FrozenLake-v1", is_slippery=slippery, success_rate=success_rate,
                   reward_schedule=tuple(reward_schedule), **kwargs)
    kinds = tuple(FROZENLAKE_KINDS[ch] for row in rows for ch in row)
    kind = "custom" if map is not None else "random" if random_size is not None else preset
    return from_gymnasium(env, name=f"frozenlake:{kind}",
                          action_labels=FROZENLAKE_ACTIONS, shape=(len(rows), len(rows[0])),
                          cell_kinds=kinds, cell_letters=tuple("".join(rows)))


def parse_frozenlake_map(rows: Sequence[str], *, max_cells: int = MAX_CELLS) -> None:
    """Raise ValueError, saying where, unless ``rows`` is a valid FrozenLake map."""
    if not rows or not rows[0]:
        raise ValueError("the map is empty")
    width = len(rows[0])
    if len(rows) * width > max_cells:
        raise ValueError(f"the map has {len(rows) * width} cells, over the limit of {max_cells}")
    for i, row in enumerate(rows):
        if len(row) != width:
            raise ValueError(f"row {i} has {len(row)} cells, row 0 has {width} (ragged map)")
        for j, ch in enumerate(row):
            if ch not in FROZENLAKE_KINDS:
                raise ValueError(f"unknown letter {ch!r} at (row {i}, column {j}); "
                                 "FrozenLake's legend is S, F, H, G")
    if "S" not in "".join(rows):
        raise ValueError("the map has no start cell 'S'")


def random_walk(n_states: int = 5) -> TabularMDP:
    """The random walk of S&B Example 6.2: states A.. between two terminals, start in the middle.

    One action; each step goes left or right with probability 1/2. Reaching the right end gives
    +1, the left end 0, and ends the episode. True values are i / (n + 1).
    """
    if n_states < 1 or n_states % 2 == 0:
        raise ValueError(f"n_states must be odd and positive, got {n_states}")
    n = n_states + 2  # two terminal ends
    model = {0: {0: [(1.0, 0, 0.0, True)]}, n - 1: {0: [(1.0, n - 1, 0.0, True)]}}
    for s in range(1, n - 1):
        model[s] = {0: [(0.5, s - 1, 0.0, s - 1 == 0),
                        (0.5, s + 1, 1.0 if s + 1 == n - 1 else 0.0, s + 1 == n - 1)]}
    start = np.zeros(n)
    start[n // 2] = 1.0
    letters = [chr(ord("A") + i) if i < 26 else str(i + 1) for i in range(n_states)]
    kinds = ("goal",) + ("empty",) * n_states + ("goal",)
    kinds = kinds[: n // 2] + ("start",) + kinds[n // 2 + 1:]
    return from_model(model, start=start, action_labels=("walk",), name="randomwalk",
                      shape=(1, n), cell_kinds=kinds,
                      state_labels=("T",) + tuple(letters) + ("T",))


def random_walk_true_values(n_states: int = 5) -> np.ndarray:
    """v_pi of the random walk, terminals included (0 at both ends)."""
    v = np.arange(n_states + 2) / (n_states + 1)
    v[0] = v[-1] = 0.0
    return v


__all__ = ["frozenlake", "random_walk", "random_walk_true_values", "parse_map"]
