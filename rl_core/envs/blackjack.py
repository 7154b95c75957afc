"""Blackjack (S&B Example 5.1) with Gymnasium's ``Blackjack-v1`` rules (``sab=True``) as an exact
finite MDP: its model, its Gymnasium env (``BlackjackEnv``, the sections of toy_text's
docstrings) and its entry in the registry."""

from __future__ import annotations

from functools import cache

import numpy as np

from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Environment, Limits, Param, ParamError, Values, register
from rl_core.envs._gym import RegistryEnv

CARDS = tuple(range(1, 11))
CARD_P = tuple([1 / 13] * 9 + [4 / 13])  # an infinite deck: a ten-valued card is 4 of 13
STICK, HIT = 0, 1
ACTIONS = ("stick", "hit")
SUMS = tuple(range(12, 22))
N_PLAYING = 200  # (sum, dealer, usable ace)
NATURAL0 = N_PLAYING  # 10 states: a natural 21 against each dealer card
END = N_PLAYING + 10  # the terminal state
N_STATES = END + 1


def state_index(player_sum: int, dealer: int, usable_ace: bool) -> int:
    """The index of a decision state [player_sum, dealer, usable_ace]."""
    return int(usable_ace) * 100 + (player_sum - 12) * 10 + (dealer - 1)


def _hand(hard: int, ace: bool) -> tuple[int, bool]:
    """(sum as the player counts it, usable ace) of a hand of hard total ``hard``."""
    usable = ace and hard + 10 <= 21
    return (hard + 10 if usable else hard), usable


@cache
def dealer_final(showing: int) -> dict:
    """The exact distribution of the dealer's final hand given the card showing: keys 17-21
    (21 not a natural), "natural" (the hidden card makes an ace and a ten) and "bust"."""
    out: dict = {}

    def play(hard: int, ace: bool, p: float) -> None:
        total, _ = _hand(hard, ace)
        if total > 21:
            out["bust"] = out.get("bust", 0.0) + p
        elif total >= 17:  # the dealer sticks on 17 or more, a soft 17 too
            out[total] = out.get(total, 0.0) + p
        else:
            for c, pc in zip(CARDS, CARD_P, strict=True):
                play(hard + c, ace or c == 1, p * pc)

    for hidden, ph in zip(CARDS, CARD_P, strict=True):
        if {showing, hidden} == {1, 10}:
            out["natural"] = out.get("natural", 0.0) + ph
        else:
            play(showing + hidden, 1 in (showing, hidden), ph)
    return out


def stick_outcomes(player_sum: int, showing: int, natural: bool) -> dict[float, float]:
    """reward -> probability of sticking on ``player_sum`` (Gymnasium's cmp of the scores;
    with sab=True a natural wins unless the dealer has one too)."""
    out = {1.0: 0.0, 0.0: 0.0, -1.0: 0.0}
    for final, p in dealer_final(showing).items():
        if natural:
            r = 0.0 if final == "natural" else 1.0
        else:
            score = 0 if final == "bust" else 21 if final == "natural" else final
            r = float(np.sign(player_sum - score))
        out[r] += p
    return out


def deal_distribution() -> np.ndarray:
    """The exact distribution of the first decision state: Gymnasium's deal, then hits below
    12 (which can never bust)."""
    start = np.zeros(N_STATES)

    def hit_below_12(hard: int, ace: bool, dealer: int, p: float) -> None:
        total, usable = _hand(hard, ace)
        if total >= 12:
            start[state_index(total, dealer, usable)] += p
            return
        for c, pc in zip(CARDS, CARD_P, strict=True):
            hit_below_12(hard + c, ace or c == 1, dealer, p * pc)

    for d, pd in zip(CARDS, CARD_P, strict=True):
        for c1, p1 in zip(CARDS, CARD_P, strict=True):
            for c2, p2 in zip(CARDS, CARD_P, strict=True):
                if {c1, c2} == {1, 10}:
                    start[NATURAL0 + d - 1] += pd * p1 * p2
                else:
                    hit_below_12(c1 + c2, 1 in (c1, c2), d, pd * p1 * p2)
    return start


@cache
def _arrays() -> tuple[np.ndarray, ...]:
    """The model as padded (S, A, K) arrays, K = 10 (a hit has one outcome per card)."""
    k = len(CARDS)
    ns = np.full((N_STATES, 2, k), END, dtype=np.int64)
    p = np.zeros((N_STATES, 2, k))
    r = np.zeros((N_STATES, 2, k))
    t = np.ones((N_STATES, 2, k), dtype=bool)
    p[END, :, 0] = 1.0  # the terminal state: a terminated self-loop with reward 0
    for s in range(N_STATES - 1):
        natural = s >= NATURAL0
        if natural:
            total, usable, dealer = 21, True, s - NATURAL0 + 1
        else:
            usable, rest = divmod(s, 100)
            total, dealer = 12 + rest // 10, rest % 10 + 1
        for j, (reward, prob) in enumerate(stick_outcomes(total, dealer, natural).items()):
            p[s, STICK, j], r[s, STICK, j] = prob, reward  # the game ends: into END
        hard, ace = (total - 10, True) if usable else (total, False)
        for j, (c, pc) in enumerate(zip(CARDS, CARD_P, strict=True)):
            new, new_usable = _hand(hard + c, ace or c == 1)
            p[s, HIT, j] = pc
            if new > 21:
                r[s, HIT, j] = -1.0  # bust: lose at once
            else:
                ns[s, HIT, j], t[s, HIT, j] = state_index(new, dealer, new_usable), False
    for a in (ns, p, r, t):
        a.setflags(write=False)
    return ns, p, r, t, deal_distribution()


def labels() -> tuple:
    out: list = [None] * N_STATES
    for usable in (False, True):
        for total in SUMS:
            for d in CARDS:
                out[state_index(total, d, usable)] = [total, d, usable]
    for d in CARDS:
        out[NATURAL0 + d - 1] = [21, d, True, "natural"]
    out[END] = "end"
    return tuple(out)


def policies() -> dict[str, np.ndarray]:
    """The book's policy of Example 5.1: stick only on 20 or 21."""
    stick_20 = np.zeros((N_STATES, 2))
    for s, label in enumerate(labels()):
        sticks = isinstance(label, list) and label[0] >= 20
        stick_20[s, STICK if sticks else HIT] = 1.0
    stick_20[END] = 0.5  # never acted in
    stick_20.setflags(write=False)
    return {"stick_20": stick_20}


def view_options() -> dict:
    """Two 10x10 panels (usable ace, no usable ace): player sum (rows, 21 on top as the book's
    figures) against dealer showing (columns, A first)."""
    cells = [None] * N_STATES
    for s, label in enumerate(labels()):
        if isinstance(label, list) and len(label) == 3:
            total, d, usable = label
            cells[s] = [0 if usable else 1, 21 - total, d - 1]
    return {"panels": ["Usable ace", "No usable ace"], "rows": [str(x) for x in SUMS[::-1]],
            "columns": ["A"] + [str(d) for d in range(2, 11)], "cells": cells,
            "row_title": "player sum", "column_title": "dealer showing",
            "marks": {"stick": "S", "hit": "H"}}


def blackjack(player_sum: int | None = None, dealer: int | None = None,
              usable_ace: bool | None = None) -> TabularMDP:
    """Blackjack as a :class:`TabularMDP`; with all three arguments every episode starts in
    [player_sum, dealer, usable_ace], else from Gymnasium's deal."""
    ns, p, r, t, start = _arrays()
    if player_sum is not None:
        start = np.zeros(N_STATES)
        start[state_index(player_sum, dealer, usable_ace)] = 1.0
    return TabularMDP(ns, p, r, t, start, ACTIONS, name="blackjack", state_labels=labels(),
                      view="panels", view_options=view_options(), policies=policies())


class BlackjackEnv(RegistryEnv):
    """Blackjack (S&B Example 5.1) with Gymnasium's ``Blackjack-v1`` rules (``sab=True``), as an
    exact finite MDP.

    ## Description
    The player plays against a dealer with an infinite deck (cards drawn with replacement: A,
    2-9 with probability 1/13 each, a ten-valued card with 4/13), so every draw is independent
    and the game is a finite MDP whose model is written down exactly. The player's hand counts
    from 12 on: below 12 the player always hits (as in the book), so the first decision is at
    12 or more. Unlike ``Blackjack-v1`` the observation is one of the model's states, so the
    env, DP and every tabular learner share one state space.

    ## Action Space
    ``Discrete(2)``: 0 stick, 1 hit (Gymnasium's order).

    ## Observation Space
    ``Discrete(211)``: the decision states (player sum 12-21, dealer showing 1-10 with 1 the
    ace, usable ace) at ``usable_ace * 100 + (player_sum - 12) * 10 + dealer - 1`` (the book's
    200 states; ``state_index`` computes it, ``labels()`` names each); 200-209 "natural 21" (an
    ace and a ten dealt) against dealer 1-10 (with ``sab=True`` a natural that sticks wins
    unless the dealer also has a natural, where any other 21 draws against a dealer's 21); 210
    the end of the game.

    ## Starting State
    Gymnasium's deal (two cards each, one of the dealer's shown), hitting below 12: the exact
    distribution of the first decision state. With ``player_sum``, ``dealer`` and
    ``usable_ace`` together every episode starts there (Example 5.4).

    ## Rewards
    +1 win, 0 draw, -1 loss, at the end of the game. The dealer draws until 17 or more (a soft
    17 stands). A bust loses at once.

    ## Episode End
    Terminated on a stick or a bust, in the end state 210. No time limit.

    ## Information
    ``{"prob": p}``: the model probability of the transition taken (a card's 1/13 or 4/13, a
    stick's chance of that result; 1.0 on reset).

    ## Arguments
    ``player_sum`` (12-21), ``dealer`` (1-10) and ``usable_ace``: an optional start state, all
    three or none.

    ```python
    gym.make("rl_core/Blackjack-v0", player_sum=13, dealer=2, usable_ace=True)
    ```

    ## References
    Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), Examples 5.1,
    5.3 and 5.4, Figures 5.1-5.3; Gymnasium's ``toy_text/blackjack.py``.

    ## Version History
    - v0: the exact model of the registry's ``blackjack`` (``Blackjack-v1``'s rules with
      ``sab=True``) and its 211 states, ``ansi`` rendering.
    """

    gym_id = "rl_core/Blackjack-v0"
    environment = "blackjack"


START = ("player_sum", "dealer", "usable_ace")


def build(v: Values, limits: Limits) -> TabularMDP:
    given = [name for name in START if v.get(name) is not None]
    if given and len(given) < len(START):
        missing = next(name for name in START if v.get(name) is None)
        raise ParamError(missing, f"a start state needs player_sum, dealer and usable_ace "
                         f"together; {missing} is missing", None)
    return blackjack(*(v.get(name) for name in START))


register(Environment(
    "blackjack", "Blackjack", "Example 5.1: Gymnasium's Blackjack-v1 (sab=True), exact model",
    "mdp", (
        Param("player_sum", "int", None, "start every episode with this player sum (12-21; "
              "with dealer and usable_ace); empty: Gymnasium's deal", lo=12, hi=21,
              nullable=True),
        Param("dealer", "int", None, "the dealer's card showing at the start (1 = ace .. 10)",
              lo=1, hi=10, nullable=True),
        Param("usable_ace", "bool", None, "whether the start hand has a usable ace",
              nullable=True),
    ), build, book="S&B Example 5.1", order=40, default_algorithm="mc_prediction",
    defaults={"policy": "stick_20"}))
