"""Independent repetitions of a run, advanced in lockstep, with curves averaged over runs."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace

import numpy as np

from rl_core.dp import DPParams, policy_evaluation, uniform_policy
from rl_core.mdp import TabularMDP
from rl_core.snapshot import Snapshot

RunFactory = Callable[[np.random.Generator], Iterator[Snapshot]]


def mean_and_se(values: list[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (0 for a single run)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size < 2:
        return float(x.mean()), 0.0
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size))


def repeated(make_run: RunFactory, runs: int, seed: int) -> Iterator[Snapshot]:
    """Run 0's snapshots (seed ``seed``), each episode's metrics averaged over ``runs`` runs.

    Run i uses ``numpy.random.default_rng(seed + i)``, so algorithms compared with one seed
    face the same sequence of generators. The other runs advance one episode each time run 0
    finishes one; only run 0 is shown step by step.
    """
    main = make_run(np.random.default_rng(seed))
    if runs == 1:
        yield from main
        return
    others = [make_run(np.random.default_rng(seed + i)) for i in range(1, runs)]
    for snap in main:
        if snap.kind != "episode":
            yield snap
            continue
        episodes = [snap] + [next(s for s in run if s.kind == "episode") for run in others]
        metrics = {}
        for key in snap.metrics:
            mean, se = mean_and_se([e.metrics[key] for e in episodes])
            metrics[key], metrics[f"{key}_se"] = mean, se
        metrics["runs"] = runs
        yield replace(snap, metrics=metrics)


def true_values(mdp: TabularMDP, gamma: float) -> np.ndarray | None:
    """v of the equiprobable random policy, by DP to 1e-10; None where it does not converge."""
    snaps = list(policy_evaluation(mdp, DPParams(gamma=gamma, theta=1e-10, max_sweeps=100_000),
                                   np.random.default_rng(0), pi=uniform_policy(mdp)))
    return np.array(snaps[-1].v) if snaps[-1].status == "converged" else None
