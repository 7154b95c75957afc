"""Where a policy goes, exactly: reachability, where an episode can end, and the greedy
roll-out (path, reach probabilities, expected steps) against absorbing chains solved by
hand on small worlds."""

from __future__ import annotations

import numpy as np
import pytest

import rl_core
from rl_core.core import rollout as ro
from rl_core.core.rollout import can_end, ends, reachable, rollout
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


def policy(m, moves: dict[int, dict[int, float]], default: int = RIGHT) -> np.ndarray:
    """A policy: ``moves[state] = {action: probability}``, ``default`` elsewhere."""
    pi = only(m, default)
    for s, row in moves.items():
        pi[s] = 0.0
        for a, p in row.items():
            pi[s, a] = p
    return pi


def test_a_corridor_with_slip_takes_three_over_one_minus_slip_steps():
    # 1 x 4: a slip perpendicular to "right" bumps the edge (the agent stays), so each step
    # advances with probability 1 - slip: 3 / (1 - slip) steps on average, always to G.
    for slip in (0.0, 0.2, 0.5):
        m = mdp("S..G", slip=slip)
        out = rollout(m, only(m, RIGHT))
        assert out["path"] == [0, 1, 2, 3]
        assert out["reach"] == [[3, pytest.approx(1.0, abs=1e-12)]]
        assert out["expected_steps"] == pytest.approx(3 / (1 - slip), rel=1e-12)
        assert "after" in out["note"] and "(0, 3) (1)" in out["note"]
    # a long expected episode is written with thousands separators, as every count on a page
    m = mdp("S..G", slip=0.998)
    out = rollout(m, only(m, RIGHT))
    assert out["expected_steps"] == pytest.approx(1500, rel=1e-9)
    assert "after 1,500 steps on average" in out["note"]


def test_beside_holes_each_end_has_the_probability_a_hand_solution_gives():
    # S . G over H H H, always right, slip s: each step advances with a = 1 - s, falls with
    # b = s / 2, stays with b. From a cell the agent advances before falling with
    # a / (a + b) and spends 1 / (a + b) steps there on average.
    s = 0.2
    a, b = 1 - s, s / 2
    m = mdp("S.G/HHH", slip=s)
    out = rollout(m, only(m, RIGHT))
    reach = dict((j, p) for j, p in out["reach"])
    assert set(reach) == {2, 3, 4}
    assert reach[2] == pytest.approx((a / (a + b)) ** 2, rel=1e-12)
    assert reach[3] == pytest.approx(b / (a + b), rel=1e-12)
    assert reach[4] == pytest.approx(a / (a + b) * b / (a + b), rel=1e-12)
    assert out["expected_steps"] == pytest.approx((1 + a / (a + b)) / (a + b), rel=1e-12)
    assert out["path"] == [0, 1, 2]
    assert out["note"].startswith("Episodes end in (0, 2) (0.79), (1, 0) (0.111), (1, 1) "
                                  "(0.0988), after 2.099 steps")


def test_a_policy_that_can_run_forever_has_no_expected_steps():
    # S G over two open cells: from S half right (the goal), half down; below, always down
    # (the bottom edge: a bump, forever). Half the episodes never end.
    m = mdp("SG/..")
    pi = policy(m, {0: {RIGHT: 0.5, DOWN: 0.5}}, default=DOWN)
    out = rollout(m, pi)
    assert out["reach"] == [[1, pytest.approx(0.5, abs=1e-12)]]
    assert out["expected_steps"] is None
    assert out["note"] == ("The greedy policy can run forever: from (1, 0) it never reaches "
                           "the end of an episode (probability 0.5 of never ending).")
    assert out["path"] == [0, 1]  # the first of the tied actions: right
    stuck = rollout(m, only(m, LEFT))
    assert stuck["reach"] == [] and stuck["expected_steps"] is None
    assert stuck["path"] == [0, 0] and "probability 1 of never ending" in stuck["note"]


def test_the_path_follows_the_most_likely_outcome_and_stops_on_a_repeat():
    m = mdp("S../...", slip=0.4)  # no terminal at all: it loops
    pi = policy(m, {0: {RIGHT: 1.0}, 1: {DOWN: 1.0}, 4: {LEFT: 1.0}, 3: {UP: 1.0}})
    out = rollout(m, pi)
    assert out["path"] == [0, 1, 4, 3, 0]
    assert out["expected_steps"] is None and out["reach"] == []
    teleport = mdp("SA.aG")  # A jumps to a whatever the action
    assert rollout(teleport, only(teleport, RIGHT))["path"] == [0, 1, 3, 4]


def test_several_starts_average_over_the_start_distribution():
    # Example 4.1: every non-terminal cell starts; greedy in v_pi is the shortest way to a
    # corner, so an episode takes the mean Manhattan distance to the nearest corner (28/14),
    # and by the grid's half-turn symmetry half end in each corner.
    world = rl_core.make("gridworld", preset="sb-4x4")
    result = rl_core.run("policy_evaluation", world, gamma=1.0)
    out = result.results["rollout"]
    assert out["expected_steps"] == pytest.approx(2.0, rel=1e-9)
    assert out["reach"] == [[0, pytest.approx(0.5, rel=1e-9)], [15, pytest.approx(0.5,
                                                                                    rel=1e-9)]]
    assert out["path"] == [1, 0]


def test_stepping_the_chain_gives_the_dense_solution_and_says_when_it_was_cut(monkeypatch):
    m = mdp("S.G/HHH/...", slip=0.3)
    pi = only(m, RIGHT)
    dense = rollout(m, pi)
    monkeypatch.setattr(ro, "DENSE_STATES", 0)
    stepped = rollout(m, pi)
    assert [j for j, _ in stepped["reach"]] == [j for j, _ in dense["reach"]]
    assert np.allclose([p for _, p in stepped["reach"]], [p for _, p in dense["reach"]],
                       rtol=0, atol=1e-12)
    assert stepped["expected_steps"] == pytest.approx(dense["expected_steps"], abs=1e-11)
    monkeypatch.setattr(ro, "WORK", 10)  # a few steps only
    cut = rollout(m, pi)
    assert cut["expected_steps"] is None and "cut after" in cut["note"]
    assert "lower bounds" in cut["note"]
    assert sum(p for _, p in cut["reach"]) < sum(p for _, p in dense["reach"]) - 1e-3


def test_a_roll_out_is_kept_per_model_and_policy():
    m = mdp("S..G", slip=0.2)
    pi = only(m, RIGHT)
    first = ro.kept(m, pi)
    assert ro.kept(m, pi.copy()) is first  # the same policy: the same roll-out
    assert ro.kept(m, only(m, LEFT)) is not first
    for a in range(ro.KEPT + 1):  # the oldest go
        ro.kept(m, policy(m, {1: {UP: 1.0 - a / 100, DOWN: a / 100}}))
    assert ro.kept(m, pi) is not first and ro.kept(m, pi) == first


def test_dp_sweeps_and_the_result_carry_the_greedy_roll_out_but_state_backups_do_not():
    from rl_core import dp

    world = rl_core.make("gridworld", map="S.G/HHH", slip=0.2, step_reward=-0.1)
    snaps = list(rl_core.stream("value_iteration", world, gamma=0.9, granularity="state"))
    backups = [s for s in snaps if s.kind == "backup"]
    sweeps = [s for s in snaps if s.kind == "sweep"]
    assert backups and sweeps and snaps[-1].status == "converged"
    assert all("rollout" not in s.results for s in backups)
    m = world.problem
    for s in sweeps:  # the policy greedy in the sweep's V, ties split
        q = dp.backup_for(m, 0.9).q(np.asarray(s.v))
        assert s.results["rollout"] == rollout(m, dp.greedy(m, q))
    result = rl_core.run("value_iteration", world, gamma=0.9)
    assert result.results["rollout"] == rollout(m, np.asarray(result.policy))
    assert result.results["rollout"]["path"] == [0, 1, 2]
    improved = list(rl_core.stream("policy_iteration", world, gamma=0.9))
    assert all("rollout" in s.results for s in improved if s.kind == "improvement")
    assert improved[-1].results["rollout"] == result.results["rollout"]


def test_a_large_worlds_sweeps_leave_the_roll_out_to_the_end(monkeypatch):
    monkeypatch.setattr(ro, "EVERY_SWEEP", 6 * 4 * 3 - 1)  # one outcome too many
    world = rl_core.make("gridworld", map="S.G/HHH", slip=0.2, step_reward=-0.1)
    snaps = list(rl_core.stream("value_iteration", world, gamma=0.9))
    assert all("rollout" not in s.results for s in snaps[:-1])
    assert snaps[-1].results["rollout"]["path"] == [0, 1, 2]
    monkeypatch.setattr(ro, "EVERY_SWEEP", 6 * 4 * 3)
    snaps = list(rl_core.stream("value_iteration", world, gamma=0.9))
    assert all("rollout" in s.results for s in snaps)


def test_a_roll_out_needs_finite_values_and_a_run_cut_short_has_one():
    world = rl_core.make("gridworld", map="S.G", rewards="0,1:5", step_reward=0.0)
    last = list(rl_core.stream("policy_evaluation", world, gamma=1.0, max_sweeps=5))[-1]
    assert last.status == "budget_exhausted" and "rollout" in last.results
    from rl_core import dp

    m = world.problem
    assert dp.rollout_of(m, np.full((m.n_states, m.n_actions), np.inf)) == {}
    tied = dp.rollout_of(m, np.zeros((m.n_states, m.n_actions)))["rollout"]
    assert tied["path"] == [0, 0]  # every action tied: the first, up, bumps the edge
