"""GridWorld (rl_core.gridworld.GridWorldEnv) in the registry: the book's grids and custom maps."""

from __future__ import annotations

from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Environment, Limits, Param, ParamError, Values, register
from rl_core.gridworld import PRESETS, GridWorldEnv

MAP_HELP = ("custom map, rows joined by '/' (overrides preset); legend S start, . empty, # wall, "
            "G goal, H hole, C cliff, X penalty, A/a and B/b teleports")
SLIP = Param("slip", "float", 0.0, "probability of moving perpendicular to the intended "
             "direction", lo=0.0, hi=1.0)


def build(v: Values, limits: Limits) -> TabularMDP:
    rewards = {} if v["step_reward"] is None else {"step_reward": v["step_reward"]}
    try:
        if v["map"]:
            env = GridWorldEnv(map=v["map"], slip=v["slip"], max_cells=limits.max_cells,
                               **rewards)
        else:
            env = GridWorldEnv(preset=v["preset"], slip=v["slip"], **rewards)
    except ValueError as e:
        raise ParamError("map" if v["map"] else "preset", str(e), v["map"]) from None
    return env.to_mdp()


register(Environment(
    "gridworld", "GridWorld", "Our grid world with the book's presets", "mdp", (
        Param("preset", "choice", "sb-4x4", "a book example: sb-4x4 (Ex. 4.1), sb-5x5 "
              "(Ex. 3.5), cliff (Ex. 6.6), windy (Ex. 6.5), maze (walls, penalties)",
              choices=tuple(PRESETS)),
        Param("map", "text", None, MAP_HELP, nullable=True),
        SLIP,
        Param("step_reward", "float", None, "reward per step (empty: the preset's own)",
              lo=-1000.0, hi=1000.0, nullable=True),
    ), build, book="S&B Examples 3.5, 4.1, 6.5, 6.6", order=10,
    default_algorithm="value_iteration"))
