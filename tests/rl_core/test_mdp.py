import gymnasium as gym
import numpy as np
import pytest

import rl_core
from rl_core.envs.frozenlake import frozenlake
from rl_core.envs.randomwalk import random_walk
from rl_core.mdp import Sampler, TabularMDP, from_gymnasium, from_model, to_model


def normalised(model):
    return {s: {a: [(float(p), int(n), float(r), bool(t)) for p, n, r, t in model[s][a]]
                for a in model[s]} for s in model}


@pytest.mark.parametrize("env_id, kwargs", [
    ("FrozenLake-v1", {"map_name": "4x4"}),
    ("FrozenLake-v1", {"map_name": "8x8", "is_slippery": False}),
    ("CliffWalking-v1", {}),
    ("Taxi-v4", {}),
])
def test_gymnasium_models_convert_exactly(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    mdp = from_gymnasium(env)
    expected = normalised(env.unwrapped.P)
    assert to_model(mdp) == {s: {a: [t for t in expected[s][a] if t[0] > 0] for a in expected[s]}
                             for s in expected}
    assert np.allclose(mdp.start, env.unwrapped.initial_state_distrib)


def test_taxi_terminals_come_from_transition_flags():
    mdp = from_gymnasium(gym.make("Taxi-v4"))
    # Every successful drop-off ends the episode and nothing else does.
    assert mdp.terminated.sum() > 0
    assert np.all(mdp.reward[mdp.terminated & (mdp.prob > 0)] == 20)


def one_state(p, ns=0, r=0.0):
    return dict(next_state=np.array([[ns]]).reshape(1, 1, -1), prob=np.array(p).reshape(1, 1, -1),
                reward=np.full((1, 1, len(p)), r), terminated=np.zeros((1, 1, len(p)), bool),
                start=np.array([1.0]), action_labels=("a",))


@pytest.mark.parametrize("kwargs, message", [
    (one_state([0.5, 0.4], ns=[0, 0]), "sum to"),
    (one_state([1.5, -0.5], ns=[0, 0]), "negative probability"),
    (one_state([1.0], ns=[3]), "out of range"),
])
def test_invalid_models_say_what_is_wrong(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TabularMDP(**kwargs)


def test_model_with_missing_state_is_rejected():
    with pytest.raises(ValueError, match="no entry for state 1"):
        from_model({0: {0: [(1.0, 0, 0.0, False)]}, 2: {0: [(1.0, 0, 0.0, False)]}},
                   start=[1, 0, 0], action_labels=("a",))


def test_arrays_are_read_only():
    mdp = rl_core.make_gridworld("sb-4x4")
    with pytest.raises(ValueError):
        mdp.prob[0, 0, 0] = 0.5


def test_sampler_matches_model_distribution():
    """Chi-square check of sampled successors against p(s'|s,a) on slippery FrozenLake."""
    mdp = frozenlake("4x4", slippery=True)
    sampler = Sampler(mdp, np.random.default_rng(1))
    s, a, n = 6, 1, 30_000
    counts = np.zeros(mdp.n_states)
    for _ in range(n):
        counts[sampler.step(s, a)[0]] += 1
    expected = np.zeros(mdp.n_states)
    np.add.at(expected, mdp.next_state[s, a], mdp.prob[s, a] * n)
    mask = expected > 0
    chi2 = (((counts - expected) ** 2)[mask] / expected[mask]).sum()
    assert counts[~mask].sum() == 0
    # 3 outcomes -> 2 degrees of freedom; P(chi2 > 13.8) = 0.001
    assert chi2 < 13.8


def test_sampler_is_reproducible():
    mdp = frozenlake("8x8")
    a = Sampler(mdp, np.random.default_rng(5))
    b = Sampler(mdp, np.random.default_rng(5))
    assert [a.step(10, 2) for _ in range(100)] == [b.step(10, 2) for _ in range(100)]


def test_random_walk_shape():
    mdp = random_walk(5)
    assert mdp.n_states == 7 and mdp.terminal[[0, 6]].all() and mdp.start[3] == 1.0


def test_sampler_and_gymnasium_step_draw_the_same_distribution():
    """Two-sample chi-square: our sampler against FrozenLake-v1's own step, per (s, a)."""
    env = gym.make("FrozenLake-v1", map_name="8x8")
    env.reset(seed=0)
    mdp = frozenlake("8x8")
    sampler = Sampler(mdp, np.random.default_rng(0))
    n = 4000
    for s, a in [(0, 1), (19, 2), (50, 3)]:
        ours, theirs = np.zeros(64), np.zeros(64)
        for _ in range(n):
            ours[sampler.step(s, a)[0]] += 1
            env.unwrapped.s = s
            theirs[env.step(a)[0]] += 1
        seen = (ours + theirs) > 0
        expected = (ours + theirs)[seen] / 2
        chi2 = (((ours[seen] - expected) ** 2 + (theirs[seen] - expected) ** 2) / expected).sum()
        # at most 3 successors -> at most 2 degrees of freedom; P(chi2 > 13.8) = 0.001
        assert chi2 < 13.8, (s, a, chi2)
