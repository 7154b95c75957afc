"""GridWorldEnv against Gymnasium's own expectations: its env checker, pickling, info, rendering."""

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rl_core  # noqa: F401 - registers rl_core/GridWorld-v0
from rl_core.envs.gridworld import CELL_PIXELS, COLOURS, PRESETS, GridWorldEnv

ENV_ID = "rl_core/GridWorld-v0"
CUSTOM_MAP = "S.A.X/C#..H/a...G"  # every kind of cell: start, teleport, penalty, cliff, hole, goal
# Slippery everywhere, so a lost or re-seeded generator changes the trajectory.
SLIPPERY = [{"preset": p, "slip": 0.3} for p in PRESETS] + [{"map": CUSTOM_MAP, "slip": 0.3}]


def actions(n: int, seed: int) -> list[int]:
    return np.random.default_rng(seed).integers(0, 4, size=n).tolist()


def rollout(env: gym.Env, acts: list[int]) -> list[tuple]:
    """The transitions of ``acts``, resetting (unseeded: the env's generator goes on) at ends."""
    out = []
    for a in acts:
        step = env.step(a)
        out.append(step)
        if step[2] or step[3]:
            out.append(env.reset())
    return out


@pytest.mark.parametrize("kwargs", SLIPPERY, ids=lambda k: k.get("preset", "custom"))
@pytest.mark.parametrize("clone", [lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy],
                         ids=["pickle", "deepcopy"])
def test_a_copy_rolls_out_as_the_original(kwargs, clone):
    env = GridWorldEnv(**kwargs)
    env.reset(seed=11)
    rollout(env, actions(30, seed=1))  # mid-episode, the generator well advanced
    twin = clone(env)
    assert twin is not env and twin.s == env.s
    acts = actions(150, seed=2)
    assert rollout(twin, acts) == rollout(env, acts)
    # and a seeded reset of the copy starts the same trajectory as the original's
    assert twin.reset(seed=5) == env.reset(seed=5)
    assert rollout(twin, acts) == rollout(env, acts)


def test_a_made_env_pickles_with_its_wrappers():
    """Gymnasium's own test_pickle_env: make, reset with a seed, pickle, step both alike."""
    env = gym.make(ENV_ID, preset="maze", slip=0.2)
    env.reset(seed=0)
    twin = pickle.loads(pickle.dumps(env))
    acts = actions(120, seed=3)
    assert rollout(twin, acts) == rollout(env, acts)


def test_slippery_maze_rolls_out_identically_from_one_seed():
    acts = actions(300, seed=4)
    runs = []
    for seed in (7, 7, 8):
        env = GridWorldEnv(preset="maze", slip=0.2)
        runs.append([env.reset(seed=seed), *rollout(env, acts)])
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]  # the seed does matter: slips happen


def test_info_prob_is_the_model_probability_of_the_transition_taken():
    env = GridWorldEnv(preset="maze", slip=0.2)
    s, info = env.reset(seed=0)
    assert info == {"prob": 1.0}
    seen = set()
    for a in actions(400, seed=5):
        s_next, r, terminated, truncated, info = env.step(a)
        assert (info["prob"], s_next, r, terminated) in env.P[s][a]
        seen.add(info["prob"])
        s = env.reset()[0] if terminated else s_next
    assert seen == {0.8, 0.1}


def test_step_draws_the_model_distribution():
    """Chi-square of env.step's successors against P(s' | s, a) on a slippery map."""
    env = GridWorldEnv(map="S.../..../...G", slip=0.4, step_reward=0.0)
    env.reset(seed=0)
    s, a, n = 5, 0, 20_000  # row 1, column 1, up: 0.6 up, 0.2 left, 0.2 right
    counts = np.zeros(env.observation_space.n)
    for _ in range(n):
        env.s = s
        counts[env.step(a)[0]] += 1
    expected = np.zeros_like(counts)
    for p, s_next, _, _ in env.P[s][a]:
        expected[s_next] += p * n
    mask = expected > 0
    assert mask.sum() == 3 and counts[~mask].sum() == 0
    chi2 = (((counts - expected) ** 2)[mask] / expected[mask]).sum()
    assert chi2 < 13.8  # 2 degrees of freedom; P(chi2 > 13.8) = 0.001


def test_step_before_reset_raises():
    with pytest.raises(RuntimeError, match="reset"):
        GridWorldEnv(preset="cliff").step(0)


@pytest.mark.parametrize("preset", PRESETS)
def test_gym_make_builds_each_preset(preset):
    env = gym.make(ENV_ID, preset=preset)
    assert isinstance(env.unwrapped, GridWorldEnv) and env.unwrapped.preset == preset
    assert env.spec.id == ENV_ID and env.spec.kwargs["preset"] == preset
    s, info = env.reset(seed=0)
    assert env.unwrapped.initial_state_distrib[s] > 0 and info == {"prob": 1.0}
    s_next, r, terminated, truncated, info = env.step(1)
    assert s_next in env.observation_space and truncated is False and info["prob"] == 1.0


# --- Gymnasium's env checker, render check included ---------------------------------------
ENVS = [{"preset": p} for p in PRESETS] + [{"map": CUSTOM_MAP}, {"preset": "maze", "slip": 0.2}]


def check_env_strictly(env: gym.Env) -> None:
    """check_env with every warning it gives raised as an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


@pytest.mark.parametrize("render_mode", [None, "ansi", "rgb_array"])
@pytest.mark.parametrize("kwargs", ENVS, ids=lambda k: k.get("preset", "custom"))
def test_check_env_passes_without_warnings(kwargs, render_mode):
    # Through gym.make, so the env has a spec and check_env also renders in every declared mode.
    check_env_strictly(gym.make(ENV_ID, render_mode=render_mode, **kwargs).unwrapped)


def test_the_strict_check_does_fail_on_a_warning(monkeypatch):
    """Guards the harness: a missing render_fps (the warning of issue 9) must fail it."""
    env = gym.make(ENV_ID, preset="sb-4x4", render_mode="ansi").unwrapped
    monkeypatch.setattr(env, "metadata", {"render_modes": ["ansi", "rgb_array"]})
    with pytest.raises(UserWarning, match="render fps"):
        check_env_strictly(env)


def agent_cell(img: np.ndarray) -> tuple[int, int]:
    """The (row, col) of the only cell whose centre has the agent's colour."""
    centres = img[CELL_PIXELS // 2::CELL_PIXELS, CELL_PIXELS // 2::CELL_PIXELS]
    hits = np.argwhere((centres == COLOURS["agent"]).all(axis=2))
    assert len(hits) == 1, hits
    return tuple(int(i) for i in hits[0])


def test_rgb_array_colours_cells_by_kind_and_marks_the_agent():
    env = GridWorldEnv(map=CUSTOM_MAP, render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (3 * CELL_PIXELS, 5 * CELL_PIXELS, 3)
    assert agent_cell(img) == (0, 0)
    env.step(1)  # right
    img = env.render()
    assert agent_cell(img) == (0, 1)
    centres = img[CELL_PIXELS // 2::CELL_PIXELS, CELL_PIXELS // 2::CELL_PIXELS]
    for s, kind in enumerate(env.cell_kinds):
        if s != env.s:
            assert tuple(centres.reshape(-1, 3)[s]) == COLOURS[kind], kind
    assert len({COLOURS[k] for k in env.cell_kinds}) == 9  # nine kinds, nine colours


@pytest.mark.parametrize("preset", PRESETS)
def test_rgb_array_size_follows_the_grid(preset):
    env = gym.make(ENV_ID, preset=preset, render_mode="rgb_array")
    env.reset(seed=0)
    rows = PRESETS[preset].rows
    assert env.render().shape == (len(rows) * CELL_PIXELS, len(rows[0]) * CELL_PIXELS, 3)


def test_ansi_marks_the_agent():
    env = GridWorldEnv(preset="cliff", render_mode="ansi")
    env.reset(seed=0)
    env.step(0)  # up from the start
    lines = env.render().split("\n")
    assert lines[2] == "@..........." and lines[3] == "SCCCCCCCCCCG"


def test_render_without_a_mode_warns_and_draws_nothing():
    env = GridWorldEnv(preset="sb-4x4")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_an_unknown_render_mode_is_refused():
    with pytest.raises(ValueError, match="render_mode"):
        GridWorldEnv(preset="sb-4x4", render_mode="human")


def test_docstring_has_toy_texts_sections_in_order():
    doc = GridWorldEnv.__doc__
    sections = ["Description", "Action Space", "Observation Space", "Starting State", "Rewards",
                "Episode End", "Information", "Arguments", "References", "Version History"]
    at = [doc.find(f"\n    ## {name}\n") for name in sections]
    assert -1 not in at and at == sorted(at), dict(zip(sections, at, strict=True))
