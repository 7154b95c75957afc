"""The maximization-bias MDP of S&B Example 6.7 (Figure 6.5).

Description: episodes start in state A, which has two actions. ``right`` ends the episode with
reward 0; ``left`` moves to state B with reward 0. B has ``n_b_actions`` actions, each ending the
episode with a reward drawn from N(``b_mean``, 1). Every path through B is worth ``b_mean`` < 0
on average, so left is the mistake; but some of B's sample means are positive early on, and a
learner that maximises over them (Q-learning) is drawn left.

Actions: A: left, right; B: its n_b_actions actions (all end the episode). The view (``bars``)
draws each state's action values against the true ones, as a grid has no room for B's.
Observations: the state (A, B, or one of the two ends). Start: A.
Rewards: 0, except B's actions: N(b_mean, 1) each time (a TabularMDP keeps the expected reward
b_mean for DP; the sampler adds the unit-variance noise).
Episode end: after right from A, or any action in B.
Curves: ``left_from_a``, 1 if the episode's action in A was left (its mean over runs is the
fraction of left actions that Figure 6.5 plots; an epsilon-greedy optimal policy goes left
epsilon / 2 = 5% of the time with epsilon 0.1).
References: S&B 2nd ed., Example 6.7 and Figure 6.5.
"""

from __future__ import annotations

import numpy as np

from rl_core.core.mdp import TabularMDP, from_model
from rl_core.core.protocol import Curve, Environment, Limits, Param, Values, register

LEFT_END, B, A, RIGHT_END = range(4)


def maximization_bias(n_b_actions: int = 10, b_mean: float = -0.1,
                      epsilon_reference: float = 0.1) -> TabularMDP:
    n_actions = max(2, n_b_actions)
    end = [(1.0, LEFT_END, 0.0, True)]
    model = {LEFT_END: {a: end for a in range(n_actions)},
             RIGHT_END: {a: [(1.0, RIGHT_END, 0.0, True)] for a in range(n_actions)},
             A: {0: [(1.0, B, 0.0, False)], 1: [(1.0, RIGHT_END, 0.0, True)],
                 **{a: [(1.0, A, 0.0, False)] for a in range(2, n_actions)}},
             B: {a: [(1.0, LEFT_END, b_mean, True)] for a in range(n_actions)}}
    allowed = np.zeros((4, n_actions), dtype=bool)
    allowed[A, :2] = True
    allowed[B, :n_b_actions] = True
    allowed[[LEFT_END, RIGHT_END], 0] = True
    reward_sd = np.zeros((4, n_actions))
    reward_sd[B, :n_b_actions] = 1.0
    start = np.zeros(4)
    start[A] = 1.0
    labels = ("left", "right") + tuple(f"b{a + 1}" for a in range(2, n_actions))
    fraction = epsilon_reference / 2  # epsilon-greedy optimal: left only when exploring
    # The view: A's two actions and B's n_b_actions as bars of Q, against their true values
    # (gamma 1: every action of B and left from A are worth b_mean, right 0).
    b_actions = list(range(n_b_actions))
    rows = [{"state": A, "title": "state A", "actions": [0, 1], "labels": ["left", "right"],
             "reference": [b_mean, 0.0]},
            {"state": B, "title": f"state B: rewards ~ N({b_mean:g}, 1)",
             "actions": b_actions, "labels": [f"b{a + 1}" for a in b_actions],
             "reference": [b_mean] * n_b_actions}]
    return from_model(
        model, start=start, action_labels=labels, name="maximization_bias",
        state_labels=("left end", "B", "A", "right end"), allowed=allowed,
        reward_sd=reward_sd, indicators={"left_from_a": (A, 0)}, view="bars",
        view_options={"rows": rows, "value_title": "Q (run 0)",
                      "reference_title": "true value (\u03b3 = 1)"},
        curves=(Curve("left_from_a", "% left actions from A", "episode", panel="left",
                      percent=True, reference=fraction),))


def build(v: Values, limits: Limits) -> TabularMDP:
    return maximization_bias(v["n_b_actions"], v["b_mean"])


register(Environment(
    "maximization_bias", "Maximization bias", "Example 6.7: A, B and many noisy actions",
    "mdp", (
        Param("n_b_actions", "int", 10, "actions in state B", lo=1, hi=100),
        Param("b_mean", "float", -0.1, "mean reward of B's actions (each N(b_mean, 1))",
              lo=-10, hi=10),
    ), build, book="S&B Example 6.7", order=45, default_algorithm="q_learning"))
