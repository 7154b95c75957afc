"""Explaining a dynamic-programming backup: the V it read, then the backup term by term."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from rl_core.core.explain import backup_table, bellman_terms, fmt
from rl_core.core.mdp import TabularMDP

EXPECTATION = "V(s) ← Σₐ π(a|s) Σ p(s′,r|s,a) [r + γ V(s′)]"
MAX = "V(s) ← maxₐ Σ p(s′,r|s,a) [r + γ V(s′)]"


def explain_dp(alg, mdp: TabularMDP, p: SimpleNamespace, seed: int, s: int, upto: int, *,
               rule: str = "expectation") -> dict:
    """The backup of ``s`` that snapshot ``upto`` shows, from the values it read.

    ``rule`` is the algorithm's backup: ``expectation`` under the policy being evaluated, or
    ``max`` (value iteration). Replays the run: ``before`` is V just before the snapshot (in
    place, the backup read it), ``last_sweep`` the V the sweep started from (two arrays).
    """
    v = np.zeros(mdp.n_states)
    last_sweep, current = v.copy(), None
    snapshots = iter(alg.run(mdp, p, seed))
    for i, snap in enumerate(snapshots, 1):
        if i >= upto or snap.status is not None:
            current = snap
            break
        if snap.v is not None:
            v[:] = snap.v
        for state, value in snap.v_rows.items():
            v[state] = value
        if snap.kind in ("sweep", "improvement"):
            last_sweep = v.copy()
    before = v
    # The policy a backup evaluated is the one its sweep's snapshot carries.
    sweep_snap = current if current.kind != "backup" else next(
        (x for x in snapshots if x.kind == "sweep"), current)
    maximum = rule == "max" or current.kind == "improvement"
    pi = None if maximum else sweep_snap.pi
    if current.kind == "improvement":
        source_v, source = current.v, "V of the policy just evaluated; the improvement " \
            "picks the best action"
    elif p.in_place:
        source_v, source = before, "V as it was just before this backup (in place: one array)"
        if current.kind == "sweep":
            # The sweep goes through the states in order: when s was backed up, the states
            # before it held this sweep's values and the rest the previous sweep's.
            source_v = np.concatenate([current.v[:s], before[s:]])
    else:
        source_v = last_sweep
        source = (f"V of sweep {current.iteration - 1} (two arrays: the old one is read, the "
                  "new one written)")
    terms = bellman_terms(mdp, source_v, pi, s, p.gamma)
    shown = float(current.v[s]) if current.v is not None else float(
        current.v_rows.get(s, before[s]))
    out = {"heading": f"{alg.title} ({alg.book}), sweep {current.iteration}",
           "state_name": mdp.state_name(s),
           "equation": MAX if terms["mode"] == "max" else EXPECTATION,
           "context": f"γ = {fmt(p.gamma)}, from {source}.", "note": current.note,
           "shown": shown, "numbers": {"value": terms["value"], "shown": shown},
           "terms": terms}
    if terms["absorbing"]:
        return {**out, "message": "A terminal state: nothing follows, so its value stays 0.",
                "table": None, "lines": [], "value": None}
    name = "max over actions" if terms["mode"] == "max" else "Σₐ π(a|s) q(s,a)"
    return {**out, "table": backup_table(terms), "lines": [],
            "value": {"name": name, "value": terms["value"]}}
