"""Value iteration (S&B section 4.4)."""

from __future__ import annotations

from collections.abc import Iterator
from functools import partial
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register, rng
from rl_core.core.snapshot import Snapshot, readonly
from rl_core.dp.explain import explain_dp


def value_iteration(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
                    ) -> Iterator[Snapshot]:
    """Sweep V(s) <- max_a sum p(s', r|s, a)[r + gamma V(s')] (S&B eq. 4.10) until the largest
    change is below theta; then the policy greedy in V is optimal."""
    backup = dp.backup_for(mdp, p.gamma)
    v = np.zeros(mdp.n_states)
    for n in range(1, p.max_sweeps + 1):
        # q_sweep: the action values the sweep backed up from (None state by state)
        snap, q_sweep = yield from dp.sweep(mdp, p, v, n, backup.best_state, backup.best)
        delta = snap.metrics["delta"]
        done = delta < p.theta or n == p.max_sweeps or dp.diverged(v)
        # While running, the arrows show the argmax of the backups just made; at the end,
        # the policy greedy in the final V.
        q = backup.q(v) if done or q_sweep is None else q_sweep
        snap = snap.replace(pi=readonly(dp.greedy(mdp, q, ties=p.ties, rng=gen), copy=False))
        if dp.diverged(v):
            yield snap.finished("diverged", "The values diverged.")
            return
        if delta < p.theta or n == p.max_sweeps:
            snap = snap.replace(results=dp.optimal_actions(mdp, q))
        if delta < p.theta:
            yield snap.finished("converged", "Converged: the greedy policy is optimal.",
                                q=readonly(q))
            return
        if n == p.max_sweeps:
            yield snap.finished("budget_exhausted", dp.no_convergence_note(p), q=readonly(q))
            return
        yield snap


register(Algorithm(
    "value_iteration", "Value iteration", "V(s) ← maxₐ of the backup", "S&B 4.4", "mdp",
    dp.PARAMS + (dp.TIES,), lambda mdp, p, seed: value_iteration(mdp, p, rng(seed)),
    curves=dp.CURVES, counters=dp.COUNTERS, explain=partial(explain_dp, rule="max"),
    granularities=("state", "sweep"),
    overlays=dp.OVERLAYS, plans=True))
