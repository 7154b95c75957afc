"""Jack's car rental (S&B Example 4.2) against an independent exact policy iteration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rl_core.core.protocol import ALGORITHMS, ParamError, load, options
from rl_core.envs.car_rental import car_rental, poisson_means

load()
N, MOVE = 20, 5


def day(mean_req: float, mean_ret: float) -> tuple[np.ndarray, np.ndarray]:
    """One location by plain loops: P[m, e] and the expected rent income per car r[m]."""
    pois = lambda k, lam: math.exp(-lam) * lam ** k / math.factorial(k)  # noqa: E731
    p, rented = np.zeros((N + 1, N + 1)), np.zeros(N + 1)
    for m in range(N + 1):
        for req in range(m + 1):
            p_req = pois(req, mean_req) if req < m else 1 - sum(pois(k, mean_req)
                                                               for k in range(m))
            rented[m] += p_req * req
            left = m - req
            for e in range(left, N + 1):
                p_ret = pois(e - left, mean_ret) if e < N else 1 - sum(
                    pois(k, mean_ret) for k in range(N - left))
                p[m, e] += p_req * p_ret
    return p, rented


def exact_policy_iteration(gamma=0.9):
    """Policy iteration with a linear solve per evaluation, from moving nothing."""
    p1, r1 = day(3, 3)
    p2, r2 = day(4, 2)
    moves = np.arange(-MOVE, MOVE + 1)
    q_of = {}
    for n1 in range(N + 1):
        for n2 in range(N + 1):
            for a in moves:
                if a > n1 or -a > n2:
                    continue
                m1, m2 = min(n1 - a, N), min(n2 + a, N)
                q_of[n1, n2, a] = (10 * (r1[m1] + r2[m2]) - 2 * abs(a),
                                   np.outer(p1[m1], p2[m2]).ravel())
    policy = {(n1, n2): 0 for n1 in range(N + 1) for n2 in range(N + 1)}
    while True:
        S = (N + 1) ** 2
        P, R = np.zeros((S, S)), np.zeros(S)
        for (n1, n2), a in policy.items():
            R[n1 * (N + 1) + n2], P[n1 * (N + 1) + n2] = q_of[n1, n2, a]
        v = np.linalg.solve(np.eye(S) - gamma * P, R)
        new, gaps = {}, {}
        for (n1, n2), a in policy.items():
            qs = {b: r + gamma * row @ v for (x, y, b), (r, row) in
                  ((k, q_of[k]) for k in ((n1, n2, b) for b in moves)
                   if k in q_of)}
            best = max(qs.values())
            new[n1, n2] = a if qs[a] >= best - 1e-9 else max(qs, key=qs.get)
            gaps[n1, n2] = sorted(qs.values())[-2:] if len(qs) > 1 else [best, best - 1]
        if new == policy:
            return policy, v, gaps
        policy = new


@pytest.fixture(scope="module")
def exact():
    return exact_policy_iteration()


@pytest.fixture(scope="module")
def ours():
    alg = ALGORITHMS["policy_iteration"]
    return list(alg.run(car_rental(), options(alg.params, gamma=0.9), 0))


def test_model_masks_moves_of_cars_that_are_not_there():
    m = car_rental()
    assert m.n_states == 441 and m.action_labels == tuple(str(a) for a in range(-5, 6))
    assert m.state_label(10 * 21 + 4) == [10, 4]
    s = 2 * 21 + 0  # 2 cars at location 1, none at 2
    assert [int(m.action_labels[a]) for a in np.flatnonzero(m.allowed[s])] == [0, 1, 2]
    assert np.allclose(m.prob.sum(axis=2), 1.0, atol=1e-12)


def test_stable_policy_matches_exact_policy_iteration(exact, ours):
    policy, v, gaps = exact
    last = ours[-1]
    assert last.status == "policy_stable"
    move = np.argmax(last.pi, axis=1) - MOVE
    for (n1, n2), a in policy.items():
        hi, lo = gaps[n1, n2][1], gaps[n1, n2][0]
        if hi - lo > 1e-4:  # not a near tie
            assert move[n1 * 21 + n2] == a, (n1, n2)
    # values: policy evaluation to theta 1e-6 with gamma 0.9 is within 1e-5 * 10 of v_pi
    assert np.max(np.abs(last.v - v)) < 1e-4
    assert np.all(last.pi[~car_rental().allowed] == 0)


def test_figure_4_2_policies(ours):
    """pi_0 moves nothing; four improvements change the policy, the fifth finds it stable;
    pi_4 at readable cells of Figure 4.2 (rows: cars at 1, columns: cars at 2)."""
    improvements = [s for s in ours if s.kind == "improvement"]
    assert len(improvements) == 5 and improvements[-1].status == "policy_stable"
    assert np.all(np.argmax(ours[0].pi, axis=1) == MOVE)  # pi_0: move no cars
    pi4 = (np.argmax(improvements[-2].pi, axis=1) - MOVE).reshape(21, 21)
    assert pi4[20, 0] == 5  # a full first location and an empty second: move the most
    assert pi4[0, 0] == 0 and pi4[20, 20] == 0
    assert pi4[0, 20] == -4  # an empty first location: bring cars back
    assert np.array_equal(pi4, (np.argmax(improvements[-1].pi, axis=1) - MOVE).reshape(21, 21))
    assert 400 < ours[-1].v.min() < ours[-1].v.max() < 700  # Figure 4.2's v_pi4 axis


def test_gamma_one_ends_with_its_budget_not_a_hang():
    alg = ALGORITHMS["policy_iteration"]
    last = list(alg.run(car_rental(), options(alg.params, gamma=1.0, max_sweeps=30), 0))[-1]
    assert last.status == "budget_exhausted" and "gamma = 1" in last.note


@pytest.mark.parametrize("text", ["3", "3,4,5", "a,b", "0,4", "-1,2", "nan,2", "", "3,1e9"])
def test_requests_must_be_two_positive_numbers(text):
    with pytest.raises(ParamError) as e:
        poisson_means(text, "requests")
    assert e.value.param == "requests"


def test_exercise_4_7_changes_the_costs():
    plain, ex = car_rental(), car_rental(exercise_4_7=True)
    s, one = 10 * 21 + 10, MOVE + 1  # 10 and 10 cars; move one car 1 -> 2
    # the free shuttle saves $2; the second location then holds 11 cars: $4 of parking
    assert ex.expected_reward[s, one] - plain.expected_reward[s, one] == pytest.approx(2 - 4)
