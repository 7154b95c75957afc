"""The gambler's problem (S&B Example 4.3): v* against properties known exactly, masks."""

from __future__ import annotations

import numpy as np
import pytest

from rl_core import dp
from rl_core.core.protocol import ALGORITHMS, load, options
from rl_core.envs.gambler import gambler

load()


def run(name, mdp, **kw):
    alg = ALGORITHMS[name]
    return list(alg.run(mdp, options(alg.params, **kw), 0))


def test_model_masks_stakes_above_the_capital_or_the_distance_to_the_goal():
    m = gambler(0.4, 100)
    assert m.n_states == 101 and m.n_actions == 50 and m.action_labels[0] == "1"
    assert m.action_labels[-1] == "50"
    assert [m.state_label(s) for s in (0, 37, 100)] == [0, 37, 100]
    stakes = np.arange(1, 51)
    for s in range(1, 100):
        assert np.array_equal(np.flatnonzero(m.allowed[s]), np.flatnonzero(
            stakes <= min(s, 100 - s)))
    assert set(np.flatnonzero(m.absorbing)) == {0, 100}
    assert m.terminal[0] and m.terminal[100]
    pi = dp.uniform_policy(m)
    assert np.all(pi[~m.allowed] == 0)


def test_value_iteration_finds_v_star():
    """v*(s) is the probability of reaching 100: with p_h < 0.5 bold play is optimal, so
    v*(50) = p_h and v*(25) = p_h^2, v*(75) = p_h + (1 - p_h) p_h exactly."""
    snaps = run("value_iteration", gambler(0.4, 100), theta=1e-12)
    last = snaps[-1]
    assert last.status == "converged"
    v = last.v
    assert v[50] == pytest.approx(0.4, abs=1e-12)
    assert v[25] == pytest.approx(0.16, abs=1e-12)
    assert v[75] == pytest.approx(0.4 + 0.6 * 0.4, abs=1e-12)
    assert np.all(np.diff(v[:100]) > 0)  # strictly increasing in the capital
    assert v[0] == 0 and v[100] == 0  # terminal: reward comes on entering the goal
    # v* solves the Bellman optimality equation
    q = dp.backup_for(gambler(0.4, 100), 1.0).q(v)
    assert np.max(np.abs(np.where(gambler().allowed, q, -np.inf).max(1)[1:100] - v[1:100])) \
        < 1e-11


def test_every_optimal_stake_is_listed_and_the_policy_is_masked():
    m = gambler(0.4, 100)
    last = run("value_iteration", m, theta=1e-12)[-1]
    opt = last.results["optimal_actions"]
    stake = lambda s: [a + 1 for a in opt[s]]  # noqa: E731
    assert stake(50) == [50]
    assert stake(51) == [1, 49]  # bet 1, or bold play towards 100: equally good
    assert stake(25) == [25] and stake(75) == [25]
    assert opt[0] == [] and opt[100] == []
    for s in range(1, 100):
        assert opt[s] and all(m.allowed[s, a] for a in opt[s])
    assert np.all(last.pi[~m.allowed] == 0)
    # policy iteration ends with the same set (a different algorithm, the same v*)
    pi_last = run("policy_iteration", m, theta=1e-12)[-1]
    assert pi_last.status == "policy_stable"
    assert pi_last.results["optimal_actions"] == opt


@pytest.mark.parametrize("p_h, value", [(0.0, 0.0), (1.0, 1.0)])
def test_degenerate_coins_run_honestly(p_h, value):
    m = gambler(p_h, 10)
    last = run("value_iteration", m)[-1]
    assert last.status == "converged"
    assert np.allclose(last.v[1:10], value)
    # every allowed stake is optimal
    assert all(opt == list(np.flatnonzero(m.allowed[s]))
               for s, opt in enumerate(last.results["optimal_actions"]) if 0 < s < 10)


def test_in_place_state_by_state_backups_honour_the_mask():
    last = run("value_iteration", gambler(0.4, 20), in_place=True, granularity="state")[-1]
    assert last.status == "converged" and last.v[10] == pytest.approx(0.4, abs=1e-6)
