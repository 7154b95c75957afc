"""GridWorld's checks of a world, each problem as the 422 a page receives (``detail()``: the
parameter, the message word for word, the input at fault, the cell), and the pieces of a
GridWorld model a page reads: its name, its editor's world, Example 4.1's numbers, the
reward of entering a goal or leaving by a teleport, a slip of 1, the rgb_array's lines and
agent square."""

from __future__ import annotations

import numpy as np
import pytest

from rl_core.core.protocol import Limits, Param, WorldProblems
from rl_core.envs import gridworld as g


def detail(call) -> list[dict]:
    with pytest.raises(WorldProblems) as caught:
        call()
    return caught.value.detail()


def entry(param, msg, value=None, cell=None) -> dict:
    return {"type": "value_error", "loc": ["query", param], "msg": msg, "input": value,
            "cell": None if cell is None else list(cell)}


def test_an_empty_or_too_large_map_is_refused_at_the_cell_limit_exactly():
    assert detail(lambda: g.read_map("", "S")) == [entry("map", "the map is empty")]
    assert detail(lambda: g.read_map([], "S")) == [entry("map", "the map is empty")]
    assert g.read_map("SSS/SSS", "S", max_cells=6) == ("SSS", "SSS")
    assert detail(lambda: g.read_map("SSS/SSS", "S", max_cells=5)) == [entry(
        "map", "the map has 2x3 = 6 cells, over the limit of 5 (RLC_MAX_CELLS)")]


def test_every_unknown_letter_after_a_ragged_row_is_named_with_the_legend():
    assert detail(lambda: g.read_map(" SG/S/SQ", "SG.")) == [
        entry("map", "row 1 has 1 cells, row 0 has 2 (ragged map)"),
        entry("map", "unknown letter 'Q' at (row 2, column 1); the legend is ., G, S", "Q",
              (2, 1))]


def test_a_map_read_into_given_findings_raises_nothing_and_is_none_only_with_its_own():
    found = g.Findings()
    found.add("wind", "an earlier problem")
    assert g.read_map("SG", "SG", found=found) == ("SG",)  # the earlier one is not its own
    assert g.parse_map("S.", found=found) == ("S.",)
    assert g.read_map("SQ", "SG", found=found) is None and len(found) == 2
    assert g.parse_map("SA", found=found) is None and len(found) == 3
    assert g.parse_map("SQ", found=found) is None and len(found) == 4
    assert [e.message for e in found.errors][1:] == [
        "unknown letter 'Q' at (row 0, column 1); the legend is G, S",
        "teleport 'A' needs exactly one destination 'a', found 0: see (row 0, column 1)",
        "unknown letter 'Q' at (row 0, column 1); the legend is " + ", ".join(sorted(
            set(g.LEGEND) | set(g.TELEPORT_SOURCES) | set(g.TELEPORT_SOURCES.lower())))]


def test_findings_count_the_problems_left_out_of_the_list():
    found = g.Findings()
    for k in range(g.MAX_LISTED + 3):
        found.add("map", f"problem {k}", None, k)
    assert len(found) == g.MAX_LISTED + 3 and len(found.errors) == g.MAX_LISTED
    assert found.errors[4].value == 4


def test_a_teleport_needs_one_destination_and_a_destination_its_teleport():
    assert detail(lambda: g.parse_map("SAaa")) == [entry(
        "map", "teleport 'A' needs exactly one destination 'a', found 2: see (row 0, column 3)",
        None, (0, 3))]
    assert detail(lambda: g.parse_map("S.bb")) == [
        entry("map", "the teleport destination 'b' at (row 0, column 2) has no teleport 'B' to "
              "jump from", None, (0, 2)),
        entry("map", "the teleport destination 'b' at (row 0, column 3) has no teleport 'B' to "
              "jump from", None, (0, 3))]


def test_wind_problems_name_each_column_and_the_text_at_fault():
    assert g.read_wind([2, -2, 0], 2, 3, g.Findings()) == (2, -2, 0)  # as far as the rows
    found = g.Findings()
    assert g.read_wind("0, x,y,3", 2, 3, found) is None
    assert WorldProblems(found.errors).detail() == [
        entry("wind", "wind in column 1 is 'x', not a whole number", " x"),
        entry("wind", "wind in column 2 is 'y', not a whole number", "y"),
        entry("wind", "wind in column 3 is 3; it can push at most 2 (the number of rows) "
              "either way", "3"),
        entry("wind", "wind has 4 columns, the map has 3", "0, x,y,3")]
    found = g.Findings()
    assert g.read_wind([1, 1], 2, 3, found) is None
    assert found.errors[0].value == "1,1"


def test_cells_rewards_problems_name_the_cell_and_the_text_at_fault():
    rows = ("S.#", "..G")
    assert g.read_rewards("0,1:2;;1,0:-1000", rows, g.Findings()) == {(0, 1): 2.0,
                                                                        (1, 0): -1000.0}
    found = g.Findings()
    g.read_rewards("1:5;2,0:1;0,3:1;0,0:1000.5;0,1:1;0,1:2;0,2:4;1,1", rows, found)
    assert WorldProblems(found.errors).detail() == [
        entry("rewards", "rewards: '1:5' is not row,col:value (e.g. 1,4:10)", "1:5"),
        entry("rewards", "rewards: '1,1' is not row,col:value (e.g. 1,4:10)", "1,1"),
        entry("rewards", "rewards: (row 2, column 0) is outside the 2x3 map", "2,0:1"),
        entry("rewards", "rewards: (row 0, column 3) is outside the 2x3 map", "0,3:1"),
        entry("rewards", "rewards: the reward at (row 0, column 0) must be a number between "
              "-1000 and 1000; got 1000.5", "0,0:1000.5", (0, 0)),
        entry("rewards", "rewards: (row 0, column 1) is given twice", "0,1:2", (0, 1)),
        entry("rewards", "rewards: (row 0, column 2) is a wall, never entered, so its reward "
              "4 could never be given", "0,2:4", (0, 2))]
    assert g.read_rewards({(0, 0): 1, (1, 2): 3}, rows, g.Findings()) == {(0, 0): 1.0,
                                                                          (1, 2): 3.0}


def test_a_kinds_reward_parameter_is_bounded_and_may_be_left_to_the_preset():
    assert g._reward("goal_reward", "reward for a goal") == Param(
        "goal_reward", "float", None, "reward for a goal (empty: the preset's own)",
        lo=-1000.0, hi=1000.0, nullable=True)


def test_entering_the_mazes_goal_pays_its_goal_reward_besides_the_step():
    env = g.GridWorldEnv(preset="maze")
    goal = 9 * 10 + 9
    assert env.P[goal - 1][g.RIGHT] == [(1.0, goal, -0.04 + 1.0, True)]
    assert env.P[goal - 1][g.UP] == [(1.0, goal - 11, -0.04, False)]


def test_a_teleport_without_a_reward_pays_zero_and_a_slip_of_one_never_goes_ahead():
    assert g.GridWorldEnv(map="SA.a").P[1][g.UP] == [(1.0, 3, 0.0, False)]
    env = g.GridWorldEnv(map="S../...", slip=1.0)
    assert env.P[1][g.RIGHT] == [(0.5, 4, -1.0, False), (0.5, 1, -1.0, False)]


@pytest.mark.parametrize("preset, world", [
    ("maze", {"step_reward": -0.04, "goal_reward": 1.0, "wind": "0,0,0,0,0,0,0,0,0,0"}),
    ("windy", {"wind": "0,0,0,1,1,1,2,2,1,0"}),
    ("sb-5x5", {"step_reward": 0.0, "bump_reward": -1.0, "wind": "0,0,0,0,0"})])
def test_the_editor_keeps_the_values_that_make_a_preset_beside_its_map(preset, world):
    """What an editor writes out when it turns a preset into a map: the values that differ
    from a map's own (the wind as text)."""
    assert g.GridWorldEnv(preset=preset).to_mdp().view_options["editor"]["world"] == world


def test_a_models_name_wind_title_and_example_4_1s_numbers_are_its_worlds():
    custom = g.GridWorldEnv(map="S.G").to_mdp()
    assert custom.name == "gridworld:custom" and "column_title" not in custom.view_options
    assert "cell_numbers" not in custom.view_options and custom.view_options["editor"]
    windy = g.GridWorldEnv(preset="windy").to_mdp()
    assert windy.name == "gridworld:windy"
    assert windy.view_options["column_title"] == "wind: cells up"
    book = g.GridWorldEnv(preset="sb-4x4").to_mdp()
    assert book.view_options["cell_numbers"] == [""] + [str(k) for k in range(1, 15)] + [""]
    assert book.cell_kinds[0] == book.cell_kinds[15] == "terminal"
    assert "cell_numbers" not in g.GridWorldEnv(map="G.../..../..../...G",
                                                         uniform_start=True).to_mdp().view_options


def test_the_rgb_array_draws_each_cells_bottom_and_right_edge_and_a_centred_agent():
    env = g.GridWorldEnv(map="S./..", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    k, grid, agent = g.CELL_PIXELS, g.COLOURS["grid"], g.COLOURS["agent"]
    assert img.shape == (2 * k, 2 * k, 3)
    for x in (k - 1, 2 * k - 1):
        assert (img[x, :] == grid).all() and (img[:, x] == grid).all()
    for x in (k - 2, k, 2 * k - 2):
        assert tuple(img[x, k + 8]) == g.COLOURS["empty"]
        assert tuple(img[k + 8, x]) == g.COLOURS["empty"]
    inside = img[4:k - 4, 4:k - 4]
    assert (inside == agent).all()
    for edge in (3, k - 4):
        assert not (img[edge, 8] == agent).all() and not (img[8, edge] == agent).all()


def test_the_builds_cell_limit_is_the_settings():
    v = {p.name: p.default for p in g.OPTIONS} | {"preset": None, "map": "S.G/..."}
    assert g.build(v, Limits(max_cells=6)).n_states == 6
    with pytest.raises(WorldProblems, match="over the limit of 5"):
        g.build(v, Limits(max_cells=5))
    assert np.isclose(g.build(v, Limits()).start.sum(), 1.0)


def test_a_worlds_own_arguments_are_checked_and_named():
    with pytest.raises(ValueError) as e:
        g.GridWorldEnv(preset="cliff", map="SG")
    assert str(e.value) == "give one of preset or map, not both"
    for bad in (-0.01, 1.01):
        with pytest.raises(g.ParamError) as e:
            g.GridWorldEnv(map="SG", slip=bad)
        assert e.value.detail() == [{"type": "value_error", "loc": ["query", "slip"],
                                     "msg": f"slip must be in [0, 1], got {bad}", "input": bad}]
    with pytest.raises(g.ParamError) as e:
        g.GridWorldEnv(preset="sb-9x9")
    assert e.value.detail() == [{"type": "value_error", "loc": ["query", "preset"], "msg":
                                 "unknown preset 'sb-9x9'; choose from sb-4x4, sb-5x5, cliff, "
                                 "windy, maze", "input": "sb-9x9"}]


def test_given_rewards_replace_the_presets_and_a_bump_is_leaving_the_grid_only():
    env = g.GridWorldEnv(map="SA../#a.G", step_reward=-2.0, bump_reward=-5.0, goal_reward=7.0,
                         teleport_rewards={"A": 3.0})
    assert env.P[1][g.LEFT] == [(1.0, 5, 3.0, False)]  # the teleport's reward, not the step's
    assert env.P[0][g.UP] == [(1.0, 0, -7.0, False)]  # off the top: a bump
    assert env.P[0][g.LEFT] == [(1.0, 0, -7.0, False)]  # off the left edge
    assert env.P[3][g.RIGHT] == [(1.0, 3, -7.0, False)]  # off the right edge
    assert env.P[7][g.DOWN] == [(1.0, 7, 0.0, True)]  # the goal: absorbing
    assert env.P[6][g.DOWN] == [(1.0, 6, -7.0, False)]  # off the bottom
    assert env.P[6][g.RIGHT] == [(1.0, 7, 5.0, True)]  # into the goal: -2 + 7
    assert env.P[2][g.LEFT] == [(1.0, 1, -2.0, False)]  # into column 0's neighbour: no bump
    assert env.P[5][g.LEFT] == [(1.0, 5, -7.0, False)]  # into a wall: a bump
    assert env.P[4][g.UP] == [(1.0, 4, 0.0, True)]  # a wall: absorbing, never entered
    assert env.P[2][g.DOWN] == [(1.0, 6, -2.0, False)]
    plain = g.GridWorldEnv(map="S./..", bump_reward=-5.0)
    assert plain.P[1][g.LEFT] == [(1.0, 0, -1.0, False)]  # into column 0: no bump
    assert plain.P[0][g.DOWN] == [(1.0, 2, -1.0, False)]  # into the last row: no bump
    assert plain.P[2][g.LEFT] == [(1.0, 2, -6.0, False)]


def test_a_uniform_start_is_every_cell_an_episode_can_be_in():
    env = g.GridWorldEnv(map="S#H/C.G", uniform_start=True)
    assert env.initial_state_distrib.tolist() == [0.5, 0, 0, 0, 0.5, 0]
    assert not g.GridWorldEnv(map="S.G").uniform_start


def test_a_map_without_a_start_or_a_cliff_without_one_to_return_to_is_refused():
    assert detail(lambda: g.GridWorldEnv(map="..G")) == [
        entry("map", "the map has no start cell 'S'")]
    assert detail(lambda: g.GridWorldEnv(map=".C.G", uniform_start=True)) == [
        entry("map", "a map with cliff cells 'C' needs a start cell 'S' to return to")]


def test_the_problems_left_out_are_counted_under_the_last_listed_ones_parameter():
    found = g.Findings()
    for k in range(g.MAX_LISTED - 1):
        found.add("map", f"map problem {k}")
    for k in range(4):
        found.add("wind", f"wind problem {k}")
    with pytest.raises(WorldProblems) as e:
        found.raise_any()
    assert e.value.problems()[-2:] == [
        {"parameter": "wind", "cell": None, "message": "wind problem 0"},
        {"parameter": "wind", "cell": None, "message": "and 3 more problems like these"}]


def test_a_start_from_which_no_episode_can_end_is_named():
    assert detail(lambda: g.GridWorldEnv(map="S.#/##G", require_end=True)) == [entry(
        "map", "no episode can end from the start at (row 0, column 0): no goal 'G' or hole "
        "'H' can be reached from it", None, (0, 0))]
