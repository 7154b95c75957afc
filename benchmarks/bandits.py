"""The Figure 2.2 experiment (2000 runs x 1000 steps; greedy, epsilon 0.01, epsilon 0.1).

Run: python benchmarks/bandits.py
rl_core advances all runs of all agents in lockstep; the baseline is a per-run Python loop in
the style of the book's code (timed on 100 runs and extrapolated to 2000).
"""

from __future__ import annotations

import time

import numpy as np

from rl_core.algorithms.epsilon_greedy import EpsilonGreedy
from rl_core.bandits import Testbed, experiment
from rl_core.core.protocol import algorithms, options

RUNS, STEPS, EPSILONS = 2000, 1000, (0.0, 0.01, 0.1)


def per_run_loop(runs: int, seed: int = 0) -> float:
    """One bandit, one agent at a time, one step at a time."""
    rng = np.random.default_rng(seed)
    total = 0.0
    for epsilon in EPSILONS:
        for _ in range(runs):
            q_star = rng.normal(size=10)
            q, n = np.zeros(10), np.zeros(10)
            for _ in range(STEPS):
                if rng.random() < epsilon:
                    a = int(rng.integers(10))
                else:
                    a = int(rng.choice(np.flatnonzero(q == q.max())))
                r = q_star[a] + rng.normal()
                n[a] += 1
                q[a] += (r - q[a]) / n[a]
                total += r
    return total


def main() -> None:
    params = algorithms()["epsilon_greedy"].params
    agents = [lambda runs, k, gen, e=e: EpsilonGreedy(options(params, epsilon=e), runs, k, gen)
              for e in EPSILONS]
    times = []
    for _ in range(3):
        t = time.perf_counter()
        snaps = list(experiment(Testbed(steps=STEPS), agents, RUNS, seed=0))
        times.append(time.perf_counter() - t)
    ours = min(times)
    sample = 100
    t = time.perf_counter()
    per_run_loop(sample)
    loop = (time.perf_counter() - t) * RUNS / sample
    print(f"Figure 2.2: {RUNS} runs x {STEPS} steps x {len(agents)} agents, a snapshot per step")
    print(f"  lockstep numpy (best of 3): {ours:6.3f} s")
    print(f"  per-run loop (extrapolated from {sample} runs): {loop:7.1f} s")
    print(f"  ratio: {loop / ours:.0f}x")
    for a in snaps[-1].agents:  # each step's averages over runs, per agent
        print(f"  {a['label']:>8}: average reward at step {STEPS} {a['average_reward']:.3f}, "
              f"optimal action {100 * a['optimal_action']:.1f}%")


if __name__ == "__main__":
    main()
