"""A finished run as CSV: one row per state (its V, policy and Q) or one row per point of the
curves, every number at full precision (``repr``)."""

from __future__ import annotations

import csv
import io
from typing import Any


def csv_of(result: dict[str, Any], table: str) -> str:
    """``table="values"``: state, kind, V, pi(a)..., Q(a)...; ``"curves"``: index and one
    column per curve (a shorter curve's missing points are empty)."""
    out = io.StringIO()
    w = csv.writer(out)
    if table == "values":
        labels = result["env"]["action_labels"]
        w.writerow(["state", "kind", "V"] + [f"pi({a})" for a in labels] +
                   ([f"Q({a})" for a in labels] if "Q" in result else []))
        kinds = result["env"].get("cell_kinds") or [""] * len(result["V"])
        for i, v in enumerate(result["V"]):
            w.writerow([i, kinds[i], repr(v)] + [repr(x) for x in result["policy"][i]] +
                       ([repr(x) for x in result["Q"][i]] if "Q" in result else []))
    else:
        names = list(result["curves"])
        w.writerow(["index"] + names)
        for i in range(max((len(c) for c in result["curves"].values()), default=0)):
            w.writerow([i + 1] + [repr(c[i]) if i < len(c) else "" for c in
                                  result["curves"].values()])
    return out.getvalue()
