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
        snap, pi, stable = dp.improvement(mdp, p, gen, v, pi, n)
        if stable:
            snap = snap.replace(results=dp.optimal_actions(mdp, snap.q))
            yield snap.finished("policy_stable", "The greedy policy is optimal.")
            return
        yield snap


register(Algorithm(
    "policy_iteration", "Policy iteration", "evaluate, improve, until stable", "S&B 4.3", "mdp",
    dp.PARAMS + (dp.TIES,), lambda mdp, p, seed: policy_iteration(mdp, p, rng(seed)),
    curves=dp.CURVES, counters=dp.COUNTERS, explain=explain_dp,
    granularities=("state", "sweep"),
    overlays=dp.OVERLAYS, plans=True))
