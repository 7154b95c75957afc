"""The view contract: the cell kinds an environment declares and the layout rule, written once."""

import numpy as np
import pytest

from rl_core.core.mdp import from_model
from rl_core.core.protocol import environments
from rl_core.core.view import GOAL, START, WALL, CellKind, describe_cells, layout
from rl_core.envs.gridworld import GridWorldEnv


class Limits:
    max_cells = 10_000


def test_the_layout_rule_a_grid_at_least_1_6_times_as_wide_as_tall_takes_the_width():
    assert layout("grid", (4, 12)) == {"wide": True, "shape": [4, 12], "fit": True}  # cliff
    assert layout("grid", (7, 10))["wide"] is False  # windy: 10 < 1.6 * 7
    assert layout("grid", (5, 8)) == {"wide": True, "shape": [5, 8], "fit": True}  # 8 = 1.6 * 5
    assert layout("grid", (5, 5)) == {"wide": False, "shape": [5, 5], "fit": False}
    assert layout("grid", (8, 4)) == {"wide": False, "shape": [8, 4], "fit": True}  # tall
    assert layout("panels", (1, 9), wide=True) == {"wide": True, "shape": None, "fit": False}
    assert layout("line", (1, 9))["wide"] is False  # the rule is a grid's


def test_a_cells_letter_may_be_its_own_map_character():
    source = CellKind("teleport", "A", "{map}", "mark", "circle-dot")
    target = CellKind("teleport_target", "a", "{MAP}\u2032", "mark", "circle-open-dot")
    assert source.mark("B") == "B" and target.mark("b") == "B\u2032" and GOAL.mark("G") == "G"
    with pytest.raises(ValueError, match="role"):
        CellKind("lava", "L", "L", "red")


def test_the_page_gets_the_kinds_its_cells_have_in_the_declared_order_and_each_cells_letter():
    out = describe_cells((START, GOAL, WALL), ("goal", "wall", "start"), ("G", "#", "S"))
    assert [k["name"] for k in out["kinds"]] == ["start", "goal", "wall"]
    assert out["kinds"][2] == {"name": "wall", "char": "#", "letter": "", "role": "block",
                               "symbol": "square", "legend": "wall", "values": False,
                               "arrows": False}
    assert out["cell_marks"] == ["G", "", "S"]
    assert [k["name"] for k in describe_cells((START, GOAL, WALL), ("goal",), None)["kinds"]] \
        == ["goal"]


def test_a_problem_whose_cells_have_an_undeclared_kind_is_refused():
    model = {0: {0: [(1.0, 1, 0.0, True)]}, 1: {0: [(1.0, 1, 0.0, True)]}}
    with pytest.raises(ValueError, match="lava"):
        from_model(model, start=np.array([1.0, 0.0]), action_labels=("go",), shape=(1, 2),
                   cell_kinds=("start", "lava"), declared_kinds=(START,))


def test_every_grid_declares_its_kinds_with_the_map_character_an_editor_paints():
    for env in environments().values():
        problem = env.build({p.name: p.default for p in env.params}, Limits())
        view = problem.describe()
        assert view["layout"]["wide"] in (True, False), env.name
        if view.get("cell_kinds"):
            declared = {k["name"] for k in view["kinds"]}
            assert set(view["cell_kinds"]) == declared, env.name
    maze = GridWorldEnv(preset="sb-5x5").to_mdp().describe()
    chars = {k.name: k.char for k in GridWorldEnv(preset="sb-5x5").to_mdp().declared_kinds}
    assert chars["wall"] == "#" and chars["teleport"] == "A" and chars["empty"] == "."
    marks = [m for m in maze["cell_marks"] if m]
    assert marks == ["A", "B", "B\u2032", "A\u2032"]  # the book's A, B and where they jump
    legend = {k["name"]: k["legend"] for k in maze["kinds"]}
    assert legend["teleport"] == "every action from here jumps to {teleport_target}"
