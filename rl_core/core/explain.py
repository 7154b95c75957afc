"""Explain-a-cell: one state's update at one moment, as named numbers and readable lines.

An explanation is a plain dict that a page renders without knowing the algorithm:

- ``heading`` and ``equation``: the method, where it is in the run, and its update rule;
- ``context``: where the numbers come from (gamma, which V the backup read);
- ``table``: ``{"columns": [...], "rows": [[...], ...], "best": [row, ...]}`` or None
  (a Bellman backup's outcomes);
- ``lines``: ``[{"name", "expression", "value"}]``, each a term of the update, built term by
  term (target, error, step size, new value);
- ``value``: ``{"name", "value"}``, the update's result, and ``shown``: what the frame shows;
- ``numbers``: the same terms as a flat dict of floats, for scripts.

The algorithms' files compute them (``Algorithm.explain``); this module holds the shared parts.
"""

from __future__ import annotations

import math

import numpy as np

from rl_core.core.mdp import TabularMDP


def count(n: int, noun: str) -> str:
    """``n`` things for a sentence: "1 episode", "2,000 episodes"."""
    return f"{n:,} {noun}" + ("" if n == 1 else "s")


def fmt(x: float | None, digits: int = 4) -> str:
    """A number for a sentence: 4 significant digits, no exponent below a million."""
    if x is None:
        return "—"
    x = float(x)
    if not math.isfinite(x):
        return "−∞" if x < 0 else "∞"
    if x != 0 and (abs(x) >= 1e6 or abs(x) < 1e-4):
        return f"{x:.{digits - 1}e}".replace("-", "\u2212")
    text = f"{x:.{digits}g}"
    if "e" in text:  # 12345 at 4 digits: write it out
        text = f"{round(x):d}"
    return text.replace("-", "\u2212")


def paren(x: float) -> str:
    """``x`` as a factor: negative numbers in parentheses."""
    return f"({fmt(x)})" if x < 0 else fmt(x)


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
            outcomes.append({"s_next": s_next, "name": mdp.state_name(s_next), "p": p, "r": r,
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


def backup_table(terms: dict) -> dict:
    """A Bellman backup as a table: one row per outcome, the action's q on its first row; an
    action with many outcomes as one row: its expected reward and expected V(s′)."""
    expectation = terms["mode"] == "expectation"
    columns = ["a"] + (["π(a|s)"] if expectation else []) + ["p", "s′", "r", "V(s′)",
                                                            "r + γV(s′)", "q(s,a)"]
    rows, best = [], []
    for row in terms["actions"]:
        if len(row["outcomes"]) > MANY_OUTCOMES:  # one row of expectations (car rental's 441)
            outs = row["outcomes"]
            if row["a"] in terms["best"]:
                best.append(len(rows))
            r = sum(o["p"] * o["r"] for o in outs)
            v_next = sum(o["p"] * o["v_next"] for o in outs if not o["terminated"])
            rows.append([row["label"]] + ([fmt(row["pi"], 3)] if expectation else [])
                        + ["Σ = 1", f"any of {len(outs)} (expected)", f"E[r] = {fmt(r)}",
                           f"E[V] = {fmt(v_next)}", fmt(row["q"]), fmt(row["q"])])
            continue
        for j, o in enumerate(row["outcomes"]):
            first = j == 0
            if first and row["a"] in terms["best"]:
                best.append(len(rows))
            rows.append([row["label"] if first else ""]
                        + ([fmt(row["pi"], 3) if first else ""] if expectation else [])
                        + [fmt(o["p"], 3), o["name"] + (" (end)" if o["terminated"] else ""),
                           fmt(o["r"]), "—" if o["terminated"] else fmt(o["v_next"]),
                           fmt(o["target"]), fmt(row["q"]) if first else ""])
    return {"columns": columns, "rows": rows, "best": best}
