"""Jack's car rental of S&B Example 4.2: its model, its Gymnasium env (``CarRentalEnv``, the
sections of toy_text's docstrings) and its entry in the registry."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Environment, Limits, Param, ParamError, Values, register
from rl_core.envs._gym import RegistryEnv

OUTCOMES_PER_CELL = 400  # the model may hold 400 x RLC_MAX_CELLS (state, action, outcome)s
MAX_MEAN = 100.0  # Poisson means above this are not a car rental (and e^-mean underflows)
PARKING_FREE = 10  # Exercise 4.7: more cars than this overnight at a location cost parking
PARKING_COST = 4.0


def poisson_means(text: str, name: str) -> tuple[float, float]:
    """Two positive Poisson means from text such as "3,4" (location 1, location 2)."""
    parts = [x.strip() for x in str(text or "").replace(";", ",").split(",")]
    try:
        means = tuple(float(x) for x in parts)
    except ValueError:
        means = ()
    if len(means) != 2 or not all(math.isfinite(m) and 0 < m <= MAX_MEAN for m in means):
        raise ParamError(name, f"{name} must be two positive numbers up to {MAX_MEAN:g}, the "
                               f"Poisson means at location 1 and location 2, such as \"3,4\"; "
                               f"got {text!r}", text)
    return means


def _pmf(mean: float, n: int) -> np.ndarray:
    """Poisson probabilities of 0 .. n."""
    k = np.arange(n + 1)
    return np.exp(k * math.log(mean) - mean - np.array([math.lgamma(x + 1) for x in k]))


def location(max_cars: int, request_mean: float, return_mean: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """One location's day from ``m`` cars in the morning: ``p[m, e]``, the probability of
    ``e`` cars in the evening, and ``rented[m, e]``, the expected cars rented given ``e``.

    Requests beyond the cars there and returns beyond the capacity are truncated with their
    tail mass folded into the last value, so every row sums to 1.
    """
    n = max_cars
    m = np.arange(n + 1)[:, None]
    r = np.arange(n + 1)[None, :]
    req = _pmf(request_mean, n)
    # rented[m, r]: r < m cars asked for and rented, or all m rented (any request >= m).
    tail = np.clip(1.0 - np.concatenate([[0.0], np.cumsum(req)[:-1]]), 0.0, None)
    rent = np.where(r < m, req[r], 0.0) + np.where(r == m, tail[m], 0.0)
    # back[left, e]: returns take the `left` cars to e, full at max_cars.
    left = np.arange(n + 1)[:, None]
    e = np.arange(n + 1)[None, :]
    ret = _pmf(return_mean, n)
    back = np.where((e >= left) & (e < n), ret[np.clip(e - left, 0, n)], 0.0)
    back[:, n] = np.clip(1.0 - back[:, :n].sum(axis=1), 0.0, None)
    joint = rent[:, :, None] * back[np.clip(m - r, 0, n)]  # (m, rented, evening)
    p = joint.sum(axis=1)
    rented = np.divide((joint * r[:, :, None]).sum(axis=1), p, out=np.zeros_like(p),
                       where=p > 0)
    return p, rented


@lru_cache(maxsize=4)
def car_rental(max_cars: int = 20, max_move: int = 5, rent: float = 10.0,
               move_cost: float = 2.0, requests: tuple[float, float] = (3.0, 4.0),
               returns: tuple[float, float] = (3.0, 2.0), exercise_4_7: bool = False
               ) -> TabularMDP:
    """Jack's car rental: every next state is an outcome of every (state, action), so the
    model's arrays are (S, A, S) with S = (max_cars + 1)^2, built at once with numpy."""
    n = max_cars + 1
    n_states = n * n
    moves = np.arange(-max_move, max_move + 1)
    n1 = np.repeat(np.arange(n), n)[:, None]  # (S, 1)
    n2 = np.tile(np.arange(n), n)[:, None]
    allowed = (moves[None, :] <= n1) & (-moves[None, :] <= n2)  # only the cars there move
    m1 = np.clip(n1 - moves[None, :], 0, max_cars)  # morning counts; overflow is lost
    m2 = np.clip(n2 + moves[None, :], 0, max_cars)
    p1, rented1 = location(max_cars, requests[0], returns[0])
    p2, rented2 = location(max_cars, requests[1], returns[1])
    # Outcome k is next state k = (e1, e2): the two locations are independent given the move.
    prob = p1[m1][:, :, :, None] * p2[m2][:, :, None, :]  # (S, A, e1, e2)
    income = rent * (rented1[m1][:, :, :, None] + rented2[m2][:, :, None, :])
    paid = np.abs(moves) if not exercise_4_7 else np.where(moves > 0, moves - 1, -moves)
    cost = move_cost * paid[None, :].astype(np.float64)
    if exercise_4_7:
        cost = cost + PARKING_COST * ((m1 > PARKING_FREE).astype(float)
                                      + (m2 > PARKING_FREE).astype(float))
    reward = income - cost[:, :, None, None]
    prob = prob.reshape(n_states, len(moves), n_states)
    reward = reward.reshape(n_states, len(moves), n_states)
    # A move that is not allowed keeps a row (the arrays stay rectangular): moving nothing's
    # (so rows repeat: the backup computes each distinct row once).
    s_idx, a_idx = np.nonzero(~allowed)
    prob[s_idx, a_idx] = prob[s_idx, max_move]
    reward[s_idx, a_idx] = reward[s_idx, max_move]
    prob /= prob.sum(axis=2, keepdims=True)  # round-off of the folded tails
    next_state = np.broadcast_to(np.arange(n_states), prob.shape)
    pi0 = np.zeros((n_states, len(moves)))
    pi0[:, max_move] = 1.0  # the book's pi_0: move no cars
    return TabularMDP(
        next_state, prob, reward, np.zeros(prob.shape, dtype=bool),
        np.full(n_states, 1.0 / n_states), tuple(str(int(a)) for a in moves),
        name=f"car_rental:{max_cars}", allowed=allowed, initial_policy=pi0,
        state_labels=tuple([int(a), int(b)] for a, b in zip(n1[:, 0], n2[:, 0], strict=True)),
        view="policy_panels",
        view_options={"rows": n, "cols": n, "row_title": "cars at location 1",
                      "col_title": "cars at location 2", "action_title": "cars moved 1 \u2192 2",
                      "action_numbers": True, "history": True, "wide": True})


class CarRentalEnv(RegistryEnv):
    """Jack's car rental of S&B Example 4.2.

    ## Description
    Jack manages two locations of a car rental. Each day customers ask for cars at each
    location (Poisson, means ``requests``); a car that is there is rented for ``rent`` dollars,
    otherwise the business is lost. Returned cars (Poisson, means ``returns``) can be rented
    from the next day. A location holds at most ``max_cars`` cars (extra cars go back to the
    nationwide company). Overnight Jack may move up to ``max_move`` cars between the locations
    at ``move_cost`` dollars a car.

    ## Action Space
    ``Discrete(2 * max_move + 1)``: action ``a`` moves ``a - max_move`` cars from location 1
    to location 2 (negative: from 2 to 1; ``action_labels`` are the numbers). Only cars that are
    there can be moved: ``info["action_mask"]`` marks the moves allowed, and a move that is not
    is taken as moving nothing (never clipped to a smaller move). A move that overfills a
    location is allowed (the extra cars are lost), as in the book.

    ## Observation Space
    ``Discrete((max_cars + 1) ** 2)``: the cars at each location at the end of a day, state
    ``n1 * (max_cars + 1) + n2``.

    ## Starting State
    Every state equally likely (DP sweeps them all).

    ## Rewards
    Rent per car rented minus the cost of moving (and, with ``exercise_4_7``, parking). An
    outcome of the model is the next state; its reward is the expected income given that next
    state, so the expected reward of every (state, action) is exact, and a sampled step's
    reward is that conditional mean, not one day's actual income.

    ## Episode End
    Never: a continuing task (discount it; the book's gamma is 0.9). Wrap the env in a time
    limit to cut episodes (``gym.make(id, max_episode_steps=n)``: truncation, not termination).

    ## Information
    ``{"prob": p, "action_mask": m}``: the model probability of the next state (1.0 on reset)
    and the moves it allows (int8, 1 allowed).

    ## Arguments
    ``max_cars`` (20), ``max_move`` (5), ``rent`` (10), ``move_cost`` (2), ``requests``
    ("3,4") and ``returns`` ("3,2"), the Poisson means at locations 1 and 2, and
    ``exercise_4_7`` (False; Exercise 4.7: one car moved from 1 to 2 each night is free, and a
    location with more than 10 cars overnight costs $4 of parking).

    ```python
    gym.make("rl_core/CarRental-v0", exercise_4_7=True, max_episode_steps=365)
    ```

    ## References
    Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), section 4.3,
    Example 4.2, Figure 4.2, Exercise 4.7.

    ## Version History
    - v0: the model of the registry's ``car_rental``, ``info["action_mask"]``, ``ansi``
      rendering.
    """

    gym_id = "rl_core/CarRental-v0"
    environment = "car_rental"


def outcomes(max_cars: int, max_move: int) -> int:
    """How many (state, action, outcome) entries the model holds."""
    return (max_cars + 1) ** 4 * (2 * max_move + 1)


def build(v: Values, limits: Limits) -> TabularMDP:
    requests = poisson_means(v["requests"], "requests")
    returns = poisson_means(v["returns"], "returns")
    cap = OUTCOMES_PER_CELL * limits.max_cells
    if outcomes(v["max_cars"], v["max_move"]) > cap:
        raise ParamError("max_cars", f"max_cars {v['max_cars']} with max_move {v['max_move']} "
                         f"makes a model of {outcomes(v['max_cars'], v['max_move']):,} (state, "
                         f"action, next state) entries, over the limit of {cap:,} "
                         f"({OUTCOMES_PER_CELL} x RLC_MAX_CELLS)", v["max_cars"])
    if v["max_move"] > v["max_cars"]:
        raise ParamError("max_move", f"max_move must be at most max_cars ({v['max_cars']}); "
                         f"got {v['max_move']}", v["max_move"])
    return car_rental(v["max_cars"], v["max_move"], float(v["rent"]), float(v["move_cost"]),
                      requests, returns, bool(v["exercise_4_7"]))


register(Environment(
    "car_rental", "Jack's car rental", "Example 4.2: move cars between two locations overnight",
    "mdp", (
        Param("max_cars", "int", 20, "most cars a location holds (states 0 .. max_cars each; "
              "the book's 20 makes 441 states, and the model grows as max_cars to the fourth "
              "power: 24 is the most at the usual limit)", lo=1, hi=60),
        Param("max_move", "int", 5, "most cars moved overnight, either way", lo=0, hi=20),
        Param("rent", "float", 10.0, "dollars earned per car rented", lo=0.0, hi=1000.0),
        Param("move_cost", "float", 2.0, "dollars per car moved", lo=0.0, hi=1000.0),
        Param("requests", "text", "3,4", "Poisson means of the daily requests at locations 1 "
              "and 2 (two positive numbers)"),
        Param("returns", "text", "3,2", "Poisson means of the daily returns at locations 1 "
              "and 2 (two positive numbers)"),
        Param("exercise_4_7", "bool", False, "Exercise 4.7: one car moved 1 \u2192 2 each "
              "night is free; more than 10 cars overnight at a location cost $4 of parking"),
    ), build, book="S&B Example 4.2", order=45, default_algorithm="policy_iteration",
    defaults={"gamma": 0.9}))
