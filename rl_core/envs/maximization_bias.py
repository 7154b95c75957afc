"""The maximization-bias MDP of S&B Example 6.7 (Figure 6.5): its model, its Gymnasium env
(``MaximizationBiasEnv``, the sections of toy_text's docstrings) and its entry in the
registry."""

from __future__ import annotations

import numpy as np

from rl_core.core.mdp import TabularMDP, from_model
from rl_core.core.protocol import Curve, Environment, Limits, Param, Values, register
from rl_core.envs._gym import RegistryEnv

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


class MaximizationBiasEnv(RegistryEnv):
    """The maximization-bias MDP of S&B Example 6.7 (Figure 6.5).

    ## Description
    Episodes start in state A, which has two actions. ``right`` ends the episode with reward
    0; ``left`` moves to state B with reward 0. B has ``n_b_actions`` actions, each ending the
    episode with a reward drawn from N(``b_mean``, 1). Every path through B is worth ``b_mean``
    < 0 on average, so left is the mistake; but some of B's sample means are positive early on,
    and a learner that maximises over them (Q-learning) is drawn left. The app adds the curve
    ``left_from_a`` (the fraction of episodes going left from A, which Figure 6.5 plots).

    ## Action Space
    ``Discrete(max(2, n_b_actions))``: in A 0 left and 1 right; in B its ``n_b_actions``
    actions. ``info["action_mask"]`` marks the actions the state allows; another action leaves
    A where it is (reward 0) and ends the episode from B like B's own.

    ## Observation Space
    ``Discrete(4)``: 0 the left end, 1 B, 2 A, 3 the right end.

    ## Starting State
    A.

    ## Rewards
    0, except B's actions: a sample of N(b_mean, 1) each time (drawn from the env's
    ``np_random``). ``P`` and the model hold the expected reward ``b_mean``, as DP sees it; the
    model's ``reward_sd`` is the noise's sd.

    ## Episode End
    Terminated after right from A or any action in B.

    ## Information
    ``{"prob": p, "action_mask": m}``: the model probability of the transition taken (1.0 on
    reset) and the actions the new state allows (int8, 1 allowed).

    ## Arguments
    ``n_b_actions`` (10): the actions in B. ``b_mean`` (-0.1): the mean reward of each.

    ```python
    gym.make("rl_core/MaximizationBias-v0", n_b_actions=100)
    ```

    ## References
    Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), Example 6.7 and
    Figure 6.5.

    ## Version History
    - v0: the model of the registry's ``maximization_bias``, the Gaussian rewards sampled,
      ``info["action_mask"]``, ``ansi`` rendering.
    """

    gym_id = "rl_core/MaximizationBias-v0"
    environment = "maximization_bias"


def build(v: Values, limits: Limits) -> TabularMDP:
    return maximization_bias(v["n_b_actions"], v["b_mean"])


register(Environment(
    "maximization_bias", "Maximization bias", "Example 6.7: A, B and many noisy actions",
    "mdp", (
        Param("n_b_actions", "int", 10, "actions in state B", lo=1, hi=100),
        Param("b_mean", "float", -0.1, "mean reward of B's actions (each N(b_mean, 1))",
              lo=-10, hi=10),
    ), build, book="S&B Example 6.7", order=45, default_algorithm="q_learning"))
