"""A model-free learner's table: Q(s, a) (or V(s) for a prediction method), the visit counts
and the step sizes, and what the overlays show: the actions taken and the last TD errors.

The table is Python lists of floats: a tabular step touches one row, and list access is several
times cheaper than numpy scalar indexing, which decides the steps per second.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from rl_core.core.mdp import TabularMDP


def constant_alpha(p: SimpleNamespace) -> float | None:
    """The constant step size alpha, or None for 1/n per (s, a) (sample averages; also a
    method without a step-size parameter, as off-policy control's W / C)."""
    return p.alpha if getattr(p, "alpha_schedule", None) == "constant" else None


def initial_q(mdp: TabularMDP, q0: float) -> np.ndarray:
    """Q's first values, (S, A): q0, but 0 in absorbing states whatever q0 is (they are never
    bootstrapped from) and -inf for an action a state does not allow (no max ever picks it)."""
    return np.where(mdp.allowed, np.where(mdp.absorbing[:, None], 0.0, float(q0)), -np.inf)


class Table:
    """Q(s, a) and V(s) starting at ``q0`` (absorbing states at 0), n(s, a), step sizes."""

    def __init__(self, mdp: TabularMDP, q0: float, alpha: float | None):
        allowed = mdp.allowed.tolist()
        self.q = initial_q(mdp, q0).tolist()
        self.v = np.where(mdp.absorbing, 0.0, float(q0)).tolist()  # V(s), prediction
        self.actions = [[a for a, ok in enumerate(row) if ok] for row in allowed]
        self.n = [[0] * mdp.n_actions for _ in range(mdp.n_states)]
        self.returns = [0.0] * mdp.n_states  # sum of the returns seen from s (MC prediction)
        # what the overlays show: how often each action was taken in each state (every step,
        # whether or not it updated anything; N(s, a) at s * A + a: one flat list, which a
        # snapshot copies at once), and each state's last TD error (TD methods)
        self.visits = [0] * (mdp.n_states * mdp.n_actions)
        self.td_error = [0.0] * mdp.n_states
        self.constant_alpha = alpha

    def alpha(self, s: int, a: int) -> float:
        """The step size of this visit of (s, a): alpha, or 1/n(s, a) counting it."""
        self.n[s][a] += 1
        return self.constant_alpha or 1.0 / self.n[s][a]

    def expected(self, s: int, epsilon: float) -> float:
        """sum_a pi(a|s) Q(s, a) under the epsilon-greedy policy (S&B eq. 6.9)."""
        row = [self.q[s][a] for a in self.actions[s]]
        return (1 - epsilon) * max(row) + epsilon * sum(row) / len(row)
