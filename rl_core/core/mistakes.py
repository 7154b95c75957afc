"""The common mistakes of one update, recomputed from its explanation (``Algorithm.explain``):
what a student who forgets the discount, or combines the actions the other way, would write.

A backup's explanation carries its terms (``terms``: each action's probability, outcomes and
q); a sampled update's carries the update (``update``: the old value, step size, reward and
bootstrap). Either way :func:`of_update` says which entry the update wrote, the value it wrote,
the values it read, and the mistakes, each a value of that same entry.
"""

from __future__ import annotations


def of_update(explained: dict) -> dict | None:
    """{"table": "V" or "Q", "action": a or None, "new": the value written, "read": the
    values the update read, "mistakes": [{"name", "value"}]}; None if ``explained`` is not
    an update (nothing happened yet, a terminal state)."""
    terms, u = explained.get("terms"), explained.get("update")
    if terms and not terms.get("absorbing") and terms.get("actions"):
        return _backup(terms)
    if u and "old" in u:
        return _sampled(u)
    return None


def _backup(terms: dict) -> dict:
    """A Bellman backup (S&B eq. 4.5 or 4.10) with the discount forgotten, or with the other
    combination of the actions: the max for an evaluation, the equiprobable mean for a
    control backup."""
    actions = terms["actions"]
    qs = [a["q"] for a in actions]
    weights = None if terms["mode"] == "max" else [a["pi"] for a in actions]

    def combine(values: list[float]) -> float:
        if weights is None:
            return max(values)
        return sum(w * q for w, q in zip(weights, values, strict=True))

    undiscounted = [sum(o["p"] * (o["r"] + (0.0 if o["terminated"] else o["v_next"]))
                        for o in a["outcomes"]) for a in actions]
    mistakes = [{"name": "forgot gamma", "value": combine(undiscounted)}]
    if weights is not None:
        mistakes.append({"name": "took the max instead of the expectation", "value": max(qs)})
    else:
        mistakes.append({"name": "took the expectation instead of the max",
                         "value": sum(qs) / len(qs)})
    read = [o["v_next"] for a in actions for o in a["outcomes"]]
    return {"table": "V", "action": None, "new": terms["value"], "read": read,
            "mistakes": mistakes}


def _sampled(u: dict) -> dict:
    """A sampled update (S&B eq. 6.2, 6.7, 6.8): with the discount forgotten, the target is
    R + V(S') for R + gamma V(S') (nothing to forget at an episode's end, or for a Monte Carlo
    return, whose discounting is the return's own)."""
    new = u["old"] + u["alpha"] * u["error"]
    mistakes = []
    if "g" not in u and not u["terminated"]:
        mistakes.append({"name": "forgot gamma",
                         "value": u["old"] + u["alpha"] * (u["r"] + u["bootstrap"] - u["old"])})
    return {"table": "V" if u.get("table") == "V" else "Q", "action": u.get("a"), "new": new,
            "read": [u["old"]] + ([u["bootstrap"]] if "bootstrap" in u else []),
            "mistakes": mistakes}
