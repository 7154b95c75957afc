"""Figure 2.6 at the book's size: 2000 runs x 1000 steps, 24 settings, through the study code,
beside the plain lockstep reference (each setting as one ordinary run). Prints seconds and
the ratio; the target is under 15 s for the study.

    python benchmarks/studies.py [runs] [steps]
"""

from __future__ import annotations

import sys
import time

from app.runner import Run
from app.settings import Settings
from app.spec import parse
from app.studies import Study, parse_study

RUNS = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
STEPS = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
STUDIES = [("epsilon_greedy", "epsilon", "2^-7..2^-2", {}),
           ("gradient_bandit", "alpha", "2^-5..2^2", {}),
           ("ucb", "c", "2^-4..2^2", {}),
           ("epsilon_greedy", "q0", "2^-2..2^2", {"epsilon": 0, "alpha": 0.1})]


def main() -> None:
    s = Settings(max_seconds=1e9)
    t0 = time.perf_counter()
    n = 0
    for alg, sweep, values, extra in STUDIES:
        spec = parse_study({"env": "bandit", "algorithm": alg, "runs": RUNS, "steps": STEPS,
                            "sweep": sweep, "values": values, "metric": "average_reward",
                            **extra}, s)
        out = Study(spec, s).result()
        n += len(out["values"])
        print(f"{alg:16s} {sweep:8s} " + " ".join(f"{m:.3f}" for m in out["mean"]), flush=True)
    study = time.perf_counter() - t0
    t0 = time.perf_counter()
    for alg, sweep, values, extra in STUDIES:
        for x in parse_study({"env": "bandit", "algorithm": alg, "runs": RUNS, "steps": STEPS,
                              "sweep": sweep, "values": values, "metric": "average_reward",
                              **extra}, s).values:
            for _ in Run(parse({"env": "bandit", "algorithm": alg, "runs": RUNS,
                                "steps": STEPS, sweep: x, **extra}, s), s):
                pass
    plain = time.perf_counter() - t0
    print(f"{n} settings, {RUNS} runs x {STEPS} steps: study {study:.1f} s (target < 15 s), "
          f"plain lockstep runs {plain:.1f} s, ratio {plain / study:.2f}")


if __name__ == "__main__":
    main()
