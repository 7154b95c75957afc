"""Iterative policy evaluation (S&B section 4.1), of the equiprobable random policy unless
another is given."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core.core.explain import fmt
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register
from rl_core.core.snapshot import Snapshot, readonly
from rl_core.dp.explain import explain_dp


def policy_evaluation(mdp: TabularMDP, p: SimpleNamespace, pi: np.ndarray | None = None
                      ) -> Iterator[Snapshot]:
    """Sweep V(s) <- sum_a pi(a|s) sum p(s', r|s, a)[r + gamma V(s')] until the largest
    change is below theta (the book's box in section 4.1). The first snapshot is V_0 = 0,
    before any sweep (Figure 4.1's k = 0); it and each sweep's carry the greedy policy with
    respect to their V (Figure 4.1's right column), built when read."""
    pi = readonly(dp.uniform_policy(mdp) if pi is None else pi)
    v = np.zeros(mdp.n_states)
    yield Snapshot(kind="start", iteration=0, v=readonly(v), pi=pi,
                   greedy=dp.greedy_of(mdp, p.gamma, v),
                   note="Before the first sweep: V₀(s) = 0 for every state (k = 0)")
    for n in range(1, p.max_sweeps + 1):
        snap = yield from dp.evaluation_sweep(mdp, p, v, pi, n)  # yields its state backups
        snap = snap.replace(greedy=dp.greedy_of(mdp, p.gamma, v))
        delta = snap.metrics["delta"]
        if dp.diverged(v):
            yield snap.finished("diverged", "The values diverged.")
            return
        if delta < p.theta or n == p.max_sweeps:
            q = readonly(dp.backup_for(mdp, p.gamma).q(v))
            if delta < p.theta:
                yield snap.finished("converged", f"Converged: change below θ = {fmt(p.theta)}.",
                                    q=q)
            else:
                yield snap.finished("budget_exhausted", dp.no_convergence_note(p), q=q)
            return
        yield snap


register(Algorithm(
    "policy_evaluation", "Iterative policy evaluation",
    "v of the equiprobable random policy, sweep by sweep", "S&B 4.1", "mdp", dp.PARAMS,
    lambda mdp, p, seed: policy_evaluation(mdp, p), curves=dp.CURVES, counters=dp.COUNTERS,
    explain=explain_dp, prediction=True, granularities=("state", "sweep"),
    overlays=(dp.GREEDY, *dp.OVERLAYS), plans=True))
