"""What the small environments declare for a page and a script, written out by hand: each
model's names, labels, view and curves (what the lab draws and a learner reads), FrozenLake's
map checks word for word (a goal reached only by moving left or up), and each build's
parameters passed through."""

from __future__ import annotations

import numpy as np
import pytest

from rl_core.core.protocol import Limits, ParamError, WorldProblems, environments
from rl_core.envs import frozenlake as fl
from rl_core.envs.maximization_bias import maximization_bias
from rl_core.envs.one_state import one_state
from rl_core.envs.randomwalk import random_walk

ENVS = environments()


def build(name, **given):
    env = ENVS[name]
    values = {p.name: p.default for p in env.params} | given | {"seed": given.get("seed", 0)}
    return env.build(values, Limits())


def test_the_one_state_mdp_is_drawn_as_two_cells_with_its_target_policy_read_only():
    m = one_state()
    d = m.describe()
    assert (d["name"], d["view"], d["shape"]) == ("one_state", "grid", [1, 2])
    assert d["actions"] == ["left", "right"] and d["states"] == ["s", "terminal"]
    assert d["cell_kinds"] == ["start", "goal"] and d["cell_letters"] == ["s", "T"]
    assert [k["name"] for k in d["kinds"]] == ["start", "goal"]
    assert m.policies["left"].tolist() == [[1.0, 0.0], [0.5, 0.5]]
    assert not m.policies["left"].flags.writeable


def test_the_maximization_bias_mdp_declares_its_bars_and_figure_6_5s_curve():
    m = maximization_bias(3, -0.2, 0.2)
    d = m.describe()
    assert (d["name"], d["view"]) == ("maximization_bias", "bars")
    assert d["states"] == ["left end", "B", "A", "right end"]
    assert d["actions"] == ["left", "right", "b3"]
    assert d["view_options"] == {
        "rows": [{"state": 2, "title": "state A", "actions": [0, 1], "labels": ["left", "right"],
                  "reference": [-0.2, 0.0]},
                 {"state": 1, "title": "state B: rewards ~ N(-0.2, 1)", "actions": [0, 1, 2],
                  "labels": ["b1", "b2", "b3"], "reference": [-0.2, -0.2, -0.2]}],
        "value_title": "Q (run 0)", "reference_title": "true value (\u03b3 = 1)"}
    (curve,) = m.curves
    assert curve.describe() == {
        "name": "left_from_a", "label": "% left actions from A", "x": "episode",
        "panel": "left", "log": False, "percent": True, "smooth": False, "log_x": False,
        "reference": 0.1, "runs": False, "live": None}
    assert m.allowed.dtype == bool
    # the book's B has 10 actions
    assert maximization_bias().n_actions == 10 and maximization_bias().reward[1, 9, 0] == -0.1


def test_the_random_walks_default_is_the_books_five_states():
    assert random_walk().n_states == 7
    with pytest.raises(ParamError) as e:
        build("randomwalk", n_states=4)
    assert e.value.message == "n_states must be odd (the walk starts in the middle), got 4"


def test_frozenlakes_default_preset_is_gymnasiums_4x4_and_the_build_passes_its_ice():
    m = fl.frozenlake()
    assert m.name == "frozenlake:4x4" and m.shape == (4, 4) and m.time_limit == 100
    assert m.action_labels == fl.ACTIONS
    assert m.view_options["editor"]["numbers"] == [
        {"name": "success_rate", "min": 0.0, "max": 1.0, "step": 0.01, "value": 1 / 3}]
    assert m.view_options["editor"]["rows"] == ["SFFF", "FHFH", "FFFH", "HFFG"]
    firm = build("frozenlake", slippery=False)
    assert firm.prob[0, 2].max() == 1.0  # right from the start: one outcome
    sure = build("frozenlake", success_rate=0.5)
    assert sorted(sure.prob[0, 2][sure.prob[0, 2] > 0].tolist()) == [0.25, 0.25, 0.5]
    assert sure.view_options["editor"]["numbers"][0]["value"] == 0.5


def test_a_random_lake_is_gymnasiums_with_its_frozen_share_within_the_cell_limit():
    from gymnasium.envs.toy_text.frozen_lake import generate_random_map

    m = fl.frozenlake(random_size=6, random_p=0.5, seed=3)
    assert "".join(m.view_options["editor"]["rows"]) == "".join(
        generate_random_map(size=6, p=0.5, seed=3))
    default = fl.frozenlake(random_size=8, seed=5)  # Gymnasium's default share frozen: 0.8
    assert "".join(default.view_options["editor"]["rows"]) == "".join(
        generate_random_map(size=8, p=0.8, seed=5))
    assert fl.frozenlake(random_size=10, seed=1, max_cells=100).n_states == 100
    with pytest.raises(ValueError, match="random_size 10 makes 100 cells, over the limit of 99"):
        fl.frozenlake(random_size=10, seed=1, max_cells=99)
    with pytest.raises(ValueError) as e:
        fl.frozenlake("5x5")
    assert str(e.value) == "unknown FrozenLake preset '5x5'; choose from 4x4, 8x8"


@pytest.mark.parametrize("rows", [
    "GFS",  # left along a row
    "GH/FH/SH",  # up along a column
    "FFG/FHH/FFS/HHH",  # left, up the left column, then right along the top
])
def test_a_goal_reached_only_leftward_or_upward_is_reachable(rows):
    assert fl.check_map(rows, 100) == tuple(rows.split("/"))
    assert fl.frozenlake(map=rows).name == "frozenlake:custom"


@pytest.mark.parametrize("rows", ["SHG", "S/H/G", "GHS", "G/H/S", "SFH/HHG"])
def test_a_goal_behind_holes_is_refused_naming_the_start(rows):
    with pytest.raises(WorldProblems) as e:
        fl.check_map(rows, 100)
    (start,) = [(i, j) for i, row in enumerate(rows.split("/")) for j, c in enumerate(row)
                if c == "S"]
    assert e.value.problems() == [{"parameter": "map", "cell": list(start), "message": (
        f"no goal 'G' can be reached from the start at {fl.at(*start)} without crossing a "
        "hole 'H'")}]


def test_a_maps_missing_or_second_start_and_missing_goal_are_named():
    with pytest.raises(WorldProblems) as e:
        fl.check_map("FF/FF", 100)
    assert [p["message"] for p in e.value.problems()] == [
        "the map has no start cell 'S'", "the map has no goal cell 'G'"]
    with pytest.raises(WorldProblems) as e:
        fl.check_map("SFS/FSG", 100)
    assert e.value.problems() == [
        {"parameter": "map", "cell": [0, 2], "message": f"a second start 'S' at {fl.at(0, 2)}: "
         f"FrozenLake starts from one cell (the first is at {fl.at(0, 0)})"},
        {"parameter": "map", "cell": [1, 1], "message": f"a second start 'S' at {fl.at(1, 1)}: "
         f"FrozenLake starts from one cell (the first is at {fl.at(0, 0)})"}]
    with pytest.raises(WorldProblems) as e:  # the cell limit reaches read_map
        fl.check_map("SFFF/FFFG", 7)
    assert "8" in str(e.value) and "7" in str(e.value)
    with pytest.raises(WorldProblems) as e:  # two problems of the map's letters at once
        fl.check_map("SX/YG", 100)
    assert len(e.value.problems()) == 2


@pytest.mark.parametrize("given, param", [
    # a one-column map passes check_map, but Gymnasium's FrozenLakeEnv cannot unpack its
    # shape: its ValueError is still an error naming the map
    ({"map": "S/G"}, "map"), ({"random_size": 3, "seed": 0}, "random_size"),
    ({"preset": "9x9"}, "preset")])
def test_a_frozenlake_build_names_the_parameter_at_fault_and_its_value(given, param):
    env = ENVS["frozenlake"]
    values = {p.name: p.default for p in env.params} | {"seed": 0} | given
    with pytest.raises(ParamError) as e:
        env.build(values, Limits(max_cells=4))
    assert e.value.param == param and e.value.value == given[param]
    assert type(e.value) is ParamError


def test_the_contextual_bandits_build_passes_whether_the_context_is_shown():
    for show in (True, False):
        assert build("contextual_bandit", show_context=show).show_context is show
        assert build("contextual_bandit", preset="testbed", show_context=show,
                     contexts=3).show_context is show


def test_every_environment_builds_a_problem_that_describes_itself():
    for name in ENVS:
        d = build(name).describe()
        assert isinstance(d, dict) and d, name
    assert np.isclose(build("randomwalk").start.sum(), 1.0)
