"""Jack's car rental (S&B Example 4.2): policy iteration to a stable policy, rl_core against a
plain loop.

Run: python -m benchmarks.car_rental   (from the repository root)
Prints the model build (Poisson transitions, once per process), the backup's setup, policy
iteration to a stable policy, and one evaluation sweep both ways with their ratio. The plain
loop is the book's pseudocode over the same (S, A, S) arrays, one state and next state at a
time; a whole plain policy iteration would take minutes, so it is timed per sweep and scaled
by the number of sweeps policy iteration made.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's code

import numpy as np  # noqa: E402

from rl_core import dp  # noqa: E402
from rl_core.core.protocol import ALGORITHMS, load, options  # noqa: E402
from rl_core.envs.car_rental import car_rental  # noqa: E402

GAMMA = 0.9


def plain_sweep(prob: list, reward: list, pi: list[int], v: list[float]) -> list[float]:
    """One sweep of iterative policy evaluation, the way the book's box reads."""
    new = list(v)
    for s in range(len(v)):
        a = pi[s]
        total = 0.0
        for s_next, p in enumerate(prob[s][a]):
            total += p * (reward[s][a][s_next] + GAMMA * v[s_next])
        new[s] = total
    return new


def main() -> None:
    load()
    t = time.perf_counter()
    mdp = car_rental()
    build = time.perf_counter() - t
    t = time.perf_counter()
    dp.backup_for(mdp, GAMMA)
    setup = time.perf_counter() - t
    alg = ALGORITHMS["policy_iteration"]
    t = time.perf_counter()
    snaps = list(alg.run(mdp, options(alg.params, gamma=GAMMA), 0))
    run = time.perf_counter() - t
    sweeps = snaps[-1].iteration
    improvements = sum(s.kind == "improvement" for s in snaps)
    print(f"build the model (441 states, 11 actions, 441 outcomes): {build:.2f} s")
    print(f"backup setup (distinct rows): {setup:.2f} s")
    print(f"policy iteration: {run:.3f} s, {sweeps} sweeps, {improvements} improvements, "
          f"{snaps[-1].status}; with the setup {run + setup:.2f} s (target < 2 s)")
    # one evaluation sweep both ways
    pi = np.argmax(snaps[-1].pi, axis=1)
    prob, reward = mdp.prob.tolist(), mdp.reward.tolist()
    v = snaps[-1].v.tolist()
    t = time.perf_counter()
    plain = plain_sweep(prob, reward, pi.tolist(), v)
    plain_t = time.perf_counter() - t
    one_hot = np.eye(mdp.n_actions)[pi]
    p = options(alg.params, gamma=GAMMA)
    varr = np.array(v)
    reps = 50
    t = time.perf_counter()
    for _ in range(reps):
        fast = np.einsum("sa,sa->s", one_hot, dp.backup_for(mdp, GAMMA).q(varr))
    fast_t = (time.perf_counter() - t) / reps
    assert np.allclose(fast, plain), "the two sweeps disagree"
    assert p.gamma == GAMMA
    print(f"one evaluation sweep: plain loop {plain_t * 1e3:.0f} ms, rl_core "
          f"{fast_t * 1e3:.2f} ms: {plain_t / fast_t:.0f}x; a plain policy iteration of "
          f"{sweeps} sweeps would take about {plain_t * sweeps:.0f} s "
          f"({plain_t * sweeps / run:.0f}x)")


if __name__ == "__main__":
    main()
