"""Every lesson link on the front page, cold (no recordings), as its page computes it: a lab
link's run, a compare link's runs one after another, a study link's studies (all their values)
one after another, each through the app's own code (``app.runner.Run(...).frames()``,
``app.studies.Study(...).frames()``), in this one process.

For each link: seconds to its first frame (the slowest of its runs' first frames, each timed
from the start of that run, its build included) and its total compute time; beside each, the
load average when it finished and its ratio to a plain reference loop (a fixed numpy and
Python loop) timed just before it in the same run, so a slow phase of the machine shows as a
slow reference, not as a slow lesson. The target (issue 22): every link under 5 s total and
under 0.5 s to its first frame on this 2-core machine. The compiled kernel of runs in
lockstep is loaded first, as a server loads it at its start (its seconds are printed).

    python benchmarks/lessons.py [substring of a lesson id or label ...]
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from urllib.parse import parse_qsl

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's code
os.environ["RLC_CACHE_MB"] = "0"

import numpy as np  # noqa: E402

from app import encoder  # noqa: E402
from app.lessons import LESSONS  # noqa: E402
from app.queries import compare_specs, study_queries  # noqa: E402
from app.runner import Run, problems  # noqa: E402
from app.settings import Settings  # noqa: E402
from app.spec import parse  # noqa: E402
from app.studies import Study, parse_study  # noqa: E402
from rl_core.modelfree import lockstep  # noqa: E402

TOTAL, FIRST = 5.0, 0.5


class Multi:
    """A query's values by name, as the pages' multi-dict gives them."""

    def __init__(self, pairs):
        self.items: dict[str, list[str]] = {}
        for k, v in pairs:
            self.items.setdefault(k, []).append(str(v).lower() if isinstance(v, bool)
                                                else str(v))

    def keys(self):
        return self.items.keys()

    def getlist(self, key):
        return self.items[key]


def reference() -> float:
    """Seconds of a fixed plain loop (about 0.05 s on an idle core): numpy calls on small
    arrays and Python arithmetic, as a run's step loop mixes them."""
    rng = np.random.default_rng(0)
    q = np.zeros((48, 4))
    t0 = time.perf_counter()
    total = 0.0
    for i in range(20000):
        a = int(np.argmax(q[i % 48]))
        q[i % 48, a] += 0.1 * (rng.random() - q[i % 48, a])
        total += a * 0.5
    return time.perf_counter() - t0


def timed(streams) -> tuple[float, float]:
    """(first frame, total) over ``streams``: callables each returning an iterator of frames,
    run one after another."""
    first, start = 0.0, time.perf_counter()
    for make in streams:
        t0 = time.perf_counter()
        frames = iter(make())
        next(frames, None)
        first = max(first, time.perf_counter() - t0)
        for _ in frames:
            pass
    return first, time.perf_counter() - start


def streams_of(link, s):
    """The link's streams: callables each giving one run's (or study's) frames."""
    multi = Multi(link.query)
    if link.page == "lab":
        spec = parse({k: v[0] for k, v in multi.items.items()}, s)
        return [lambda: Run(spec, s).frames()]
    if link.page == "compare":
        return [lambda spec=spec: Run(spec, s).frames() for spec in compare_specs(multi, s)]
    return [lambda q=q: Study(parse_study(dict(parse_qsl(q["query"])), s), s).frames()
            for q in study_queries(multi, s)]


def main() -> None:
    s = Settings(max_seconds=1e9, max_frames=10**9)
    wanted = sys.argv[1:]
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
          f"target: total < {TOTAL:g} s, first frame < {FIRST:g} s", flush=True)
    print(f"compiled kernel loaded in {lockstep.warm():.2f} s (as a server does at its start)",
          flush=True)
    if encoder.digits is not None:
        encoder.digits.warm()  # and the frames' digits writer
    print(f"{'lesson link':62s} {'first s':>8s} {'total s':>8s} {'ref ms':>7s} "
          f"{'total/ref':>9s} {'load':>5s}  ")
    missed = []
    for lesson in LESSONS:
        for link in lesson.links:
            name = f"{lesson.book}: {link.label} ({link.page})"
            if wanted and not any(w in lesson.id or w in link.label for w in wanted):
                continue
            problems.clear()  # cold: no problem built before
            ref = min(reference() for _ in range(3))
            streams = streams_of(link, s)
            first, total = timed(streams)
            ok = total < TOTAL and first < FIRST
            if not ok:
                missed.append(name)
            print(f"{name[:62]:62s} {first:8.2f} {total:8.2f} {ref * 1e3:7.1f} "
                  f"{total / ref:9.0f} {os.getloadavg()[0]:5.2f}  {'' if ok else 'MISS'}",
                  flush=True)
    print(f"{len(missed)} link(s) miss the target" + (": " + "; ".join(missed) if missed
                                                       else ""))


if __name__ == "__main__":
    main()
