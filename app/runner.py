"""From a RunSpec to rl_core: the problem, the snapshot stream, frames and the result.

Everything here goes through rl_core's library functions (``rl_core.api``), the ones
``rl_core.make`` and ``rl_core.run`` are made of: the environment builds the problem (through the
cache below), the algorithm runs on it and says what its curves, counters and result fields are.
So a script and the API give the same numbers for the same parameters.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Iterator, Mapping
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np

from app.catalog import ALGORITHMS, ENVIRONMENTS
from app.encoder import FrameEncoder, dumps
from app.settings import Settings
from app.spec import RunSpec
from app.titles import run_title
from rl_core import api
from rl_core.core.snapshot import Snapshot


class _Reads(Mapping):
    """A run's values, noting each one read (by name: the build's result depends on those)."""

    def __init__(self, values: Mapping[str, Any]):
        self.values, self.read = values, {}

    def __getitem__(self, name: str) -> Any:
        value = self.values.get(name, _ABSENT)
        self.read[name] = value
        if value is _ABSENT:
            raise KeyError(name)
        return value

    def __iter__(self):
        self.read.update(self.values)  # every value, so all of them
        return iter(self.values)

    def __len__(self) -> int:
        return len(self.values)


_ABSENT = object()


class Problems:
    """Problems built before, shared by the runs that ask for the same one (a class of
    students on one environment with distinct seeds): a build is a pure function of the
    values it reads and of the limits, so it is kept under those, once it is known to be
    immutable (a frozen dataclass, as TabularMDP is, whose arrays are read-only). Bounded:
    the MOST most recently used, none whose arrays take more than LARGEST bytes."""

    MOST = 16
    LARGEST = 8_000_000

    def __init__(self) -> None:
        self._items: OrderedDict[tuple, Any] = OrderedDict()
        self._reads: dict[str, list[tuple[str, ...]]] = {}  # env -> names its builds read
        # id -> [problem, its description, the description's JSON once asked for]
        self._described: dict[int, list] = {}
        self._lock = threading.Lock()

    def build(self, environment: Any, values: Mapping[str, Any], settings: Settings) -> Any:
        problem = self.get(environment, values, settings)
        if problem is not None:
            return problem
        reads = _Reads(values)
        problem = environment.build(reads, settings)
        if self._keepable(problem):
            names = tuple(sorted(reads.read))
            key = (environment.name, settings, names, tuple(reads.read[n] for n in names))
            try:
                hash(key)
            except TypeError:
                return problem
            with self._lock:
                known = self._reads.setdefault(environment.name, [])
                if names not in known:
                    known.append(names)
                self._items[key] = problem
                while len(self._items) > self.MOST:
                    self._items.popitem(last=False)
        return problem

    def get(self, environment: Any, values: Mapping[str, Any], settings: Settings) -> Any:
        """The problem built before from these values, or None."""
        with self._lock:
            for names in self._reads.get(environment.name, ()):
                key = (environment.name, settings, names,
                       tuple(values.get(n, _ABSENT) for n in names))
                problem = self._items.get(key)
                if problem is not None:
                    self._items.move_to_end(key)
                    return problem
        return None

    def describe(self, problem: Any) -> dict:
        """``problem.describe()``, made once for a problem kept here (a class of students on
        one world asks for it at every run; a 10x10 grid's takes a fraction of a
        millisecond, a large world's several). Callers do not change it."""
        with self._lock:
            found = self._described.get(id(problem))
            if found is not None and found[0] is problem:
                return found[1]
        described = problem.describe()
        with self._lock:
            if any(p is problem for p in self._items.values()):  # kept: describe it once
                self._described[id(problem)] = [problem, described, None]
                while len(self._described) > self.MOST:
                    self._described.pop(next(iter(self._described)))
        return described

    def described_json(self, problem: Any) -> str:
        """``dumps(self.describe(problem))``, written once for a problem kept here (most of
        every stream's meta event)."""
        described = self.describe(problem)
        with self._lock:
            found = self._described.get(id(problem))
        if found is None or found[0] is not problem:
            return dumps(described)
        if found[2] is None:
            found[2] = dumps(described)
        return found[2]

    def _keepable(self, problem: Any) -> bool:
        params = getattr(type(problem), "__dataclass_params__", None)
        if params is None or not params.frozen:
            return False
        arrays = [v for v in vars(problem).values() if isinstance(v, np.ndarray)]
        return (all(not a.flags.writeable for a in arrays)
                and sum(a.nbytes for a in arrays) <= self.LARGEST)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self._reads.clear()
            self._described.clear()


problems = Problems()


def build_problem(spec: RunSpec, settings: Settings) -> Any:
    """The problem ``spec``'s environment builds, its rules checked (rl_core.api.build), from
    the shared cache: the one way the app builds a run's problem."""
    return api.build(ENVIRONMENTS[spec.env], spec.values, settings, builder=problems.build)


def known_problem(spec: RunSpec, settings: Settings) -> bool:
    """Whether ``spec``'s problem is in the cache (its run is then cheap to build)."""
    return problems.get(ENVIRONMENTS[spec.env], spec.values, settings) is not None


def curves_of(algorithm: str, problem: Any) -> tuple:
    """The curves a run draws: its algorithm's, then its environment's own (a problem's
    ``curves``, such as a share of episodes it counts itself)."""
    return api.curves(ALGORITHMS[algorithm], problem)


log = logging.getLogger("rl_classroom.runs")


class RunTimeout(RuntimeError):
    """The run used up its computing time, or its frames (settings). Its message is for the
    person who asked (what happened, what to do); the setting it hit goes to the server's
    log, for whoever runs the server."""

    def __init__(self, message: str, setting: str = ""):
        super().__init__(message)
        self.setting = setting
        log.info("a run stopped at its limit %s: %s", setting, message)


class Run:
    """One run: its description, its frames (for streams) and its result (for /result).

    Building it builds the problem and checks the rules that need it (a SpecError names the
    parameter); iterating it runs the algorithm, timed against RLC_MAX_SECONDS.
    """

    def __init__(self, spec: RunSpec, settings: Settings):
        self.spec, self.settings = spec, settings
        self.environment = ENVIRONMENTS[spec.env]
        self.alg = ALGORITHMS[spec.algorithm]
        self.problem = build_problem(spec, settings)
        self.options = SimpleNamespace(**spec.values)
        self.env = problems.describe(self.problem)
        # The algorithm's curves and those its environment adds (an indicator per episode).
        self.curve_list = curves_of(spec.algorithm, self.problem)
        # Blocks where the algorithm makes them (one snapshot for a block of episodes):
        # their curves are collected as lists, a frame made of one of their episodes only
        # when it is sent. The algorithm's rules are checked here.
        self._snapshots = api.snapshots(self.alg, self.problem, self.options, spec["seed"],
                                        settings, blocks=True)
        self.last: Snapshot | None = None
        self._curves = api.Curves(self.curve_list)
        self.started = time.monotonic()

    def title(self) -> str:
        """The run as a person names it, with the environment's parameters that differ."""
        return run_title(self.spec, detail=True)

    def meta(self) -> dict:
        return {"spec": self.spec.normalised(), "query": self.spec.query(), "env": self.env,
                "title": self.title(), "algorithm": self._algorithm_meta()}

    def _algorithm_meta(self) -> dict:
        a = self.alg
        return {"name": a.name, "title": a.title, "book": a.book, "prediction": a.prediction,
                "plans": a.plans, "curves": [c.describe() for c in self.curve_list],
                "counters": dict(a.counters)}

    def meta_json(self) -> str:
        """``dumps(self.meta())``: the environment's description, most of it and the same for
        every run of the problem (its problem's, kept), written once per description."""
        return (f'{{"spec":{dumps(self.spec.normalised())},"query":{dumps(self.spec.query())},'
                f'"env":{problems.described_json(self.problem)},"title":{dumps(self.title())},'
                f'"algorithm":{dumps(self._algorithm_meta())}}}')

    @property
    def curves(self) -> dict[str, list]:
        """Each curve's points so far (and its SE's), in the order the curves are declared."""
        return self._curves.points()

    def __iter__(self) -> Iterator[Snapshot]:
        """The run's snapshots, guarded, with its curves collected from every one, whatever
        frames are kept."""
        collect = self._curves.add
        for snap in self.guarded(self._snapshots):
            self.last = snap
            collect(snap)
            yield snap

    def guarded(self, snapshots: Iterator[Snapshot]) -> Iterator[Snapshot]:
        """Snapshots timed: RLC_MAX_SECONDS bounds the time spent computing them, not the
        time a paced stream or a slow client spends between them. Every computation of this
        run (its replays for explain too) goes through here."""
        budget, spent = self.settings.max_seconds, 0.0
        snapshots = iter(snapshots)
        while True:
            t0 = time.monotonic()
            snap = next(snapshots, None)
            if snap is None:
                return
            spent += time.monotonic() - t0
            yield snap
            if spent > budget:
                raise RunTimeout(
                    f"this run stopped after {budget:g} s of computing, the most the server "
                    "gives one run: ask for a shorter run (fewer episodes, runs, steps or "
                    "sweeps), or ask whoever runs the server for a longer limit",
                    "RLC_MAX_SECONDS")

    def frames(self, after: int = 0) -> Iterator[tuple[int, bytes]]:
        """Frames with ids 1, 2, ...: one snapshot in ``every`` and always the last one, each
        as its id and its JSON (app.encoder).

        Frames up to ``after`` are computed (replay is deterministic) but not returned. At
        most RLC_MAX_FRAMES frames are returned; a frame beyond them raises RunTimeout.
        """
        encoder = FrameEncoder(self.spec["precision"])
        every, limit = self.spec["every"], self.settings.max_frames

        fid = 0
        for fid, snap in enumerate(self._shown(every), 1):
            js = encoder.encode(snap, fid)  # encoded even if not returned: it sends changes
            if fid - after > limit:
                raise RunTimeout(
                    f"this stream stopped at {limit:,} frames, the most the server sends in "
                    "one stream: show one frame in several (a larger 'every') or ask for a "
                    "shorter run", "RLC_MAX_FRAMES")
            if fid > after:
                yield fid, js
        self.frame_count = fid

    def _shown(self, every: int) -> Iterator[Snapshot]:
        """The snapshots that are frames: number ``index`` (from 1) if ``every`` divides it or
        it is the run's last. A block's moments are numbered one by one and made only when
        shown."""
        if every == 1:  # every moment is a frame, each as soon as it is made
            for snap in self:
                if snap.span == 1:
                    yield snap
                else:
                    yield from snap.units()
            return
        pending, index = None, 0
        for snap in self:
            if pending is not None and index % every == 0:  # the last is not the run's last
                yield pending
            for i in range(every - index % every - 1, snap.span - 1, every):
                yield snap.at(i)
            index += snap.span
            pending = snap.at(snap.span - 1)
        if pending is not None:
            yield pending

    def snapshot_index(self, frame: int) -> int:
        """The snapshot (1-based) that frame ``frame`` shows (the last frame: the last one)."""
        return frame * self.spec["every"]

    def counters(self) -> dict:
        return api.counters(self.alg, self.last, self.spec.values)

    def summary(self) -> dict:
        """What the done event says: status, counters and the last value of each curve."""
        out: dict[str, Any] = {"status": self.last.status,
                               "outcome": self.last.results.get("outcome", self.last.status),
                               "frames": getattr(
            self, "frame_count", None), "seconds": round(time.monotonic() - self.started, 3)}
        out.update(self.counters())
        out["final"] = {k: v[-1] for k, v in self.curves.items() if v}
        return out

    def result(self) -> dict:
        """The finished run, full precision (call after iterating the run to its end)."""
        done = api.result(self.alg, self.last, self.curves, self.spec.values)
        out: dict[str, Any] = {"status": done.status, **done.counters,
                               "spec": self.spec.normalised(), "env": self.env,
                               "curves": done.curves}
        for key, table in (("V", done.V), ("Q", done.Q), ("policy", done.policy),
                           ("td_error", done.td_error), ("greedy", done.greedy)):
            if table is not None:
                a = np.asarray(table, dtype=np.float64)
                # A masked action's value is -inf in a learner's Q: JSON says null.
                out[key] = a.tolist() if np.all(np.isfinite(a)) else np.where(
                    np.isfinite(a), a, None).tolist()
        if done.visits is not None:  # counts, as ints
            out["visits"] = np.asarray(done.visits, dtype=np.int64).tolist()
        out.update(done.results)
        return out

    def explain(self, state: int, frame: int) -> dict:
        """The update of ``state`` that frame ``frame`` shows, from rl_core (this run is
        replayed there; it must be fresh)."""
        states = self.env.get("states")
        if self.alg.explain is None or not states:
            return {"message": "This run has no states to explain; read its values beside "
                               "the curves."}
        if not 0 <= state < len(states):
            return {"message": f"there is no state {state}"}
        guarded = replace(self.alg, run=lambda *args: self.guarded(self.alg.run(*args)))
        return self.alg.explain(guarded, self.problem, self.options, self.spec["seed"], state,
                                self.snapshot_index(frame))
