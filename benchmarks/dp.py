"""Value iteration speed: rl_core's vectorised sweep against a textbook loop and scipy CSR.

Run: python benchmarks/dp.py   (prints per grid size the time per sweep, totals and ratios)
The CSR comparison needs scipy (pip install scipy); without it that column is skipped.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's code

import numpy as np  # noqa: E402

from rl_core import dp  # noqa: E402
from rl_core.algorithms.value_iteration import value_iteration  # noqa: E402
from rl_core.core.protocol import options  # noqa: E402
from rl_core.envs.gridworld import GridWorldEnv  # noqa: E402

GAMMA, TOL = 0.99, 1e-8


def random_wall_map(n: int, seed: int = 0) -> list[str]:
    rng = np.random.default_rng(seed)
    cells = np.where(rng.random((n, n)) < 0.2, "#", ".")
    cells[0, 0], cells[-1, -1] = "S", "G"
    return ["".join(row) for row in cells]


def textbook_sweep(P: dict, v: list[float], n_actions: int) -> list[float]:
    """One synchronous sweep the way the book's pseudocode reads, over Gymnasium's P."""
    new = list(v)
    for s in range(len(v)):
        best = -float("inf")
        for a in range(n_actions):
            total = 0.0
            for p, s_next, r, terminated in P[s][a]:
                total += p * (r + (0.0 if terminated else GAMMA * v[s_next]))
            best = max(best, total)
        new[s] = best
    return new


def csr_operator(mdp):
    """One value-iteration sweep as a sparse matrix-vector product, or None without scipy."""
    try:
        from scipy import sparse
    except ImportError:
        return None

    n, a, k = mdp.next_state.shape
    w = (mdp.prob * GAMMA * ~mdp.terminated).ravel()
    rows = np.repeat(np.arange(n * a), k)
    m = sparse.csr_matrix((w, (rows, mdp.next_state.ravel())), shape=(n * a, n))
    m.sum_duplicates()
    r = mdp.expected_reward.ravel()
    return lambda v: (r + m @ v).reshape(n, a).max(axis=1)


def per_sweep(fn, v, repeats: int) -> float:
    t = time.perf_counter()
    for _ in range(repeats):
        v = fn(v)
    return (time.perf_counter() - t) / repeats


def main() -> None:
    print(f"value iteration, gamma {GAMMA}, tol {TOL:g}; random walls (20%), one goal")
    for n in (10, 100, 300):
        env = GridWorldEnv(map=random_wall_map(n), max_cells=n * n, step_reward=-1.0)
        mdp = env.to_mdp()
        backup = dp.Backup(mdp, GAMMA)

        def ours(v, backup=backup):
            return backup.best(backup.q(v))  # the sweep value_iteration makes

        v0 = np.zeros(mdp.n_states)
        repeats = max(50, 2_000_000 // mdp.n_states)
        t_ours = per_sweep(ours, v0, repeats)
        t = time.perf_counter()
        # Keep only the last snapshot, as the app does: holding all of a 300x300 run's
        # snapshots (V and pi per sweep) would measure gigabytes of page faults instead.
        p = options(dp.PARAMS + (dp.TIES,), gamma=GAMMA, theta=TOL, max_sweeps=100_000)
        (last,) = deque(value_iteration(mdp, p, np.random.default_rng(0)), maxlen=1)
        total = time.perf_counter() - t
        csr = csr_operator(mdp)
        if csr is None:
            csr_note = "scipy CSR not measured (pip install scipy)"
        else:
            t_csr = per_sweep(csr, v0, repeats)
            csr_note = f"scipy CSR {t_csr * 1e3:.3f} ms = {t_csr / t_ours:.2f}x"
        loop_repeats = 3 if n >= 100 else 50
        t_loop = per_sweep(lambda v, P=env.P: textbook_sweep(P, v, 4), [0.0] * mdp.n_states,
                           loop_repeats)
        sweeps = last.iteration
        model_bytes = sum(a.nbytes for a in (mdp.next_state, mdp.prob, mdp.reward,
                                             mdp.terminated, mdp.expected_reward))
        print(f"{n:>3}x{n:<3} S={mdp.n_states:>6} K={mdp.n_outcomes}: "
              f"sweep {t_ours * 1e3:.3f} ms | loop {t_loop * 1e3:.2f} ms/sweep = "
              f"{t_loop / t_ours:.1f}x | {csr_note}")
        print(f"        full run {total:.3f} s over {sweeps} sweeps ({last.status}) = "
              f"{total / sweeps * 1e3:.2f} ms/sweep with snapshots | model "
              f"{model_bytes / mdp.n_states:.0f} B/state")


if __name__ == "__main__":
    main()
