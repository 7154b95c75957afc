"""Blocks of episodes as one snapshot (Snapshot.block, Algorithm.blocks): a consumer that reads
them sees the very run that ``run`` yields one snapshot per episode."""

from __future__ import annotations

import numpy as np
import pytest

import rl_core
from rl_core.core.protocol import ALGORITHMS, load, options
from rl_core.core.snapshot import Snapshot, units
from rl_core.envs.blackjack import blackjack
from rl_core.envs.randomwalk import random_walk
from rl_core.modelfree.blocks import updates

load()
MC = ALGORITHMS["mc_prediction"]


def same_run(a: list[Snapshot], b: list[Snapshot]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert (x.kind, x.iteration, x.step, x.status, x.note) == (
            y.kind, y.iteration, y.step, y.status, y.note)
        assert dict(x.metrics) == dict(y.metrics)
        assert dict(x.results) == dict(y.results)
        assert np.array_equal(x.v, y.v) and np.array_equal(x.pi, y.pi)


@pytest.mark.parametrize("make, given", [
    (blackjack, {"policy": "stick_20", "episodes": 3000}),
    (blackjack, {"policy": "random", "episodes": 700, "alpha_schedule": "constant",
                 "alpha": 0.02}),
    (lambda: random_walk(5), {"episodes": 300, "first_visit": False}),
    (lambda: random_walk(5), {"episodes": 300, "alpha_schedule": "constant", "alpha": 0.1}),
    (lambda: rl_core.make_gridworld("sb-4x4"), {"episodes": 40, "max_steps": 400,
                                                "first_visit": False}),
])
def test_blocks_taken_apart_are_the_run_episode_by_episode(make, given):
    mdp = make()
    p = options(MC.params, runs=1, **given)
    blocks = list(MC.blocks(mdp, p, 5))
    assert any(b.span > 1 for b in blocks)  # the fast path made blocks
    assert sum(b.span for b in blocks) == given["episodes"]
    one_by_one = list(MC.run(mdp, p, 5))
    same_run(list(units(blocks)), one_by_one)
    # a block reads as its last episode, with every episode's points in its curves
    at = 0
    for b in blocks:
        last = one_by_one[at + b.span - 1]
        assert (b.iteration, b.step, b.status) == (last.iteration, last.step, last.status)
        assert np.array_equal(b.v, last.v)
        for key, points in b.metrics.items():
            points = list(points) if b.span > 1 else [points]  # a block of one is plain
            assert points == [s.metrics[key] for s in one_by_one[at:at + b.span]]
        at += b.span


def test_blocks_are_the_step_by_step_run_bit_for_bit():
    """The step-by-step path is the book's box literally; the blocks' V is its V exactly."""
    mdp = blackjack()
    for schedule in ("1/n", "constant"):
        given = {"policy": "stick_20", "episodes": 2000, "alpha_schedule": schedule,
                 "alpha": 0.05}
        fast = list(MC.blocks(mdp, options(MC.params, runs=1, **given), 1))[-1]
        slow = list(MC.run(mdp, options(MC.params, runs=1, granularity="step", **given), 1))[-1]
        assert np.array_equal(fast.v, slow.v)


def box(s, g, v, n, returns, alpha):
    """The updates one by one, in order, as the book's box writes them."""
    old, new = [], []
    for state, g_t in zip(s.tolist(), g.tolist(), strict=True):
        old.append(v[state])
        n[state] += 1
        if alpha is None:
            returns[state] += g_t
            v[state] = returns[state] / n[state]
        else:
            v[state] = v[state] + alpha * (g_t - v[state])
        new.append(v[state])
    return np.array(old), np.array(new)


@pytest.mark.parametrize("alpha", [None, 0.1])
@pytest.mark.parametrize("dense", [None, 0])  # a grid by state, or gathering each k's updates
def test_all_states_kth_updates_at_once_are_the_box_one_by_one(alpha, dense):
    rng = np.random.default_rng(3)
    s = rng.integers(0, 9, size=500)
    g = rng.normal(size=500) * 10
    start = rng.normal(size=9)
    counts = rng.integers(0, 5, size=9)
    sums = start * counts
    expected_v, expected_n, expected_sums = start.copy(), counts.copy(), sums.copy()
    old0, new0 = box(s, g, expected_v, expected_n, expected_sums, alpha)
    v, n, returns = start.copy(), counts.copy(), sums.copy()
    old, new = updates(s, g, v, n, returns, alpha, dense=dense)
    assert np.array_equal(old, old0) and np.array_equal(new, new0)
    assert np.array_equal(v, expected_v) and np.array_equal(n, expected_n)
    if alpha is None:
        assert np.array_equal(returns, expected_sums)


def test_a_block_is_its_last_moment_with_the_curves_of_all():
    made = []

    def unit(i):
        made.append(i)
        return Snapshot("episode", 11 + i, metrics={"x": float(i)})

    last = Snapshot("episode", 13, metrics={"x": 2.0}, status="budget_exhausted")
    block = Snapshot.block(last, {"x": [0.0, 1.0, 2.0]}, unit)
    assert (block.span, block.iteration, block.status) == (3, 13, "budget_exhausted")
    assert block.at(2) is last and made == []
    assert [m.iteration for m in units([block, last])] == [11, 12, 13, 13]
    assert made == [0, 1]
    with pytest.raises(IndexError):
        block.at(3)
    with pytest.raises(TypeError):
        block.replace(note="x")
    with pytest.raises(ValueError):
        Snapshot.block(last, {"x": [1.0], "y": [1.0, 2.0]}, unit)
    assert last.at(0) is last and last.span == 1


def test_a_block_without_updates_changes_nothing():
    v, n, returns = np.ones(3), np.ones(3, dtype=np.int64), np.ones(3)
    old, new = updates(np.zeros(0, dtype=np.int64), np.zeros(0), v, n, returns, None)
    assert old.size == new.size == 0
    assert v.tolist() == n.tolist() == returns.tolist() == [1, 1, 1]
