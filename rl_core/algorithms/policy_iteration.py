"""Policy iteration (S&B section 4.3)."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register, rng
from rl_core.core.snapshot import Snapshot, readonly
from rl_core.dp.explain import explain_dp


def improvement(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator, v: np.ndarray,
                pi: np.ndarray, n: int) -> tuple[Snapshot, np.ndarray, bool]:
    """Policy improvement (S&B eq. 4.9): pi'(s) = argmax_a q_pi(s, a), keeping a choice that
    is still among the best, so that equally good policies do not alternate forever."""
    q = dp.backup_for(mdp, p.gamma).q(v)
    stable = dp.is_greedy(mdp, pi, q)
    new_pi = dp.greedy(mdp, q, ties=p.ties, rng=gen, keep=pi if p.ties == "random" else None)
    changed = np.flatnonzero(np.any(np.abs(new_pi - pi) > 1e-12, axis=1))
    note = (f"Improvement after sweep {n}: policy stable" if stable else
            f"Improvement after sweep {n}: policy changed in {changed.size} states")
    snap = Snapshot(kind="improvement", iteration=n, v=readonly(v), q=readonly(q, copy=False),
                    pi=readonly(new_pi), updated=tuple(int(s) for s in changed), note=note)
    return snap, new_pi, stable


def policy_iteration(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator,
                     pi: np.ndarray | None = None) -> Iterator[Snapshot]:
    """Evaluate pi to theta, improve it, until it is stable (the book's box in section 4.3).

    Evaluation starts from the previous V; the sweep budget counts every evaluation sweep.
    """
    pi = dp.initial_policy(mdp) if pi is None else np.asarray(pi, dtype=np.float64)
    v = np.zeros(mdp.n_states)
    n = 0
    while True:
        # 2. Policy evaluation: sweeps until the change is below theta.
        frozen_pi = readonly(pi)
        while True:
            n += 1
            snap = yield from dp.evaluation_sweep(mdp, p, v, frozen_pi, n)
            if dp.diverged(v):
                yield snap.finished("diverged", "The values diverged.")
                return
            if snap.metrics["delta"] < p.theta:
                yield snap
                break
            if n == p.max_sweeps:
                yield snap.finished("budget_exhausted", dp.no_convergence_note(p))
                return
            yield snap
        # 3. Policy improvement.
        snap, pi, stable = improvement(mdp, p, gen, v, pi, n)
        if stable:
            snap = snap.replace(results=dp.optimal_actions(mdp, snap.q))
            yield snap.finished("policy_stable", "The greedy policy is optimal.")
            return
        yield snap


register(Algorithm(
    "policy_iteration", "Policy iteration", "evaluate, improve, until stable", "S&B 4.3", "mdp",
    dp.PARAMS + (dp.TIES,), lambda mdp, p, seed: policy_iteration(mdp, p, rng(seed)),
    curves=dp.CURVES, counters=dp.COUNTERS, explain=explain_dp,
    granularities=("state", "sweep")))
