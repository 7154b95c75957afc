"""Snapshots into compact frames: arrays only when they changed, floats rounded to ``precision``
(decimals; significant digits for ``delta``).

A frame is a JSON object: ``id``, ``kind``, ``iteration``, ``note`` always; ``step``,
``updated``, ``tr`` (the update's terms), ``m`` (the curves' points), ``arms``, ``status``
and ``results`` (extra result fields) when the snapshot has them. ``V`` is the whole value
array and ``dV`` a list of ``[state, value]`` pairs changed since the previous frame; ``pi``
and ``Q`` come only when they changed, whole, or as ``dpi`` and ``dQ``: lists of ``[state,
row]`` for the rows that changed. The overlays' tables follow the same rule: ``visits``
(whole numbers) or ``dvisits``, ``td_error`` or ``dtd_error``, ``greedy`` or ``dgreedy``, where
the snapshot has them. A client rebuilds the state at frame n by applying frames 1..n in order,
without knowing the algorithm.

The encoder writes a frame's JSON itself, because on a paced class of hundreds of runs the
JSON of the tables is most of a frame's cost: whole tables are rounded and written in a few
numpy operations (:func:`rows_json`), a table's rows that did not change keep the text they
had in the previous frame, and the small fields go through ``json``. The text is what
``json.dumps(frame, separators=(",", ":"))`` makes of the same frame as a dict (a test holds
the two to the same bytes).
"""

from __future__ import annotations

import json
import math
import operator
from typing import Any

import numpy as np

from rl_core.core.snapshot import Snapshot

try:  # the compiled writer of the tables' digits (app/digits.py), where numba is installed
    from app import digits
except ImportError:  # pragma: no cover (numba is a dependency; a bare install may lack it)
    digits = None

FULL = 17  # precision that means "no rounding"
SIGNIFICANT = ("delta",)  # metrics that span orders of magnitude: significant digits

dumps = json.JSONEncoder(separators=(",", ":"), allow_nan=False).encode
_string = json.encoder.encode_basestring_ascii  # what ``dumps`` writes for a str


_KEYS: dict[str, str] = {}  # a metric's name -> its JSON string and the colon after it


def _scalar(x: Any) -> str:
    """What ``dumps`` writes for ``x``: a finite float, a str, an int or None written here (a
    frame has a few, and ``dumps`` costs more in its call than in them), anything else by
    ``dumps``."""
    kind = type(x)
    if kind is float:
        return float.__repr__(x) if math.isfinite(x) else dumps(x)  # (dumps refuses NaN)
    if kind is str:
        return _string(x)
    if kind is int:
        return int.__repr__(x)
    if x is None:
        return "null"
    return dumps(x)


def _ints(xs: Any) -> str:
    """What ``dumps`` writes for the list of ``xs`` (ints, as ``updated`` has them)."""
    if all(type(x) is int for x in xs):
        return "[" + ",".join(map(int.__repr__, xs)) + "]"
    return dumps(list(xs))

# Written from lookup tables for 1 to FAST_DECIMALS decimals, integer parts below HEADS: a
# number rounded to p decimals is k / 10**p for a whole k, and the shortest repr of that double
# is k's digits with the point set in (up to 15 significant digits, which these are), trailing
# zeros dropped, one kept: the same text as ``repr`` (and so as ``json``), without the cost of
# the shortest-repr search for each float.
FAST_DECIMALS = 4
HEADS = 10_000
FAST_MISSES = 3  # a stream's frames _fast_members could not write before it stops trying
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
        return [dumps(v) for v in _plain(x, precision)]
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
            items[i] = dumps(_plain(x[i:i + 1], precision)[0])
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
        return [dumps(x) for x in _plain(a, precision)]
    fast = _tables_bytes([a], precision)  # "[..],[..]": its rows, split where they meet
    if fast is not None:
        return ["[" + text + "]" for text in fast[0].decode()[1:-1].split("],[")]
    return _grouped(numbers_json(a.ravel(), precision), a.shape[1], a.shape[0])


_INTS: np.ndarray | None = None  # each integer part below HEADS: its digits' characters
_DECIMALS: dict[int, np.ndarray] = {}  # each q-digit fractional part: its characters
_TEMPLATES: dict[tuple, np.ndarray] = {}
_MINUS = np.uint8(ord("-"))


def _digit_tables(q: int) -> tuple[np.ndarray, np.ndarray]:
    """Characters (4 and ``q`` bytes, 0 where nothing is written) of each integer part 0 ..
    HEADS - 1, right-aligned without leading zeros, and of each fractional part of ``q``
    digits without its trailing zeros (one always kept)."""
    global _INTS
    if _INTS is None:
        _INTS = np.frombuffer(b"".join(str(i).rjust(4, "\0").encode() for i in range(HEADS)),
                              dtype="V4")
    table = _DECIMALS.get(q)
    if table is None:
        table = _DECIMALS[q] = np.frombuffer(b"".join(
            (f"{i:0{q}d}".rstrip("0") or "0").ljust(q, "\0").encode() for i in range(10 ** q)),
            dtype=f"V{q}")
    return _INTS, table


def _template(shapes: tuple[tuple[int, ...], ...], q: int) -> np.ndarray:
    """The characters _tables_bytes writes for the numbers of tables of these shapes with
    ``q`` decimals, one record a number, all but its sign and digits filled in: '[' opening
    a table's row, '.', ']' closing the row, then ',' or a newline after a table's last
    number (nothing after the last)."""
    found = _TEMPLATES.get((shapes, q))
    if found is None:
        parts = []
        for shape in shapes:
            n, m = (shape[0], 1) if len(shape) == 1 else shape
            i = np.arange(n * m)
            first, last, rows = i % m == 0, i % m == m - 1, len(shape) == 2
            part = np.zeros(n * m, dtype=[("open", "u1"), ("sign", "u1"), ("int", "V4"),
                                          ("point", "u1"), ("decimals", f"V{q}"),
                                          ("close", "u1"), ("sep", "u1")])
            part["open"] = (first & rows) * ord("[")
            part["point"] = ord(".")
            part["close"] = (last & rows) * ord("]")
            part["sep"] = ord(",")
            part["sep"][-1] = ord("\n")  # the end of a table
            parts.append(part)
        found = np.concatenate(parts)
        found["sep"][-1] = 0
        if len(_TEMPLATES) >= 64:  # bounded (clear is one step: threads share these)
            _TEMPLATES.clear()
        _TEMPLATES[(shapes, q)] = found
    return found


def _tables_bytes(tables: list[np.ndarray], precision: int) -> list[bytes] | None:
    """The JSON of each 1-D or 2-D float array of ``tables`` rounded like ``np.round(a,
    precision)``, without its outer brackets; None where this cannot write them (precision
    above FAST_DECIMALS, a number not finite or of HEADS or more): then ``rows_json`` does.

    A number rounded to p decimals is k / 10**p for a whole k, written as k's digits with
    the point set in (see FAST_DECIMALS). The characters of all the tables' numbers are one
    array of records ('[', sign, integer digits and decimals from lookup tables, '.', ']',
    separator), zero where nothing is written, and the zeros are dropped from its bytes: a
    few numpy operations for a frame's tables (their cost is in the calls, not the numbers).
    """
    if precision > FAST_DECIMALS or not tables or not all(t.size for t in tables):
        return None
    if digits is not None and digits.ready():  # the same bytes from one compiled loop
        return digits.tables_bytes(tables, precision, HEADS)
    x = np.concatenate([t.ravel() for t in tables]) if len(tables) > 1 else tables[0].ravel()
    q = max(precision, 1)  # whole numbers are written 3.0
    k = np.rint(x * 10.0 ** precision) if precision else np.rint(x) * 10.0
    w = np.abs(k)
    if not w.max() < HEADS * 10 ** q:  # NaN fails it too
        return None
    ints, decimals = _digit_tables(q)
    head, tail = np.divmod(w.astype(np.intp), 10 ** q)  # whole numbers: exact
    chars = _template(tuple(t.shape for t in tables), q).copy()
    chars["sign"] = np.signbit(k).view(np.uint8) * _MINUS
    chars["int"] = ints[head]
    chars["decimals"] = decimals[tail]
    return chars.tobytes().translate(None, b"\0").split(b"\n")


def _changed_rows(old: np.ndarray, new: np.ndarray) -> list[int]:
    """The rows where ``old`` and ``new`` (one shape, 1-D or 2-D) differ, in order."""
    if digits is not None and digits.ready():  # the same rows from one compiled loop
        return digits.changed_rows(old, new)
    diff = old != new
    return np.flatnonzero(diff if new.ndim == 1 else diff.any(axis=1)).tolist()


class Table:
    """What the client has of one table (V, pi or Q): the values last sent (``a``)."""

    def __init__(self, name: str):
        self.name = name
        self.a: np.ndarray | None = None

    def rows(self, out: dict, rows: dict, encoder: FrameEncoder) -> None:
        """A partial update: ``[[state, row], ...]`` of the rows given."""
        if not rows or self.a is None:
            return
        if not self.a.flags.writeable:
            self.a = self.a.copy()  # a snapshot's array, read-only
        text = encoder.text
        for s, row in rows.items():
            self.a[s] = row
        out[self] = f'"d{self.name}":[' + ",".join(
            f"[{int(s)},{text(row)}]" for s, row in rows.items()) + "]"

    def other(self, out: dict, a: np.ndarray, precision: int) -> None:
        """A table that is not rows of numbers or of lists (a number, a 3-D array): plainly."""
        old = self.a
        if old is not None and old.shape == a.shape and a.ndim:
            if not np.any(old != a):
                return
        out[self] = f'"{self.name}":' + dumps(_plain(a, precision))
        self.a = a


# A snapshot's attributes when all it changes is rows of V (Snapshot.backup's).
_ROWS_OF_V = frozenset(("kind", "iteration", "_note", "v_rows", "updated"))


_INT_ROWS: dict[tuple[int, int, bool], str] = {}


def int_rows_json(a: np.ndarray, index: list[int] | None = None) -> str:
    """What ``dumps`` writes for the rows of the 2-D int array ``a`` (with ``index``: for
    ``[[index[i], a[i]], ...]``), from a %-template kept for the shape."""
    if digits is not None and digits.ready():  # the same text from one compiled loop
        return digits.int_rows_json(a, index)
    n, m = a.shape
    key = (n, m, index is not None)
    template = _INT_ROWS.get(key)
    if template is None:
        row = "[" + ",".join(["%d"] * m) + "]"
        template = "[" + ",".join([f"[%d,{row}]" if index is not None else row] * n) + "]"
        if len(_INT_ROWS) >= 64:
            _INT_ROWS.clear()
        _INT_ROWS[key] = template
    if index is None:
        return template % tuple(a.ravel().tolist())
    flat = np.empty((n, m + 1), dtype=np.int64)
    flat[:, 0], flat[:, 1:] = index, a
    return template % tuple(flat.ravel().tolist())


class Counts(Table):
    """A table of whole numbers (the visits): written as ints, its changed rows (where they
    are fewer than most, so shorter than the whole) or whole."""

    def rows(self, out: dict, rows: dict, encoder: FrameEncoder) -> None:
        if not rows or self.a is None:
            return
        if not self.a.flags.writeable:
            self.a = self.a.copy()  # a snapshot's array, read-only
        for s, row in rows.items():
            self.a[s] = row
        out[self] = f'"d{self.name}":' + dumps([[int(s), list(row)] for s, row in rows.items()])

    def whole(self, out: dict, a: np.ndarray) -> None:
        old, self.a = self.a, a
        if a.ndim == 2 and a.size and digits is not None and digits.ready():
            mode, text = digits.counts_frame(old, a)  # the same, from one compiled loop
            if mode:
                out[self] = f'"{"d" if mode == 1 else ""}{self.name}":' + text
            return
        if old is not None and old.shape == a.shape and a.ndim == 2:
            moved = _changed_rows(old, a)
            if not moved:
                return
            if len(moved) <= max(8, a.shape[0] * 3 // 5):
                out[self] = f'"d{self.name}":' + int_rows_json(a[moved], moved)
                return
        out[self] = f'"{self.name}":' + (int_rows_json(a) if a.ndim == 2 and a.size
                                          else dumps(a.tolist()))


class FrameEncoder:
    """Turns snapshots into frames (their JSON), remembering what the client already has.

    The whole tables of a frame are laid end to end in one array and handled in one pass:
    the rows that changed (against the previous frame), their JSON, and for each table
    whether nothing, its changed rows or all of it goes out: a handful of numpy operations a
    frame however many tables it has, and JSON written only for rows that changed."""

    def __init__(self, precision: int):
        self.precision = precision
        self.tables = [(Table("V"), "v", "v_rows"), (Table("pi"), "pi", "pi_rows"),
                       (Table("Q"), "q", "q_rows")]
        # the overlays' tables: read only from a snapshot that has them (in its fields, as
        # the lazy slot or the rows), so that one without them (a state's backup) pays nothing
        self.visits = Counts("visits")
        self.overlays = [(Table("td_error"), "td_error", "td_error_rows"),
                         (Table("greedy"), "greedy", "")]
        self.order = [t for t, _, _ in self.tables] + [self.visits] + [
            t for t, _, _ in self.overlays]
        self.overlay_fields = frozenset(("_visits", "visits_rows", "_td_error",
                                         "td_error_rows", "_greedy"))
        self._frame_tables = None  # digits.FrameTables, once a frame has whole tables
        self._frame_members = None  # digits.FrameMembers, once a frame goes by _fast_members
        # Whether _fast_members may write a frame's tables: where the compiled writer is
        # loaded, until it has failed FAST_MISSES frames of this stream (tables it leaves
        # to the path of _members: a frame then costs both).
        self._fast = digits is not None and precision <= FAST_DECIMALS
        self._misses = 0

    def num(self, x: Any) -> Any:
        if x is None or isinstance(x, bool | int | str):
            return x
        x = float(x)
        if not math.isfinite(x):
            return None
        return x if self.precision >= FULL else round(x, self.precision)

    def significant(self, x: float) -> float | None:
        """``x`` to ``precision`` significant digits: a convergence delta spans many orders of
        magnitude, and rounding it to decimals would turn 1e-7 into 0 on a log axis."""
        x = float(x)
        if not math.isfinite(x):
            return None
        return x if self.precision >= FULL else float(f"{x:.{max(1, self.precision)}g}")

    def arr(self, a: Any) -> Any:
        return _plain(np.asarray(a, dtype=np.float64), self.precision)

    def row(self, x: Any) -> Any:
        """A row of a partial update: a list (Q, pi) or one number (V)."""
        return self.arr(x) if np.ndim(x) else self.num(x)

    def text(self, x: Any) -> str:
        """The JSON of ``row(x)``; a Python float (one state's V) written here, as
        ``dumps`` would."""
        if type(x) is float:
            if not math.isfinite(x):
                return "null"
            return float.__repr__(x if self.precision >= FULL else round(x, self.precision))
        return dumps(self.row(x))

    def obj(self, d: Any) -> Any:
        if isinstance(d, dict):
            return {k: self.obj(v) for k, v in d.items()}
        if isinstance(d, list | tuple):
            return [self.obj(v) for v in d]
        return self.num(d)

    def encode(self, snap: Snapshot, fid: int) -> bytes:
        """The frame's JSON (UTF-8), members in the order the module docstring gives."""
        d = snap.__dict__
        if d.keys() == _ROWS_OF_V and type(d["_note"]) is str:
            return self._rows_of_v(d, fid)
        parts = ['{"id":' + _scalar(fid), '"kind":' + _scalar(snap.kind),
                 '"iteration":' + _scalar(snap.iteration), '"note":' + _scalar(snap.note)]
        if snap.step is not None:
            parts.append('"step":' + _scalar(snap.step))
        if snap.updated:
            parts.append('"updated":' + _ints(snap.updated))
        if snap.terms is not None:
            parts.append('"tr":' + dumps(self.obj(dict(snap.terms))))
        overlay = not self.overlay_fields.isdisjoint(d)
        fast = self._fast_members(snap, overlay) if self._fast else None
        if fast is not None:
            if fast:
                parts.append(fast)
        else:
            self._members(snap, overlay, parts)
        if snap.metrics:  # written here, as ``dumps`` writes it (its call costs more)
            keys, num = _KEYS, self.num
            items = []
            for k, v in snap.metrics.items():
                key = keys.get(k)
                if key is None:
                    key = _string(k) + ":"
                    if len(keys) < 1024:  # (the algorithms' metrics' names: a few dozen)
                        keys[k] = key
                items.append(key + _scalar(self.significant(v) if k in SIGNIFICANT
                                           else num(v)))
            parts.append('"m":{' + ",".join(items) + "}")
        tail: dict[str, Any] = {}
        if snap.arms is not None:
            tail["arms"] = self.obj(dict(snap.arms))
        if snap.status:
            tail["status"] = snap.status
        if snap.results:  # the run's extra result fields, for a view that draws them
            tail["results"] = self.obj(dict(snap.results))
        text = ",".join(parts)
        return (text + ("," + dumps(tail)[1:] if tail else "}")).encode()

    def _members(self, snap: Snapshot, overlay: bool, parts: list[str]) -> None:
        """The members of the snapshot's tables (V, pi, Q, the overlays'), in order, onto
        ``parts``: each whole, its changed rows, or nothing where the client has it."""
        members: dict[Table, str] = {}
        whole: list[tuple[Table, np.ndarray]] = []
        tables = self.tables
        if overlay:
            counts = snap.visits
            if counts is not None:
                self.visits.whole(members, np.asarray(counts))
            elif snap.visits_rows:
                self.visits.rows(members, snap.visits_rows, self)
            tables = tables + self.overlays
        for table, attr, rows in tables:
            a = getattr(snap, attr)
            if a is None:
                changed = getattr(snap, rows) if rows else None
                if changed:
                    table.rows(members, changed, self)
                continue
            a = np.asarray(a, dtype=np.float64)
            if a.ndim in (1, 2) and a.size:
                whole.append((table, a))
            else:
                table.other(members, a, self.precision)
        if whole:
            self._whole(members, whole)
        if members:
            parts += [members[t] for t in self.order if t in members]

    def _fast_members(self, snap: Snapshot, overlay: bool) -> str | None:
        """What ``_members`` writes (comma-separated), from one compiled call
        (digits.FrameMembers) where every table the snapshot has is whole (a float table
        of 1 or 2 dimensions, the visits 2-D) and none is 1-D with few changed rows (those
        ``_numbers`` rounds as Python does); else None, having changed nothing."""
        if not digits.ready():
            return None
        picked: list[Table] = []
        arrays: list[np.ndarray] = []
        counts, counts_at = None, -1
        if overlay:
            counts = snap.visits
            if counts is not None:
                counts = np.asarray(counts)
                if counts.ndim != 2 or not counts.size:
                    return None
            elif snap.visits_rows:
                return None
        for i, (table, attr, rows) in enumerate(self.tables + self.overlays if overlay
                                                else self.tables):
            if i == 3 and counts is not None:  # the visits go after V, pi and Q
                counts_at = len(picked)
            a = getattr(snap, attr)
            if a is None:
                if rows and getattr(snap, rows):
                    return None
                continue
            a = np.asarray(a, dtype=np.float64)
            if a.ndim not in (1, 2) or not a.size:
                return None
            picked.append(table)
            arrays.append(a)
        if not picked:
            return None
        if self._frame_members is None:
            self._frame_members = digits.FrameMembers()
        names = tuple([t.name for t in picked]) + (self.visits.name,)
        text = self._frame_members(arrays, [t.a for t in picked], names, counts,
                                   self.visits.a if counts is not None else None, counts_at,
                                   self.precision, HEADS)
        if text is None:
            self._misses += 1
            self._fast = self._misses < FAST_MISSES
            return None
        for t, a in zip(picked, arrays, strict=True):
            t.a = a
        if counts is not None:
            self.visits.a = counts
        return text.decode()

    def _rows_of_v(self, d: dict, fid: int) -> bytes:
        """``encode`` of a snapshot that only changes rows of V (a state's backup, made by
        the thousand in a sweep): the same bytes, without looking for what it lacks."""
        text = (f'{{"id":{fid:d},"kind":{_string(d["kind"])},"iteration":'
                f'{_scalar(d["iteration"])},"note":{_string(d["_note"])}')
        if d["updated"]:
            text += ',"updated":' + _ints(d["updated"])
        rows, table = d["v_rows"], self.tables[0][0]
        if rows and table.a is not None:
            if len(rows) == 1 and table.a.flags.writeable:
                [(s, value)] = rows.items()
                table.a[s] = value
                text += f',"dV":[[{int(s)},{self.text(value)}]]'
            else:
                members: dict[Table, str] = {}
                table.rows(members, rows, self)
                text += "," + members[table]
        return (text + "}").encode()

    def _whole(self, out: dict, whole: list[tuple[Table, np.ndarray]]) -> None:
        """The members of the whole tables ``whole``: nothing for a table the client has
        already, its changed rows when few changed, else all of it; those all written at
        once (one compiled call, digits.FrameTables, where it is loaded; else
        _tables_bytes)."""
        if digits is not None and self.precision <= FAST_DECIMALS and digits.ready():
            if self._frame_tables is None:
                self._frame_tables = digits.FrameTables()
            made = self._frame_tables([a for _, a in whole], [t.a for t, _ in whole],
                                      self.precision, HEADS)
            if made is not None:
                for (t, a), (mode, text) in zip(whole, made, strict=True):
                    t.a = a
                    if mode == 1:
                        out[t] = f'"d{t.name}":[' + text.decode() + "]"
                    elif mode == 2:
                        out[t] = f'"{t.name}":[' + text.decode() + "]"
                    elif mode == 3:
                        out[t] = self._numbers(t, text, a)
                return
        full: list[tuple[Table, np.ndarray]] = []
        for t, a in whole:
            old, t.a = t.a, a
            if old is not None and old.shape == a.shape:
                moved = _changed_rows(old, a)
                if not moved:
                    continue
                if len(moved) <= max(8, a.shape[0] // 4):
                    if a.ndim == 1:
                        out[t] = self._numbers(t, moved, a)
                    else:
                        out[t] = f'"d{t.name}":[' + ",".join(
                            f"[{s},{text}]" for s, text in
                            zip(moved, rows_json(a[moved], self.precision), strict=True)) + "]"
                    continue
            full.append((t, a))
        if not full:
            return
        fast = _tables_bytes([a for _, a in full], self.precision)
        for i, (t, a) in enumerate(full):
            text = fast[i].decode() if fast is not None else ",".join(
                rows_json(a, self.precision))
            out[t] = f'"{t.name}":[' + text + "]"

    def _numbers(self, t: Table, moved: list[int], a: np.ndarray) -> str:
        """The member of the changed rows ``moved`` of the 1-D table ``a``: one number a
        row, rounded as FrameEncoder.num does."""
        num = self.num
        return f'"d{t.name}":' + dumps([[s, num(x)] for s, x in zip(
            moved, a[moved].tolist(), strict=True)])
