"""The view contract: what an environment declares a page (and the terminal) draws.

An environment's problem says which *view kind* draws it (``grid``, ``line``, ``panels``,
``arms``, ...: one browser module each, ``static/js/views/<kind>.js``), the options that kind
reads (axis titles and labels, panel layout), and, for a grid, its *cell kinds*: each one's
map character, the letter drawn in the cell, its colour role, its mark and its legend. The
page and the CLI read this declaration and name no cell kind; the world editor paints with the
declared kinds, through the parameters an environment's :class:`Editing` names.

The layout rule lives here once: a grid at least 1.6 times as wide as it is tall takes the
page's whole width (:func:`layout`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

WIDE = 1.6  # a grid whose columns are at least this many times its rows takes the whole width
ROLES = ("plain", "mark", "block")


@dataclass(frozen=True)
class CellKind:
    """One kind of cell on a grid, as it is drawn and named.

    ``role`` is its colour role: ``plain`` (the value's colour only), ``mark`` (a symbol and a
    letter in the cell's top-left corner, in black or white, whichever reads on the value's
    colour) or ``block`` (the cell filled dark: it has no value). ``letter`` may hold
    ``{map}`` (the cell's own map character) or ``{MAP}`` (the same, in capitals), for kinds
    whose cells each carry their own name (the teleports A, B). ``legend`` is what the grid's
    legend says of it (empty: not listed); it may name another kind as ``{kind}``, replaced by
    that kind's letters. ``values`` and ``arrows``: whether the cell shows its value and the
    policy's arrows.
    """

    name: str
    char: str = ""  # the map character that makes it (what an editor paints)
    letter: str = ""
    role: str = "plain"
    symbol: str = ""  # the mark's shape (a plot symbol name); "" for none
    legend: str = ""
    values: bool = True
    arrows: bool = True

    def __post_init__(self):
        if self.role not in ROLES:
            raise ValueError(f"cell kind {self.name!r}: role must be one of {ROLES}")

    def mark(self, char: str) -> str:
        """The letter drawn on a cell of this kind whose map character is ``char``."""
        return self.letter.replace("{map}", char).replace("{MAP}", char.upper())

    def describe(self) -> dict:
        return {"name": self.name, "char": self.char, "letter": self.letter, "role": self.role,
                "symbol": self.symbol, "legend": self.legend, "values": self.values,
                "arrows": self.arrows}


# The kinds most grids share (an environment lists those it has, in its legend's order).
START = CellKind("start", "S", "S", "mark", "diamond-open", "start")
EMPTY = CellKind("empty", ".")
WALL = CellKind("wall", "#", "", "block", "square", "wall", values=False, arrows=False)
GOAL = CellKind("goal", "G", "G", "mark", "star", "goal")
HOLE = CellKind("hole", "H", "H", "mark", "circle-open", "hole")
TERMINAL = CellKind("terminal", "T", "T", "mark", "square-open", "terminal: the episode ends")
CLIFF = CellKind("cliff", "C", "C", "mark", "triangle-down", "cliff", values=False,
                 arrows=False)
PENALTY = CellKind("penalty", "X", "\u2212", "mark", "x-thin-open", "penalty cell")


@dataclass(frozen=True)
class Editing:
    """How a world editor changes a grid, in the environment's own parameters.

    ``map`` names the parameter that holds the map (rows joined by ``/``) and ``replaces``
    the parameters an edited map makes void (a preset). ``paint`` is the palette: the kinds a
    student paints, each made by its ``char``. ``pairs`` are kinds painted two at a time: a
    source kind, its target kind and the source characters (a source's target is the same
    character in lower case). ``columns`` names a parameter of one whole number per column,
    comma separated (``column_title`` says what a column's number does), ``cells`` one of a
    cell's own number, ``row,col:value`` joined by ``;``. ``numbers`` are the environment's
    parameters a what-if drags, each as (name, low, high, step) of its slider.
    """

    map: str
    paint: tuple[CellKind, ...]
    replaces: tuple[str, ...] = ()
    pairs: tuple[tuple[str, str, str], ...] = ()
    columns: str = ""
    column_title: str = ""
    cells: str = ""
    cells_title: str = ""
    numbers: tuple[tuple[str, float, float, float], ...] = ()

    def describe(self, rows: Sequence[str], world: Mapping[str, object],
                 now: Mapping[str, float]) -> dict:
        """The declaration as a page reads it, with this world's map ``rows`` (its map
        characters: a cell's drawn letter may be another kind's); ``world`` holds the values of
        the parameters that, beside the map, make this world (a preset's own rewards): an
        editor writes them out when it turns a preset into a map, so the world stays the same.
        ``now`` holds the current value of each of ``numbers`` (where its slider starts)."""
        return {"map": self.map, "rows": list(rows), "replaces": list(self.replaces),
                "paint": [k.describe() for k in self.paint],
                "pairs": [{"source": s, "target": t, "chars": chars}
                          for s, t, chars in self.pairs],
                "columns": self.columns, "column_title": self.column_title,
                "cells": self.cells, "cells_title": self.cells_title,
                "numbers": [{"name": n, "min": lo, "max": hi, "step": step, "value": now.get(n)}
                            for n, lo, hi, step in self.numbers],
                "world": dict(world)}


def layout(view: str, shape: Sequence[int] | None, wide: bool = False) -> dict:
    """How a page lays the view out: whether it takes the page's whole width (``wide``: its
    own declaration, or a grid at least 1.6 times as wide as tall) and, for a grid, its
    shape and whether its box fits the grid's height (``fit``: wide or taller than wide)."""
    out = {"wide": bool(wide), "shape": None, "fit": False}
    if view == "grid" and shape:
        rows, cols = shape
        out.update(wide=out["wide"] or cols >= WIDE * rows, shape=[rows, cols],
                   fit=cols >= WIDE * rows or rows > cols)
    return out


def describe_cells(kinds: Sequence[CellKind], cell_kinds: Sequence[str],
                   cell_letters: Sequence[str] | None) -> dict:
    """A grid's cell kinds as the page reads them: the declarations of the kinds its cells
    have (in the declared order) and the letter drawn on each cell."""
    declared = {k.name: k for k in kinds}
    missing = sorted(set(cell_kinds) - set(declared))
    if missing:
        raise ValueError(f"cell kinds {missing} are not declared")
    present = set(cell_kinds)
    letters = cell_letters or [""] * len(cell_kinds)
    return {"kinds": [k.describe() for k in kinds if k.name in present],
            "cell_marks": [declared[k].mark(ch) for k, ch in zip(cell_kinds, letters,
                                                                 strict=True)]}

