"""The digits of a frame's whole tables written by one compiled loop (numba), where it is
installed: the same bytes as ``app.encoder._tables_bytes`` writes with numpy, and the same text
as ``app.encoder.int_rows_json`` writes for the visits (those stay the reference and the path
without numba, or until :func:`warm` has loaded these), at a fraction of their cost: a
grid world episode's float tables (720 numbers) 69-81 -> 31-40 us, its visits 42 -> 14 us.
tests/app/test_encoder.py holds them to the same bytes.

A number rounded to p decimals is k / 10**p for a whole k = rint(x 10**p) (p = 0: rint(x) 10,
written with one decimal), written as k's sign, its integer part and its q = max(p, 1)
decimals without their trailing zeros (one kept): the text ``repr`` gives the rounded double.
"""

from __future__ import annotations

import math
import threading

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def write(x, rows, cols, rowed, scale, precision, tq, limit, heads, head_len, tails, tail_len,
          buf, ends):  # pragma: no cover (compiled: the tests call it through tables_bytes)
    """The numbers of ``x`` (tables of ``rows[t]`` x ``cols[t]`` end to end, ``rowed[t]``:
    2-D, its rows in brackets) into ``buf``, each table's end in ``ends``; the length
    written, or -1 if a number is not finite or its whole k is ``limit`` or more. An integer
    part's characters are ``heads[h, :head_len[h]]``, the decimals' ``tails[d, :tail_len[d]]``
    (``tq`` = 10**q of them)."""
    pos, i = 0, 0
    for t in range(rows.shape[0]):
        n, m, two = rows[t], cols[t], rowed[t]
        for r in range(n):
            if two:
                buf[pos] = 91  # [
                pos += 1
            for c in range(m):
                v = x[i]
                i += 1
                k = np.rint(v * scale) if precision > 0 else np.rint(v) * 10.0
                w = abs(k)
                if not w < limit:  # NaN fails it too
                    return -1
                if math.copysign(1.0, k) < 0.0:  # -0.0 too, as repr writes it
                    buf[pos] = 45  # -
                    pos += 1
                whole = np.int64(w)
                head, tail = whole // tq, whole % tq
                for j in range(head_len[head]):
                    buf[pos + j] = heads[head, j]
                pos += head_len[head]
                buf[pos] = 46  # .
                pos += 1
                for j in range(tail_len[tail]):
                    buf[pos + j] = tails[tail, j]
                pos += tail_len[tail]
                if c < m - 1:
                    buf[pos] = 44  # ,
                    pos += 1
            if two:
                buf[pos] = 93  # ]
                pos += 1
            if r < n - 1:
                buf[pos] = 44
                pos += 1
        ends[t] = pos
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


@numba.njit(cache=True, nogil=True)
def write_int_rows(a, index, indexed, buf):  # pragma: no cover (compiled)
    """The JSON of the rows of the int table ``a`` (with ``indexed``: ``[[index[i],
    a[i]], ...]``) into ``buf``; its length."""
    n, m = a.shape
    buf[0] = 91  # [
    pos = 1
    for r in range(n):
        buf[pos] = 91
        pos += 1
        if indexed:
            pos = _int(buf, pos, index[r])
            buf[pos], buf[pos + 1] = 44, 91  # ,[
            pos += 2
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


def _characters(texts: list[str], width: int) -> tuple[np.ndarray, np.ndarray]:
    """Each text's characters (a row of ``width``, left-aligned) and its length."""
    chars = np.zeros((len(texts), width), dtype=np.uint8)
    for i, text in enumerate(texts):
        chars[i, :len(text)] = np.frombuffer(text.encode(), dtype=np.uint8)
    return chars, np.array([len(t) for t in texts], dtype=np.int64)


_TABLES: dict[int, tuple] = {}


def _digit_tables(q: int, heads: int) -> tuple:
    """The characters of each integer part below ``heads`` and of each q-digit fractional
    part without its trailing zeros (one kept)."""
    found = _TABLES.get((q, heads))
    if found is None:
        found = _TABLES[(q, heads)] = (
            *_characters([str(h) for h in range(heads)], len(str(heads))),
            *_characters([f"{d:0{q}d}".rstrip("0") or "0" for d in range(10 ** q)], q))
    return found


_READY = threading.Event()
_LAYOUTS: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray, int]] = {}


def ready() -> bool:
    """Whether the compiled writer is loaded (:func:`warm`): until then the numpy one serves."""
    return _READY.is_set()


def warm() -> None:
    """Load the compiled writer (from numba's cache, or compile it once: about a second)."""
    tables_bytes([np.array([[1.5, -0.25]]), np.array([3.0])], 4)
    alone = np.array([1.5, -0.25])  # one table alone: a snapshot's own (read-only) array
    alone.setflags(write=False)
    tables_bytes([alone], 4)
    int_rows_json(np.array([[1, -2]]), [3])
    int_rows_json(np.array([[1, 2]]))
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
        rows = np.array([s[0] for s in shapes], dtype=np.int64)
        cols = np.array([1 if len(s) == 1 else s[1] for s in shapes], dtype=np.int64)
        rowed = np.array([len(s) == 2 for s in shapes])
        size = int((rows * cols).sum())
        if len(_LAYOUTS) >= 64:  # bounded (clear is one step: threads share these)
            _LAYOUTS.clear()
        layout = _LAYOUTS[shapes] = (rows, cols, rowed, size)
    rows, cols, rowed, size = layout
    x = np.concatenate([t.ravel() for t in tables]) if len(tables) > 1 else tables[0].ravel()
    q = max(precision, 1)
    buf = np.empty(size * (8 + q) + 2 * int(rows.sum()) + 8, dtype=np.uint8)
    ends = np.empty(len(tables), dtype=np.int64)
    used = write(np.ascontiguousarray(x, dtype=np.float64), rows, cols, rowed,
                 10.0 ** precision, precision, 10 ** q, float(heads * 10 ** q),
                 *_digit_tables(q, heads), buf, ends)
    if used < 0:
        return None
    data, out, start = buf[:used].tobytes(), [], 0
    for end in ends.tolist():
        out.append(data[start:end])
        start = end
    return out
