"""Blackjack (S&B Example 5.1): the exact model against the book and against Gymnasium's own
Blackjack-v1 (sab=True)."""

from __future__ import annotations

from collections import Counter, deque
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.toy_text.blackjack import draw_card

from rl_core import dp
from rl_core.core.mdp import Sampler
from rl_core.core.protocol import ALGORITHMS, ParamError, load, options
from rl_core.envs.blackjack import END, HIT, NATURAL0, STICK, blackjack, labels, state_index

load()

# Figure 5.2's optimal policy, rows player sum 21 down to 12, columns dealer A, 2, ..., 10
FIGURE_5_2 = {
    True: ["SSSSSSSSSS", "SSSSSSSSSS", "SSSSSSSSSS", "HSSSSSSSHH"] + ["HHHHHHHHHH"] * 6,
    False: ["SSSSSSSSSS"] * 5 + ["HSSSSSHHHH"] * 4 + ["HHHSSSHHHH"],
}


def final(snapshots):
    """The last snapshot of a run."""
    return deque(snapshots, maxlen=1)[0]


def chi2_limit(df: int) -> float:
    """The 0.999 quantile of chi-square with df degrees of freedom (Wilson-Hilferty, within
    about 1% for df >= 1): a correct sampler fails one test in a thousand."""
    z = 3.090
    return df * (1 - 2 / (9 * df) + z * np.sqrt(2 / (9 * df))) ** 3


def test_the_exact_value_of_stick_20_at_13_2_usable_ace_is_the_books():
    """Figure 5.3's text: about -0.27726, from 100 million episodes (SE about 1e-4)."""
    m = blackjack()
    v = dp.exact_values(m, m.policy("stick_20"), 1.0)
    assert abs(v[state_index(13, 2, True)] - (-0.27726)) < 4e-4
    assert m.n_states == 211 and m.terminal.tolist().count(True) == 1
    assert labels()[state_index(13, 2, True)] == [13, 2, True]


def test_value_iteration_finds_figure_5_2s_policy():
    alg = ALGORITHMS["value_iteration"]
    m = blackjack()
    last = final(alg.run(m, options(alg.params, theta=1e-10), 0))
    assert last.status == "converged"
    q = np.asarray(last.q)
    for usable, rows in FIGURE_5_2.items():
        for total, row in zip(range(21, 11, -1), rows, strict=True):
            got = "".join("S" if q[state_index(total, d, usable), STICK]
                          >= q[state_index(total, d, usable), HIT] else "H" for d in range(1, 11))
            assert got == row, (usable, total)


def _gym_hand(total: int, usable: bool) -> list[int]:
    if usable:
        return [1, total - 11] if total < 21 else [1, 5, 5]
    return [10, total - 10]


def _ours(label) -> object:
    return tuple(label) if isinstance(label, list) else label


@pytest.mark.parametrize(("total", "dealer", "usable", "natural"), [
    (13, 2, True, False), (16, 10, False, False), (21, 1, True, True), (21, 10, True, False)])
def test_the_sampler_is_gymnasiums_dynamics(total, dealer, usable, natural):
    """Two-sample chi-square per action: (next state, reward) from our Sampler on the exact model
    against Blackjack-v1 (sab=True) stepped from the same hand."""
    n = 3000
    m = blackjack()
    s = NATURAL0 + dealer - 1 if natural else state_index(total, dealer, usable)
    sampler = Sampler(m, np.random.default_rng(1))
    env = gym.make("Blackjack-v1", sab=True).unwrapped
    env.reset(seed=2)
    names = labels()
    for a in (STICK, HIT):
        ours, theirs = Counter(), Counter()
        for _ in range(n):
            s_next, r, done = sampler.step(s, a)
            ours[(_ours(names[s_next]) if not done else "end", r)] += 1
            env.player = [1, 10] if natural else _gym_hand(total, usable)
            env.dealer = [dealer, draw_card(env.np_random)]  # the hidden card: Gymnasium's draw
            obs, r, done, _, _ = env.step(a)
            theirs[((obs[0], obs[1], bool(obs[2])) if not done else "end", r)] += 1
        cells = sorted(set(ours) | set(theirs), key=str)
        o = np.array([ours[c] for c in cells], float)
        t = np.array([theirs[c] for c in cells], float)
        keep = o + t > 0
        chi2 = (((o - t) ** 2)[keep] / (o + t)[keep]).sum()  # equal sample sizes
        assert chi2 < chi2_limit(max(1, keep.sum() - 1)), (a, chi2, cells)
        assert set(ours) <= set(theirs) | {c for c in ours if ours[c] < 5}


def test_the_start_distribution_is_gymnasiums_deal_hitting_below_12():
    n = 8000
    m = blackjack()
    env = gym.make("Blackjack-v1", sab=True).unwrapped
    env.reset(seed=3)
    counts = np.zeros(m.n_states)
    for _ in range(n):
        obs, _ = env.reset()
        natural = sorted(env.player) == [1, 10]
        while obs[0] < 12:
            obs, _, _, _, _ = env.step(HIT)
        s = NATURAL0 + obs[1] - 1 if natural else state_index(obs[0], obs[1], bool(obs[2]))
        counts[s] += 1
    expected = n * m.start
    big = expected >= 5  # cells too small for chi-square are pooled into one
    o = np.append(counts[big], counts[~big].sum())
    e = np.append(expected[big], expected[~big].sum())
    chi2 = ((o - e) ** 2 / e).sum()
    assert chi2 < chi2_limit(len(o) - 1), chi2
    assert m.start[END] == 0


def test_mc_prediction_of_stick_20_is_within_its_standard_error():
    alg = ALGORITHMS["mc_prediction"]
    m = blackjack(13, 2, True)
    p = options(alg.params, policy="stick_20", episodes=10_000, runs=1)
    last = final(alg.run(m, p, 5))
    exact = dp.exact_values(m, m.policy("stick_20"), 1.0)[state_index(13, 2, True)]
    # returns are in [-1, 1]: SE <= 1 / sqrt(n); 4 SE
    assert abs(last.v[state_index(13, 2, True)] - exact) < 4 / np.sqrt(10_000)
    assert "rms_error" in last.metrics


def test_monte_carlo_es_starts_everywhere_and_nears_figure_5_2():
    alg = ALGORITHMS["mc_control_es"]
    m = blackjack()
    last = final(alg.run(m, options(alg.params, episodes=30_000, runs=1), 0))
    q = np.asarray(last.q)
    # every pair was tried (a pair's average return can be exactly 0 by chance: a few)
    assert (q[:210] != 0).mean() > 0.97
    alg_vi = ALGORITHMS["value_iteration"]
    opt_q = final(alg_vi.run(m, options(alg_vi.params), 0)).q
    best = dp.best_actions(m, np.asarray(opt_q))
    agree = np.mean([best[s, int(np.argmax(q[s]))] for s in range(200)])
    assert agree > 0.85, agree


@pytest.mark.parametrize(("given", "param"), [
    ({"player_sum": 13}, "dealer"), ({"player_sum": 13, "dealer": 2}, "usable_ace"),
    ({"dealer": 2, "usable_ace": True}, "player_sum")])
def test_a_start_needs_all_three(given, param):
    from rl_core.envs.blackjack import build

    values = {"player_sum": None, "dealer": None, "usable_ace": None, **given}
    with pytest.raises(ParamError) as e:
        build(values, SimpleNamespace())
    assert e.value.param == param
