"""Snapshots into compact frames: arrays only when they changed, floats rounded to ``precision``
(decimals; significant digits for ``delta``).

A frame is a JSON object. Every kind carries ``id``, ``kind`` and ``note``; ``V`` is the whole
value array and ``dV`` a list of ``[state, value]`` pairs changed since the previous frame;
``pi`` and ``Q`` come only when they changed, whole, or as ``dpi`` and ``dQ``: lists of
``[state, row]`` for the rows that changed. A client rebuilds the state at frame n by applying
frames 1..n in order.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.catalog import ALGORITHMS
from app.spec import RunSpec
from rl_core.mdp import TabularMDP

FULL = 17  # precision that means "no rounding"


def env_description(spec: RunSpec, mdp: TabularMDP | None) -> dict:
    """What a client needs to draw the environment."""
    if mdp is None:
        return {"name": "bandit", "family": "bandit", "k": spec["k"],
                "testbed": spec["testbed"], "runs": spec["runs"], "steps": spec["steps"]}
    out = mdp.describe()
    out["family"] = "mdp"
    out["absorbing"] = [int(s) for s in np.flatnonzero(mdp.absorbing)]
    return out


class FrameEncoder:
    """Turns snapshots into frames, remembering what the client already has."""

    def __init__(self, spec: RunSpec, mdp: TabularMDP | None):
        self.precision = spec["precision"]
        self.family = ALGORITHMS[spec.algorithm].family
        self.mdp = mdp
        self._v: np.ndarray | None = None
        self._pi: np.ndarray | None = None
        self._q: np.ndarray | None = None
        self._q_star: np.ndarray | None = None

    # --- rounding ----------------------------------------------------------------------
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

    def arr(self, a: np.ndarray) -> list:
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

    # --- changes -----------------------------------------------------------------------
    def _values(self, frame: dict, v: np.ndarray) -> None:
        if self._v is not None and v.shape == self._v.shape:
            changed = np.flatnonzero(v != self._v)
            if changed.size <= max(8, v.size // 4):
                if changed.size:
                    frame["dV"] = [[int(s), self.num(v[s])] for s in changed]
                self._v = v
                return
        frame["V"] = self.arr(v)
        self._v = v

    def _changed(self, key: str, frame: dict, a: np.ndarray | None, name: str) -> None:
        """``name`` whole when it is new, ``d<name>`` (changed rows, ``[state, row]``) when
        few rows changed, nothing when none did: a greedy policy or Q mostly changes in a
        handful of states, and a 60x60 lake's whole pi is 100 kB a frame."""
        if a is None:
            return
        old = getattr(self, key)
        if old is not None and old.shape == a.shape:
            if np.array_equal(old, a):
                return
            if a.ndim == 2:
                rows = np.flatnonzero(np.any(old != a, axis=1))
                if rows.size <= max(8, a.shape[0] // 4):
                    frame["d" + name] = [[int(s), self.arr(a[s])] for s in rows]
                    setattr(self, key, a)
                    return
        frame[name] = self.arr(a)
        setattr(self, key, a)

    # --- frames ------------------------------------------------------------------------
    def encode(self, snap: Any, fid: int) -> dict:
        if self.family == "bandit":
            return self._bandit(snap, fid)
        frame: dict[str, Any] = {"id": fid, "kind": snap.kind, "iteration": snap.iteration,
                                 "note": snap.note}
        if snap.step is not None:
            frame["step"] = snap.step
        if snap.delta is not None:
            frame["delta"] = self.significant(snap.delta)
        if snap.updated:
            frame["updated"] = list(snap.updated)
        if snap.transition is not None:
            frame["tr"] = self.obj(dict(snap.transition))
        if snap.v is not None:
            self._values(frame, snap.v)
        self._changed("_pi", frame, snap.pi, "pi")
        self._changed("_q", frame, snap.q, "Q")
        if snap.metrics:
            frame["m"] = self.obj(dict(snap.metrics))
        if snap.status:
            frame["status"] = snap.status
        return frame

    def _bandit(self, snap: Any, fid: int) -> dict:
        frame: dict[str, Any] = {"id": fid, "kind": "step", "step": snap.step, "note": snap.note,
                                 "agents": [self.obj(a) for a in snap.agents]}
        self._changed("_q_star", frame, snap.q_star, "q_star")
        if snap.status:
            frame["status"] = snap.status
        return frame
