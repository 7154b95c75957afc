"""Explain-a-cell: what one state's last update was at one frame, for the explain partial.

The run is replayed (deterministically) up to the frame; the maths is rl_core's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.catalog import ALGORITHMS
from app.runner import Run
from rl_core.explain import bellman_terms
from rl_core.snapshot import cell_name

# The value of s' in each TD target, as the book writes it (HTML; constant text only).
BOOTSTRAP = {
    "td0": "V(s')",
    "sarsa": "Q(s', a')",
    "q_learning": "max<sub>a</sub> Q(s', a)",
    "expected_sarsa": "&Sigma;<sub>a</sub> &pi;(a|s') Q(s', a)",
}


def bootstrap_name(algorithm: str, update: dict | None) -> str:
    """How the target's value of s' was formed; Double Q names which estimate did what."""
    if algorithm == "double_q_learning":
        mine = (update or {}).get("updated_estimate", 1)
        other = 3 - mine
        return f"Q<sub>{other}</sub>(s', argmax<sub>a</sub> Q<sub>{mine}</sub>(s', a))"
    return BOOTSTRAP.get(algorithm, "V(s')")


def explain_state(run: Run, s: int, frame: int | None = None) -> dict[str, Any]:
    """The update of state ``s`` that frame ``frame`` shows; ``run`` must be fresh (it is
    replayed here up to that frame)."""
    alg = ALGORITHMS[run.spec.algorithm]
    mdp = run.mdp
    if mdp is None:
        return {"kind": "none", "message": "Bandits have no cells; read the arms' estimates "
                                           "against q* beside the curves."}
    if not 0 <= s < mdp.n_states:
        return {"kind": "none", "message": f"there is no state {s}"}
    every = run.spec["every"]
    target = None if frame is None else frame * every
    zeros = np.zeros(mdp.n_states)
    last_sweep_v, prev_v, current = zeros, zeros, None
    source_sync, source_prev = zeros, zeros
    last_update: dict | None = None
    for i, snap in enumerate(run, 1):
        source_sync, source_prev = last_sweep_v, prev_v
        current = snap
        tr = snap.transition
        if tr is not None and tr.get("s") == s and "target" in tr:
            last_update = {"episode": snap.iteration, "step": snap.step, **tr}
            if "s_next" in tr:
                last_update["s_next_name"] = cell_name(mdp, tr["s_next"])
        if target is not None and i >= target:
            break
        if alg.family == "dp" and snap.v is not None:  # model-free V is built only if read
            prev_v = snap.v
            if snap.kind in ("sweep", "improvement"):
                last_sweep_v = snap.v
    base = {"name": cell_name(mdp, s), "state": s, "frame": frame, "note": current.note,
            "algorithm": alg.title, "book": alg.book, "kind_of_cell": (mdp.cell_kinds or
                                                                   ["state"] * mdp.n_states)[s]}
    if alg.family == "dp":
        gamma = run.spec["gamma"]
        if current.kind == "improvement":
            terms = bellman_terms(mdp, current.v, None, s, gamma)
            source = "V of the policy just evaluated; the improvement picks the best action"
        else:
            in_place = run.spec["in_place"]
            source_v = source_prev if in_place else source_sync
            if in_place and current.kind == "sweep" and run.spec["granularity"] == "sweep":
                # The sweep goes through the states in order: when s was backed up, the states
                # before it held this sweep's values and the rest the previous sweep's.
                source_v = np.concatenate([current.v[:s], source_prev[s:]])
            pi = None if run.spec.algorithm == "value_iteration" else current.pi
            terms = bellman_terms(mdp, source_v, pi, s, gamma)
            source = ("V as it was just before this backup (in place: one array)" if in_place
                      else f"V of sweep {current.iteration - 1} (two arrays: the old one is "
                           "read, the new one written)")
        return {**base, "kind": "dp", "terms": terms, "source": source,
                "shown": float(current.v[s]), "sweep": current.iteration}
    q_row = None if current.q is None else [float(x) for x in current.q[s]]
    v_now = None if current.v is None else float(current.v[s])
    return {**base, "kind": alg.family, "last": last_update, "q_row": q_row, "v_now": v_now,
            "labels": list(mdp.action_labels), "prediction": alg.prediction,
            "algorithm_name": run.spec.algorithm, "gamma": run.spec["gamma"],
            "bootstrap_name": bootstrap_name(run.spec.algorithm, last_update),
            "granularity": run.spec["granularity"], "episode": current.iteration}
