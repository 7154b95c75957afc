"""Repetitions of a model-free run (``runs``), each episode's metrics averaged over them, and
the RMS error of an estimate against the exact v_pi."""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Iterator, Mapping
from types import SimpleNamespace

import numpy as np

from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import per_run_window
from rl_core.core.snapshot import Snapshot, WindowSums, units
from rl_core.modelfree.lockstep import SIDE_BY_SIDE, Update, study
from rl_core.modelfree.lockstep import lockstep as engine


def mean_and_se(values: list[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (0 for a single run)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size < 2:
        return float(x.mean()), 0.0
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size))


def repeated(make_run: Callable[[np.random.Generator], Iterator[Snapshot]], runs: int,
             seed: int, window: tuple[int, int | None] | None = None, blocks: bool = False
             ) -> Iterator[Snapshot]:
    """Run 0's snapshots (seed ``seed``), each episode's metrics averaged over ``runs`` runs.

    Run i uses ``numpy.random.default_rng(seed + i)``, so algorithms compared with one seed
    face the same sequence of generators. The other runs advance one episode each time run 0
    finishes one; only run 0 is shown step by step. With ``window`` (first, last episode,
    1-based inclusive; last None: the end), the last snapshot's ``results["per_run"]`` has
    each curve's mean over the window, run by run (what a parameter study averages).
    A run's blocks (Snapshot.block) are kept as they are with ``blocks`` and a single run
    (nothing to average), else taken apart.
    """
    sums = WindowSums(window) if window else None
    main = make_run(np.random.default_rng(seed))
    if runs == 1 and sums is None:
        yield from (main if blocks else units(main))  # nothing to average
        return
    main = units(main)
    others = [episode_metrics(make_run(np.random.default_rng(seed + i)))
              for i in range(1, runs)]
    for snap in main:
        if snap.kind != "episode":
            yield snap
            continue
        episodes = [snap.metrics] + [next(run) for run in others]
        if sums is not None:
            sums.add(snap.iteration, {k: [e[k] for e in episodes] for k in snap.metrics})
            if snap.status is not None:
                snap = snap.replace(results={**snap.results, "per_run": sums.means()})
        if runs == 1:
            yield snap
            continue
        metrics = {}
        for key in snap.metrics:
            metrics[key], metrics[f"{key}_se"] = mean_and_se([e[key] for e in episodes])
        yield snap.replace(metrics=metrics)


def episode_metrics(snapshots: Iterator[Snapshot]) -> Iterator[Mapping[str, float]]:
    """Each episode's metrics of a run that is averaged, not shown: a block's (Snapshot.block)
    read off its curves' points, with no snapshot made per episode."""
    for snap in snapshots:
        if snap.kind != "episode":
            continue
        if snap.span == 1:
            yield snap.metrics
            continue
        points = snap.metrics
        for i in range(snap.span):
            yield {k: x[i] for k, x in points.items()}


LOCKSTEP_RUNS = 100  # from this many runs the numpy lockstep engine is faster (cliff: 50 runs,
# 1.0 s in lockstep against 0.5 s one by one; the maximization bias, 1000 runs: 1.7 s against 34 s)
# From this many runs the compiled kernel: from one, since run i of the kernel is run i of
# the box number for number, and its frames the box's byte for byte (tests/rl_core/
# test_lockstep.py; a class of 300 paced students: 13 ms of a student's CPU was the box).
COMPILED_RUNS = 1


def lockstep_from(update: Update) -> int:
    """How many runs (all values' runs, in a study) go to the lockstep engine: from 1 where
    the compiled kernel makes them (lockstep.COMPILED), else from LOCKSTEP_RUNS."""
    from rl_core.modelfree import lockstep as ls

    fast = ls.compiled_ready() and update.target is not None
    return COMPILED_RUNS if fast else LOCKSTEP_RUNS


def repeat(algorithm: Callable[..., Iterator[Snapshot]], blocks: bool = False,
           lockstep: Update | None = None, many: Callable[..., Iterator[Snapshot]] | None = None
           ) -> Callable:
    """The registry's ``run`` for a model-free method: ``p.runs`` runs from ``seed`` (its
    ``run_blocks`` with ``blocks``). With ``lockstep`` (the method's update for the lockstep
    engine), ``LOCKSTEP_RUNS`` runs or more shown episode by episode are advanced together
    (lockstep.py): the same numbers, one numpy operation per step across the runs, or from 1
    run the compiled kernel's run by run (``lockstep_from``; its frames are the box's).
    Fewer go one by one: a numpy step costs about as much as 30 to 50 steps of a box. A
    parameter study of alpha or epsilon (``p.per_value``, with a window) runs all its values side by
    side in lockstep (lockstep.study) and its last results hold ``per_value``. ``many``
    (mdp, p, seed, window): a method's own lockstep engine for ``LOCKSTEP_RUNS`` runs or
    more shown episode by episode (lockstep.td_prediction)."""
    def run(mdp: TabularMDP, p: SimpleNamespace, seed: int) -> Iterator[Snapshot]:
        window, sweep = per_run_window(p), getattr(p, "per_value", None)
        if lockstep is not None and p.granularity == "episode":
            least = lockstep_from(lockstep)
            if (window and sweep is not None and sweep[0] in SIDE_BY_SIDE
                    and p.runs * len(sweep[1]) >= least):
                yield from study(mdp, p, seed, lockstep, window, sweep[0], list(sweep[1]))
                return
            if p.runs >= least:
                yield from engine(mdp, p, seed, lockstep, window)
                return
        if many is not None and p.granularity == "episode" and p.runs >= LOCKSTEP_RUNS:
            yield from many(mdp, p, seed, window)
            return
        yield from repeated(lambda gen: algorithm(mdp, p, gen), p.runs, seed,
                            per_run_window(p), blocks)
    return run


def rms_error(v: list[float] | np.ndarray, exact: np.ndarray | None, live: np.ndarray
              ) -> dict[str, float]:
    """{"rms_error": ...} over the non-terminal states, or nothing without exact values."""
    if exact is None:
        return {}
    getter, target, root_n = _live_values(exact, live)
    # math.dist and itemgetter run in C: this is called once per episode of every run
    return {"rms_error": math.dist(getter(v), target) / root_n}


_LIVE: dict = {}  # (exact's bytes, live's bytes) -> (getter, exact's live values, root n)


def _live_values(exact: np.ndarray, live: np.ndarray) -> tuple:
    """(a getter of V's live entries, exact's live entries, sqrt of their number), built once
    per problem: keyed by the arrays' contents, so the runs of a comparison, each with arrays
    of its own and advanced episode by episode in turn, share one entry."""
    key = (exact.tobytes(), live.tobytes())
    hit = _LIVE.get(key)
    if hit is None:
        idx = [int(i) for i in live] or [0]
        getter = operator.itemgetter(*idx) if len(idx) > 1 else (lambda v, i=idx[0]: (v[i],))
        hit = _LIVE[key] = (getter, tuple(float(exact[i]) for i in idx), math.sqrt(len(idx)))
        while len(_LIVE) > 16:
            _LIVE.pop(next(iter(_LIVE)))
    return hit
