import gymnasium as gym
import numpy as np
import pytest

import rl_core
from rl_core.core.mdp import from_gymnasium
from rl_core.envs.frozenlake import frozenlake
from rl_core.envs.gridworld import GridWorldEnv, parse_map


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


def test_frozenlake_time_limits_are_gymnasiums():
    # Gymnasium registers FrozenLake-v1 with max_episode_steps 100 (4x4) and 200 (8x8).
    assert frozenlake("4x4").time_limit == 100 and frozenlake("8x8").time_limit == 200
    assert gym.spec("FrozenLake-v1").max_episode_steps == 100
    assert frozenlake(map="SF/HG").time_limit is None  # a custom map has no registered limit
    assert rl_core.make_gridworld("cliff").time_limit is None


def test_random_walk_true_values_are_i_over_n_plus_1():
    from rl_core.dp import exact_values, uniform_policy
    from rl_core.envs.randomwalk import random_walk

    for n in (1, 5, 19):
        mdp = random_walk(n)
        v = exact_values(mdp, uniform_policy(mdp), 1.0)
        assert v[1:-1] == pytest.approx(np.arange(1, n + 1) / (n + 1), abs=1e-12)
        assert v[0] == v[-1] == 0.0
    with pytest.raises(ValueError, match="odd"):
        random_walk(4)


def test_registered_environments_build_with_their_defaults():
    from types import SimpleNamespace

    from rl_core.core.protocol import ParamError, environments, options

    limits = SimpleNamespace(max_cells=10_000, max_episodes=10**6, max_runs_x_steps=10**9,
                             max_sweeps=100_000)
    envs = environments()
    assert {"gridworld", "frozenlake", "randomwalk", "bandit"} <= set(envs)
    # The app passes the run's seed beside the environment's own values (FrozenLake's random
    # maps are made from it).
    for env in envs.values():
        problem = env.build({**vars(options(env.params)), "seed": 0}, limits)
        assert problem.describe(), env.name
    lake = envs["frozenlake"]
    with pytest.raises(ParamError, match="unknown letter") as e:
        lake.build({**vars(options(lake.params, map="SX/FG")), "seed": 0}, limits)
    assert e.value.param == "map"
    one = lake.build({**vars(options(lake.params, random_size=5)), "seed": 3}, limits)
    two = lake.build({**vars(options(lake.params, random_size=5)), "seed": 3}, limits)
    assert one.cell_kinds == two.cell_kinds and one.n_states == 25
