"""One state's Bellman backup, term by term, for a learner (explain-a-cell)."""

from __future__ import annotations

import numpy as np

from rl_core.mdp import TabularMDP
from rl_core.snapshot import cell_name


def bellman_terms(mdp: TabularMDP, v: np.ndarray, pi: np.ndarray | None, s: int, gamma: float
                  ) -> dict:
    """The backup of ``s`` from values ``v``: every action, every outcome, every product.

    With ``pi`` the result is the expectation sum_a pi(a|s) q(s, a) (policy evaluation, S&B
    eq. 4.5); without it the maximum over actions (value iteration, eq. 4.10).
    """
    actions = []
    for a in range(mdp.n_actions):
        outcomes, q = [], 0.0
        for k in np.flatnonzero(mdp.prob[s, a] > 0):
            s_next, p, r = int(mdp.next_state[s, a, k]), float(mdp.prob[s, a, k]), \
                float(mdp.reward[s, a, k])
            terminated = bool(mdp.terminated[s, a, k])
            future = 0.0 if terminated else gamma * float(v[s_next])  # terminal: no bootstrap
            outcomes.append({"s_next": s_next, "name": cell_name(mdp, s_next), "p": p, "r": r,
                             "terminated": terminated, "v_next": float(v[s_next]),
                             "target": r + future, "product": p * (r + future)})
            q += p * (r + future)
        actions.append({"a": a, "label": mdp.action_labels[a],
                        "pi": None if pi is None else float(pi[s, a]), "outcomes": outcomes,
                        "q": q})
    qs = [row["q"] for row in actions]
    if pi is None:
        value, best = max(qs), [i for i, q in enumerate(qs) if q >= max(qs) - 1e-12]
    else:
        value, best = float(sum(row["pi"] * row["q"] for row in actions)), []
    return {"state": s, "name": cell_name(mdp, s), "gamma": gamma, "actions": actions,
            "value": value, "mode": "expectation" if pi is not None else "max", "best": best,
            "absorbing": bool(mdp.absorbing[s])}
