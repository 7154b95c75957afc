"""Roll-outs of small hand-made models, each solved by hand: an outcome of probability 0
is no move and no end, the policy's own actions decide what is reached, the greedy path
takes the most likely outcome wherever it sits, the stepped chain over states numbered
out of order, a note naming three of five equally likely ends, the kept roll-outs."""

from __future__ import annotations

import numpy as np
import pytest

from rl_core.core import rollout as ro
from rl_core.core.mdp import from_model


def model(p: dict, start: list[float], actions: int = 1):
    return from_model(p, start=start, action_labels=tuple(f"a{i}" for i in range(actions)),
                      state_labels=tuple(f"s{i}" for i in range(len(p))))


def pi_of(m, action: int = 0) -> np.ndarray:
    pi = np.zeros((m.n_states, m.n_actions))
    pi[:, action] = 1.0
    return pi


END = [(1.0, 1, 0.0, True)]


def test_an_outcome_of_probability_zero_is_neither_a_move_nor_an_end():
    # s0 ends in s1 for sure; a zero-probability outcome would lead into the trap s2
    trap = model({0: {0: [(1.0, 1, 1.0, True), (0.0, 2, 0.0, False)]}, 1: {0: END},
                  2: {0: [(1.0, 2, 0.0, False)]}}, [1.0, 0.0, 0.0])
    out = ro.rollout(trap, pi_of(trap))
    assert out["reach"] == [[1, 1.0]] and out["expected_steps"] == 1.0
    # s0 loops for sure; a zero-probability end would seem to let it end
    loop = model({0: {0: [(1.0, 0, 0.0, False), (0.0, 1, 0.0, True)]}, 1: {0: END}},
                 [1.0, 0.0])
    assert not ro.ends(loop)[0]
    assert ro.rollout(loop, pi_of(loop))["expected_steps"] is None


def test_only_the_policys_actions_decide_what_it_reaches():
    # a1 from s0 would enter the trap s2, but the policy only takes a0
    m = model({0: {0: END, 1: [(1.0, 2, 0.0, False)]}, 1: {0: END, 1: END},
               2: {0: [(1.0, 2, 0.0, False)], 1: [(1.0, 2, 0.0, False)]}},
              [1.0, 0.0, 0.0], actions=2)
    out = ro.rollout(m, pi_of(m, 0))
    assert out["reach"] == [[1, 1.0]] and out["expected_steps"] == 1.0
    assert out["note"] == "Episodes end in s1 (1), after 1 steps on average."


def test_the_greedy_path_takes_the_most_likely_outcome_wherever_it_sits():
    m = model({0: {0: [(0.2, 2, 0.0, False), (0.8, 1, 0.0, True)]}, 1: {0: END},
               2: {0: END}}, [1.0, 0.0, 0.0])
    assert ro.greedy_path(m, pi_of(m)) == [0, 1]


def test_the_stepped_chain_reads_states_numbered_out_of_order(monkeypatch):
    # the start is s2, then s0, then the end s1: two steps
    m = model({0: {0: END}, 1: {0: END}, 2: {0: [(1.0, 0, 0.0, False)]}}, [0.0, 0.0, 1.0])
    monkeypatch.setattr(ro, "DENSE_STATES", 0)
    out = ro.rollout(m, pi_of(m))
    assert out["expected_steps"] == pytest.approx(2.0) and out["reach"] == [[1, 1.0]]


def test_a_chain_cut_after_its_first_step_says_so(monkeypatch):
    # s0 stays with probability 0.5: cut after one step, half the probability still moves
    m = model({0: {0: [(0.5, 0, 0.0, False), (0.5, 1, 0.0, True)]}, 1: {0: END}}, [1.0, 0.0])
    monkeypatch.setattr(ro, "DENSE_STATES", 0)
    monkeypatch.setattr(ro, "WORK", 1)
    out = ro.rollout(m, pi_of(m))
    assert out["note"] == ("Computed step by step and cut after 1 steps with probability "
                           "0.5 still moving: the reach probabilities are lower bounds.")


def test_a_note_names_the_three_likeliest_ends_and_counts_the_rest():
    ends = {k: {0: [(1.0, k, 0.0, True)]} for k in range(1, 6)}
    m = model({0: {0: [(0.2, k, 0.0, True) for k in range(1, 6)]}, **ends},
              [1.0] + [0.0] * 5)
    assert ro.rollout(m, pi_of(m))["note"] == (
        "Episodes end in s1 (0.2), s2 (0.2), s3 (0.2) and 2 more, after 1 steps on average.")


def test_a_roll_out_is_kept_for_the_same_policy_in_any_dtype_up_to_kept_policies():
    m = model({0: {0: END, 1: END}, 1: {0: END, 1: END}}, [1.0, 0.0], actions=2)
    first = ro.kept(m, np.array([[1, 0], [1, 0]]))
    assert ro.kept(m, np.array([[1.0, 0.0], [1.0, 0.0]])) is first
    for k in range(1, ro.KEPT):  # seven more: the first is still among the eight kept
        ro.kept(m, np.array([[1 - k / 100, k / 100], [1.0, 0.0]]))
    assert ro.kept(m, np.array([[1.0, 0.0], [1.0, 0.0]])) is first


def test_a_zero_probability_first_slot_is_no_move_under_a_policy_either():
    trap = model({0: {0: [(0.0, 2, 0.0, False), (1.0, 1, 1.0, True)]}, 1: {0: END},
                  2: {0: [(1.0, 2, 0.0, False)]}}, [1.0, 0.0, 0.0])
    assert ro.reachable(trap, np.array([0]), pi_of(trap)).tolist() == [True, False, False]
    assert ro.rollout(trap, pi_of(trap))["expected_steps"] == 1.0


def test_the_stepped_budget_counts_only_the_policys_possible_moves(monkeypatch):
    # one move inside (s0 stays, 0.5) under a0; a1's move and a0's empty slot are not the
    # policy's: a budget of 2 outcome updates is 2 steps, leaving 0.25 moving
    m = model({0: {0: [(0.5, 0, 0.0, False), (0.5, 1, 0.0, True), (0.0, 0, 0.0, False)],
                   1: [(1.0, 0, 0.0, False)]}, 1: {0: END, 1: END}}, [1.0, 0.0], actions=2)
    monkeypatch.setattr(ro, "DENSE_STATES", 0)
    monkeypatch.setattr(ro, "WORK", 2)
    assert ro.rollout(m, pi_of(m, 0))["note"] == (
        "Computed step by step and cut after 2 steps with probability 0.25 still moving: the "
        "reach probabilities are lower bounds.")
