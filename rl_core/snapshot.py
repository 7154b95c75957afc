"""What an algorithm shows a learner at one moment: immutable snapshots."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

STATUSES = ("converged", "policy_stable", "budget_exhausted", "diverged")


def readonly(a: Any, *, copy: bool = True) -> np.ndarray | None:
    """``a`` as a read-only float array (a copy unless ``copy=False`` says nothing else
    holds it)."""
    if a is None:
        return None
    a = np.array(a, dtype=np.float64, copy=copy)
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


_EMPTY: Mapping = MappingProxyType({})


def _frozen_mapping(m: Mapping | None) -> Mapping:
    return MappingProxyType(dict(m)) if m else _EMPTY  # most snapshots leave most empty


@dataclass(frozen=True)
class Snapshot:
    """One moment of an algorithm.

    ``kind`` is what the moment is (``backup`` of one state, ``sweep``, ``improvement``,
    ``step``, ``episode``). Whole arrays (``v``, ``q``, ``pi``) come when the algorithm has
    them at hand; a step that changes a few states gives only those rows (``v_rows``,
    ``q_rows``, ``pi_rows``: state -> new value or row), so a snapshot never copies a whole
    table to say that one entry changed. ``metrics`` are the curves' points at this moment
    (with ``<name>_se`` beside a mean over runs); ``terms`` the named numbers of the update
    just made (target, error, step size, ...); ``arms`` what a bandit's arms show. ``status``
    is set on the last snapshot of a run, and ``results`` adds fields to the run's result.
    """

    kind: str
    iteration: int  # the sweep, episode or step, from 1
    note: str
    v: np.ndarray | None = Derived()
    q: np.ndarray | None = Derived()
    pi: np.ndarray | None = Derived()
    v_rows: Mapping[int, float] = field(default_factory=dict)
    q_rows: Mapping[int, tuple[float, ...]] = field(default_factory=dict)
    pi_rows: Mapping[int, tuple[float, ...]] = field(default_factory=dict)
    updated: tuple[int, ...] = ()
    step: int | None = None  # the time step within the run (model-free, bandits)
    metrics: Mapping[str, float] = field(default_factory=dict)
    terms: Mapping[str, Any] | None = None
    arms: Mapping[str, Any] | None = None
    status: str | None = None
    results: Mapping[str, Any] = field(default_factory=dict)  # more fields of the result

    def __post_init__(self) -> None:
        for name in ("v_rows", "q_rows", "pi_rows", "metrics", "results"):
            object.__setattr__(self, name, _frozen_mapping(getattr(self, name)))
        for name in ("terms", "arms"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen_mapping(getattr(self, name)))

    def finished(self, status: str, note: str, **changes: Any) -> Snapshot:
        """This snapshot as the last of its run: with ``status`` and ``note`` appended (the
        note says the outcome to a person, in the result as ``outcome``)."""
        from dataclasses import replace

        return replace(self, status=status, note=f"{self.note}. {note}",
                       results={**self.results, "outcome": note}, **changes)


class WindowSums:
    """Per-run sums of curves over a window of steps or episodes (1-based, inclusive; ``last``
    None: to the end), for parameter studies: a run's mean over the window, run by run, is
    what a study averages and takes its standard error over."""

    def __init__(self, window: tuple[int, int | None]):
        self.first, self.last = window
        self.sums: dict[str, np.ndarray] = {}
        self.count = 0

    def add(self, x: int, values: dict[str, np.ndarray | Sequence[float]]) -> None:
        if x < self.first or (self.last is not None and x > self.last):
            return
        self.count += 1
        for key, v in values.items():
            v = np.asarray(v, dtype=np.float64)
            if key in self.sums:
                self.sums[key] += v
            else:
                self.sums[key] = v.copy()

    def means(self) -> dict[str, np.ndarray]:
        """Each curve's per-run mean over the window (empty if the window saw nothing)."""
        return {k: v / self.count for k, v in self.sums.items()} if self.count else {}
