import gymnasium as gym
import numpy as np
import pytest

import rl_core
from rl_core.environments import frozenlake
from rl_core.gridworld import GridWorldEnv, parse_map
from rl_core.mdp import from_gymnasium


def test_registered_with_gymnasium():
    env = gym.make("rl_core/GridWorld-v0", preset="sb-4x4")
    s, _ = env.reset(seed=3)
    assert 0 <= s < 16
    s2, r, terminated, truncated, _ = env.step(0)
    assert r == -1.0 and not truncated


def test_cliff_matches_gymnasium_cliffwalking():
    ours = rl_core.make_gridworld("cliff")
    theirs = from_gymnasium(gym.make("CliffWalking-v1"))
    assert ours.action_labels == ("up", "right", "down", "left")
    # Every state the agent can stand in (not the cliff, not the goal) moves identically.
    for s in range(48):
        if ours.cell_kinds[s] in ("cliff", "goal"):
            continue
        for a in range(4):
            assert ours.next_state[s, a, 0] == theirs.next_state[s, a, 0], (s, a)
            assert ours.reward[s, a, 0] == theirs.reward[s, a, 0], (s, a)
            assert ours.terminated[s, a, 0] == theirs.terminated[s, a, 0], (s, a)


def test_sb5x5_teleports_and_border():
    mdp = rl_core.make_gridworld("sb-5x5")
    a_cell, a_prime, b_cell, b_prime = 1, 21, 3, 13
    for a in range(4):
        assert (mdp.next_state[a_cell, a, 0], mdp.reward[a_cell, a, 0]) == (a_prime, 10.0)
        assert (mdp.next_state[b_cell, a, 0], mdp.reward[b_cell, a, 0]) == (b_prime, 5.0)
    assert mdp.next_state[0, 0, 0] == 0 and mdp.reward[0, 0, 0] == -1.0  # bump: stay, -1
    assert mdp.reward[6, 0, 0] == 0.0 and not mdp.terminal.any()


def test_windy_pushes_up_by_column():
    env = GridWorldEnv(preset="windy")
    mdp = env.to_mdp()
    s = 3 * 10 + 6  # row 3, column 6 (wind 2): moving right lands two rows up, column 7
    assert mdp.next_state[s, 1, 0] == 1 * 10 + 7
    assert env.wind == (0, 0, 0, 1, 1, 1, 2, 2, 1, 0)


def test_slip_moves_perpendicular():
    mdp = rl_core.make_gridworld(map="S../.../..G", slip=0.2, step_reward=0.0)
    probs = dict(zip(mdp.next_state[4, 0], mdp.prob[4, 0], strict=True))
    assert probs == pytest.approx({1: 0.8, 5: 0.1, 3: 0.1})


def test_maze_preset_has_walls_goal_penalties():
    mdp = rl_core.make_gridworld("maze")
    kinds = set(mdp.cell_kinds)
    assert {"wall", "goal", "penalty", "start"} <= kinds and mdp.shape == (10, 10)
    assert mdp.cell_kinds.count("goal") == 1


@pytest.mark.parametrize("rows, message", [
    ("..../....", "no start"),
    ("S..Q", r"unknown letter 'Q' at \(row 0, column 3\)"),
    ("S.../...", "row 1 has 3 cells"),
    ("S" + "." * 200, "over the limit"),
    ("SA..", "teleport 'A' needs exactly one destination"),
])
def test_bad_maps_raise_value_error(rows, message):
    with pytest.raises(ValueError, match=message):
        GridWorldEnv(map=rows, max_cells=100)


def test_parse_map_accepts_slashes():
    assert parse_map("S./.G") == ("S.", ".G")


def test_frozenlake_variants():
    assert frozenlake("4x4").n_states == 16 and frozenlake("8x8").n_states == 64
    custom = frozenlake(map="SF/HG", slippery=False)
    assert custom.cell_kinds == ("start", "empty", "hole", "goal")
    sure = frozenlake("4x4", slippery=True, success_rate=1.0)
    assert np.allclose(sure.prob.max(axis=2), 1.0)
    scored = frozenlake("4x4", slippery=False, reward_schedule=(10, -1, 0))
    assert scored.reward[14, 2, 0] == 10 and scored.reward[0, 1, 0] == 0
    r1, r2 = frozenlake(random_size=6, seed=7), frozenlake(random_size=6, seed=7)
    assert r1.cell_kinds == r2.cell_kinds and r1.n_states == 36
    with pytest.raises(ValueError, match="unknown letter"):
        frozenlake(map="SX/FG")
