"""The explanations' number writing (rl_core.core.explain) and the core's small containers,
case by case: a power of ten at 4 significant digits, fixed decimals written short only when
exact (to 1e-12 of the number), the decimals at which a shown sum reads right (agreeing),
a grid's cell marks, a study window's sums of whole numbers then fractions, a Derived field
declared at test time."""

from __future__ import annotations

import pytest

from rl_core.core.explain import agreeing, fixed, power
from rl_core.core.snapshot import Derived, WindowSums
from rl_core.core.view import GOAL, START, CellKind, describe_cells

M = "\u2212"


def test_a_power_of_ten_keeps_four_significant_digits_by_default():
    assert power(9.4871e-7) == "9.487 × 10⁻⁷"
    assert power(-2e-5) == f"{M}2 × 10⁻⁵" and power(1e6) == "10⁶"
    assert power(9.4871e-7, 5) == "9.4871 × 10⁻⁷"


@pytest.mark.parametrize("x, places, text", [
    (100.0, 0, "100"),  # no decimals: its zeros are the number's own
    (-7.0, 4, f"{M}7"),  # exact: written short
    (-5.30101, 4, f"{M}5.3010"),  # rounded: every decimal shown
    (1e6 + 1e-7, 4, "1,000,000"),  # within 1e-12 of its size: exact
    (0.5 + 1.5e-12, 4, "0.5000"),  # 1.5e-12 off a number below 1: not exact
    (-0.00001, 4, "0"),  # rounds to zero: no minus sign
    (2.5, 1, "2.5"),
])
def test_fixed_decimals_are_written_short_only_for_an_exact_number(x, places, text):
    assert fixed(x, places) == text


def test_agreeing_finds_the_decimals_at_which_each_shown_check_reads_right():
    plus = lambda a, b: a + b  # noqa: E731
    assert agreeing([(plus, (10000.0, 2345.0), 12345.0)]) == 0  # 4 digits need none
    assert agreeing([(lambda a, b: a - b, (2.5, 2.5), 0.0)]) == 3  # a 0 result: its inputs'
    assert agreeing([(lambda: 0.0, (), 0.0)]) == 0  # nothing to scale by
    assert agreeing([(lambda a: a, (5e-8,), 5e-8)]) == 11  # 4 digits of 5e-8
    # off by half a unit at 0 decimals: it reads right (within the rounding)
    assert agreeing([(lambda a: a + 0.5, (0.0,), 0.0)]) == 0
    assert agreeing([(lambda a: a + 0.5 * (1 + 1e-9), (0.0,), 0.0)]) == 0  # the edge itself
    # from 1 decimal (4 digits of 100): 0.048 off is within half of 0.1
    assert agreeing([(lambda a: a + 0.048, (100.0,), 100.0)]) == 1
    # off by a whole unit at every number of decimals: at most 12
    assert agreeing([(lambda a: a + 1.0, (0.0,), 0.0)]) == 12
    # right only at 13 decimals: never within 12
    assert agreeing([(lambda a: 3 * a, (0.3333333333333,), 0.9999999999999)]) == 12


def test_cell_marks_without_letters_and_kinds_not_declared():
    teleport = CellKind("teleport", "A", "{map}", "mark")
    out = describe_cells((START, GOAL, teleport), ("start", "teleport"), None)
    assert out["cell_marks"] == ["S", ""]
    with pytest.raises(ValueError) as e:
        describe_cells((START, GOAL), ("start", "lava", "ice"), None)
    assert str(e.value) == "cell kinds ['ice', 'lava'] are not declared"
    with pytest.raises(ValueError):  # a letter for every cell
        describe_cells((START, GOAL), ("start", "goal"), ("S",))


def test_window_sums_of_whole_numbers_then_fractions():
    sums = WindowSums((1, None))
    sums.add(1, {"steps": [1, 2]})
    sums.add(2, {"steps": [0.5, 0.5]})
    assert sums.means()["steps"].tolist() == [0.75, 1.25]
    assert WindowSums((3, 4)).means() == {}


def test_a_derived_field_reads_its_default_or_computes_its_value_once():
    calls = []

    class Moment:
        seen = Derived(7)
        plain = Derived()

    m = Moment()
    assert (m.seen, m.plain) == (7, None) and Moment.seen.slot == "_seen"
    m.__dict__["_plain"] = lambda: calls.append(1) or 3.5
    assert (m.plain, m.plain, calls) == (3.5, 3.5, [1])


def test_an_editing_declaration_is_what_a_world_editor_reads():
    from rl_core.core.view import EMPTY, WALL, Editing

    e = Editing("map", (EMPTY, WALL), replaces=("preset",), pairs=(("tp", "tp_to", "AB"),),
                columns="wind", column_title="wind up", cells="rewards", cells_title="own",
                numbers=(("slip", 0.0, 1.0, 0.01), ("gamma", 0.5, 1.0, 0.1)))
    assert e.describe(("S.", ".G"), {"step_reward": -2.0}, {"slip": 0.25}) == {
        "map": "map", "rows": ["S.", ".G"], "replaces": ["preset"],
        "paint": [EMPTY.describe(), WALL.describe()],
        "pairs": [{"source": "tp", "target": "tp_to", "chars": "AB"}],
        "columns": "wind", "column_title": "wind up", "cells": "rewards", "cells_title": "own",
        "numbers": [{"name": "slip", "min": 0.0, "max": 1.0, "step": 0.01, "value": 0.25},
                    {"name": "gamma", "min": 0.5, "max": 1.0, "step": 0.1, "value": None}],
        "world": {"step_reward": -2.0}}


def test_a_snapshot_replaced_keeps_its_note_and_takes_a_new_kind_and_lazy_results():
    import numpy as np

    from rl_core.core.snapshot import Snapshot, readonly

    snap = Snapshot("step", 3, "the note", results=lambda: {"outcome": "done"})
    assert snap.results == {"outcome": "done"}
    moved = snap.replace(iteration=4)
    assert (moved.kind, moved.iteration, moved.note) == ("step", 4, "the note")
    swept = snap.replace(kind="sweep", note="new")
    assert (swept.kind, swept.iteration, swept.note) == ("sweep", 3, "new")
    block = Snapshot.block(snap, {"x": [1.0, 2.0]}, lambda i: snap)
    with pytest.raises(TypeError) as e:
        block.replace(iteration=1)
    assert str(e.value) == "a block's moments are its own: replace them, not the block"
    own = np.zeros(3)
    assert readonly(own, copy=False) is own and not own.flags.writeable
    assert readonly([1, 2]) is not None and readonly(np.ones(2)).base is None
