"""What an algorithm shows a learner at one moment: immutable snapshots."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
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
    for those, or even the note's text, would cost more than the episode's learning steps.
    The function's value is kept, so a field is computed at most once and reads the same
    every time.
    """

    def __init__(self, default: Any = None):
        self.default = default  # the value of a field not given

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = f"_{name}"

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        value = obj.__dict__.get(self.slot, self.default)
        if callable(value):
            value = value()
            obj.__dict__[self.slot] = value
        return value


_EMPTY: Mapping = MappingProxyType({})


def _frozen_mapping(m: Mapping | None) -> Mapping:
    return MappingProxyType(dict(m)) if m else _EMPTY  # most snapshots leave most empty


_LAZY = ("note", "v", "q", "pi", "visits", "td_error", "greedy")
_MAPPINGS = ("v_rows", "q_rows", "pi_rows", "visits_rows", "td_error_rows", "metrics")
_OPTIONAL_MAPPINGS = ("terms", "arms")
_PLAIN = ("updated", "step", "status")
# How __init__ keeps each keyword: a frozen mapping, an optional one, a frozen mapping that
# may be given as a function (``results``), or under this key.
_HOW = {**{n: "mapping" for n in _MAPPINGS}, **{n: "optional" for n in _OPTIONAL_MAPPINGS},
        **{n: "_" + n for n in _LAZY}, **{n: n for n in _PLAIN}, "results": "lazy mapping"}


class Snapshot:
    """One moment of an algorithm; immutable once made.

    ``kind`` is what the moment is (``backup`` of one state, ``sweep``, ``improvement``,
    ``step``, ``episode``) and ``iteration`` the sweep, episode or step, from 1. Whole arrays
    (``v``, ``q``, ``pi``) come when the algorithm has them at hand; a step that changes a few
    states gives only those rows (``v_rows``, ``q_rows``, ``pi_rows``: state -> new value or
    row), so a snapshot never copies a whole table to say that one entry changed. ``updated``
    lists the states changed; ``step`` is the time step within the run (model-free, bandits).
    ``metrics`` are the curves' points at this moment (with ``<name>_se`` beside a mean over
    runs); ``terms`` the named numbers of the update just made (target, error, step size,
    ...); ``arms`` what a bandit's arms show. ``status`` (one of STATUSES) is set on the last
    snapshot of a run, and ``results`` adds fields to the run's result. The overlays: a
    model-free learner's ``visits`` (states x actions: how often each action was taken in each
    state so far) and a TD method's ``td_error`` (per state, |delta| of its last update; 0 if
    none yet), whole or as rows (``visits_rows``, ``td_error_rows``); an evaluation's
    ``greedy`` (the greedy policy with respect to its V, ties sharing). ``note``, ``v``, ``q``,
    ``pi``, the overlays' tables and ``results`` may be given as functions, computed when first
    read (see Derived): a DP sweep's roll-out is made only for the frames that are sent.

    A plain class rather than a frozen dataclass: a run makes one per step or episode, and a
    dataclass's __init__ sets and checks every field, which cost more than a TD step. Fields
    not given are read from the class's defaults.
    """

    note = Derived()
    v = Derived()
    q = Derived()
    pi = Derived()
    visits = Derived()
    td_error = Derived()
    greedy = Derived()
    results = Derived(_EMPTY)
    v_rows = q_rows = pi_rows = visits_rows = td_error_rows = metrics = _EMPTY
    terms: Mapping[str, Any] | None = None
    arms: Mapping[str, Any] | None = None
    updated: tuple[int, ...] = ()
    step: int | None = None
    status: str | None = None
    span = 1  # how many of its run's moments it stands for (a block, see block())

    def __init__(self, kind: str, iteration: int, note: str | Any = "", **fields: Any):
        d = self.__dict__
        d["kind"], d["iteration"], d["_note"] = kind, iteration, note
        for name, value in fields.items():
            how = _HOW.get(name)
            if how is None:
                raise TypeError(f"Snapshot has no field {name!r}")
            if how == "mapping":
                d[name] = _frozen_mapping(value)
            elif how == "optional":
                d[name] = None if value is None else _frozen_mapping(value)
            elif how == "lazy mapping":
                d["_" + name] = ((lambda made=value: _frozen_mapping(made())) if callable(value)
                                 else _frozen_mapping(value))
            else:
                d[how] = value  # the field's own name, or the lazy field's slot

    @classmethod
    def episode(cls, iteration: int, note: str | Any, step: int, metrics: dict[str, float],
                tables: Mapping[str, Any]) -> Snapshot:
        """The snapshot of an episode's end (``tables``: v, q, pi, each lazy or not), made
        without __init__'s checks: a run makes one per episode and most are never read.
        ``metrics`` must be a new dict that nothing else holds."""
        out = object.__new__(cls)
        d = out.__dict__
        d["kind"], d["iteration"], d["_note"], d["step"] = "episode", iteration, note, step
        d["metrics"] = MappingProxyType(metrics)
        for name, value in tables.items():
            d[_HOW[name]] = value
        return out

    @classmethod
    def backup(cls, iteration: int, s: int, value: float, v: np.ndarray | None,
               note: str) -> Snapshot:
        """The snapshot of one state's backup (DP at granularity ``state``): ``s``'s new
        ``value`` as its only row of V (and the whole ``v`` where given), made without
        __init__'s checks, as ``episode`` is: a sweep makes one per state."""
        out = object.__new__(cls)
        d = out.__dict__
        d["kind"], d["iteration"], d["_note"] = "backup", iteration, note
        d["v_rows"], d["updated"] = MappingProxyType({s: value}), (s,)
        if v is not None:
            d["_v"] = v
        return out

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"a Snapshot is immutable; use replace() for a changed copy "
                             f"(setting {name!r})")

    __delattr__ = __setattr__

    def __repr__(self) -> str:
        return f"Snapshot({self.kind!r}, {self.iteration!r}, {self.note!r})"

    def replace(self, **changes: Any) -> Snapshot:
        """A copy with ``changes``; lazy fields not changed stay lazy (not computed here)."""
        if self.span != 1:
            raise TypeError("a block's moments are its own: replace them, not the block")
        d = self.__dict__
        fresh = Snapshot(changes.pop("kind", self.kind), changes.pop("iteration", self.iteration),
                         changes.pop("note", d["_note"]), **changes)  # checked as __init__ does
        out = object.__new__(Snapshot)
        out.__dict__.update(d)
        out.__dict__.update(fresh.__dict__)
        return out

    @classmethod
    def block(cls, last: Snapshot, metrics: Mapping[str, Sequence[float]],
              unit: Callable[[int], Snapshot]) -> Snapshot:
        """One snapshot for ``len`` of ``metrics``' lists consecutive moments of a run (a
        block of episodes simulated side by side), so that a consumer that reads only the
        curves and the end (a result, a benchmark of 500,000 episodes) does not pay for a
        Python object per episode. It is ``last`` (the block's last moment: its kind,
        iteration, step, tables, status) but for ``span`` and ``metrics``, which hold each
        curve's points for the whole block, in order; ``at(i)`` is the block's i-th moment as
        the run made one by one would give it (``unit(i)``, called only for those read)."""
        out = object.__new__(cls)
        d = out.__dict__
        d.update(last.__dict__)
        spans = {len(points) for points in metrics.values()}
        if len(spans) != 1:
            raise ValueError(f"a block's curves need as many points each, not {spans}")
        d["span"], d["metrics"] = spans.pop(), MappingProxyType(dict(metrics))
        d["_last"], d["_unit"] = last, unit
        return out

    def at(self, i: int) -> Snapshot:
        """This snapshot's i-th moment (from 0): itself for a plain snapshot."""
        if self.span == 1 and i == 0:
            return self
        if not 0 <= i < self.span:
            raise IndexError(f"a snapshot of {self.span} moments has no moment {i}")
        d = self.__dict__
        return d["_last"] if i == self.span - 1 else d["_unit"](i)

    def units(self) -> Iterator[Snapshot]:
        """Its moments one by one (a plain snapshot's only moment is itself)."""
        return (self.at(i) for i in range(self.span))

    def finished(self, status: str, note: str, **changes: Any) -> Snapshot:
        """This snapshot as the last of its run: with ``status`` and ``note`` appended (the
        note says the outcome to a person, in the result as ``outcome``)."""
        return self.replace(status=status, note=f"{self.note}. {note}",
                            results={**self.results, "outcome": note}, **changes)


def units(snapshots: Iterable[Snapshot]) -> Iterator[Snapshot]:
    """Snapshots one moment each: blocks (``Snapshot.block``) taken apart."""
    for snap in snapshots:
        if snap.span == 1:
            yield snap
        else:
            yield from snap.units()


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
