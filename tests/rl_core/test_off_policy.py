"""Off-policy Monte Carlo (S&B sections 5.5-5.7): importance sampling against exact values."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from rl_core import dp
from rl_core.envs.blackjack import blackjack, state_index
from rl_core.envs.one_state import one_state
from rl_core.protocol import ALGORITHMS, ParamError, load, options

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
