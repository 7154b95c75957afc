"""Snapshots into compact frames: arrays only when they changed, floats rounded to ``precision``
(decimals; significant digits for ``delta``).

A frame is a JSON object: ``id``, ``kind``, ``iteration``, ``note`` always; ``step``,
``updated``, ``tr`` (the update's terms), ``m`` (the curves' points), ``arms``, ``status``
and ``results`` (extra result fields) when the snapshot has them. ``V`` is the whole value
array and ``dV`` a list of ``[state, value]`` pairs changed since the previous frame; ``pi``
and ``Q`` come only when they changed, whole, or as ``dpi`` and ``dQ``: lists of ``[state,
row]`` for the rows that changed. A client rebuilds the state at frame n by applying frames
1..n in order, without knowing the algorithm.

The encoder writes a frame's JSON itself, because on a paced class of hundreds of runs the
JSON of the tables is most of a frame's cost: whole tables are rounded and written in a few
numpy operations (:func:`rows_json`), a table's rows that did not change keep the text they
had in the previous frame, and the small fields go through ``json``. The text is what
``json.dumps(frame, separators=(",", ":"))`` makes of the same frame as a dict (a test holds
the two to the same bytes).
"""

from __future__ import annotations

import json
import operator
from bisect import bisect_left
from typing import Any

import numpy as np

from rl_core.snapshot import Snapshot

FULL = 17  # precision that means "no rounding"
SIGNIFICANT = ("delta",)  # metrics that span orders of magnitude: significant digits

_dumps = json.JSONEncoder(separators=(",", ":"), allow_nan=False).encode

# Written from lookup tables for 1 to FAST_DECIMALS decimals, integer parts below HEADS: a
# number rounded to p decimals is k / 10**p for a whole k, and the shortest repr of that double
# is k's digits with the point set in (up to 15 significant digits, which these are), trailing
# zeros dropped, one kept: the same text as ``repr`` (and so as ``json``), without the cost of
# the shortest-repr search for each float.
FAST_DECIMALS = 4
HEADS = 10_000
_HEAD = np.array([s for i in range(HEADS) for s in (str(i), f"-{i}")], dtype=object)
_FRAC: dict[int, np.ndarray] = {}


def _fractions(q: int) -> np.ndarray:
    """".d..." for each fractional part 0 .. 10**q - 1 of q digits, trailing zeros dropped."""
    table = _FRAC.get(q)
    if table is None:
        table = _FRAC[q] = np.array(
            [("." + f"{i:0{q}d}".rstrip("0")) if i else ".0" for i in range(10 ** q)],
            dtype=object)
    return table


def _plain(a: np.ndarray, precision: int) -> list:
    """Rounded like ``FrameEncoder.arr`` (None where not finite), as Python lists."""
    if precision < FULL:
        a = np.round(a, precision)
    if np.all(np.isfinite(a)):
        return a.tolist()
    return np.where(np.isfinite(a), a, None).tolist()  # JSON has no inf or NaN


def numbers_json(x: np.ndarray, precision: int) -> list[str]:
    """The JSON of each number of the 1-D float array ``x`` rounded like ``np.round(x,
    precision)``: what ``json.dumps`` writes for it (``null`` where it is not finite)."""
    if precision > FAST_DECIMALS:
        return [_dumps(v) for v in _plain(x, precision)]
    q = max(precision, 1)  # whole numbers are written 3.0
    k = np.rint(x * 10.0 ** precision) if precision else np.rint(x) * 10.0
    whole = np.abs(k)
    ok = whole < HEADS * 10 ** q  # NaN and inf fail it
    fine = bool(ok.all())
    ints, fracs = np.divmod((whole if fine else np.where(ok, whole, 0.0)).astype(np.int64),
                            10 ** q)
    ints <<= 1
    ints += np.signbit(k)  # -0.0 is written "-0.0", as repr does
    items = list(map(operator.add, _HEAD[ints].tolist(), _fractions(q)[fracs].tolist()))
    if not fine:  # NaN, inf or large numbers: those one by one, as before
        for i in np.flatnonzero(~ok).tolist():
            items[i] = _dumps(_plain(x[i:i + 1], precision)[0])
    return items


def _grouped(items: list[str], m: int, n: int) -> list[str]:
    """``n`` rows of ``m`` items each, as JSON lists."""
    if not n:
        return []
    if m == 1:
        return [f"[{t}]" for t in items]
    row = "[" + ",".join(["%s"] * m) + "]"
    return ("\0".join([row] * n) % tuple(items)).split("\0")


def rows_json(a: np.ndarray, precision: int) -> list[str]:
    """The JSON of each row of ``a`` (1-D: each number; 2-D: each row's list), rounded like
    ``np.round(a, precision)``; what ``json.dumps`` writes for it, row by row."""
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 1:
        return numbers_json(a, precision)
    if a.ndim != 2 or not a.size:
        return [_dumps(x) for x in _plain(a, precision)]
    return _grouped(numbers_json(a.ravel(), precision), a.shape[1], a.shape[0])


class Table:
    """What the client has of one table (V, pi or Q): the values last sent (``a``) and, when
    known, the JSON of each of its rows (``text``, as ``rows_json(a)`` writes them)."""

    def __init__(self, name: str):
        self.name = name
        self.a: np.ndarray | None = None
        self.text: list[str] | None = None

    def rows(self, out: dict, rows: dict, encoder: FrameEncoder) -> None:
        """A partial update: ``[[state, row], ...]`` of the rows given."""
        if not rows or self.a is None:
            return
        if not self.a.flags.writeable:
            self.a = self.a.copy()  # a snapshot's array, read-only
        for s, row in rows.items():
            self.a[s] = row
        self.text = None  # written again when next whole
        out[self] = f'"d{self.name}":' + _dumps([[int(s), encoder.row(row)]
                                                 for s, row in rows.items()])

    def other(self, out: dict, a: np.ndarray, precision: int) -> None:
        """A table that is not rows of numbers or of lists (a number, a 3-D array): plainly."""
        old = self.a
        if old is not None and old.shape == a.shape and a.ndim:
            if not np.any(old != a):
                return
        out[self] = f'"{self.name}":' + _dumps(_plain(a, precision))
        self.a, self.text = a, None


class _Layout:
    """Where each table's rows lie when a frame's whole tables are laid end to end."""

    def __init__(self, shapes: list[tuple[int, ...]]):
        self.bounds: list[tuple[int, int]] = []  # each table's first and last + 1 row
        self.widths: list[int] = []  # numbers in each of its rows
        starts, counts, row, at = [], [], 0, 0
        for shape in shapes:
            n, m = shape[0], shape[1] if len(shape) == 2 else 1
            self.bounds.append((row, row + n))
            self.widths.append(m)
            starts.append(at + m * np.arange(n))
            counts.append(n)
            row, at = row + n, at + n * m
        self.starts = np.concatenate(starts)  # each row's first number
        self.row_widths = np.repeat(self.widths, counts)


class FrameEncoder:
    """Turns snapshots into frames (their JSON), remembering what the client already has.

    The whole tables of a frame are laid end to end in one array and handled in one pass:
    the rows that changed (against the previous frame), their JSON, and for each table
    whether nothing, its changed rows or all of it goes out: a handful of numpy operations a
    frame however many tables it has, and JSON written only for rows that changed."""

    def __init__(self, precision: int):
        self.precision = precision
        self.tables = [(Table("V"), "v"), (Table("pi"), "pi"), (Table("Q"), "q")]
        self._layouts: dict[tuple, _Layout] = {}
        self._shapes: tuple = ()  # the previous frame's whole tables, and their numbers
        self._flat: np.ndarray | None = None

    def num(self, x: Any) -> Any:
        if x is None or isinstance(x, bool | int | str):
            return x
        x = float(x)
        if not np.isfinite(x):
            return None
        return x if self.precision >= FULL else round(x, self.precision)

    def significant(self, x: float) -> float | None:
        """``x`` to ``precision`` significant digits: a convergence delta spans many orders of
        magnitude, and rounding it to decimals would turn 1e-7 into 0 on a log axis."""
        x = float(x)
        if not np.isfinite(x):
            return None
        return x if self.precision >= FULL else float(f"{x:.{max(1, self.precision)}g}")

    def arr(self, a: Any) -> Any:
        return _plain(np.asarray(a, dtype=np.float64), self.precision)

    def row(self, x: Any) -> Any:
        """A row of a partial update: a list (Q, pi) or one number (V)."""
        return self.arr(x) if np.ndim(x) else self.num(x)

    def obj(self, d: Any) -> Any:
        if isinstance(d, dict):
            return {k: self.obj(v) for k, v in d.items()}
        if isinstance(d, list | tuple):
            return [self.obj(v) for v in d]
        return self.num(d)

    def encode(self, snap: Snapshot, fid: int) -> bytes:
        """The frame's JSON (UTF-8), members in the order the module docstring gives."""
        head: dict[str, Any] = {"id": fid, "kind": snap.kind, "iteration": snap.iteration,
                                "note": snap.note}
        if snap.step is not None:
            head["step"] = snap.step
        if snap.updated:
            head["updated"] = list(snap.updated)
        if snap.terms is not None:
            head["tr"] = self.obj(dict(snap.terms))
        members: dict[Table, str] = {}
        whole: list[tuple[Table, np.ndarray]] = []
        for table, attr in self.tables:
            a = getattr(snap, attr)
            if a is None:
                table.rows(members, getattr(snap, attr + "_rows"), self)
                continue
            a = np.asarray(a, dtype=np.float64)
            if a.ndim in (1, 2) and a.size:
                whole.append((table, a))
            else:
                table.other(members, a, self.precision)
        self._whole(members, whole)
        parts = [_dumps(head)[:-1]]
        parts += [members[t] for t, _ in self.tables if t in members]
        tail: dict[str, Any] = {}
        if snap.metrics:
            tail["m"] = {k: self.significant(v) if k in SIGNIFICANT else self.num(v)
                         for k, v in snap.metrics.items()}
        if snap.arms is not None:
            tail["arms"] = self.obj(dict(snap.arms))
        if snap.status:
            tail["status"] = snap.status
        if snap.results:  # the run's extra result fields, for a view that draws them
            tail["results"] = self.obj(dict(snap.results))
        text = ",".join(parts)
        return (text + ("," + _dumps(tail)[1:] if tail else "}")).encode()

    def _whole(self, out: dict, whole: list[tuple[Table, np.ndarray]]) -> None:
        """The members of the whole tables ``whole``, in one pass over all their numbers."""
        shapes = tuple((t.name, a.shape) for t, a in whole)
        previous, self._shapes = self._shapes, shapes
        if not whole:
            return
        layout = self._layouts.get(shapes)
        if layout is None:
            layout = self._layouts[shapes] = _Layout([a.shape for _, a in whole])
        flat = np.concatenate([a.ravel() for _, a in whole]) if len(whole) > 1 else \
            whole[0][1].ravel()
        old, self._flat = self._flat, flat
        # Each row: changed since the previous frame? (a table seen whole in the previous
        # frame, and nothing since, is compared in one go with all the others)
        known = [t.a is not None and t.a.shape == a.shape for t, a in whole]
        if shapes == previous and old is not None:
            changed = np.logical_or.reduceat(flat != old, layout.starts)
        else:
            changed = np.concatenate([
                np.any((t.a != a).reshape(a.shape[0], -1), axis=1) if k
                else np.ones(a.shape[0], dtype=bool)
                for (t, a), k in zip(whole, known, strict=True)])
        # Each row whose JSON is needed: the changed ones, and all of a table with no text
        need = changed
        for (t, _), (r0, r1) in zip(whole, layout.bounds, strict=True):
            if t.text is None:
                need = need.copy() if need is changed else need
                need[r0:r1] = True
        rows = np.flatnonzero(need).tolist()
        items = numbers_json(flat[np.repeat(need, layout.row_widths)], self.precision) \
            if rows else []
        changed_rows = np.flatnonzero(changed).tolist()
        at, i, c = 0, 0, 0  # positions in items, rows and changed_rows
        for (t, a), (r0, r1), m, k in zip(whole, layout.bounds, layout.widths, known,
                                          strict=True):
            j = bisect_left(rows, r1, i)
            mine = [r - r0 for r in rows[i:j]]
            texts = items[at:at + m * len(mine)] if a.ndim == 1 else _grouped(
                items[at:at + m * len(mine)], m, len(mine))
            at, i = at + m * len(mine), j
            if t.text is None:
                t.text = texts
            else:
                for s, text in zip(mine, texts, strict=True):
                    t.text[s] = text
            d = bisect_left(changed_rows, r1, c)
            moved = [r - r0 for r in changed_rows[c:d]]
            c = d
            t.a = a
            n = r1 - r0
            if k and not moved:
                continue
            if k and len(moved) <= max(8, n // 4):
                if a.ndim == 1:  # one number per row, rounded as FrameEncoder.num does
                    num = self.num
                    out[t] = f'"d{t.name}":' + _dumps(
                        [[s, num(x)] for s, x in zip(moved, a[moved].tolist(), strict=True)])
                else:
                    out[t] = f'"d{t.name}":[' + ",".join(
                        f"[{s},{t.text[s]}]" for s in moved) + "]"
            else:
                out[t] = f'"{t.name}":[' + ",".join(t.text) + "]"
