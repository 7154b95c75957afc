"""Modified (truncated) policy iteration (S&B section 4.6): k evaluation sweeps between
improvements."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register, rng
from rl_core.core.snapshot import Snapshot, readonly
from rl_core.dp.explain import explain_dp


def modified_policy_iteration(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
                              ) -> Iterator[Snapshot]:
    """Improve, then ``k`` sweeps evaluating the improved policy, until the first sweep after an
    improvement changes V by less than theta (that sweep is a value-iteration sweep)."""
    v = np.zeros(mdp.n_states)
    pi = dp.greedy(mdp, dp.backup_for(mdp, p.gamma).q(v), ties=p.ties, rng=gen)
    n = 0
    while True:
        frozen_pi = readonly(pi)
        for i in range(p.k):
            n += 1
            snap = yield from dp.evaluation_sweep(mdp, p, v, frozen_pi, n)
            if dp.diverged(v):
                yield snap.finished("diverged", "The values diverged.")
                return
            if i == 0 and snap.metrics["delta"] < p.theta:
                q = dp.backup_for(mdp, p.gamma).q(v)
                snap = snap.replace(results=dp.optimal_actions(mdp, q))
                yield snap.finished("converged", "Converged: the greedy policy is optimal.",
                                    q=readonly(q, copy=False),
                                    pi=readonly(dp.greedy(mdp, q, ties=p.ties, rng=gen)))
                return
            if n == p.max_sweeps:
                yield snap.finished("budget_exhausted", dp.no_convergence_note(p))
                return
            yield snap
        snap, pi, _ = dp.improvement(mdp, p, gen, v, pi, n)
        yield snap


register(Algorithm(
    "modified_policy_iteration", "Modified policy iteration",
    "k evaluation sweeps between improvements", "S&B 4.6", "mdp", dp.PARAMS + (dp.TIES, dp.K),
    lambda mdp, p, seed: modified_policy_iteration(mdp, p, rng(seed)), curves=dp.CURVES,
    counters=dp.COUNTERS, explain=explain_dp, granularities=("state", "sweep"),
    overlays=dp.OVERLAYS, plans=True))
