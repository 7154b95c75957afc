"""Jack's car rental (S&B Example 4.2): one location's day and the whole model against the
day played out request by request and return by return (Poisson sums written out), on small
worlds. The model is cached (lru_cache); each test clears it first, so it checks what the
builder computes now (mutation testing forks one process per mutant from one whose cache holds
the unmutated model)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rl_core.envs import car_rental as cr


@pytest.fixture(autouse=True)
def cold_cache():
    cr.car_rental.cache_clear()
    yield
    cr.car_rental.cache_clear()


def poisson(mean: float, k: int) -> float:
    return math.exp(-mean) * mean**k / math.factorial(k)


def day(max_cars: int, request_mean: float, return_mean: float):
    """p[m, e] and E[rented | m, e], summing requests and returns up to 60 (the tail beyond
    is below 1e-40 for means up to 4)."""
    n = max_cars + 1
    p, rented = np.zeros((n, n)), np.zeros((n, n))
    for m in range(n):
        for asked in range(60):
            out = min(asked, m)
            for back in range(60):
                e = min(m - out + back, max_cars)
                w = poisson(request_mean, asked) * poisson(return_mean, back)
                p[m, e] += w
                rented[m, e] += w * out
    return p, np.divide(rented, p, out=np.zeros_like(p), where=p > 0)


def test_the_poisson_probabilities_are_the_books():
    assert cr._pmf(3.0, 4) == pytest.approx([poisson(3.0, k) for k in range(5)], rel=1e-12)


@pytest.mark.parametrize("max_cars, req, ret", [(4, 3.0, 3.0), (3, 4.0, 2.0), (5, 0.5, 1.5)])
def test_a_locations_day_is_its_requests_then_its_returns(max_cars, req, ret):
    """Kills: requests beyond the cars there not all turned into renting every car, returns
    beyond the capacity not folded into the full lot, the tails' mass lost, rented counted
    from the wrong requests."""
    p, rented = cr.location(max_cars, req, ret)
    want_p, want_rented = day(max_cars, req, ret)
    assert p == pytest.approx(want_p, abs=1e-12)
    assert rented == pytest.approx(want_rented, abs=1e-9)
    assert p.sum(axis=1) == pytest.approx(np.ones(max_cars + 1), abs=1e-12)


def test_an_evening_count_of_probability_zero_has_no_rent_to_average():
    """Kills: E[rented | e] divided where p(e) = 0 (0/0: NaN, which a backup then multiplies
    by p = 0 and still gets NaN): from few cars, the returns' tail beyond about 30 cars is 0
    in floating point."""
    p, rented = cr.location(30, 0.5, 0.5)
    assert (p == 0).any() and np.isfinite(rented).all()
    assert (rented[p == 0] == 0).all()


@pytest.mark.parametrize("max_cars, req, ret", [(25, 2.5, 2.5), (21, 1.0, 1.0)])
def test_a_tails_round_off_never_makes_a_probability_negative(max_cars, req, ret):
    """Kills: the requests' or the returns' folded tail (1 - the sum of the rest) left
    unclipped: here it is -2.2e-16 in floating point, and an evening of probability -1e-16
    follows."""
    p, rented = cr.location(max_cars, req, ret)
    assert (p >= 0).all() and np.isfinite(rented).all()
    assert p.sum(axis=1) == pytest.approx(np.ones(max_cars + 1), abs=1e-12)


@pytest.mark.parametrize("exercise", [False, True])
def test_the_model_is_both_locations_days_after_the_move(exercise):
    """Kills: a move applied the wrong way or not clipped at the capacity, a move of cars
    not there allowed, its row not that of moving nothing, the rent or the moving cost (and
    Exercise 4.7's free car and parking) wrong, the locations' means swapped."""
    max_cars, max_move, rent, cost = 12, 2, 7.0, 3.0
    m = cr.car_rental(max_cars, max_move, rent, cost, (3.0, 4.0), (3.0, 2.0), exercise)
    n = max_cars + 1
    p1, r1 = day(max_cars, 3.0, 3.0)
    p2, r2 = day(max_cars, 4.0, 2.0)
    assert m.n_states == n * n and m.action_labels == ("-2", "-1", "0", "1", "2")
    assert m.name == "car_rental:12" and not m.terminated.any()
    assert m.start == pytest.approx(np.full(n * n, 1 / n**2))
    assert m.state_labels[3 * n + 5] == [3, 5]
    assert m.initial_policy[:, 2].all() and m.initial_policy.sum() == n * n
    for n1, n2, a in [(3, 5, 4), (3, 5, 0), (0, 5, 3), (12, 12, 4), (11, 1, 0), (12, 2, 1),
                      (1, 0, 1), (1, 0, 3), (6, 6, 3)]:
        s, move = n1 * n + n2, a - max_move
        allowed = move <= n1 and -move <= n2
        assert m.allowed[s, a] == allowed, (n1, n2, move)
        if not allowed:
            move = 0
        a1, a2 = min(n1 - move, max_cars), min(n2 + move, max_cars)
        paid = (move - 1 if move > 0 else -move) if exercise else abs(move)
        parking = 4.0 * ((a1 > 10) + (a2 > 10)) if exercise else 0.0
        want_p = np.outer(p1[a1], p2[a2]).ravel()
        want_r = (rent * (r1[a1][:, None] + r2[a2][None, :]) - cost * paid - parking).ravel()
        assert m.prob[s, a] == pytest.approx(want_p, abs=1e-12), (n1, n2, move)
        keep = want_p > 1e-12
        assert m.reward[s, a][keep] == pytest.approx(want_r[keep], abs=1e-6), (n1, n2, move)
        assert (m.next_state[s, a] == np.arange(n * n)).all()


def test_requests_and_returns_are_read_per_location():
    assert cr.poisson_means("3, 4", "requests") == (3.0, 4.0)
    assert cr.poisson_means("2;1.5", "returns") == (2.0, 1.5)
    assert cr.poisson_means("0.5,0.01", "returns") == (0.5, 0.01)
    assert cr.poisson_means(f"{cr.MAX_MEAN:g},1", "x") == (cr.MAX_MEAN, 1.0)
    for bad in ("0,1", f"1,{cr.MAX_MEAN * 1.01}", None, "1,inf", "1", "1,2,3", "a,b"):
        with pytest.raises(cr.ParamError) as e:
            cr.poisson_means(bad, "returns")
        assert e.value.param == "returns" and "up to 100" in e.value.message
        assert "such as \"3,4\"" in e.value.message and e.value.value == bad


def test_the_build_reads_each_parameter_and_keeps_the_model_within_the_limit():
    from rl_core.core.protocol import Limits

    v = {"max_cars": 4, "max_move": 2, "rent": 5, "move_cost": 1, "requests": "2,3",
         "returns": "1,2", "exercise_4_7": True}
    m = cr.build(v, Limits())
    same = cr.car_rental.__wrapped__(4, 2, 5.0, 1.0, (2.0, 3.0), (1.0, 2.0), True)
    assert np.array_equal(m.prob, same.prob) and np.array_equal(m.reward, same.reward)
    assert cr.outcomes(4, 2) == 5**4 * 5 and cr.outcomes(2, 1) == 81 * 3
    # 10**4 entries at max_cars 9, max_move 0: 25 cells' worth exactly is allowed, 24 not
    v9 = {**v, "max_cars": 9, "max_move": 0}
    with pytest.raises(cr.ParamError) as e:
        cr.build(v9, Limits(max_cells=24))
    assert e.value.param == "max_cars" and e.value.value == 9
    assert e.value.message == ("max_cars 9 with max_move 0 makes a model of 10,000 (state, "
                               "action, next state) entries, over the limit of 9,600 "
                               "(400 x RLC_MAX_CELLS)")
    assert cr.build(v9, Limits(max_cells=25)).n_states == 100
    with pytest.raises(cr.ParamError) as e:
        cr.build({**v, "max_move": 5}, Limits())
    assert (e.value.param, e.value.value) == ("max_move", 5)
    assert e.value.message == "max_move must be at most max_cars (4); got 5"
    cr.build({**v, "max_move": 4}, Limits())
    for name in ("requests", "returns"):
        with pytest.raises(cr.ParamError) as e:
            cr.build({**v, name: "3"}, Limits())
        assert e.value.param == name and e.value.message.startswith(f"{name} must be")
