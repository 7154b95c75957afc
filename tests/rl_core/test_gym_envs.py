"""Every rl_core/* Gymnasium id against Gymnasium's own env tests (tests/envs/test_envs.py: the
env checker, the passive checker, seeded determinism, pickling), its model (P rebuilds the
registry's TabularMDP; steps and resets follow it, chi-square), and toy_text's docstrings."""

from __future__ import annotations

import copy
import importlib
import pickle
import pkgutil
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence

import rl_core  # noqa: F401 - registers the ids
import rl_core.envs
from rl_core.core.mdp import from_gymnasium
from rl_core.core.protocol import ENVIRONMENTS, ParamError, environments
from rl_core.envs._gym import GYM_ENVS, TabularEnv
from rl_core.envs.frozenlake import frozenlake
from tests.rl_core.test_blackjack import chi2_limit
from tests.rl_core.test_gridworld_gym import check_env_strictly

IDS = sorted(k for k in gym.registry if k.startswith("rl_core/"))
LIMITS = type("Limits", (), {"max_cells": 10_000})()


def test_every_environment_with_a_sampler_is_registered():
    assert IDS == sorted(f"rl_core/{name}-v0" for name in (
        "GridWorld", "RandomWalk", "Gambler", "CarRental", "Blackjack", "MaximizationBias",
        "OneState"))
    assert sorted(GYM_ENVS) == IDS
    for env_id in IDS:
        assert gym.spec(env_id).entry_point.startswith("rl_core.envs.")


def model_of(env_id: str, **params):
    """The registry's own TabularMDP of the environment behind ``env_id``: its defaults, and
    ``params`` over them."""
    env = ENVIRONMENTS[GYM_ENVS[env_id].environment]
    return env.build({p.name: p.default for p in env.params} | params, LIMITS)


# --- Gymnasium's tests/envs/test_envs.py, for our ids -------------------------------------
@pytest.mark.parametrize("render_mode", [None, "ansi"])
@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes_without_warnings(env_id, render_mode):
    """test_all_env_api, render check included: made by gymnasium.make(id) alone."""
    check_env_strictly(gym.make(env_id, render_mode=render_mode).unwrapped)


@pytest.mark.parametrize(("env_id", "kwargs"), [
    ("rl_core/Gambler-v0", {"goal": 2, "p_h": 0.0}), ("rl_core/Gambler-v0", {"p_h": 1.0}),
    ("rl_core/Blackjack-v0", {"player_sum": 21, "dealer": 1, "usable_ace": True}),
    ("rl_core/RandomWalk-v0", {"n_states": 1}),
    ("rl_core/CarRental-v0", {"max_cars": 2, "max_move": 2}),
    ("rl_core/MaximizationBias-v0", {"n_b_actions": 1}),
    ("rl_core/GridWorld-v0", {"map": "S.A/#Ca/..G", "slip": 0.5})], ids=str)
def test_check_env_passes_at_the_edges_of_the_arguments(env_id, kwargs):
    check_env_strictly(gym.make(env_id, render_mode="ansi", **kwargs).unwrapped)


@pytest.mark.parametrize("env_id", IDS)
def test_the_passive_checker_is_silent(env_id):
    """test_all_env_passive_env_checker: make, reset, one sampled step, no warning at all."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id)
        env.reset()
        env.step(env.action_space.sample())
        env.close()


def rollout(env: gym.Env, n: int, seed: int, reset_seed: int | None = None) -> list:
    """n steps of actions sampled from an action space seeded with ``seed``, reset (seeded
    with ``reset_seed``, else ``seed``) at each end."""
    env.action_space.seed(seed)
    out = []
    for _ in range(n):
        step = env.step(env.action_space.sample())
        out.append(step)
        if step[2] or step[3]:
            out.append(env.reset(seed=seed if reset_seed is None else reset_seed))
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_two_envs_from_one_seed_roll_out_identically(env_id):
    """test_env_determinism_rollout (200 steps rather than 50), and another seed differs."""
    one, two, other = (gym.make(env_id, disable_env_checker=True) for _ in range(3))
    first = one.reset(seed=0)
    assert data_equivalence(first, two.reset(seed=0), exact=True)
    steps = rollout(one, 200, seed=0)
    assert data_equivalence(steps, rollout(two, 200, seed=0), exact=True)
    for step in steps:
        assert one.observation_space.contains(step[0])
    assert not data_equivalence([first, *steps],
                                [other.reset(seed=1), *rollout(other, 200, 0, reset_seed=1)])


@pytest.mark.parametrize("env_id", IDS)
def test_a_seeded_reset_then_unseeded_resets_repeat(env_id):
    """check_env's reset check, over many resets: reset(seed) then reset() n times gives the
    same starts twice, in one env and in another."""
    env, twin = gym.make(env_id), gym.make(env_id)
    runs = []
    for e in (env, env, twin):
        runs.append([e.reset(seed=123)] + [e.reset() for _ in range(30)])
    assert data_equivalence(runs[0], runs[1], exact=True)
    assert data_equivalence(runs[0], runs[2], exact=True)


@pytest.mark.parametrize("clone", [lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy],
                         ids=["pickle", "deepcopy"])
@pytest.mark.parametrize("env_id", IDS)
def test_a_copy_steps_as_the_original(env_id, clone):
    """test_pickle_env, and more: copied mid-episode, the copy goes on as the original."""
    env = gym.make(env_id)
    action = env.action_space.sample()
    reset, step = env.reset(seed=123), env.step(action)
    twin = clone(env)
    assert data_equivalence(twin.reset(seed=123), reset)
    assert data_equivalence(twin.step(action), step)
    env.reset(seed=7)
    rollout(env, 25, seed=7)
    twin = clone(env)
    assert data_equivalence(rollout(twin, 100, seed=8), rollout(env, 100, seed=8), exact=True)


# --- the model: P, steps and resets -------------------------------------------------------
def compacted(mdp) -> tuple[np.ndarray, ...]:
    """The model's outcomes of positive probability, in order, moved to the front of each
    (s, a) row (the padding of P's convention left out): what P lists."""
    order = np.argsort(mdp.prob == 0, axis=2, kind="stable")
    keep = np.take_along_axis(mdp.prob, order, 2) > 0
    return keep, *(np.where(keep, np.take_along_axis(a, order, 2), 0) for a in (
        mdp.next_state, mdp.prob, mdp.reward, mdp.terminated))


# from_gymnasium reads P in Python: car rental's default model (2.1 million outcomes) takes
# seconds, a smaller one the same code in a tenth of the time.
SMALLER = {"rl_core/CarRental-v0": {"max_cars": 10}}


@pytest.mark.parametrize("env_id", IDS)
def test_p_rebuilds_the_registrys_model(env_id):
    """from_gymnasium(gymnasium.make(id)) is the registry's build, outcome for outcome."""
    kwargs = SMALLER.get(env_id, {})
    built, rebuilt = model_of(env_id, **kwargs), from_gymnasium(gym.make(env_id, **kwargs))
    assert (rebuilt.n_states, rebuilt.n_actions) == (built.n_states, built.n_actions)
    assert rebuilt.action_labels == built.action_labels
    k = min(built.n_outcomes, rebuilt.n_outcomes)
    for a, b in zip(compacted(built), compacted(rebuilt), strict=True):
        assert np.array_equal(a[:, :, k:], np.zeros_like(a[:, :, k:]))
        assert np.array_equal(b[:, :, k:], np.zeros_like(b[:, :, k:]))
        assert np.array_equal(a[:, :, :k], b[:, :, :k])
    for name in ("start", "expected_reward", "terminal", "absorbing"):
        assert np.array_equal(getattr(rebuilt, name), getattr(built, name)), name


def test_p_is_gymnasiums_convention():
    env = gym.make("rl_core/Gambler-v0", goal=4, p_h=0.25).unwrapped
    assert len(env.P) == 5 and len(env.P[2]) == 2
    assert env.P[2][1] == [(0.25, 4, 1.0, True), (0.75, 0, 0.0, True)]  # stake 2 from 2
    assert env.P[1][1] == [(0.25, 1, 0.0, False), (0.75, 1, 0.0, False)]  # not allowed: stays
    with pytest.raises(KeyError):
        env.P[5]


def chi2_ok(counts: np.ndarray, p: np.ndarray) -> None:
    """Chi-square of counts against the probabilities p, cells expected under 5 pooled into
    one; nothing where p is 0."""
    n = counts.sum()
    assert counts[p == 0].sum() == 0
    expected = n * p
    big = expected >= 5
    o = np.append(counts[big], counts[~big & (p > 0)].sum())
    e = np.append(expected[big], expected[~big & (p > 0)].sum())
    o, e = o[e > 0], e[e > 0]
    chi2 = ((o - e) ** 2 / e).sum()
    assert chi2 < chi2_limit(max(1, len(o) - 1)), (chi2, len(o))


def random_pairs(mdp, n: int, seed: int) -> list[tuple[int, int]]:
    """n (state, action) pairs with more than one outcome (else any), drawn at random."""
    many = np.argwhere(np.count_nonzero(mdp.prob > 0, axis=2) > 1)
    if not len(many):
        many = np.argwhere(mdp.prob.sum(axis=2) > 0)
    rng = np.random.default_rng(seed)
    return [tuple(int(x) for x in many[i]) for i in rng.choice(len(many), min(n, len(many)),
                                                                replace=False)]


# The default grid moves as told: a slippery one has random transitions to test.
RANDOM = {"rl_core/GridWorld-v0": {"preset": "cliff", "slip": 0.3}}


@pytest.mark.parametrize("env_id", IDS)
def test_steps_follow_the_model(env_id):
    """From a few (s, a) of more than one outcome, env.step's next states are the model's
    (chi-square), each step one of P[s][a]'s outcomes with its probability as info["prob"]."""
    env = gym.make(env_id, disable_env_checker=True, **RANDOM.get(env_id, {})).unwrapped
    mdp = env.to_mdp()
    env.reset(seed=0)
    pairs = random_pairs(mdp, 3, seed=1)
    noisy = mdp.reward_sd is not None
    for s, a in pairs:
        outcomes = env.P[s][a]
        counts = np.zeros(mdp.n_states)
        for _ in range(3000):
            env.s = s
            s_next, r, terminated, truncated, info = env.step(a)
            counts[s_next] += 1
            assert truncated is False
            assert any((p, s2, t) == (info["prob"], s_next, terminated) and (noisy or r == r2)
                       for p, s2, r2, t in outcomes)
        p = np.zeros(mdp.n_states)
        np.add.at(p, mdp.next_state[s, a], mdp.prob[s, a])
        chi2_ok(counts, p)


@pytest.mark.parametrize("env_id", IDS)
def test_resets_follow_the_start_distribution(env_id):
    env = gym.make(env_id, disable_env_checker=True).unwrapped
    start = env.to_mdp().start
    env.reset(seed=0)
    counts = np.bincount([env.reset()[0] for _ in range(4000)], minlength=len(start))
    chi2_ok(counts, start)


STANDARD_NORMAL_DECILES = (-1.2816, -0.8416, -0.5244, -0.2533, 0.0, 0.2533, 0.5244, 0.8416,
                           1.2816)


def test_maximization_bias_rewards_from_b_are_normal_around_b_mean():
    """Chi-square of B's sampled rewards over the ten deciles of N(b_mean, 1), per action."""
    env = gym.make("rl_core/MaximizationBias-v0", n_b_actions=3, b_mean=-0.5).unwrapped
    env.reset(seed=0)
    b = env.to_mdp().state_labels.index("B")
    for a in range(3):
        rewards = []
        for _ in range(3000):
            env.s = b
            s_next, r, terminated, _, _ = env.step(a)
            assert terminated and env.to_mdp().state_labels[s_next] == "left end"
            rewards.append(r)
        counts = np.bincount(np.searchsorted(STANDARD_NORMAL_DECILES, np.array(rewards) + 0.5),
                             minlength=10)
        chi2_ok(counts, np.full(10, 0.1))
    env.s = env.to_mdp().state_labels.index("A")
    assert env.step(0)[1] == 0.0  # A's rewards are exact


def test_a_masked_action_is_flagged_and_kept_as_the_model_says():
    env = gym.make("rl_core/CarRental-v0", max_cars=3, max_move=1).unwrapped
    _, info = env.reset(seed=0)
    mdp = env.to_mdp()
    env.s = 0  # no cars anywhere: only moving nothing is allowed
    s_next, _, _, _, info = env.step(0)
    assert info["action_mask"].tolist() == mdp.allowed[s_next].astype(int).tolist()
    assert env.P[0][0] == env.P[0][1]  # a move of cars that are not there is moving none


def test_unknown_or_bad_parameters_are_named():
    with pytest.raises(TypeError, match=r"'goa'.*p_h, goal"):
        gym.make("rl_core/Gambler-v0", goa=10)
    with pytest.raises(ParamError, match="p_h") as e:
        gym.make("rl_core/Gambler-v0", p_h=1.5)
    assert e.value.param == "p_h"
    with pytest.raises(ParamError, match="dealer"):
        gym.make("rl_core/Blackjack-v0", player_sum=13, usable_ace=True)
    with pytest.raises(ValueError, match="render_mode"):
        GYM_ENVS["rl_core/OneState-v0"](render_mode="human")


def test_parameters_reach_the_model():
    env = gym.make("rl_core/Blackjack-v0", player_sum=13, dealer=2, usable_ace=True).unwrapped
    assert env.to_mdp().state_labels[env.reset(seed=0)[0]] == [13, 2, True]
    assert gym.make("rl_core/RandomWalk-v0", n_states=19).observation_space.n == 21
    assert gym.make("rl_core/GridWorld-v0").unwrapped.preset == "sb-4x4"


def test_ansi_draws_the_agent_on_a_row_or_names_the_state():
    walk = gym.make("rl_core/RandomWalk-v0", render_mode="ansi")
    walk.reset(seed=0)
    assert walk.render() == "0AB@DE1"
    gambler = gym.make("rl_core/Gambler-v0", render_mode="ansi")
    gambler.reset(seed=0)
    assert gambler.render() == "state 50"
    quiet = gym.make("rl_core/Gambler-v0").unwrapped
    quiet.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert quiet.render() is None


@pytest.mark.parametrize(("preset", "kwargs"), [
    ("8x8", {"slippery": False}), (None, {"map": "SFH/FFF/HFG", "success_rate": 0.6})])
def test_frozenlake_is_gymnasiums_own(preset, kwargs):
    """Nothing registered for FrozenLake: our problem is FrozenLake-v1's model, arguments
    passed through."""
    ours = frozenlake(preset, **kwargs)
    theirs = gym.make("FrozenLake-v1", is_slippery=kwargs.get("slippery", True),
                      success_rate=kwargs.get("success_rate", 1 / 3),
                      **({"desc": kwargs["map"].split("/")} if "map" in kwargs
                         else {"map_name": preset}))
    rebuilt = from_gymnasium(theirs)
    for name in ("next_state", "prob", "reward", "terminated", "start"):
        assert np.array_equal(getattr(ours, name), getattr(rebuilt, name)), name
    assert not any(k.startswith("rl_core/FrozenLake") for k in gym.registry)


# --- toy_text's docstring sections --------------------------------------------------------
SECTIONS = ["Description", "Action Space", "Observation Space", "Starting State", "Rewards",
            "Episode End", "Arguments", "References", "Version History"]
MODULES = [info.name for info in pkgutil.iter_modules(rl_core.envs.__path__)
           if not info.name.startswith("_")]


def documented(module_name: str) -> tuple[str, list]:
    """The docstring carrying a module's sections (its Gymnasium env class's, else the
    module's own) and the registry environments it documents."""
    module = importlib.import_module(f"rl_core.envs.{module_name}")
    classes = [c for c in vars(module).values() if isinstance(c, type)
               and issubclass(c, TabularEnv) and c.__module__ == module.__name__]
    envs = [e for e in environments().values() if e.build.__module__ == module.__name__]
    return (classes[0].__doc__ if classes else module.__doc__), envs


@pytest.mark.parametrize("module_name", MODULES)
def test_every_environment_file_has_toy_texts_sections(module_name):
    doc, envs = documented(module_name)
    at = [doc.find(f"## {name}\n") for name in SECTIONS]
    assert -1 not in at and at == sorted(at), dict(zip(SECTIONS, at, strict=True))
    arguments = doc[doc.find("## Arguments"):doc.find("## References")]
    assert envs
    for env in envs:
        for p in env.params:
            assert f"``{p.name}``" in arguments, (env.name, p.name)
