"""Gymnasium's own ``FrozenLake-v1``, as a TabularMDP: made by ``gymnasium.make("FrozenLake-v1",
...)`` and converted from its ``P`` (nothing of ours is registered for it).

## Description
Cross a frozen lake from the start to the goal without falling into a hole; on slippery ice
the move may go perpendicular to the one intended. Gymnasium's ``FrozenLakeEnv`` docstring
has the full story.

## Action Space
``Discrete(4)``: 0 left, 1 down, 2 right, 3 up (Gymnasium's order; ``ACTIONS``).

## Observation Space
``Discrete(rows * cols)``: the cell ``row * cols + col``.

## Starting State
The ``S`` cell.

## Rewards
+1 on reaching the goal, 0 otherwise (Gymnasium's default ``reward_schedule``).

## Episode End
Terminated in a hole or at the goal. Gymnasium's registered time limit (100 steps on 4x4, 200
on 8x8) is the model's ``time_limit``; a custom or random map has none.

## Arguments
``preset`` (``4x4`` or ``8x8``, Gymnasium's ``map_name``), ``map`` (custom rows joined by
``/``: S start, F frozen, H hole, G goal; Gymnasium's ``desc``; one start and a goal that
can be reached from it without crossing a hole, Gymnasium's own test of a valid map: every
problem is raised at once, as one ``WorldProblems`` naming each cell), ``random_size`` (a random
valid map of that size from the run's seed, Gymnasium's ``generate_random_map``),
``slippery`` (``is_slippery``), ``success_rate`` (the intended move's probability when
slippery).

## References
Gymnasium's ``toy_text/frozen_lake.py``; Sutton & Barto, *Reinforcement Learning: An
Introduction* (2nd ed., 2018), chapter 4 for the DP solved on it.

## Version History
- Gymnasium's ``FrozenLake-v1`` itself: its map, slip and model, unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
from gymnasium.envs.toy_text.frozen_lake import MAPS, generate_random_map

from rl_core.core.mdp import TabularMDP, from_gymnasium
from rl_core.core.protocol import Environment, Limits, Param, ParamError, Values, register
from rl_core.core.view import GOAL, HOLE, START, CellKind, Editing
from rl_core.envs.gridworld import MAX_CELLS, Findings, at, read_map

ACTIONS = ("left", "down", "right", "up")  # Gymnasium's FrozenLake order
KINDS = {"S": "start", "F": "empty", "H": "hole", "G": "goal"}
DRAWN = (START, GOAL, HOLE, CellKind("empty", "F"))  # what a page draws of each kind
EDITING = Editing("map", (DRAWN[3], START, HOLE, GOAL), replaces=("preset", "random_size"),
                  numbers=(("success_rate", 0.0, 1.0, 0.01),))  # the lab's world editor
TIME_LIMIT = {"4x4": 100, "8x8": 200}  # Gymnasium's registered max_episode_steps


def frozenlake(preset: str | None = "4x4", map: Sequence[str] | str | None = None,  # noqa: A002
               *, slippery: bool = True, success_rate: float = 1.0 / 3.0,
               reward_schedule: tuple[float, float, float] = (1, 0, 0),
               random_size: int | None = None, random_p: float = 0.8, seed: int | None = None,
               max_cells: int = MAX_CELLS) -> TabularMDP:
    """Gymnasium's FrozenLake-v1 as a :class:`TabularMDP`.

    ``preset`` is ``4x4`` or ``8x8``; ``map`` gives custom rows (S, F, H, G); ``random_size``
    asks Gymnasium for a random valid map made from ``seed``.
    """
    if map is not None:
        rows = check_map(map, max_cells)
        kwargs = {"desc": list(rows)}
    elif random_size is not None:
        if random_size ** 2 > max_cells:
            raise ValueError(f"random_size {random_size} makes {random_size ** 2} cells, over "
                             f"the limit of {max_cells} (RLC_MAX_CELLS)")
        rows = generate_random_map(size=random_size, p=random_p, seed=seed)
        kwargs = {"desc": rows}
    else:
        if preset not in MAPS:
            raise ValueError(f"unknown FrozenLake preset {preset!r}; choose from 4x4, 8x8")
        rows = MAPS[preset]
        kwargs = {"map_name": preset}
    env = gym.make("FrozenLake-v1", is_slippery=slippery, success_rate=success_rate,
                   reward_schedule=tuple(reward_schedule), **kwargs)
    kind = "custom" if map is not None else "random" if random_size is not None else preset
    return from_gymnasium(env, name=f"frozenlake:{kind}", action_labels=ACTIONS,
                          shape=(len(rows), len(rows[0])),
                          cell_kinds=tuple(KINDS[ch] for row in rows for ch in row),
                          declared_kinds=DRAWN,
                          cell_letters=tuple("".join(rows)), time_limit=TIME_LIMIT.get(kind),
                          view_options={"editor": EDITING.describe(
                              rows, {}, {"success_rate": success_rate})})


def check_map(map: Sequence[str] | str, max_cells: int) -> tuple[str, ...]:  # noqa: A002
    """A custom map's rows, or every problem with it at once (WorldProblems): its letters,
    one start, at least one goal, and a goal that can be reached from the start without
    crossing a hole (Gymnasium's own test of a valid map, ``is_valid``)."""
    found = Findings()
    rows = read_map(map, KINDS, max_cells=max_cells, found=found)
    if rows is None:
        found.raise_any()
    cells = {ch: [(i, j) for i, row in enumerate(rows) for j, c in enumerate(row) if c == ch]
             for ch in KINDS}
    if not cells["S"]:
        found.add("map", "the map has no start cell 'S'")
    for cell in cells["S"][1:]:
        found.add("map", f"a second start 'S' at {at(*cell)}: FrozenLake starts from one "
                  f"cell (the first is at {at(*cells['S'][0])})", cell)
    if not cells["G"]:
        found.add("map", "the map has no goal cell 'G'")
    if len(found) == 0 and not _goal_reachable(rows, cells["S"][0]):
        found.add("map", f"no goal 'G' can be reached from the start at "
                  f"{at(*cells['S'][0])} without crossing a hole 'H'", cells["S"][0])
    found.raise_any()
    return rows


def _goal_reachable(rows: tuple[str, ...], start: tuple[int, int]) -> bool:
    """Whether a path of moves between neighbouring cells leads from ``start`` to a goal
    without entering a hole (on slippery ice too: the intended move is always possible)."""
    seen, stack = {start}, [start]
    while stack:
        i, j = stack.pop()
        if rows[i][j] == "G":
            return True
        for di, dj in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            ni, nj = i + di, j + dj
            if (0 <= ni < len(rows) and 0 <= nj < len(rows[0]) and (ni, nj) not in seen
                    and rows[ni][nj] != "H"):
                seen.add((ni, nj))
                stack.append((ni, nj))
    return False


def build(v: Values, limits: Limits) -> TabularMDP:
    try:
        return frozenlake(v["preset"], v["map"] or None, slippery=v["slippery"],
                          success_rate=v["success_rate"], random_size=v["random_size"],
                          seed=v.get("seed"), max_cells=limits.max_cells)
    except ParamError:
        raise
    except ValueError as e:
        name = "map" if v["map"] else "random_size" if v["random_size"] else "preset"
        raise ParamError(name, str(e), v.get(name)) from None


register(Environment(
    "frozenlake", "FrozenLake", "Gymnasium's FrozenLake-v1", "mdp", (
        Param("preset", "choice", "4x4", "Gymnasium's map", choices=tuple(TIME_LIMIT), names=True),
        Param("map", "text", None, "custom map, rows joined by '/': S start, F frozen, H hole, "
              "G goal", nullable=True, overrides=("preset",), example="rows joined by /"),
        Param("random_size", "int", None, "a random valid map of this size, made from seed "
              "(Gymnasium's generate_random_map; overrides preset)", lo=2, hi=100,
              nullable=True, overrides=("preset",)),
        Param("slippery", "bool", True, "slippery ice: the intended move succeeds with "
              "probability success_rate, else a perpendicular one"),
        Param("success_rate", "float", 1.0 / 3.0, "probability of the intended move when "
              "slippery", lo=0.0, hi=1.0),
    ), build, book="Gymnasium FrozenLake-v1", order=20, default_algorithm="value_iteration"))
