"""The digits of a frame's whole tables written by one compiled loop (numba), where it is
installed: the same bytes as ``app.encoder._tables_bytes`` writes with numpy, and the same text
as ``app.encoder.int_rows_json`` writes for the visits (those stay the reference and the path
without numba, or until :func:`warm` has loaded these), at a fraction of their cost.
``frame_tables`` writes all of a frame's float tables in one call, each as unchanged, its
changed rows or whole: a grid world episode's four tables 69-81 us (numpy) -> 26 us;
``counts_frame`` its visits the same way, 42 -> 9 us. tests/app/test_encoder.py holds them
to the same bytes.

A number rounded to p decimals is k / 10**p for a whole k = rint(x 10**p) (p = 0: rint(x) 10,
written with one decimal), written as k's sign, its integer part and its q = max(p, 1)
decimals without their trailing zeros (one kept): the text ``repr`` gives the rounded double.
"""

from __future__ import annotations

import math
import operator
import threading

import numba
import numpy as np

_TEN = np.uint64(10)


@numba.njit(cache=True, nogil=True, inline="always")
def _number(buf, pos, v, scale, precision, q, limit):  # pragma: no cover (compiled)
    """The number ``v`` rounded to ``precision`` decimals into ``buf`` at ``pos``: its whole
    k's sign and digits with the point set before its last ``q`` digits, those without their
    trailing zeros (one kept). The position after, or -1 if ``v`` is not finite or k's
    magnitude is ``limit`` or more. (Unsigned: a division by ten is a multiplication.)"""
    k = np.rint(v * scale) if precision > 0 else np.rint(v) * 10.0
    w = abs(k)
    if not w < limit:  # NaN fails it too
        return -1
    if math.copysign(1.0, k) < 0.0:  # -0.0 too, as repr writes it
        buf[pos] = 45  # -
        pos += 1
    n = np.uint64(w)
    kept = q
    while kept > 1 and n % _TEN == 0:  # the decimals' trailing zeros
        n //= _TEN
        kept -= 1
    size, rest = kept + 1, n  # the digits: the decimals kept and at least one before them
    for _ in range(kept + 1):
        rest //= _TEN
    while rest > 0:
        size += 1
        rest //= _TEN
    end = pos + size + 1
    j = end - 1
    for _ in range(kept):
        buf[j] = np.uint8(48 + n % _TEN)
        n //= _TEN
        j -= 1
    buf[j] = 46  # .
    j -= 1
    while j >= pos:
        buf[j] = np.uint8(48 + n % _TEN)
        n //= _TEN
        j -= 1
    return end


@numba.njit(cache=True, nogil=True, inline="always")
def _row(buf, pos, x, i, m, two, scale, precision, q, limit):  # pragma: no cover (compiled)
    """The ``m`` numbers ``x[i:i + m]``, comma-separated (in brackets if ``two``), into
    ``buf`` at ``pos``; the position after, or -1 (see _number)."""
    if two:
        buf[pos] = 91  # [
        pos += 1
    for c in range(m):
        pos = _number(buf, pos, x[i + c], scale, precision, q, limit)
        if pos < 0:
            return -1
        if c < m - 1:
            buf[pos] = 44  # ,
            pos += 1
    if two:
        buf[pos] = 93  # ]
        pos += 1
    return pos


@numba.njit(cache=True, nogil=True)
def write(x, rows, cols, rowed, scale, precision, q, limit, buf,
          ends):  # pragma: no cover (compiled: the tests call it through tables_bytes)
    """The numbers of ``x`` (tables of ``rows[t]`` x ``cols[t]`` end to end, ``rowed[t]``:
    2-D, its rows in brackets) into ``buf``, each table's end in ``ends``; the length
    written, or -1 if a number cannot be written (see _number)."""
    pos, i = 0, 0
    for t in range(rows.shape[0]):
        n, m, two = rows[t], cols[t], rowed[t]
        for r in range(n):
            pos = _row(buf, pos, x, i, m, two, scale, precision, q, limit)
            if pos < 0:
                return -1
            i += m
            if r < n - 1:
                buf[pos] = 44
                pos += 1
        ends[t] = pos
    return pos


@numba.njit(cache=True, nogil=True)
def write_frame(new, old, fresh, rows, cols, rowed, scale, precision, q, limit, buf, modes,
                ends, moved):  # pragma: no cover (compiled: the tests call it through frame_tables)
    """A frame's whole float tables (``new``, tables of ``rows[t]`` x ``cols[t]`` end to end)
    against what the client has (``old``, the same layout; ``fresh[t]``: it has nothing of
    table t) into ``buf``, as ``app.encoder.FrameEncoder._whole`` decides: ``modes[t]`` 0
    where no row changed, 1 where few changed (at most max(8, rows // 4)) and it is 2-D:
    ``[s,[..]],...`` written, 3 where few changed and it is 1-D: the rows left in ``moved``
    (from the table's first row's place) for the caller, who rounds them as Python does, 2
    where it goes whole: ``[..],[..]`` or ``a,b`` written. ``ends[t]``: the end of table t's
    bytes (modes 1 and 2) or the number of its rows in ``moved`` (mode 3). -1 if a number
    cannot be written (see _number), else the length written."""
    pos, i, first = 0, 0, 0
    for t in range(rows.shape[0]):
        n, m, two = rows[t], cols[t], rowed[t]
        count = 0
        if not fresh[t]:
            for r in range(n):
                for c in range(m):
                    if old[i + r * m + c] != new[i + r * m + c]:  # NaN differs too
                        moved[first + count] = r
                        count += 1
                        break
        if not fresh[t] and count == 0:
            modes[t] = 0
        elif not fresh[t] and count <= max(8, n // 4) and not two:
            modes[t] = 3
            ends[t] = count
            first += n
            i += n * m
            continue
        elif not fresh[t] and count <= max(8, n // 4):
            modes[t] = 1
            for j in range(count):
                r = moved[first + j]
                buf[pos] = 91  # [
                pos = _int(buf, pos + 1, r)
                buf[pos] = 44  # ,
                pos = _row(buf, pos + 1, new, i + r * m, m, True, scale, precision, q, limit)
                if pos < 0:
                    return -1
                buf[pos] = 93  # ]
                pos += 1
                if j < count - 1:
                    buf[pos] = 44
                    pos += 1
        else:
            modes[t] = 2
            for r in range(n):
                pos = _row(buf, pos, new, i + r * m, m, two, scale, precision, q, limit)
                if pos < 0:
                    return -1
                if r < n - 1:
                    buf[pos] = 44
                    pos += 1
        ends[t] = pos
        first += n
        i += n * m
    return pos


@numba.njit(cache=True, nogil=True)
def _int(buf, pos, value):  # pragma: no cover (compiled)
    """``value``'s decimal digits (and sign) into ``buf`` at ``pos``; the position after."""
    if value < 0:
        buf[pos] = 45  # -
        pos += 1
        value = -value
    digits, rest = 1, value // 10
    while rest > 0:
        digits += 1
        rest //= 10
    j = pos + digits - 1
    for _ in range(digits):
        buf[j] = 48 + value % 10
        value //= 10
        j -= 1
    return pos + digits


@numba.njit(cache=True, nogil=True, inline="always")
def _int_row(buf, pos, a, r, label, indexed):  # pragma: no cover (compiled)
    """Row ``r`` of the int table ``a`` as JSON (with ``indexed``: ``[label,[..]]``) into
    ``buf`` at ``pos``; the position after."""
    buf[pos] = 91  # [
    pos += 1
    if indexed:
        pos = _int(buf, pos, label)
        buf[pos], buf[pos + 1] = 44, 91  # ,[
        pos += 2
    m = a.shape[1]
    for c in range(m):
        pos = _int(buf, pos, a[r, c])
        if c < m - 1:
            buf[pos] = 44
            pos += 1
    buf[pos] = 93  # ]
    pos += 1
    if indexed:
        buf[pos] = 93
        pos += 1
    return pos


@numba.njit(cache=True, nogil=True)
def write_int_rows(a, index, indexed, buf):  # pragma: no cover (compiled)
    """The JSON of the rows of the int table ``a`` (with ``indexed``: ``[[index[i],
    a[i]], ...]``) into ``buf``; its length."""
    n = a.shape[0]
    buf[0] = 91  # [
    pos = 1
    for r in range(n):
        pos = _int_row(buf, pos, a, r, index[r] if indexed else 0, indexed)
        if r < n - 1:
            buf[pos] = 44
            pos += 1
    buf[pos] = 93
    return pos + 1


def int_rows_json(a: np.ndarray, index: list[int] | None = None) -> str:
    """``app.encoder.int_rows_json``'s text (the rows of the 2-D int array ``a``, with
    ``index``: ``[[index[i], a[i]], ...]``), from the compiled loop."""
    n, m = a.shape
    rows = np.array(a, dtype=np.int64)  # a fresh C-ordered copy: one compiled signature
    at = np.array(index if index is not None else (), dtype=np.int64)
    buf = np.empty(n * (21 * m + 26) + 2, dtype=np.uint8)
    used = write_int_rows(rows, at, index is not None, buf)
    return buf[:used].tobytes().decode()


@numba.njit(cache=True, nogil=True)
def write_counts(old, new, fresh, buf, moved):  # pragma: no cover (compiled)
    """A frame's int table ``new`` (2-D) against the client's ``old`` (unless ``fresh``):
    (0, 0) where no row changed; (1, length) for ``[[s,[..]],...]`` of the changed rows when
    they are at most max(8, 3/5 of the rows) (they are written into ``buf``); else (2,
    length) for the whole table's rows."""
    n = new.shape[0]
    count = 0 if fresh else _changed(old, new, moved)
    if not fresh and count == 0:
        return 0, 0
    indexed = not fresh and count <= max(8, n * 3 // 5)
    rows = count if indexed else n
    buf[0] = 91  # [
    pos = 1
    for i in range(rows):
        r = moved[i] if indexed else i
        pos = _int_row(buf, pos, new, r, r, indexed)
        if i < rows - 1:
            buf[pos] = 44
            pos += 1
    buf[pos] = 93
    return (1 if indexed else 2), pos + 1


def counts_frame(old: np.ndarray | None, new: np.ndarray) -> tuple[int, str]:
    """``app.encoder.Counts.whole``'s choice and text for the 2-D int table ``new`` against
    what the client has (``old``: None, or an array of another shape, for nothing): (0, "")
    unchanged, (1, text) of ``[[s,[..]],...]`` for its changed rows, (2, text) for all of it;
    from one compiled loop."""
    new = np.ascontiguousarray(new, dtype=np.int64)
    fresh = old is None or old.shape != new.shape
    old = new if fresh else np.ascontiguousarray(old, dtype=np.int64)
    n, m = new.shape
    buf = np.empty(n * (21 * m + 26) + 2, dtype=np.uint8)
    mode, used = write_counts(old, new, fresh, buf, np.empty(n, dtype=np.int64))
    return mode, buf[:used].tobytes().decode()


@numba.njit(cache=True, nogil=True)
def _changed(old, new, out):  # pragma: no cover (compiled)
    """The rows where the 2-D ``old`` and ``new`` differ (NaN differs from itself, as numpy's
    ``!=`` says) into ``out``; how many."""
    n, m = new.shape
    count = 0
    for r in range(n):
        for c in range(m):
            if old[r, c] != new[r, c]:
                out[count] = r
                count += 1
                break
    return count


def changed_rows(old: np.ndarray, new: np.ndarray) -> list[int]:
    """``np.flatnonzero`` of the rows where ``old`` and ``new`` (the same shape, 1-D or 2-D)
    differ, as a list, from one compiled loop."""
    if new.ndim == 1:
        old, new = old.reshape(-1, 1), new.reshape(-1, 1)
    out = np.empty(new.shape[0], dtype=np.int64)
    return out[:_changed(old, new, out)].tolist()


_READY = threading.Event()
_LAYOUTS: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray, int, int, np.ndarray]] = {}


def _layout(shapes: tuple[tuple[int, ...], ...]) -> tuple:
    """Each table's rows, columns and whether it is 2-D, their numbers and rows in all, and
    that the client has something of each (kept)."""
    rows = np.array([s[0] for s in shapes], dtype=np.int64)
    cols = np.array([1 if len(s) == 1 else s[1] for s in shapes], dtype=np.int64)
    rowed = np.array([len(s) == 2 for s in shapes])
    if len(_LAYOUTS) >= 64:  # bounded (clear is one step: threads share these)
        _LAYOUTS.clear()
    layout = _LAYOUTS[shapes] = (rows, cols, rowed, int((rows * cols).sum()), int(rows.sum()),
                                 np.zeros(len(shapes), dtype=bool))
    return layout


def ready() -> bool:
    """Whether the compiled writer is loaded (:func:`warm`): until then the numpy one serves."""
    return _READY.is_set()


def warm() -> None:
    """Load the compiled writer (from numba's cache, or compile it once: about a second)."""
    tables_bytes([np.array([[1.5, -0.25]]), np.array([3.0])], 4)
    alone = np.array([1.5, -0.25])  # one table alone: a snapshot's own (read-only) array
    alone.setflags(write=False)
    tables_bytes([alone], 4)
    for olds in ([None, None], [np.array([[1.5, 0.0]]), np.array([3.0])]):
        frame_tables([np.array([[1.5, -0.25]]), np.array([3.0])], olds, 4)
    frame_tables([alone], [alone], 4)
    frame_tables([alone], [None], 4)  # the first frame of a run of one table (V)
    writable = alone.copy()
    for new, old in ((writable, alone), (writable, writable)):  # (and read-only ones)
        frame_tables([new], [old], 4)
    int_rows_json(np.array([[1, -2]]), [3])
    int_rows_json(np.array([[1, 2]]))
    counts = np.array([[1, -2]])
    seen = counts.copy()
    seen.setflags(write=False)  # a snapshot's own (read-only) array
    for old, new in ((None, counts), (counts, counts), (seen, counts), (counts, seen),
                     (seen, seen), (None, seen)):
        counts_frame(old, new)
    members = FrameMembers()  # (its arrays are all its own: one signature)
    for olds in ([None, None], [np.array([[1.5, 0.0]]), np.array([3.0])]):
        members([np.array([[1.5, -0.25]]), np.array([3.0])], olds, ("Q", "V", "visits"),
                counts, seen, 1, 4)
    for dtype in (np.float64, np.int64):  # a frame's tables: a snapshot's (read-only) or not
        a, b = np.zeros((2, 2), dtype=dtype), np.ones((2, 2), dtype=dtype)
        ro = b.copy()
        ro.setflags(write=False)
        for x, y in ((a, b), (a, ro), (ro, a), (ro, ro)):
            changed_rows(x, y)
    _READY.set()


def tables_bytes(tables: list[np.ndarray], precision: int, heads: int = 10_000
                 ) -> list[bytes] | None:
    """``app.encoder._tables_bytes``'s result (each table's JSON without its outer brackets,
    or None where a number cannot be written so), from the compiled loop."""
    shapes = tuple(t.shape for t in tables)
    layout = _LAYOUTS.get(shapes)
    if layout is None:
        layout = _layout(shapes)
    rows, cols, rowed, size, lines, _ = layout
    x = np.concatenate([t.ravel() for t in tables]) if len(tables) > 1 else tables[0].ravel()
    q = max(precision, 1)
    buf = np.empty(size * (8 + q) + 2 * lines + 8, dtype=np.uint8)
    ends = np.empty(len(tables), dtype=np.int64)
    used = write(np.ascontiguousarray(x, dtype=np.float64), rows, cols, rowed,
                 10.0 ** precision, precision, q, float(heads * 10 ** q), buf, ends)
    if used < 0:
        return None
    data, out, start = buf[:used].tobytes(), [], 0
    for end in ends.tolist():
        out.append(data[start:end])
        start = end
    return out


def frame_tables(tables: list[np.ndarray], olds: list[np.ndarray | None], precision: int,
                 heads: int = 10_000) -> list[tuple[int, bytes | list[int]]] | None:
    """``app.encoder.FrameEncoder._whole``'s choice and text for a frame's whole float tables
    (1-D or 2-D, none empty) against what the client has of each (``olds``: None, or an
    array of another shape, for nothing), from one compiled loop: for each table (0, b"")
    where nothing changed, (1, rows' text) for ``[s,[..]],...`` of its changed rows, (2,
    text) for all of it, (3, rows) for the changed rows of a 1-D table, left to the caller;
    None where a number cannot be written so (the caller's numpy path does)."""
    return FrameTables()(tables, olds, precision, heads)


def _had(tables: list[np.ndarray], olds: list[np.ndarray | None], shapes: tuple,
         sent: tuple | None, none: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What the client has of ``tables`` (``olds``), laid end to end in their layout, and
    which of them it has nothing of (None, or another shape: those go whole; ``none`` where
    it has something of each). Where ``olds`` are the very tables a writer's last call wrote
    (``sent``: those and its flat copy of them), that copy."""
    if shapes == tuple([None if o is None else o.shape for o in olds]):
        if (sent is not None and len(sent[0]) == len(olds)
                and all(map(operator.is_, olds, sent[0]))):
            return sent[1], none  # what the client has, laid end to end at the last call
        return (np.concatenate(olds, axis=None) if len(olds) > 1 else olds[0].ravel()), none
    fresh = np.array([o is None or o.shape != t.shape for o, t in zip(olds, tables,
                                                                         strict=True)])
    return np.concatenate([t.ravel() if f else o.ravel() for o, t, f in zip(
        olds, tables, fresh.tolist(), strict=True)]), fresh


class FrameTables:
    """:func:`frame_tables` for one encoder (one stream, one call at a time), the same
    results, with what a call makes kept for its next: the scratch arrays of its layout, and
    the flat copy of the tables it wrote. That copy is what the client has at the next call
    when that call's ``olds`` are those very arrays and read-only (nothing wrote into them:
    a Table copies a read-only array before it writes rows), so they are not laid end to end
    again."""

    def __init__(self) -> None:
        self._scratch: tuple | None = None  # (layout, precision, buf, modes_ends, moved)
        self._sent: tuple | None = None  # (the tables last written, their flat copy)

    def __call__(self, tables: list[np.ndarray], olds: list[np.ndarray | None],
                 precision: int, heads: int = 10_000
                 ) -> list[tuple[int, bytes | list[int]]] | None:
        shapes = tuple([t.shape for t in tables])
        layout = _LAYOUTS.get(shapes)
        if layout is None:
            layout = _layout(shapes)
        rows, cols, rowed, size, lines, fresh = layout
        new = np.concatenate(tables, axis=None) if len(tables) > 1 else tables[0].ravel()
        old, fresh = _had(tables, olds, shapes, self._sent, fresh)
        q = max(precision, 1)
        scratch = self._scratch
        if scratch is None or scratch[0] is not layout or scratch[1] != precision:
            # a changed row's index as well as its numbers: at most 21 + 4 more bytes a row
            scratch = self._scratch = (layout, precision,
                                       np.empty(size * (8 + q) + 27 * lines + 8, np.uint8),
                                       np.empty((2, len(tables)), dtype=np.int64),
                                       np.empty(lines, dtype=np.int64))
        _, _, buf, (modes, ends), moved = scratch
        new = np.ascontiguousarray(new, dtype=np.float64)
        used = write_frame(new, np.ascontiguousarray(old, dtype=np.float64), fresh, rows,
                           cols, rowed, 10.0 ** precision, precision, q,
                           float(heads * 10 ** q), buf, modes, ends, moved)
        # Kept for the next call only if nothing can write into these tables meanwhile
        # (``new`` is this call's own copy, or a table's read-only array itself).
        self._sent = ((tuple(tables), new) if all(not t.flags.writeable for t in tables)
                      else None)
        if used < 0:
            return None
        data, out, start, first = buf[:used].tobytes(), [], 0, 0
        for mode, end, n in zip(modes.tolist(), ends.tolist(), rows.tolist(), strict=True):
            if mode == 3:
                out.append((3, moved[first:first + end].tolist()))
            elif mode == 0:
                out.append((0, b""))
            else:
                out.append((mode, data[start:end]))
                start = end
            first += n
        return out


@numba.njit(cache=True, nogil=True)
def write_members(new, old, fresh, layout, scales, counts_at, names, name_ends, cnew, cold,
                  cfresh, buf, ints):  # pragma: no cover (compiled: tests call FrameMembers)
    """A frame's members for its whole tables, as ``app.encoder.FrameEncoder.encode`` writes
    them, comma-separated in order: the float tables (``new`` against the client's ``old``,
    ``layout`` their rows, columns and 2-D-ness, as write_frame takes them) with the int table
    ``cnew`` (the visits, against ``cold`` unless ``cfresh``) before float table ``counts_at``
    (-1: none), each ``"name":[..]``, ``"dname":[..]`` of its changed rows, or nothing where
    none changed (names: ``names`` up to each of ``name_ends``, the int table's last). The
    length written into ``buf`` (``ints`` is scratch), -1 if a number cannot be written so
    (see _number), -2 if a 1-D table's few changed rows are to go as ``dname`` (Python rounds
    those: FrameEncoder._numbers)."""
    t_count = layout.shape[1]
    rows, cols, rowed = layout[0], layout[1], layout[2] != 0
    lines = 0
    for t in range(t_count):
        lines += rows[t]
    modes, ends = ints[:t_count], ints[t_count:2 * t_count]
    moved, cmoved = ints[2 * t_count:2 * t_count + lines], ints[2 * t_count + lines:]
    half = buf.shape[0] // 2  # the tables' text first in the upper half, then moved down
    scale, limit = scales[0], scales[1]
    precision = np.int64(scales[2])
    q = max(precision, 1)
    used = write_frame(new, old, fresh, rows, cols, rowed, scale, precision, q, limit,
                       buf[half:], modes, ends, moved)
    if used < 0:
        return -1
    for t in range(t_count):
        if modes[t] == 3:
            return -2
    cmode, clen = 0, 0
    if counts_at >= 0:
        cmode, clen = write_counts(cold, cnew, cfresh, buf[half + used:], cmoved)
    pos, start = 0, 0
    for k in range(t_count + 1):
        if k == counts_at and cmode:
            if pos:
                buf[pos] = 44
                pos += 1
            pos = _name(buf, pos, names, name_ends, t_count, cmode == 1)
            for j in range(clen):
                buf[pos + j] = buf[half + used + j]
            pos += clen
        if k == t_count:
            break
        if modes[k] == 0:
            continue
        if pos:
            buf[pos] = 44
            pos += 1
        pos = _name(buf, pos, names, name_ends, k, modes[k] == 1)
        buf[pos] = 91  # [
        pos += 1
        for j in range(start, ends[k]):
            buf[pos] = buf[half + j]
            pos += 1
        buf[pos] = 93  # ]
        pos += 1
        start = ends[k]
    return pos


@numba.njit(cache=True, nogil=True, inline="always")
def _name(buf, pos, names, name_ends, k, changed):  # pragma: no cover (compiled)
    """``"name":`` (``"dname":`` if ``changed``) of member ``k`` into ``buf`` at ``pos``."""
    buf[pos] = 34  # "
    pos += 1
    if changed:
        buf[pos] = 100  # d
        pos += 1
    for j in range(name_ends[k - 1] if k else 0, name_ends[k]):
        buf[pos] = names[j]
        pos += 1
    buf[pos], buf[pos + 1] = 34, 58  # ":
    return pos + 2


class FrameMembers:
    """The members of a frame's whole tables (its float tables and, among them, the visits)
    for one encoder (one stream, one call at a time), written by one compiled call
    (write_members): the text ``app.encoder.FrameEncoder`` makes of them with FrameTables and
    counts_frame, for a paced stream's frames at a fraction of the calls. As FrameTables it
    keeps its scratch and the flat copy of the float tables it wrote, for the next call."""

    def __init__(self) -> None:
        self._plan: tuple | None = None  # (key, layout, names, ends, scales, buf, ints, fresh)
        self._sent: tuple | None = None  # (the tables last written, their flat copy)

    def __call__(self, tables: list[np.ndarray], olds: list[np.ndarray | None],
                 names: tuple[str, ...], counts: np.ndarray | None,
                 counts_old: np.ndarray | None, counts_at: int, precision: int,
                 heads: int = 10_000) -> bytes | None:
        """The members' text (empty if none changed), or None where write_members cannot
        write it (then FrameEncoder's own path does). ``names``: the float tables' then the
        visits'; ``counts_at``: where the visits go among the float tables (-1: none)."""
        shapes = tuple([t.shape for t in tables])
        key = (shapes, names, precision, counts_at, None if counts is None else counts.shape)
        plan = self._plan
        if plan is None or plan[0] != key:
            plan = self._plan = self._new_plan(key, precision, heads)
        _, layout, name_bytes, name_ends, scales, buf, ints, fresh_none = plan
        # Every array write_members takes is its own, C-ordered and writable: one compiled
        # signature (read-only ones, a snapshot's, would each make another).
        new = np.concatenate(tables, axis=None, dtype=np.float64)
        old, fresh = _had(tables, olds, shapes, self._sent, fresh_none)
        if not (old.flags.writeable and old.flags.c_contiguous and old.dtype == np.float64):
            old = np.array(old, dtype=np.float64)  # (a table's own view: copied)
        if counts is None:
            cnew = cold = _NO_COUNTS
            cfresh = True
        else:
            cnew = np.array(counts, dtype=np.int64)
            cfresh = counts_old is None or counts_old.shape != cnew.shape
            cold = cnew if cfresh else np.array(counts_old, dtype=np.int64)
        used = write_members(new, old, fresh, layout, scales, counts_at, name_bytes,
                             name_ends, cnew, cold, cfresh, buf, ints)
        # Kept for the next call only if nothing can write into these tables meanwhile (a
        # snapshot's read-only arrays; ``new`` is this call's own copy of them).
        self._sent = ((tuple(tables), new) if used >= 0 and not any(
            t.flags.writeable for t in tables) else None)
        return buf[:used].tobytes() if used >= 0 else None

    @staticmethod
    def _new_plan(key: tuple, precision: int, heads: int) -> tuple:
        shapes, names, _, counts_at, counts_shape = key
        rows, cols, rowed, size, lines, fresh_none = _LAYOUTS.get(shapes) or _layout(shapes)
        layout = np.array([rows, cols, rowed.astype(np.int64)], dtype=np.int64)
        encoded = [n.encode() for n in names]
        name_bytes = np.frombuffer(b"".join(encoded), dtype=np.uint8)
        name_ends = np.cumsum([len(n) for n in encoded]).astype(np.int64)
        q = max(precision, 1)
        scales = np.array([10.0 ** precision, float(heads * 10 ** q), precision])
        n, m = counts_shape if counts_shape is not None else (0, 0)
        # the members' names and brackets, the rows' indices, then the tables' text (twice:
        # written in the upper half, moved down)
        text = size * (8 + q) + 27 * lines + 8 + n * (21 * m + 26) + 2
        room = text + sum(len(e) + 6 for e in encoded) + 8
        buf = np.empty(2 * room, dtype=np.uint8)
        ints = np.empty(2 * len(shapes) + lines + n, dtype=np.int64)
        return key, layout, name_bytes, name_ends, scales, buf, ints, fresh_none


_NO_COUNTS = np.zeros((0, 0), dtype=np.int64)
