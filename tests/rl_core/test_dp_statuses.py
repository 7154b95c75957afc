"""How every dynamic-programming run ends: its status, its note, and the tables of its last
snapshot (what the result reports), for each of the four algorithms."""

import numpy as np
import pytest

import rl_core
from rl_core import dp
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import algorithms, options

DP = ["policy_evaluation", "policy_iteration", "value_iteration", "modified_policy_iteration"]


def run(name, mdp, **given):
    alg = algorithms()[name]
    return list(alg.run(mdp, options(alg.params, **given), 0))


def exploding() -> TabularMDP:
    """One state that loops forever paying 1e11: with gamma 1 its value passes 1e12 (the
    divergence bound) after 11 sweeps."""
    return TabularMDP(next_state=np.zeros((1, 1, 1), dtype=int), prob=np.ones((1, 1, 1)),
                      reward=np.full((1, 1, 1), 1e11), terminated=np.zeros((1, 1, 1), bool),
                      start=np.ones(1), action_labels=("stay",))


@pytest.mark.parametrize("name", DP)
def test_values_past_the_bound_end_as_diverged(name):
    snaps = run(name, exploding(), gamma=1.0, max_sweeps=1000)
    last = snaps[-1]
    assert last.status == "diverged" and last.note.endswith("The values diverged.")
    assert last.results["outcome"] == "The values diverged."
    assert 10 <= last.iteration <= 12 and all(s.status is None for s in snaps[:-1])


@pytest.mark.parametrize("name", DP)
def test_a_sweep_budget_ends_the_run_after_exactly_that_many_sweeps(name):
    mdp = rl_core.make_gridworld("sb-4x4")
    snaps = run(name, mdp, gamma=1.0, max_sweeps=3)
    last = snaps[-1]
    assert last.status == "budget_exhausted" and last.iteration == 3
    assert "Did not converge within 3 sweeps" in last.note
    assert last.results["outcome"] == last.note.split(". ", 1)[1]
    sweeps = [s for s in snaps if s.kind == "sweep"]
    assert [s.iteration for s in sweeps] == [1, 2, 3]


@pytest.mark.parametrize("name", ["policy_evaluation", "value_iteration"])
def test_the_last_snapshot_has_q_of_the_final_values(name):
    mdp = rl_core.make_gridworld("sb-5x5")
    for given in ({"gamma": 0.9}, {"gamma": 0.9, "max_sweeps": 4}):
        last = run(name, mdp, **given)[-1]
        assert last.q is not None
        np.testing.assert_allclose(last.q, dp.Backup(mdp, 0.9).q(np.asarray(last.v)),
                                   atol=1e-9)


def test_policy_evaluation_evaluates_the_policy_it_is_given():
    from rl_core.algorithms.policy_evaluation import policy_evaluation

    mdp = rl_core.make_gridworld("sb-4x4")
    left = np.zeros((16, 4))
    left[:, 3] = 1.0  # always left: from column c the corner is c steps away on row 0
    p = options(algorithms()["policy_evaluation"].params, gamma=0.5, theta=1e-12)
    last = list(policy_evaluation(mdp, p, pi=left))[-1]
    assert np.array_equal(last.pi, left)
    # row 0: V(0, c) = -(1 - 0.5^c) / 0.5, the discounted sum of c rewards of -1
    for c in range(1, 4):
        assert last.v[c] == pytest.approx(-(1 - 0.5 ** c) / 0.5, abs=1e-9)


@pytest.mark.parametrize("name", DP)
def test_greedy_ties_split_or_break_at_random(name):
    # sb-4x4 has exact ties (two ways to a corner): split gives 0.5s, random gives 0/1 rows.
    if name == "policy_evaluation":
        pytest.skip("evaluation keeps the given policy")
    mdp = rl_core.make_gridworld("sb-4x4")
    split = run(name, mdp, gamma=1.0, ties="split")[-1].pi
    chosen = run(name, mdp, gamma=1.0, ties="random")[-1].pi
    live = ~mdp.absorbing  # (policy iteration keeps a terminal state's first policy)
    assert np.any((split[live] > 0) & (split[live] < 1))
    assert set(np.unique(chosen[live])) <= {0.0, 1.0}


@pytest.mark.parametrize("name, outcome", [
    ("policy_evaluation", "Converged: change below θ = 10⁻⁶."),
    ("policy_iteration", "The greedy policy is optimal."),
    ("value_iteration", "Converged: the greedy policy is optimal."),
    ("modified_policy_iteration", "Converged: the greedy policy is optimal.")])
def test_a_converged_run_says_so_and_reports_q_its_greedy_policy_and_every_optimal_action(
        name, outcome):
    """Kills: an outcome note lost or changed, the last snapshot without its action values or
    with another policy, the optimal actions (Exercise 4.8's every way to act) not reported."""
    mdp = rl_core.make_gridworld("sb-5x5")
    last = run(name, mdp, gamma=0.9)[-1]
    assert last.status in ("converged", "policy_stable") and last.results["outcome"] == outcome
    assert last.note.endswith(". " + outcome)
    q = dp.Backup(mdp, 0.9).q(np.asarray(last.v))
    np.testing.assert_allclose(last.q, q, atol=1e-6)
    if name != "policy_evaluation":
        assert last.results["optimal_actions"] == dp.optimal_actions(mdp, last.q)[
            "optimal_actions"]
        assert dp.is_greedy(mdp, last.pi, last.q)
        assert any(len(a) > 1 for a in last.results["optimal_actions"])  # 5x5 has ties


def test_value_iteration_out_of_sweeps_still_reports_the_optimal_actions_of_its_last_v():
    mdp = rl_core.make_gridworld("sb-5x5")
    last = run("value_iteration", mdp, gamma=0.9, max_sweeps=5)[-1]
    assert last.status == "budget_exhausted"
    assert last.results["optimal_actions"] == dp.optimal_actions(mdp, last.q)["optimal_actions"]


@pytest.mark.parametrize("granularity", ["sweep", "state"])
def test_value_iterations_arrows_while_running_are_greedy_in_the_backups_just_made(granularity):
    """Kills: the arrows of a whole sweep drawn from the V it wrote instead of the action
    values it backed up from (what the sweep computed), or the reverse state by state."""
    mdp = rl_core.make_gridworld("sb-4x4")
    backup = dp.Backup(mdp, 1.0)
    sweeps = [s for s in run("value_iteration", mdp, gamma=1.0, granularity=granularity)
              if s.kind == "sweep"]
    differs = 0
    for before, after in zip(sweeps, sweeps[1:-1], strict=False):
        read = dp.greedy(mdp, backup.q(np.asarray(before.v)))  # from the V the sweep read
        written = dp.greedy(mdp, backup.q(np.asarray(after.v)))
        expected = read if granularity == "sweep" else written
        assert np.array_equal(after.pi, expected), after.iteration
        differs += not np.array_equal(read, written)
    assert differs  # the two readings do differ on this grid


def test_modified_policy_iteration_starts_from_a_policy_greedy_with_its_ties_rule():
    mdp = rl_core.make_gridworld("sb-4x4")
    live = ~mdp.absorbing
    first = {ties: run("modified_policy_iteration", mdp, gamma=1.0, ties=ties)[0].pi[live]
             for ties in ("split", "random")}
    assert np.allclose(first["split"], 0.25)  # V = 0: every action ties
    assert set(np.unique(first["random"])) == {0.0, 1.0}


@pytest.mark.parametrize("name", ["policy_iteration", "modified_policy_iteration"])
def test_an_improvement_names_the_sweep_it_follows(name):
    mdp = rl_core.make_gridworld("sb-4x4")
    improvements = [s for s in run(name, mdp, gamma=1.0) if s.kind == "improvement"]
    assert improvements
    for snap in improvements:
        assert snap.note.startswith(f"Improvement after sweep {snap.iteration}: policy ")
