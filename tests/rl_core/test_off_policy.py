"""Off-policy Monte Carlo (S&B sections 5.5-5.7): importance sampling against exact values."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from rl_core import dp
from rl_core.core.protocol import ALGORITHMS, ParamError, load, options
from rl_core.envs.blackjack import blackjack, state_index
from rl_core.envs.one_state import one_state

load()
PREDICTION = ALGORITHMS["mc_off_policy_prediction"]


def run(mdp, seed=0, **values):
    runs = values.pop("runs", 1)
    p = options(PREDICTION.params, runs=runs, **values)
    return list(PREDICTION.run(mdp, p, seed))


def test_weighted_has_lower_error_than_ordinary_early_figure_5_3():
    """Mean squared error over the first 10 episodes of 1000 runs: weighted well below
    ordinary (by more than 3 standard errors, taking the episodes' errors as fully
    correlated), and both estimates are within 4 SE of the exact -0.2772 at the end."""
    m = blackjack(13, 2, True)
    out = {}
    for sampling in ("ordinary", "weighted"):
        snaps = run(m, sampling=sampling, policy="stick_20", episodes=300, runs=1000)
        out[sampling] = snaps
    early = {k: (np.mean([s.metrics["squared_error"] for s in v[:10]]),
                 np.sqrt(np.mean([s.metrics["squared_error_se"] ** 2 for s in v[:10]])))
             for k, v in out.items()}
    (o, o_se), (w, w_se) = early["ordinary"], early["weighted"]
    assert o - w > 3 * np.hypot(o_se, w_se), early
    exact = out["ordinary"][-1].results["exact_value"]
    assert abs(exact - (-0.27726)) < 4e-4
    for snaps in out.values():
        last = snaps[-1].metrics
        assert abs(last["estimate"] - exact) < 4 * last["estimate_se"] + 1e-9


def test_run_0s_table_is_its_curve_and_estimate_runs_are_offered():
    """For a fixed start, run 0's incremental V(S_0) is the estimate of its curve."""
    m = one_state()
    snaps = run(m, sampling="ordinary", policy="left", episodes=500, runs=10)
    last = snaps[-1]
    runs = last.results["estimate_runs"]
    assert len(runs) == 10 and all(len(r) == 500 for r in runs)
    assert last.v[0] == pytest.approx(runs[0][-1], rel=1e-9, abs=1e-12)
    assert last.results["exact_value"] == pytest.approx(1.0)
    assert np.mean([r[-1] for r in runs]) == pytest.approx(last.metrics["estimate"])
    many = run(m, sampling="weighted", policy="left", episodes=50, runs=30)[-1]
    assert len(many.results["estimate_runs"]) == 20  # at most 20 runs are offered


def test_weighted_importance_sampling_on_one_state_is_exactly_1_once_it_has_a_weight():
    """Example 5.5: an episode with a non-zero weight went left every time and ended with +1,
    so the weighted estimate is exactly 1 from then on (ordinary IS keeps jumping)."""
    m = one_state()
    last = run(m, sampling="weighted", policy="left", episodes=100, runs=20, seed=3)[-1]
    for curve in last.results["estimate_runs"]:
        first = next(i for i, x in enumerate(curve) if x != 0.0)
        assert all(x == pytest.approx(1.0, abs=1e-12) for x in curve[first:])


def test_a_behaviour_that_does_not_cover_the_target_is_refused():
    m = one_state()
    values = {"policy": "random", "behaviour": "left", "episodes": 10, "runs": 1}
    with pytest.raises(ParamError) as e:
        PREDICTION.check(values, m, type("L", (), {"max_episodes": 10**6})())
    assert e.value.param == "behaviour"


def test_off_policy_control_learns_to_go_left():
    alg = ALGORITHMS["mc_off_policy_control"]
    m = one_state()
    last = deque(alg.run(m, options(alg.params, episodes=2000, epsilon=0.5, runs=1), 0),
                 maxlen=1)[0]
    q = np.asarray(last.q)
    assert q[0, 0] > q[0, 1]
    assert abs(q[0, 0] - 1.0) < 0.2


def test_off_policy_control_nears_the_optimal_blackjack_policy():
    alg = ALGORITHMS["mc_off_policy_control"]
    m = blackjack()
    last = deque(alg.run(m, options(alg.params, episodes=30_000, epsilon=0.3, runs=1), 0),
                 maxlen=1)[0]
    vi = ALGORITHMS["value_iteration"]
    best = dp.best_actions(m, np.asarray(deque(vi.run(m, options(vi.params), 0),
                                               maxlen=1)[0].q))
    q = np.asarray(last.q)
    agree = np.mean([best[s, int(np.argmax(q[s]))] for s in range(200)])
    assert agree > 0.8, agree
    assert state_index(21, 10, True) < 200


def test_ordinary_estimates_are_running_means_of_rho_g_across_chunks():
    """Ordinary importance sampling on Example 5.5 (target left, behaviour random): each
    run's estimate after k episodes is the mean of its k values rho G, and rho G is 0 (a
    right, rho = 0) or 2^T (T lefts, then +1). Recovering each episode's rho G from the curve
    (k est_k - (k - 1) est_{k-1}) gives only such values, over 3000 episodes of 20 runs,
    which the sampler generates in two chunks. The curves' mean, standard error and squared
    error are those of the 20 runs."""
    m = one_state()
    last = run(m, sampling="ordinary", policy="left", episodes=3000, runs=20, seed=2)[-1]
    est = np.asarray(last.results["estimate_runs"])  # (runs, episodes)
    k = np.arange(1, 3001)
    sums = est * k
    x = np.diff(np.concatenate([np.zeros((20, 1)), sums], axis=1), axis=1)  # each rho G
    rounded = np.round(x)
    assert np.abs(x - rounded).max() < 1e-6 * max(1.0, np.abs(sums).max())
    values = set(rounded.astype(int).ravel().tolist())
    assert values <= {0} | {2 ** t for t in range(1, 64)} and len(values) > 2
    final = est[:, -1]
    assert last.metrics["estimate"] == pytest.approx(final.mean(), rel=1e-12)
    assert last.metrics["estimate_se"] == pytest.approx(final.std(ddof=1) / np.sqrt(20),
                                                        rel=1e-9)
    sq = (final - 1.0) ** 2
    assert last.metrics["squared_error"] == pytest.approx(sq.mean(), rel=1e-9)
    assert last.metrics["squared_error_se"] == pytest.approx(sq.std(ddof=1) / np.sqrt(20),
                                                             rel=1e-9)
    assert last.note == (f"Episode 3,000: estimate of the start value "
                         f"{last.metrics['estimate']:.4f} (exact 1.0000)").replace("-", "\u2212")
    assert last.status == "budget_exhausted"
    assert last.results["outcome"] == "finished: 3,000 episodes"


def discounted_choice():
    """One decision state 0 with three actions and two outcomes each, and a second state 1:
    from 0, a0 -> 1 (0.7, reward 1) or ends (0.3, reward 0); a1 -> 1 (0.2, reward 2) or ends
    (0.8, reward 3); a2 ends with reward -1. From 1 every action stays in 1 (0.5, reward 0)
    or ends with reward 4 (0.5), so episodes run several steps and later rewards are
    discounted more. Behaviour b = (0.2, 0.3, 0.5); target pi = (0.6, 0.4, 0)."""
    from rl_core.core.mdp import from_model

    end = [(0.5, 1, 0.0, False), (0.5, 2, 4.0, True)]
    model = {0: {0: [(0.7, 1, 1.0, False), (0.3, 2, 0.0, True)],
                 1: [(0.2, 1, 2.0, False), (0.8, 2, 3.0, True)],
                 2: [(1.0, 2, -1.0, True)]},
             1: {0: end, 1: end, 2: end},
             2: {a: [(1.0, 2, 0.0, True)] for a in range(3)}}
    b = np.array([[0.2, 0.3, 0.5], [0.2, 0.3, 0.5], [1 / 3, 1 / 3, 1 / 3]])
    pi = np.array([[0.6, 0.4, 0.0], [0.6, 0.4, 0.0], [1 / 3, 1 / 3, 1 / 3]])
    return from_model(model, start=[1.0, 0.0, 0.0], action_labels=("a0", "a1", "a2"),
                      policies={"b": b, "pi": pi})


@pytest.mark.parametrize("sampling", ["ordinary", "weighted"])
def test_estimates_of_a_discounted_start_value_near_the_exact_one(sampling):
    """gamma = 0.9: v(1) = 0.5 * 4 + 0.5 * 0.9 v(1), so v(1) = 2 / 0.55 = 40/11, and
    v_pi(0) = 0.6 * 0.7 (1 + 0.9 v(1)) + 0.4 (0.2 (2 + 0.9 v(1)) + 0.8 * 3) (also by a linear
    solve here). The mean estimate of 200 runs of 400
    episodes is within 4 standard errors of it; run 0's incremental table V(0) is its own
    curve's last value (the same discounted returns and ratios)."""
    m = discounted_choice()
    snaps = run(m, sampling=sampling, policy="pi", behaviour="b", gamma=0.9, episodes=400,
                runs=200, seed=1)
    last = snaps[-1]
    v1 = 2 / 0.55
    v0 = 0.6 * 0.7 * (1 + 0.9 * v1) + 0.4 * (0.2 * (2 + 0.9 * v1) + 0.8 * 3)
    gp, r = m.transition_matrix(m.policy("pi"), 0.9)
    assert np.linalg.solve(np.eye(3) - gp, r)[0] == pytest.approx(v0, rel=1e-12)
    assert last.results["exact_value"] == pytest.approx(v0, rel=1e-12)
    assert abs(last.metrics["estimate"] - v0) < 4 * last.metrics["estimate_se"]
    assert last.metrics["estimate_se"] < 0.1  # so 4 SE is a tight check
    assert last.v[0] == pytest.approx(last.results["estimate_runs"][0][-1], rel=1e-9)
    assert last.v[1] != 0.0  # state 1 has its own first-visit estimate too


def test_without_an_exact_value_there_is_no_squared_error():
    """A target policy that never ends (A <-> B for ever, gamma = 1) has no v_pi: the run
    reports estimates only, and its note has no exact value."""
    from rl_core.core.mdp import from_model

    model = {0: {0: [(1.0, 1, 1.0, False)]}, 1: {0: [(1.0, 0, 2.0, False)]}}
    m = from_model(model, start=[1.0, 0.0], action_labels=("go",))
    snaps = run(m, sampling="ordinary", policy="random", behaviour="random", episodes=3,
                max_steps=5)
    for snap in snaps:
        assert set(snap.metrics) == {"estimate", "estimate_se"}
        assert snap.metrics["estimate"] == 7.0  # rho = 1, G = 1 + 2 + 1 + 2 + 1
        assert snap.note == f"Episode {snap.iteration}: estimate of the start value 7.0000"
    assert snaps[-1].results["exact_value"] is None and list(snaps[-1].v) == [7.0, 6.0]


def test_a_negative_estimate_is_written_with_the_minus_sign():
    """The same loop with rewards -1 and -2: G = -7, which the note writes as the book's
    minus sign (U+2212), not a hyphen."""
    from rl_core.core.mdp import from_model

    model = {0: {0: [(1.0, 1, -1.0, False)]}, 1: {0: [(1.0, 0, -2.0, False)]}}
    m = from_model(model, start=[1.0, 0.0], action_labels=("go",))
    snaps = run(m, sampling="ordinary", policy="random", behaviour="random", episodes=2,
                max_steps=5)
    assert [s.note for s in snaps] == [
        f"Episode {e}: estimate of the start value \u22127.0000" for e in (1, 2)]


def test_the_run_is_its_seeds_and_its_snapshots_say_what_they_are():
    """One seed, one run; every snapshot is an episode's, with the target policy as the
    result's policy and no result fields before the last; run 0's table leaves the terminal
    state at 0; one run has no spread (standard errors 0), two runs have one."""
    m = one_state()
    a = run(m, sampling="weighted", policy="left", episodes=40, seed=5)
    b = run(m, sampling="weighted", policy="left", episodes=40, seed=5)
    assert [s.metrics for s in a] == [s.metrics for s in b]
    assert {s.kind for s in a} == {"episode"} and [s.iteration for s in a] == list(range(1, 41))
    assert all(s.results == {} for s in a[:-1])
    assert np.array_equal(a[-1].pi, m.policy("left"))
    assert a[-1].v[1] == 0.0
    assert all(s.metrics["estimate_se"] == 0.0 and s.metrics["squared_error_se"] == 0.0
               for s in a)
    two = run(m, sampling="ordinary", policy="left", episodes=200, runs=2, seed=5)[-1]
    x = np.asarray(two.results["estimate_runs"])[:, -1]
    assert x[0] != x[1]
    assert two.metrics["estimate_se"] == pytest.approx(abs(x[0] - x[1]) / 2, rel=1e-9)
    sq = (x - 1.0) ** 2
    assert two.metrics["squared_error_se"] == pytest.approx(abs(sq[0] - sq[1]) / 2, rel=1e-9)


def test_weighted_estimate_is_0_until_an_episode_has_a_weight():
    """Before any episode with a non-zero weight (every step left, then the +1), the
    weighted estimate has nothing to average: it is 0, not a guess."""
    m = one_state()
    last = run(m, sampling="weighted", policy="left", episodes=30, runs=20, seed=3)[-1]
    curves = last.results["estimate_runs"]
    assert any(curve[0] == 0.0 for curve in curves)
    for curve in curves:
        first = next((i for i, x in enumerate(curve) if x != 0.0), len(curve))
        assert all(x == 0.0 for x in curve[:first])
