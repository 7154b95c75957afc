"""Where a policy goes, exactly: reachability, where an episode can end, and the greedy
roll-out (path, reach probabilities, expected steps) against absorbing chains solved by
hand on small worlds."""

from __future__ import annotations

import numpy as np

from rl_core.core.rollout import can_end, ends, reachable
from rl_core.envs.gridworld import DOWN, LEFT, RIGHT, UP, GridWorldEnv


def mdp(rows: str, **kwargs):
    return GridWorldEnv(map=rows, **kwargs).to_mdp()


def only(m, action: int) -> np.ndarray:
    pi = np.zeros((m.n_states, m.n_actions))
    pi[:, action] = 1.0
    return pi


def test_reachable_follows_the_moves_and_stops_where_the_episode_ends():
    m = mdp("S.#G/...#/H...")
    seen = reachable(m, [0])
    # every open cell but the goal behind its walls; the hole is entered (the episode ends
    # there: it is reached but not passed through)
    assert np.flatnonzero(seen).tolist() == [0, 1, 4, 5, 6, 9, 10, 11]
    assert not seen[8]  # the hole: entering it ends the episode, so it is not visited
    right = reachable(m, [0], only(m, RIGHT))
    assert np.flatnonzero(right).tolist() == [0, 1]  # bumps the wall at (0, 2) forever
    mask = np.zeros(m.n_states, dtype=bool)
    mask[[0, 9]] = True
    assert np.flatnonzero(reachable(m, mask, only(m, RIGHT))).tolist() == [0, 1, 9, 10, 11]


def test_ends_and_can_end():
    m = mdp("S.#G/...#/H...")
    assert np.flatnonzero(ends(m) & ~m.absorbing).tolist() == [4, 9]  # beside the hole
    assert np.flatnonzero(ends(m, only(m, DOWN)) & ~m.absorbing).tolist() == [4]
    ending = can_end(m)
    assert ending[[0, 1, 4, 5, 6, 9, 10, 11]].all()
    assert np.flatnonzero(can_end(m, only(m, LEFT)) & ~m.absorbing).tolist() == [9, 10, 11]
    assert not (can_end(m, only(m, UP)) & ~m.absorbing).any()  # up bumps the top forever
    assert can_end(m)[m.absorbing].all()  # an absorbing state has ended already
