"""Figure 2.6 at the book's size: 2000 runs x 1000 steps, 26 settings, through the study code,
beside the plain lockstep reference (each setting as one ordinary run, all its runs in
lockstep, a snapshot per step). Prints seconds (wall clock, and this process's CPU time),
the reference's ratio (of wall and of CPU times) and the load average: on a shared, loaded
machine the wall clock measures the share of a core the script got, the CPU times less so.
The target is under 15 s (wall clock, idle machine) for the study.

    python benchmarks/studies.py [runs] [steps]
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's code

from app.runner import Run  # noqa: E402
from app.settings import Settings  # noqa: E402
from app.spec import parse  # noqa: E402
from app.studies import Study, parse_study  # noqa: E402

RUNS = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
STEPS = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
STUDIES = [("epsilon_greedy", "epsilon", "2^-7..2^-2", {}),
           ("gradient_bandit", "alpha", "2^-5..2^2", {}),
           ("ucb", "c", "2^-4..2^2", {}),
           ("epsilon_greedy", "q0", "2^-2..2^2", {"epsilon": 0, "alpha": 0.1})]


def clocks() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def main() -> None:
    s = Settings(max_seconds=1e9)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores", flush=True)
    wall, cpu = clocks()
    n = 0
    for alg, sweep, values, extra in STUDIES:
        spec = parse_study({"env": "bandit", "algorithm": alg, "runs": RUNS, "steps": STEPS,
                            "sweep": sweep, "values": values, "metric": "average_reward",
                            **extra}, s)
        out = Study(spec, s).result()
        n += len(out["values"])
        print(f"{alg:16s} {sweep:8s} " + " ".join(f"{m:.3f}" for m in out["mean"]), flush=True)
    study = clocks()
    study = study[0] - wall, study[1] - cpu
    load = os.getloadavg()[0]
    wall, cpu = clocks()
    for alg, sweep, values, extra in STUDIES:
        for x in parse_study({"env": "bandit", "algorithm": alg, "runs": RUNS, "steps": STEPS,
                              "sweep": sweep, "values": values, "metric": "average_reward",
                              **extra}, s).values:
            for _ in Run(parse({"env": "bandit", "algorithm": alg, "runs": RUNS,
                                "steps": STEPS, sweep: x, **extra}, s), s):
                pass
    plain = clocks()
    plain = plain[0] - wall, plain[1] - cpu
    print(f"{n} settings, {RUNS} runs x {STEPS} steps: study {study[0]:.1f} s (CPU "
          f"{study[1]:.1f} s; target < 15 s), plain lockstep runs {plain[0]:.1f} s (CPU "
          f"{plain[1]:.1f} s), ratio {plain[0] / study[0]:.2f} (of CPU times "
          f"{plain[1] / study[1]:.2f}); load average {load:.2f} "
          f"after the study, {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
