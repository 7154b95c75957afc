"""A TabularMDP made from plain lists keeps every field in its own type, read-only: int64
successors, bool flags, float64 probabilities and policies, tuples of labels (the arrays a
backup indexes and the flags a mask tests)."""

from __future__ import annotations

import numpy as np

from rl_core.core.mdp import TabularMDP


def test_plain_lists_become_typed_read_only_fields():
    m = TabularMDP(
        next_state=[[[1.0], [0.0]], [[1.0], [1.0]]], prob=[[[1], [1]], [[1], [1]]],
        reward=[[[1], [0]], [[0], [0]]], terminated=[[[1], [0]], [[1], [1]]], start=[1, 0],
        action_labels=["go", "stay"], allowed=[[1, 1], [1, 0]], reward_sd=[[1, 0], [0, 0]],
        initial_policy=[[1, 0], [1, 0]])
    assert m.next_state.dtype == np.int64 and m.allowed.dtype == bool
    assert m.action_labels == ("go", "stay")
    assert m.reward_sd.dtype == np.float64 and not m.reward_sd.flags.writeable
    assert m.reward_sd.tolist() == [[1.0, 0.0], [0.0, 0.0]]
    assert m.initial_policy.dtype == np.float64 and not m.initial_policy.flags.writeable
    assert m.terminal.dtype == bool and m.terminal.tolist() == [False, True]
    assert m.allowed.tolist() == [[True, True], [True, False]]
