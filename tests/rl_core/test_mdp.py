import gymnasium as gym
import numpy as np
import pytest

import rl_core
from rl_core.core.mdp import (
    Block,
    Sampler,
    TabularMDP,
    _cumulative,
    from_gymnasium,
    from_model,
    to_model,
)
from rl_core.envs.frozenlake import frozenlake
from rl_core.envs.randomwalk import random_walk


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


def _first_steps(mdp, pi, seed, n, limit=100):
    """(S_0, A_0, S_1) of n episodes from Sampler.blocks, and the blocks' episodes."""
    episodes = []
    blocks = Sampler(mdp, np.random.default_rng(seed)).blocks(pi, limit)
    while len(episodes) < n:
        episodes.extend(next(blocks).episodes())
    episodes = episodes[:n]
    firsts = [(steps[0][0], steps[0][1], steps[1][0] if len(steps) > 1 else end)
              for steps, end, _ in episodes]
    return firsts, episodes


def test_blocks_draw_the_start_the_policy_and_the_model():
    """Chi-square of (A_0, S_1) from FrozenLake's start under a policy with a zero entry
    against pi(a|s) p(s'|s, a); the zero-probability action is never taken."""
    mdp = frozenlake("4x4", slippery=True)
    pi = np.tile([0.5, 0.3, 0.0, 0.2], (16, 1))
    n = 20_000
    firsts, _ = _first_steps(mdp, pi, 2, n)
    counts = np.zeros((4, 16))
    for s0, a0, s1 in firsts:
        assert s0 == 0
        counts[a0, s1] += 1
    expected = np.zeros((4, 16))
    for a in range(4):
        np.add.at(expected[a], mdp.next_state[0, a], pi[0, a] * mdp.prob[0, a] * n)
    seen = expected > 0
    assert counts[~seen].sum() == 0 and counts[2].sum() == 0
    chi2 = (((counts - expected) ** 2)[seen] / expected[seen]).sum()
    df = seen.sum() - 1  # 3 actions x 2 successors at the corner (1 cell repeats) - 1
    assert chi2 < df * (1 - 2 / (9 * df) + 3.090 * np.sqrt(2 / (9 * df))) ** 3, chi2


def test_blocks_are_reproducible_cut_at_the_limit_and_round_trip():
    mdp = random_walk(5)
    pi = mdp.policy("random")
    _, a = _first_steps(mdp, pi, 7, 300, limit=3)
    _, b = _first_steps(mdp, pi, 7, 300, limit=3)
    assert a == b
    assert _first_steps(mdp, pi, 8, 300, limit=3)[1] != a
    for steps, end, done in a:
        assert 1 <= len(steps) <= 3
        # a walk from C ends in 3 steps only at A's left or E's right; else it is cut
        assert done == (end in (0, 6))
        if not done:
            assert len(steps) == 3 and 1 <= end <= 5
        states = [s for s, _, _ in steps] + [end]
        assert all(abs(x - y) == 1 for x, y in zip(states[:-1], states[1:], strict=True))
        assert [r for _, _, r in steps] == [0.0] * (len(steps) - 1) + [float(end == 6)]
    block = Block.of(a[:50])
    assert block.episodes() == a[:50] and block.steps == sum(len(s) for s, _, _ in a[:50])


@pytest.mark.parametrize("p", [[0.2, 0.0, 0.8], [0.0, 1.0, 0.0], [0.1, 0.3, 0.6 - 1e-12, 0.0]])
def test_cumulative_never_draws_a_zero_probability(p):
    cum = _cumulative(np.array(p))
    u = np.array([0.0, 1e-300, 0.2, 0.5, np.nextafter(1.0, 0.0)])
    drawn = (cum <= u[:, None]).sum(axis=1)
    assert all(p[i] > 0 for i in drawn), drawn
