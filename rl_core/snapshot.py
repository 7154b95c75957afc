"""What an algorithm shows a learner at one moment: immutable snapshots."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

STATUSES = ("converged", "policy_stable", "budget_exhausted", "diverged")


def frozen(a: np.ndarray | None) -> np.ndarray | None:
    """A read-only copy of ``a``."""
    if a is None:
        return None
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


def sealed(a: np.ndarray) -> np.ndarray:
    """``a`` itself, made read-only: for arrays just built that nothing else holds."""
    a.setflags(write=False)
    return a


class Derived:
    """A snapshot field that may be given as a function of no arguments, called on first read.

    Model-free runs make a snapshot per episode, but most are read only for their metrics
    (the other runs of an average, frames thinned by ``every``); building Q, pi and V as arrays
    for those would cost more than the episode's learning steps. The function's value is kept,
    so a field is computed at most once and reads the same every time.
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = f"_{name}"

    def __get__(self, obj, objtype=None):
        if obj is None:
            return None  # the dataclass field's default
        value = obj.__dict__[self.slot]
        if callable(value):
            value = value()
            obj.__dict__[self.slot] = value
        return value

    def __set__(self, obj, value) -> None:
        obj.__dict__[self.slot] = value  # only the dataclass __init__ gets here: it is frozen


@dataclass(frozen=True)
class Snapshot:
    """One moment of a tabular algorithm.

    ``kind`` is ``backup`` (one state of a DP sweep), ``sweep``, ``improvement`` (policy
    iteration), ``step`` or ``episode`` (model-free). ``status`` is set on the last snapshot.
    """

    kind: str
    iteration: int  # the sweep (DP) or the episode (model-free), from 1
    note: str
    v: np.ndarray | None = Derived()
    q: np.ndarray | None = Derived()
    pi: np.ndarray | None = Derived()
    delta: float | None = None
    updated: tuple[int, ...] = ()
    status: str | None = None
    step: int | None = None  # the time step within the run (model-free)
    transition: Mapping[str, float | int | bool] | None = None
    metrics: Mapping[str, float] = field(default_factory=dict)


def cell_name(mdp, s: int) -> str:
    """How a learner names state ``s``: (row, col) on a grid, its label, or its index."""
    if mdp.state_labels is not None:
        return mdp.state_labels[s]
    if mdp.shape is not None:
        return f"({s // mdp.shape[1]}, {s % mdp.shape[1]})"
    return str(s)
