"""GridWorld's editor parameters (wind, the kinds' rewards, cells' own rewards) and the
problems of a world (GridWorld and FrozenLake maps), each naming its parameter and cell."""

from __future__ import annotations

import numpy as np
import pytest

import rl_core
from rl_core.core.protocol import ParamError, WorldProblems
from rl_core.envs import gridworld
from rl_core.envs.frozenlake import frozenlake
from rl_core.envs.gridworld import DOWN, LEFT, RIGHT, UP, GridWorldEnv


def outcomes(env: GridWorldEnv, row: int, col: int, action: int) -> list[tuple]:
    return env.P[row * env.ncol + col][action]


def problems_of(call) -> list[dict]:
    with pytest.raises(ParamError) as caught:
        call()
    return caught.value.problems()


def test_a_cells_own_reward_replaces_its_kinds_when_entered():
    env = GridWorldEnv(map="S.XG/.C..", step_reward=-1.0, penalty_reward=-7.0,
                       goal_reward=3.0, cliff_reward=-50.0, rewards="0,1:10;0,3:2.5")
    assert outcomes(env, 0, 0, RIGHT) == [(1.0, 1, 9.0, False)]  # -1 step + 10 own
    assert outcomes(env, 0, 1, RIGHT) == [(1.0, 2, -8.0, False)]  # penalty: -1 - 7
    assert outcomes(env, 0, 2, RIGHT) == [(1.0, 3, 1.5, True)]  # own 2.5 instead of goal 3
    assert outcomes(env, 1, 0, RIGHT) == [(1.0, 0, -50.0, False)]  # the cliff: back to S
    own_cliff = GridWorldEnv(map="S.XG/.C..", cliff_reward=-50.0, rewards="1,1:-5")
    assert outcomes(own_cliff, 1, 0, RIGHT) == [(1.0, 0, -5.0, False)]  # replaces the cliff's
    assert env.cell_rewards == {(0, 1): 10.0, (0, 3): 2.5}
    mapping = GridWorldEnv(map="S.XG/.C..", rewards={(0, 1): 10.0})
    assert mapping.cell_rewards == {(0, 1): 10.0}


def test_the_kinds_rewards_and_the_bump():
    env = GridWorldEnv(map="SHG", step_reward=-2.0, hole_reward=-9.0, bump_reward=-4.0)
    assert outcomes(env, 0, 0, RIGHT) == [(1.0, 1, -11.0, True)]
    assert outcomes(env, 0, 0, LEFT) == [(1.0, 0, -6.0, False)]  # edge: stays, step + bump
    walled = GridWorldEnv(map="S#G", bump_reward=-4.0, step_reward=0.0)
    assert outcomes(walled, 0, 0, RIGHT) == [(1.0, 0, -4.0, False)]  # a wall bumps too


def test_wind_pushes_up_from_the_column_left_and_text_is_the_same_as_a_list():
    text = GridWorldEnv(map="..../..../S..G", wind="0, 1,2,0", step_reward=-1.0)
    listed = GridWorldEnv(map="..../..../S..G", wind=(0, 1, 2, 0), step_reward=-1.0)
    assert text.wind == listed.wind == (0, 1, 2, 0) and text.P == listed.P
    assert outcomes(text, 2, 1, RIGHT) == [(1.0, 1 * 4 + 2, -1.0, False)]  # up 1 from col 1
    assert outcomes(text, 2, 2, RIGHT) == [(1.0, 0 * 4 + 3, -1.0, False)]  # up 2 from col 2
    assert outcomes(text, 2, 2, UP) == [(1.0, 2, -1.0, False)]  # clipped to the top row
    assert outcomes(text, 2, 0, DOWN) == [(1.0, 8, -1.0, False)]  # no wind: bumps the edge
    down = GridWorldEnv(map="S..G/..../....", wind="0,-1,0,0")
    assert outcomes(down, 0, 1, UP) == [(1.0, 1, -1.0, False)]  # -1 pushes down, cancels up


def test_the_registry_builds_what_the_env_builds():
    kwargs = dict(map="S...X/.#.../...C./....G", slip=0.2, wind="0,1,0,1,0",
                  step_reward=-0.5, goal_reward=4.0, hole_reward=-3.0, cliff_reward=-20.0,
                  penalty_reward=-2.0, bump_reward=-0.25, rewards="1,2:6;3,3:-1")
    made = rl_core.make("gridworld", **kwargs).problem
    direct = GridWorldEnv(**kwargs).to_mdp()
    for name in ("next_state", "prob", "reward", "terminated", "start"):
        assert np.array_equal(getattr(made, name), getattr(direct, name)), name
    assert made.cell_kinds == direct.cell_kinds and made.column_labels == ("0", "1", "0", "1",
                                                                           "0")


def test_a_kinds_reward_given_overrides_the_presets_and_empty_keeps_it():
    own = rl_core.make("gridworld", preset="cliff").problem
    assert own.reward[3 * 12 + 0, RIGHT, 0] == -100.0
    softer = rl_core.make("gridworld", preset="cliff", cliff_reward=-10.0).problem
    assert softer.reward[3 * 12 + 0, RIGHT, 0] == -10.0
    windy = rl_core.make("gridworld", preset="windy", wind="0,0,0,0,0,0,0,0,0,0").problem
    assert windy.column_labels is None  # the preset's wind replaced by none


@pytest.mark.parametrize("kwargs, parameter, cell, words", [
    (dict(map="..../...G"), "map", None, "no start cell"),
    (dict(map="S.Q./...Z"), "map", (0, 2), "unknown letter 'Q' at (row 0, column 2)"),
    (dict(map="S.../...G/.."), "map", None, "row 2 has 2 cells"),
    (dict(map="S" + "." * 200, max_cells=100), "map", None, "over the limit of 100"),
    (dict(map="SA../...G"), "map", (0, 1), "teleport 'A' needs exactly one destination"),
    (dict(map="SAa./..aG"), "map", (1, 2), "found 2"),
    (dict(map="S.b./...G"), "map", (0, 2), "has no teleport 'B'"),
    (dict(map="..C./...G", uniform_start=True), "map", None, "needs a start cell 'S' to return to"),
    (dict(map="S#../...G", rewards="0,1:5"), "rewards", (0, 1), "is a wall"),
    (dict(map="S.../...G", rewards="4,0:5"), "rewards", None, "outside the 2x4 map"),
    (dict(map="S.../...G", rewards="0,1=5"), "rewards", None, "is not row,col:value"),
    (dict(map="S.../...G", rewards="0,1:5;0,1:6"), "rewards", (0, 1), "given twice"),
    (dict(map="S.../...G", rewards="0,1:5000"), "rewards", (0, 1), "between -1000 and 1000"),
    (dict(map="S.../...G", wind="0,1,0"), "wind", None, "wind has 3 columns, the map has 4"),
    (dict(map="S.../...G", wind="0,1.5,0,0"), "wind", None, "column 1 is '1.5', not a whole"),
    (dict(map="S.../...G", wind="0,3,0,0"), "wind", None, "at most 2 (the number of rows)"),
])
def test_each_problem_names_its_parameter_and_cell(kwargs, parameter, cell, words):
    found = problems_of(lambda: GridWorldEnv(**kwargs))
    assert found[0]["parameter"] == parameter and words in found[0]["message"]
    assert found[0]["cell"] == (None if cell is None else list(cell))


def test_every_problem_comes_at_once():
    found = problems_of(lambda: GridWorldEnv(map="S#../...G", wind="1", rewards="0,1:2;x"))
    assert [(p["parameter"], p["cell"]) for p in found] == [
        ("wind", None), ("rewards", None), ("rewards", [0, 1])]
    many = problems_of(lambda: GridWorldEnv(map="S" + "?" * 80))
    assert len(many) == gridworld.MAX_LISTED + 1
    assert many[-1]["message"] == f"and {80 - gridworld.MAX_LISTED} more problems like these"
    assert many[0]["cell"] == [0, 1] and many[gridworld.MAX_LISTED - 1]["cell"] == [0, 50]


def test_a_registered_world_must_let_every_start_end_an_episode():
    # The env class accepts a world where nothing ends (a continuing task, Example 3.5's
    # kind); the registry's build, what the app and rl_core.make run, refuses it, naming each
    # start cut off from every goal and hole.
    assert GridWorldEnv(map="S.#G").to_mdp().n_states == 4
    found = problems_of(lambda: rl_core.make("gridworld", map="S.#G/S.#./..#S"))
    assert [p["cell"] for p in found] == [[0, 0], [1, 0]]
    assert "no episode can end from the start at (row 0, column 0)" in found[0]["message"]
    rl_core.make("gridworld", map="S.#G/..#H/...S")  # the third start is beside the hole
    rl_core.make("gridworld", map="SAaH")  # through a teleport
    rl_core.make("gridworld", preset="sb-5x5")  # a continuing task: every cell starts


def test_the_problems_of_a_run_are_one_value_error_naming_the_first_parameter():
    with pytest.raises(WorldProblems) as caught:
        rl_core.make("gridworld", map="S.../...G", wind="1", rewards="9,9:1")
    e = caught.value
    assert isinstance(e, ValueError) and e.param == "wind"
    assert str(e) == ("wind has 1 columns, the map has 4; rewards: (row 9, column 9) is "
                      "outside the 2x4 map")
    assert [d["loc"] for d in e.detail()] == [["query", "wind"], ["query", "rewards"]]
    assert all(d["cell"] is None for d in e.detail())
    single = ParamError("map", "no", cell=(2, 3))
    assert single.detail()[0]["cell"] == [2, 3]
    assert "cell" not in ParamError("gamma", "no").detail()[0]
    with pytest.raises(ValueError):
        WorldProblems([])


@pytest.mark.parametrize("rows, cell, words", [
    ("SF/SG", (1, 0), "a second start 'S' at (row 1, column 0)"),
    ("FF/FG", None, "no start cell"),
    ("SF/FH", None, "no goal cell"),
    ("SFH/HHF/FFG", (0, 0), "no goal 'G' can be reached from the start"),
    ("SQ/FG", (0, 1), "unknown letter 'Q'"),
    ("SFF/FG", None, "row 1 has 2 cells"),
])
def test_frozenlake_maps_problems(rows, cell, words):
    found = problems_of(lambda: frozenlake(map=rows))
    assert found[0]["parameter"] == "map" and words in found[0]["message"]
    assert found[0]["cell"] == (None if cell is None else list(cell))


def test_frozenlake_maps_that_run():
    assert frozenlake(map="SFH/FHF/FFG").n_states == 9  # around the holes
    found = problems_of(lambda: rl_core.make("frozenlake", map="SS/HH"))
    assert [p["message"][:14] for p in found] == ["a second start", "the map has no"]
