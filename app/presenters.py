"""Snapshots into compact frames: arrays only when they changed, floats rounded to ``precision``
(decimals; significant digits for ``delta``).

A frame is a JSON object: ``id``, ``kind``, ``iteration``, ``note`` always; ``step``,
``updated``, ``m`` (the curves' points), ``tr`` (the update's terms), ``arms``, ``status``
and ``results`` (extra result fields) when the snapshot has them. ``V`` is the whole value
array and ``dV`` a list of ``[state, value]`` pairs changed since the previous frame; ``pi``
and ``Q`` come only when they changed, whole, or as ``dpi`` and ``dQ``: lists of ``[state,
row]`` for the rows that changed. A client rebuilds the state at frame n by applying frames
1..n in order, without knowing the algorithm.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rl_core.snapshot import Snapshot

FULL = 17  # precision that means "no rounding"
SIGNIFICANT = ("delta",)  # metrics that span orders of magnitude: significant digits


class Table:
    """What the client has of one table (V, pi or Q) and what a frame must add to it."""

    def __init__(self, name: str):
        self.name, self.a = name, None

    def frame(self, out: dict, whole: np.ndarray | None, rows: dict, arr) -> None:
        if whole is not None:
            self._whole(out, np.asarray(whole, dtype=np.float64), arr)
        elif rows and self.a is not None:
            for s, row in rows.items():
                self.a[s] = row
            out["d" + self.name] = [[int(s), arr(row)]
                                    for s, row in rows.items()]

    def _whole(self, out: dict, a: np.ndarray, arr) -> None:
        old = self.a
        if old is not None and old.shape == a.shape:
            changed = np.flatnonzero(np.any((old != a).reshape(a.shape[0], -1), axis=1))
            if not changed.size:
                return
            if changed.size <= max(8, a.shape[0] // 4):
                out["d" + self.name] = [[int(s), arr(a[s])] for s in changed]
                self.a = a.copy()
                return
        out[self.name] = arr(a)
        self.a = a.copy()


class FrameEncoder:
    """Turns snapshots into frames, remembering what the client already has."""

    def __init__(self, precision: int):
        self.precision = precision
        self.tables = {"V": Table("V"), "pi": Table("pi"), "Q": Table("Q")}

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
        a = np.asarray(a, dtype=np.float64)
        if self.precision < FULL:
            a = np.round(a, self.precision)
        if np.all(np.isfinite(a)):
            return a.tolist()
        return np.where(np.isfinite(a), a, None).tolist()  # JSON has no inf or NaN

    def obj(self, d: Any) -> Any:
        if isinstance(d, dict):
            return {k: self.obj(v) for k, v in d.items()}
        if isinstance(d, list | tuple):
            return [self.obj(v) for v in d]
        return self.num(d)

    def encode(self, snap: Snapshot, fid: int) -> dict:
        frame: dict[str, Any] = {"id": fid, "kind": snap.kind, "iteration": snap.iteration,
                                 "note": snap.note}
        if snap.step is not None:
            frame["step"] = snap.step
        if snap.updated:
            frame["updated"] = list(snap.updated)
        if snap.terms is not None:
            frame["tr"] = self.obj(dict(snap.terms))
        self.tables["V"].frame(frame, snap.v, snap.v_rows, self.num_or_arr)
        self.tables["pi"].frame(frame, snap.pi, snap.pi_rows, self.arr)
        self.tables["Q"].frame(frame, snap.q, snap.q_rows, self.arr)
        if snap.metrics:
            frame["m"] = {k: self.significant(v) if k in SIGNIFICANT else self.num(v)
                          for k, v in snap.metrics.items()}
        if snap.arms is not None:
            frame["arms"] = self.obj(dict(snap.arms))
        if snap.status:
            frame["status"] = snap.status
        if snap.results:  # the run's extra result fields, for a view that draws them
            frame["results"] = self.obj(dict(snap.results))
        return frame

    def num_or_arr(self, x: Any) -> Any:
        return self.arr(x) if np.ndim(x) else self.num(x)
