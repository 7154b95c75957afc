import numpy as np

import rl_core
from rl_core.dp import uniform_policy
from rl_core.dp.explain import bellman_terms


def test_example_4_1_first_backup_of_a_corner_neighbour():
    mdp = rl_core.make_gridworld("sb-4x4")
    terms = bellman_terms(mdp, np.zeros(16), uniform_policy(mdp), 1, gamma=1.0)
    assert terms["value"] == -1.0 and terms["mode"] == "expectation"
    left = next(a for a in terms["actions"] if a["label"] == "left")
    assert left["outcomes"][0]["terminated"] and left["q"] == -1.0  # into the terminal corner
    v1 = np.full(16, -1.0)
    v1[[0, 15]] = 0
    # k = 2: 0.25 * (-1 + 0) + 0.75 * (-1 - 1) = -1.75, printed -1.7 in Figure 4.1.
    assert bellman_terms(mdp, v1, uniform_policy(mdp), 1, 1.0)["value"] == -1.75


def test_max_backup_names_the_best_actions():
    mdp = rl_core.make_gridworld("sb-4x4")
    v1 = np.full(16, -1.0)
    v1[[0, 15]] = 0
    terms = bellman_terms(mdp, v1, None, 1, 1.0)
    assert terms["value"] == -1.0 and [terms["actions"][a]["label"] for a in terms["best"]] == [
        "left"]


def test_only_allowed_actions_are_backed_up():
    from rl_core.core.mdp import TabularMDP

    # Two states, three actions; state 0 allows only a and c (b would pay 100).
    mdp = TabularMDP(next_state=np.array([[[1], [1], [1]], [[1], [1], [1]]]),
                     prob=np.ones((2, 3, 1)),
                     reward=np.array([[[1.0], [100.0], [2.0]], [[0.0], [0.0], [0.0]]]),
                     terminated=np.ones((2, 3, 1), bool), start=np.array([1.0, 0.0]),
                     action_labels=("a", "b", "c"),
                     allowed=np.array([[True, False, True], [True, True, True]]))
    terms = bellman_terms(mdp, np.zeros(2), None, 0, 1.0)
    assert [row["label"] for row in terms["actions"]] == ["a", "c"]
    assert terms["value"] == 2.0 and terms["best"] == [2]  # best names the action index
    pi = uniform_policy(mdp)
    assert pi[0].tolist() == [0.5, 0.0, 0.5]
    assert bellman_terms(mdp, np.zeros(2), pi, 0, 1.0)["value"] == 1.5
