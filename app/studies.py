"""Parameter studies: one algorithm at several values of one parameter, each run reduced to
one number (S&B Figures 2.6 and 6.3).

A study's query is a run's query plus ``sweep`` (the parameter), ``values`` (a comma list;
``2^-7..2^-2`` is every integer power of two between), ``metric`` (a curve of the run) and
``window`` (``first:last``, 1-based and inclusive, over the curve's steps or episodes; default
the whole run). For each value the run is made with that value, and the algorithm is asked
(``per_run_window``) for each run's mean of the curve over the window; the study's point is
their mean over runs, with its standard error over runs. Nothing here names an environment or
an algorithm: it goes through the protocol and RunSpec like every run.

All values at once: the first value's run is also given ``per_value`` = (parameter, values).
An algorithm that can run every value side by side in one experiment (as exactly as each
value alone, with the same seed) does so and returns ``per_value`` in its last results, one
``per_run`` per value; one that cannot ignores it, and each value then runs on its own.
"""

from __future__ import annotations

import math
import re
import threading
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from app.compute import ClientGone, StoppableRun
from app.settings import Settings
from app.spec import NUMBER, RunSpec, SpecError, parse

KEYS = ("sweep", "values", "metric", "window")
# ASCII digits only (as a run's numbers and Last-Event-ID): \d would take other scripts' digits,
# and an exponent is bounded before int() sees it (int() refuses over 4,300 digits).
POWERS = re.compile(r"\s*2\^(-?[0-9]{1,4})\s*\.\.\s*2\^(-?[0-9]{1,4})\s*")
POWER = re.compile(r"\s*2\^(-?[0-9]{1,4})\s*")


def parse_values(text: Any) -> list[float]:
    """``0.1,0.2`` or ``2^-7..2^-2`` (every integer power between, inclusive) or both, mixed."""
    if text is None or str(text).strip() == "":
        raise SpecError("values", "values is required: a comma list such as 0.1,0.2 or "
                        "2^-7..2^-2")
    out: list[float] = []
    for part in str(text).split(","):
        if m := POWERS.fullmatch(part):
            lo, hi = int(m[1]), int(m[2])
            if hi < lo or hi - lo > 64 or max(abs(lo), abs(hi)) > 64:
                raise SpecError("values", f"{part.strip()}: the powers must rise, at most 64 "
                                "of them, between 2^-64 and 2^64, e.g. 2^-7..2^-2", part)
            out += [2.0 ** e for e in range(lo, hi + 1)]
        elif m := POWER.fullmatch(part):
            if abs(int(m[1])) > 64:
                raise SpecError("values", f"{part.strip()}: a power of two between 2^-64 and "
                                "2^64, such as 2^-3", part)
            out.append(2.0 ** int(m[1]))
        elif part.strip().startswith("2^"):
            raise SpecError("values", f"{part.strip()[:40]}: a power of two between 2^-64 and "
                            "2^64, such as 2^-3, or a range such as 2^-7..2^-2", part[:40])
        else:
            if not NUMBER.fullmatch(part.strip()):
                raise SpecError("values", f"values must be numbers (ASCII digits) or powers "
                                f"of two such as 2^-3; got {part.strip()[:40]!r}", part[:40])
            x = float(part)
            if not math.isfinite(x):
                raise SpecError("values", f"values must be finite numbers; got "
                                f"{part.strip()[:40]!r}", part[:40])
            out.append(x)
    return out


def parse_window(text: Any) -> tuple[int, int | None]:
    if text is None or str(text).strip() == "":
        return 1, None
    m = re.fullmatch(r"\s*([0-9]{1,9})\s*:\s*([0-9]{1,9})?\s*", str(text))
    if not m or int(m[1]) < 1 or (m[2] and int(m[2]) < int(m[1])):
        raise SpecError("window", "window must be first:last (1-based, inclusive, first <= "
                        f"last), e.g. 1:100; got {str(text)[:40]!r}", str(text)[:40])
    return int(m[1]), (int(m[2]) if m[2] else None)


def _value_text(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(x)


def length_of(spec: RunSpec, run: StoppableRun | None = None) -> int:
    """How many steps, episodes or sweeps the run is asked for (its first counter that is a
    parameter; 1 if none is)."""
    from app.catalog import ALGORITHMS

    for name in ALGORITHMS[spec.algorithm].counters:
        if isinstance(spec.get(name), int):
            return spec[name]
    return 1


def runs_of(spec: RunSpec) -> int:
    """How many independent runs the run averages over (1 if the algorithm has no ``runs``)."""
    from app.catalog import ALGORITHMS

    alg = ALGORITHMS[spec.algorithm]
    return spec[alg.runs.name] if alg.runs is not None else 1


@dataclass(frozen=True)
class StudySpec:
    """A validated study: one RunSpec per value, the metric and the window."""

    sweep: str
    values: tuple[float, ...]
    metric: str
    window: tuple[int, int | None]
    specs: tuple[RunSpec, ...]

    @property
    def runs(self) -> int:
        return runs_of(self.specs[0])

    def query(self) -> str:
        from urllib.parse import urlencode

        first, last = self.window
        values = ",".join(_value_text(v) for v in self.values)
        study = {"sweep": self.sweep, "values": values, "metric": self.metric,
                 **({"window": f"{first}:{last or ''}"} if (first, last) != (1, None) else {})}
        base = {k: v for k, v in self.specs[0].differing().items() if k != self.sweep}
        from app.spec import encode

        return encode(base) + "&" + urlencode(study)


def _check_numeric(sweep: str, base: Mapping[str, Any]) -> None:
    """A sweep goes over numbers: refuse a parameter that is not one (a boolean, a choice),
    before its values are read as that parameter's. An unknown env or algorithm is left to
    ``parse`` to name."""
    from app.catalog import ENV, ENVIRONMENTS, fits, run_params

    env = str(base.get("env") or "").strip() or ENV.default
    if env not in ENVIRONMENTS:
        return
    algorithm = str(base.get("algorithm") or "").strip() or fits(env)[0]
    if algorithm not in fits(env):
        return
    param = next((p for p in run_params(env, algorithm) if p.name == sweep), None)
    if param is None:
        raise SpecError("sweep", f"{sweep} is not a parameter of {algorithm} on {env}; sweep "
                        "one of its numeric parameters", sweep)
    if param.kind not in ("int", "float"):
        raise SpecError("sweep", f"sweep must be a numeric parameter; {sweep} is "
                        f"{param.allowed()}: compare its settings side by side on /compare "
                        "instead", sweep)


def parse_study(raw: Mapping[str, Any], settings: Settings) -> StudySpec:
    """Validate a study's raw parameters (one value per name) into a StudySpec."""
    sweep = raw.get("sweep")
    if not sweep or not str(sweep).strip():
        raise SpecError("sweep", "sweep is required: the name of the run's numeric "
                        "parameter to vary (its parameters are listed on /reference)")
    sweep = str(sweep).strip()
    if sweep in KEYS or sweep in ("env", "algorithm", "seed"):
        raise SpecError("sweep", f"sweep must be a numeric parameter of the run; got {sweep!r}",
                        sweep)
    values = parse_values(raw.get("values"))
    if len(values) > settings.max_study_values:
        raise SpecError("values", f"{len(values)} values is over this server's limit of "
                        f"{settings.max_study_values} (RLC_MAX_STUDY_VALUES): use fewer values, "
                        "or a coarser range", len(values))
    window = parse_window(raw.get("window"))
    base = {k: v for k, v in raw.items() if k not in KEYS}
    _check_numeric(sweep, base)
    specs = []
    for x in values:
        specs.append(parse({**base, sweep: _value_text(x)}, settings))
    from app.runner import build_problem, curves_of

    first = specs[0]
    problem = build_problem(first, settings)
    curves = [c.name for c in curves_of(first.algorithm, problem)]
    metric = str(raw.get("metric") or "").strip()
    if metric not in curves:
        raise SpecError("metric", f"metric must be a curve of the run: one of "
                        f"{', '.join(curves)}; got {metric!r}", metric)
    length = length_of(first)
    if window[0] > length or (window[1] is not None and window[1] > length):
        raise SpecError("window", f"window {window[0]}:{window[1] or ''} reaches past the "
                        f"run's {length}", f"{window[0]}:{window[1] or ''}")
    # Every value's own runs x length: a swept runs or steps makes each value's work its own.
    work = sum(runs_of(spec) * length_of(spec) for spec in specs)
    if work > settings.max_study_work:
        raise SpecError("values", f"the study asks for {work:,} steps (or episodes) in all, "
                        "runs x length summed over its values, over this server's limit of "
                        f"{settings.max_study_work:,} (RLC_MAX_STUDY_WORK): use fewer values, "
                        "runs or steps", len(values))
    return StudySpec(sweep, tuple(values), metric, window, tuple(specs))


def window_mean(values: np.ndarray) -> tuple[float, float]:
    """Mean over runs of their window means, and its standard error over runs."""
    x = np.asarray(values, dtype=np.float64)
    if x.size < 2:
        return float(x.mean()), 0.0
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size))


class Study:
    """A study being computed: its points, one per value, in order (``points``); ``stop``
    (set from any thread) ends it at its current run's next snapshot."""

    def __init__(self, spec: StudySpec, settings: Settings):
        self.spec, self.settings = spec, settings
        self.stop = threading.Event()
        self.mean: list[float] = []
        self.se: list[float] = []
        self.status = "running"

    def meta(self) -> dict:
        s = self.spec
        first = s.specs[0]
        from app.runner import build_problem, curves_of

        problem = build_problem(first, self.settings)
        curve = next(c for c in curves_of(first.algorithm, problem) if c.name == s.metric)
        from app.titles import symbol

        return {"sweep": s.sweep, "sweep_symbol": symbol(first, s.sweep), "values": list(s.values),
                "metric": s.metric, "metric_label": curve.label,
                "unit": curve.x,  # "average reward", "step"
                "window": self.window(), "runs": s.runs, "query": s.query(),
                "spec": {k: v for k, v in first.normalised().items() if k != s.sweep}}

    def window(self) -> list[int]:
        first, last = self.spec.window
        return [first, last or length_of(self.spec.specs[0])]

    def _run(self, spec: RunSpec, values: int = 1, **options: Any) -> StoppableRun:
        """The run of ``spec`` (not started), asked for per-run window means (and
        ``options``); its computing time may be that of ``values`` runs."""
        settings = self.settings
        if values > 1:
            settings = replace(settings, max_seconds=settings.max_seconds * values)
        first, last = self.spec.window
        run = StoppableRun(replace(spec, values={
            **spec.values, "per_run_window": f"{first}:{last or ''}"}), settings)
        run.stop = self.stop
        for key, value in options.items():
            setattr(run.options, key, value)
        return run

    def _finished(self, spec: RunSpec) -> StoppableRun:
        """The run of ``spec`` to its end."""
        run = self._run(spec)
        for _ in run:
            pass
        return run

    def _point(self, run: StoppableRun, per_run: Mapping | None) -> tuple[float, float]:
        """A value's run reduced: the mean over runs of each run's window mean, and its SE."""
        per_run = (per_run or {}).get(self.spec.metric)
        if per_run is not None and len(per_run):
            return window_mean(per_run)
        first, last = self.spec.window
        curve = run.curves.get(self.spec.metric, [])[first - 1:last]
        if not curve:
            raise SpecError("metric", f"the run made no {self.spec.metric} in the window",
                            self.spec.metric)
        return float(np.mean(curve)), 0.0  # one run: no spread to take

    def points(self) -> Iterator[tuple[float, float]]:
        """Each value's (mean, SE) in order, each yielded as it finishes: all from one run
        if the algorithm runs them side by side (its snapshots' ``per_value`` lists those
        finished so far), else one run per value."""
        s = self.spec
        values = [spec[s.sweep] for spec in s.specs]
        run = self._run(s.specs[0], len(values), per_value=(s.sweep, values))
        done = 0
        for snap in run:
            per_value = snap.results.get("per_value") or ()
            for per_run in per_value[done:len(values)]:
                yield self._point(run, per_run)
            done = max(done, min(len(per_value), len(values)))
        if done == len(values):
            return
        if done == 0:
            yield self._point(run, run.last.results.get("per_run"))  # the first value only
            done = 1
        for spec in s.specs[done:]:
            if self.stop.is_set():
                raise ClientGone
            run = self._finished(spec)
            yield self._point(run, run.last.results.get("per_run"))

    def frames(self) -> Iterator[dict]:
        """One frame per value as it finishes: its index, value, mean and SE."""
        if self.stop.is_set():
            raise ClientGone
        for i, (x, (mean, se)) in enumerate(zip(self.spec.values, self.points(), strict=True)):
            self.mean.append(mean)
            self.se.append(se)
            yield {"id": i + 1, "index": i, "value": x, "mean": mean, "se": se}
        self.status = "complete"

    def result(self) -> dict:
        for _ in self.frames():
            pass
        return self.summary()

    def summary(self) -> dict:
        s = self.spec
        return {"sweep": s.sweep, "values": list(s.values), "metric": s.metric,
                "window": self.window(), "mean": self.mean, "se": self.se, "runs": s.runs,
                "status": self.status, "query": s.query()}
