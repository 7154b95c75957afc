"""Explaining a dynamic-programming backup: the V it read, then the backup term by term (every
action, every outcome, every product: S&B eqs. 4.5 and 4.10), as a table."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from rl_core.core.explain import agreeing, fixed, fmt, state_title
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
    if current.kind == "start":  # no backup yet
        return {"heading": f"{alg.title} ({alg.book}), before the first sweep",
                "state_name": state_title(mdp, s), "note": current.note, "equation": "",
                "context": "", "message": "Every value starts at 0; sweep 1 makes the first "
                "backups.", "table": None, "lines": [], "value": None, "shown": 0.0,
                "numbers": {"shown": 0.0}, "terms": None}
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
            # before it held this sweep's values and the rest the previous sweep's (at
            # granularity state, ``before`` already holds this sweep's backups).
            source_v = np.concatenate([current.v[:s], last_sweep[s:]])
    else:
        source_v = last_sweep
        source = (f"V of sweep {current.iteration - 1} (two arrays: the old one is read, the "
                  "new one written)")
    terms = bellman_terms(mdp, source_v, pi, s, p.gamma)
    shown = float(current.v[s]) if current.v is not None else float(
        current.v_rows.get(s, before[s]))
    out = {"heading": f"{alg.title} ({alg.book}), sweep {current.iteration}",
           "state_name": state_title(mdp, s),
           "equation": MAX if terms["mode"] == "max" else EXPECTATION,
           "context": f"γ = {fmt(p.gamma)}, from {source}.", "note": current.note,
           "shown": shown, "numbers": {"value": terms["value"], "shown": shown},
           "terms": terms}
    if terms["absorbing"]:
        return {**out, "message": "A terminal state: nothing follows, so its value stays 0.",
                "table": None, "lines": [], "value": None}
    name = "max over actions" if terms["mode"] == "max" else "Σₐ π(a|s) q(s,a)"
    d = table_decimals(terms)
    return {**out, "table": backup_table(terms, d), "lines": [], "shown_text": fixed(shown, d),
            "value": {"name": name, "value": terms["value"], "text": fixed(terms["value"], d)}}


def bellman_terms(mdp: TabularMDP, v: np.ndarray, pi: np.ndarray | None, s: int, gamma: float
                  ) -> dict:
    """The backup of ``s`` from values ``v``: every allowed action, every outcome, every
    product.

    With ``pi`` the result is the expectation sum_a pi(a|s) q(s, a) (policy evaluation, S&B
    eq. 4.5); without it the maximum over actions (value iteration, eq. 4.10).
    """
    actions = []
    for a in np.flatnonzero(mdp.allowed[s]):
        outcomes, q = [], 0.0
        for k in np.flatnonzero(mdp.prob[s, a] > 0):
            s_next, p, r = int(mdp.next_state[s, a, k]), float(mdp.prob[s, a, k]), \
                float(mdp.reward[s, a, k])
            terminated = bool(mdp.terminated[s, a, k])
            future = 0.0 if terminated else gamma * float(v[s_next])  # terminal: no bootstrap
            # s′ named as the heading names s: the book's number first where it numbers them
            outcomes.append({"s_next": s_next, "name": state_title(mdp, s_next), "p": p, "r": r,
                             "terminated": terminated, "v_next": float(v[s_next]),
                             "target": r + future, "product": p * (r + future)})
            q += p * (r + future)
        actions.append({"a": int(a), "label": mdp.action_labels[a],
                        "pi": None if pi is None else float(pi[s, a]), "outcomes": outcomes,
                        "q": q})
    qs = [row["q"] for row in actions]
    if pi is None:
        top = max(qs)
        value, best = top, [row["a"] for row in actions if row["q"] >= top - 1e-12]
    else:
        value, best = float(sum(row["pi"] * row["q"] for row in actions)), []
    return {"state": s, "name": mdp.state_name(s), "gamma": gamma, "actions": actions,
            "value": value, "mode": "expectation" if pi is not None else "max", "best": best,
            "absorbing": bool(mdp.absorbing[s])}


MANY_OUTCOMES = 12  # an action with more outcomes is shown as one row of expectations


def _expected(outs: list[dict]) -> tuple[float, float]:
    """An action's expected reward and expected V(s′) over its outcomes."""
    return (sum(o["p"] * o["r"] for o in outs),
            sum(o["p"] * o["v_next"] for o in outs if not o["terminated"]))


def table_decimals(terms: dict) -> int:
    """One number of decimals for a backup's table, enough for every row to add up as shown:
    r + γ V(s′), each q(s,a) from its rows, and the backup's value from the q's."""
    g, checks = terms["gamma"], []
    for row in terms["actions"]:
        outs = row["outcomes"]
        if len(outs) > MANY_OUTCOMES:
            r, v = _expected(outs)
            checks.append((lambda r, v: r + g * v, [r, v], row["q"]))
            continue
        for o in outs:
            if not o["terminated"]:
                checks.append((lambda r, v: r + g * v, [o["r"], o["v_next"]], o["target"]))
        n = len(outs)
        checks.append((lambda *t, n=n: sum(t[i] * t[n + i] for i in range(n)),
                       [o["p"] for o in outs] + [o["target"] for o in outs], row["q"]))
    qs = [row["q"] for row in terms["actions"]]
    if terms["mode"] == "max":
        checks.append((lambda *q: max(q), qs, terms["value"]))
    else:
        n = len(qs)
        checks.append((lambda *t: sum(t[i] * t[n + i] for i in range(n)),
                       [row["pi"] for row in terms["actions"]] + qs, terms["value"]))
    return agreeing(checks)


def backup_table(terms: dict, d: int | None = None) -> dict:
    """A Bellman backup as a table: one row per outcome, the action's q on its first row; an
    action with many outcomes as one row: its expected reward and expected V(s′). Numbers to
    ``d`` decimals (by default as many as make every row add up as shown)."""
    d = table_decimals(terms) if d is None else d
    num = lambda x: fixed(x, d)  # noqa: E731
    expectation = terms["mode"] == "expectation"
    columns = ["a"] + (["π(a|s)"] if expectation else []) + ["p", "s′", "r", "V(s′)",
                                                            "r + γV(s′)", "q(s,a)"]
    rows, best = [], []
    for row in terms["actions"]:
        if len(row["outcomes"]) > MANY_OUTCOMES:  # one row of expectations (car rental's 441)
            outs = row["outcomes"]
            if row["a"] in terms["best"]:
                best.append(len(rows))
            r, v_next = _expected(outs)
            rows.append([row["label"]] + ([num(row["pi"])] if expectation else [])
                        + ["Σ = 1", f"any of {len(outs)} (expected)", f"E[r] = {num(r)}",
                           f"E[V] = {num(v_next)}", num(row["q"]), num(row["q"])])
            continue
        for j, o in enumerate(row["outcomes"]):
            first = j == 0
            if first and row["a"] in terms["best"]:
                best.append(len(rows))
            rows.append([row["label"] if first else ""]
                        + ([num(row["pi"]) if first else ""] if expectation else [])
                        + [num(o["p"]), o["name"] + (" (end)" if o["terminated"] else ""),
                           num(o["r"]), "—" if o["terminated"] else num(o["v_next"]),
                           num(o["target"]), num(row["q"]) if first else ""])
    return {"columns": columns, "rows": rows, "best": best}
