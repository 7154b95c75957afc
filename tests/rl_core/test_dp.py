"""Dynamic programming against the book (Example 4.1, 3.5) and against exact linear solves."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rl_core
from rl_core import dp
from rl_core.algorithms.modified_policy_iteration import modified_policy_iteration
from rl_core.algorithms.policy_evaluation import policy_evaluation
from rl_core.algorithms.policy_iteration import policy_iteration
from rl_core.algorithms.value_iteration import value_iteration
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import ParamError, algorithms, options
from rl_core.dp import Backup, exact_values, greedy, uniform_policy
from rl_core.envs.frozenlake import frozenlake

RNG = np.random.default_rng(0)
DP_PARAMS = dp.PARAMS + (dp.TIES, dp.K)  # every DP algorithm's options


def DPParams(**given):  # noqa: N802 - reads like the dataclass it replaces
    """DP options over the declared defaults, checked (ParamError on a bad value)."""
    return options(DP_PARAMS, **given)


def q_from_v(mdp, v, gamma):
    return Backup(mdp, gamma).q(v)
BOOK_ROUNDING = 0.05 + 1e-9  # the book prints one decimal

# Figure 4.1, left column: v_k of the random policy on the 4x4 gridworld.
FIGURE_4_1 = {
    1: [0, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 0],
    2: [0, -1.7, -2.0, -2.0, -1.7, -2.0, -2.0, -2.0, -2.0, -2.0, -2.0, -1.7, -2.0, -2.0, -1.7, 0],
    3: [0, -2.4, -2.9, -3.0, -2.4, -2.9, -3.0, -2.9, -2.9, -3.0, -2.9, -2.4, -3.0, -2.9, -2.4, 0],
    10: [0, -6.1, -8.4, -9.0, -6.1, -7.7, -8.4, -8.4, -8.4, -8.4, -7.7, -6.1, -9.0, -8.4, -6.1,
         0],
}
V_RANDOM_4X4 = [0, -14, -20, -22, -14, -18, -20, -20, -20, -20, -18, -14, -22, -20, -14, 0]


def last(gen):
    snaps = list(gen)
    return snaps[-1]


def sweeps_of(gen):
    return [s for s in gen if s.kind == "sweep"]


def test_example_4_1_iterates():
    mdp = rl_core.make_gridworld("sb-4x4")
    snaps = sweeps_of(policy_evaluation(mdp, DPParams(gamma=1.0, max_sweeps=10)))
    for k, expected in FIGURE_4_1.items():
        assert snaps[k - 1].iteration == k
        assert np.abs(snaps[k - 1].v - expected).max() <= BOOK_ROUNDING, k


def test_example_4_1_random_policy_value_and_optimal_value():
    mdp = rl_core.make_gridworld("sb-4x4")
    final = last(policy_evaluation(mdp, DPParams(gamma=1.0, theta=1e-8)))
    assert final.status == "converged"
    # Exact values are integers; stopping at theta leaves an error of a few thousand thetas.
    assert np.abs(final.v - V_RANDOM_4X4).max() < 1e-4
    star = last(value_iteration(mdp, DPParams(gamma=1.0), RNG))
    rows, cols = np.divmod(np.arange(16), 4)
    distance = np.minimum(rows + cols, (3 - rows) + (3 - cols))
    assert star.status == "converged"
    assert np.array_equal(star.v, -distance)


def test_in_place_needs_fewer_sweeps_than_two_arrays():
    mdp = rl_core.make_gridworld("sb-4x4")
    two = last(policy_evaluation(mdp, DPParams(gamma=1.0, theta=1e-4)))
    one = last(policy_evaluation(mdp, DPParams(gamma=1.0, theta=1e-4, in_place=True)))
    assert one.status == two.status == "converged"
    assert one.iteration < two.iteration
    assert np.abs(one.v - two.v).max() < 1e-2


def test_state_granularity_shows_each_backup_and_ends_like_sweeps():
    mdp = rl_core.make_gridworld("sb-4x4")
    snaps = list(policy_evaluation(mdp, DPParams(gamma=1.0, granularity="state",
                                                 max_sweeps=3)))
    backups = [s for s in snaps if s.kind == "backup"]
    assert len(backups) == 3 * 14  # the 14 non-terminal states, three sweeps
    # A backup carries only the value it changed; the run's first snapshot also the whole V.
    assert backups[0].updated == (1,) and dict(backups[0].v_rows) == {1: -1.0}
    assert backups[0].v[1] == -1 and backups[0].v[2] == 0
    assert all(b.v is None and set(b.v_rows) == set(b.updated) and len(b.updated) == 1
               for b in backups[1:])
    assert [b.updated[0] for b in backups[:14]] == list(range(1, 15))
    # Replaying the rows gives every sweep's whole V, the values Figure 4.1 prints.
    v = np.array(backups[0].v)
    for snap in snaps:
        for state, value in snap.v_rows.items():
            v[state] = value
        if snap.kind == "sweep":
            assert np.array_equal(v, snap.v), snap.iteration
            assert np.abs(v - FIGURE_4_1[snap.iteration]).max() <= BOOK_ROUNDING
            assert snap.metrics["delta"] > 0
    assert [s.iteration for s in snaps if s.kind == "sweep"] == [1, 2, 3]
    assert np.abs(snaps[-1].v - FIGURE_4_1[3]).max() <= BOOK_ROUNDING
    assert snaps[-1].status == "budget_exhausted"


def test_example_3_5_book_values():
    mdp = rl_core.make_gridworld("sb-5x5")
    v_pi = last(policy_evaluation(mdp, DPParams(gamma=0.9, theta=1e-9))).v
    v_star = last(value_iteration(mdp, DPParams(gamma=0.9, theta=1e-9), RNG)).v
    assert v_pi[:5] == pytest.approx([3.3, 8.8, 4.4, 5.3, 1.5], abs=BOOK_ROUNDING)
    assert v_star[:5] == pytest.approx([22.0, 24.4, 22.0, 19.4, 17.5], abs=BOOK_ROUNDING)


def exact_v(mdp: TabularMDP, pi: np.ndarray, gamma: float) -> np.ndarray:
    gp, r_pi = mdp.transition_matrix(pi, gamma)
    return np.linalg.solve(np.eye(mdp.n_states) - gp, r_pi)


def test_exact_values_is_the_linear_solve():
    mdp = rl_core.make_gridworld("sb-4x4")
    pi = uniform_policy(mdp)
    assert np.allclose(exact_values(mdp, pi, 1.0), V_RANDOM_4X4, atol=1e-9)
    assert np.allclose(exact_values(mdp, pi, 0.9), exact_v(mdp, pi, 0.9), atol=1e-12)
    always_up = np.zeros((16, 4))
    always_up[:, 0] = 1.0
    assert exact_values(mdp, always_up, 1.0) is None  # never ends: no finite value


ALL_MDPS = {
    **{name: rl_core.make_gridworld(name) for name in rl_core.PRESETS},
    "slippery-maze": rl_core.make_gridworld("maze", slip=0.2),
    "frozenlake-4x4": frozenlake("4x4"),
    "frozenlake-8x8": frozenlake("8x8"),
}


@pytest.mark.parametrize("name", ALL_MDPS)
def test_evaluation_matches_linear_solve(name):
    mdp, gamma, theta = ALL_MDPS[name], 0.9, 1e-10
    v = last(policy_evaluation(mdp, DPParams(gamma=gamma, theta=theta))).v
    # Stopping at change < theta leaves an error below theta * gamma / (1 - gamma).
    assert np.abs(v - exact_v(mdp, uniform_policy(mdp), gamma)).max() < 10 * theta / (1 - gamma)


@pytest.mark.parametrize("name", ALL_MDPS)
def test_control_reaches_policy_iterations_fixed_point(name):
    mdp, gamma = ALL_MDPS[name], 0.95
    p = DPParams(gamma=gamma, theta=1e-10, max_sweeps=20_000)
    pi_final = last(policy_iteration(mdp, p, RNG))
    assert pi_final.status == "policy_stable"
    v_star = exact_v(mdp, pi_final.pi, gamma)  # the fixed point, solved exactly
    for alg in (value_iteration, modified_policy_iteration):
        snap = last(alg(mdp, p, RNG))
        assert snap.status == "converged"
        assert np.abs(snap.v - v_star).max() < 1e-6, alg.__name__


def test_gamma_one_policy_that_never_terminates_reports_budget():
    mdp = rl_core.make_gridworld("sb-4x4")
    always_up = np.zeros((16, 4))
    always_up[:, 0] = 1.0
    final = last(policy_evaluation(mdp, DPParams(gamma=1.0, max_sweeps=200), pi=always_up))
    assert final.status == "budget_exhausted" and final.iteration == 200
    assert "Did not converge" in final.note and "gamma = 1" in final.note


def test_policy_iteration_does_not_cycle_with_random_ties():
    # The 4x4 gridworld is full of equally good actions: a tutorial PI that re-picks ties at
    # random would never see a stable policy.
    mdp = rl_core.make_gridworld("sb-4x4")
    for seed in range(5):
        final = last(policy_iteration(mdp, DPParams(gamma=1.0, ties="random"),
                                      np.random.default_rng(seed)))
        assert final.status == "policy_stable"


def test_snapshots_are_read_only():
    snap = next(value_iteration(rl_core.make_gridworld("sb-4x4"), DPParams(), RNG))
    with pytest.raises(ValueError):
        snap.v[0] = 1.0


@st.composite
def small_mdps(draw):
    n_s = draw(st.integers(1, 6))
    n_a = draw(st.integers(1, 3))
    k = draw(st.integers(1, 3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    p = rng.random((n_s, n_a, k)) * (rng.random((n_s, n_a, k)) < 0.7) + 1e-3
    p /= p.sum(axis=2, keepdims=True)
    mdp = TabularMDP(
        next_state=rng.integers(0, n_s, (n_s, n_a, k)), prob=p,
        reward=rng.normal(size=(n_s, n_a, k)),
        terminated=rng.random((n_s, n_a, k)) < 0.2,
        start=np.full(n_s, 1.0 / n_s), action_labels=tuple("abc"[:n_a]))
    return mdp


@settings(max_examples=60, deadline=None)
@given(small_mdps(), st.sampled_from([0.5, 0.9]))
def test_properties_on_random_mdps(mdp, gamma):
    p = DPParams(gamma=gamma, theta=1e-11, max_sweeps=5000)
    vi = last(value_iteration(mdp, p, RNG))
    pi = last(policy_iteration(mdp, p, RNG))
    assert vi.status == "converged" and pi.status == "policy_stable"
    assert np.abs(vi.v - pi.v).max() < 1e-8
    # The evaluated V satisfies the Bellman equation of its policy.
    ev = last(policy_evaluation(mdp, p, pi=pi.pi))
    assert np.abs(ev.v - (pi.pi * q_from_v(mdp, ev.v, gamma)).sum(axis=1)).max() < 1e-9
    for ties in ("split", "random"):
        q = q_from_v(mdp, vi.v, gamma)
        g = greedy(mdp, q, ties=ties, rng=RNG)
        assert np.all(g >= 0) and np.allclose(g.sum(axis=1), 1.0)
        # Only the best actions get probability.
        assert np.all((g == 0) | (q >= q.max(axis=1, keepdims=True) - 1e-9))


DP_ALGORITHMS = ("policy_evaluation", "policy_iteration", "value_iteration",
                 "modified_policy_iteration")


def test_every_algorithm_ends_with_a_status():
    mdp = rl_core.make_gridworld("windy")
    registered = [a for a in algorithms().values() if a.problem == "mdp"]
    assert set(DP_ALGORITHMS) <= {a.name for a in registered}
    for alg in registered:
        given = {"gamma": 0.9, "max_sweeps": 5, "episodes": 2, "max_steps": 50}
        p = options(alg.params + ((alg.runs,) if alg.runs else ()),
                    **{k: v for k, v in given.items() if k in {x.name for x in alg.params}})
        snaps = list(alg.run(mdp, p, 0))
        assert snaps[-1].status in ("converged", "policy_stable", "budget_exhausted"), alg.name
        assert all(s.status is None for s in snaps[:-1]), alg.name
        assert "outcome" in snaps[-1].results, alg.name
        if alg.name in DP_ALGORITHMS:
            assert all("delta" in s.metrics for s in snaps if s.kind == "sweep"), alg.name
            assert snaps[-1].iteration <= 5, alg.name


def test_bad_parameters_are_rejected():
    with pytest.raises(ParamError, match="gamma") as e:
        DPParams(gamma=1.5)
    assert e.value.param == "gamma"
    with pytest.raises(ParamError, match="granularity"):
        DPParams(granularity="episode")
    with pytest.raises(ParamError, match="theta"):
        DPParams(theta=0.0)  # theta > 0: a sweep never changes V by less than 0
    assert DPParams().gamma == 1.0 and DPParams().ties == "split" and DPParams().k == 3
