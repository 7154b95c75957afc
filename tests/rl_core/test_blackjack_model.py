"""Blackjack's exact model (S&B Example 5.1, Gymnasium's Blackjack-v1 rules with sab=True)
against the same game computed another way: hands as a distribution over (hard total, ace),
dealt card by card in increasing hard total (the recursion of rl_core.envs.blackjack, unrolled).

The model's arrays and the dealer's distribution are cached; each test here clears the caches
first, so it checks what the builders compute now (mutation testing forks one process per
mutant from one whose caches hold the unmutated model).
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest

from rl_core.envs import blackjack as bj

CARDS = range(1, 11)


def card_p(c: int) -> float:
    return 4 / 13 if c == 10 else 1 / 13


def count(hard: int, ace: bool) -> int:
    """A hand's count: an ace counts 11 while that does not bust."""
    return hard + 10 if ace and hard <= 11 else hard


@pytest.fixture(autouse=True)
def cold_caches():
    bj._arrays.cache_clear()
    bj.dealer_final.cache_clear()
    yield
    bj._arrays.cache_clear()
    bj.dealer_final.cache_clear()


def play_out(hands: dict, stops) -> None:
    """Deal cards to ``hands`` ((hard total, ace) -> probability) a card at a time, in
    increasing hard total, until ``stops(hard, ace, p)`` takes the hand (returns True)."""
    for hard in range(2, 32):
        for ace in (False, True):
            p = hands.pop((hard, ace), 0.0)
            if p and not stops(hard, ace, p):
                for c in CARDS:
                    hands[(hard + c, ace or c == 1)] += p * card_p(c)
    assert not hands


def dealer(showing: int) -> dict:
    """The dealer's final count (17-21, "bust") or "natural", breadth first by hard total."""
    hands: dict = defaultdict(float)
    out: dict = defaultdict(float)
    for hidden in CARDS:
        if sorted((showing, hidden)) == [1, 10]:
            out["natural"] += card_p(hidden)
        else:
            hands[(showing + hidden, showing == 1 or hidden == 1)] += card_p(hidden)

    def stands(hard: int, ace: bool, p: float) -> bool:
        total = count(hard, ace)
        if total > 21:
            out["bust"] += p
        elif total >= 17:
            out[total] += p
        return total >= 17

    play_out(hands, stands)
    return dict(out)


def test_the_dealers_final_hand_is_the_game_played_out():
    """Kills: the dealer hitting a soft 17 or standing on 16, an ace never or always counted
    as 11, a natural not split off, a card's probability from the wrong card."""
    for showing in CARDS:
        ours, theirs = bj.dealer_final(showing), dealer(showing)
        assert set(ours) == set(theirs), showing
        for key, p in theirs.items():
            assert ours[key] == pytest.approx(p, rel=1e-12, abs=1e-15), (showing, key)
    # by hand: showing a ten, the hidden card is an ace with probability 1/13 (a natural);
    # showing 7, the hidden 10 (4/13) stands at once on 17
    assert bj.dealer_final(10)["natural"] == pytest.approx(1 / 13)
    assert bj.dealer_final(1)["natural"] == pytest.approx(4 / 13)
    assert bj.dealer_final(7)[17] > 4 / 13


@pytest.mark.parametrize("player_sum, showing", [(12, 2), (17, 7), (20, 10), (21, 1), (16, 6)])
def test_sticking_wins_draws_or_loses_against_the_dealers_count(player_sum, showing):
    """Kills: a bust counted as a dealer's win, a tie counted as a win or a loss, the dealer's
    natural scored other than 21."""
    final = dealer(showing)
    win = sum(p for k, p in final.items() if k == "bust" or (k != "natural" and k < player_sum))
    draw = sum(p for k, p in final.items()
               if k == player_sum or (k == "natural" and player_sum == 21))
    lose = 1.0 - win - draw
    got = bj.stick_outcomes(player_sum, showing, False)
    assert list(got) == [1.0, 0.0, -1.0]
    assert [got[1.0], got[0.0], got[-1.0]] == pytest.approx([win, draw, lose], abs=1e-14)


@pytest.mark.parametrize("showing", [1, 10, 5])
def test_a_natural_wins_unless_the_dealer_has_one_too(showing):
    got = bj.stick_outcomes(21, showing, True)
    natural = dealer(showing).get("natural", 0.0)
    assert [got[1.0], got[0.0], got[-1.0]] == pytest.approx([1 - natural, natural, 0.0],
                                                            abs=1e-14)


def test_the_first_decision_state_is_the_deal_hitting_below_12():
    """Kills: the deal's natural put at the wrong dealer card or not split off, a hit below 12
    that stops early or late, a soft hand counted hard, a card's probability wrong."""
    start = np.zeros(bj.N_STATES)
    for d in CARDS:
        hands: dict = defaultdict(float)
        for c1 in CARDS:
            for c2 in CARDS:
                p = card_p(d) * card_p(c1) * card_p(c2)
                if sorted((c1, c2)) == [1, 10]:
                    start[bj.NATURAL0 + d - 1] += p
                else:
                    hands[(c1 + c2, c1 == 1 or c2 == 1)] += p

        def decides(hard: int, ace: bool, p: float, d: int = d) -> bool:
            total = count(hard, ace)
            if total >= 12:
                start[100 * (ace and hard <= 11) + 10 * (total - 12) + d - 1] += p
            return total >= 12

        play_out(hands, decides)
    got = bj.deal_distribution()
    assert got == pytest.approx(start, abs=1e-15)
    assert got.sum() == pytest.approx(1.0)
    # by hand: a natural against a showing 2 is (1/13) * 2 * (1/13) * (4/13)
    assert got[bj.NATURAL0 + 1] == pytest.approx(8 / 13**3)
    # soft 12 at once only from two aces: showing 10 (4/13), A, A (1/13 each), never hit
    assert got[bj.state_index(12, 10, True)] == pytest.approx(4 / 13**3)
    assert bj.blackjack().start == pytest.approx(start, abs=1e-15)


def test_a_hit_draws_each_card_into_the_hand_it_makes():
    """Kills: a hit's card probability, its next state, its bust, its reward or its
    termination wrong; an ace made usable or not in the wrong hands; a stick's outcomes in
    the wrong columns."""
    ns, p, r, t, _ = bj._arrays()
    for s in range(bj.END):
        natural = s >= bj.NATURAL0
        if natural:
            total, d, usable = 21, s - bj.NATURAL0 + 1, True
        else:
            usable, total, d = s >= 100, 12 + (s % 100) // 10, s % 10 + 1
        hard = total - 10 if usable else total
        for j, c in enumerate(CARDS):
            assert p[s, bj.HIT, j] == card_p(c)
            new_hard, ace = hard + c, usable or c == 1
            new = count(new_hard, ace)
            if new > 21:
                assert (ns[s, bj.HIT, j], r[s, bj.HIT, j], t[s, bj.HIT, j]) == (bj.END, -1, True)
            else:
                to = bj.state_index(new, d, ace and new_hard <= 11)
                assert (ns[s, bj.HIT, j], r[s, bj.HIT, j], t[s, bj.HIT, j]) == (to, 0, False)
        stick = bj.stick_outcomes(total, d, natural)
        assert p[s, bj.STICK, :3].tolist() == [stick[1.0], stick[0.0], stick[-1.0]]
        assert r[s, bj.STICK, :3].tolist() == [1.0, 0.0, -1.0]
        assert (ns[s, bj.STICK] == bj.END).all() and t[s, bj.STICK].all()
        assert p[s, bj.STICK, 3:].sum() == 0
    # the end: a terminated self-loop of reward 0 under both actions
    assert p[bj.END, :, 0].tolist() == [1.0, 1.0] and p[bj.END, :, 1:].sum() == 0
    assert (ns[bj.END] == bj.END).all() and t[bj.END].all() and not r[bj.END].any()
    for a in (ns, p, r, t):
        assert not a.flags.writeable


def test_states_are_named_and_drawn_as_figure_5_1s_two_panels():
    """Kills: a state named or placed in the wrong panel, row or column; the natural states
    or the end misnamed; the panels' titles and marks changed."""
    names = bj.labels()
    assert len(names) == bj.N_STATES == 211
    assert names[bj.state_index(13, 2, True)] == [13, 2, True]
    assert names[bj.state_index(21, 10, False)] == [21, 10, False] == names[99]
    assert names[bj.state_index(12, 1, False)] == [12, 1, False] == names[0]
    assert names[bj.NATURAL0 + 3] == [21, 4, True, "natural"] and names[bj.END] == "end"
    view = bj.view_options()
    assert view["panels"] == ["Usable ace", "No usable ace"]
    assert view["rows"] == [str(x) for x in range(21, 11, -1)]
    assert view["columns"] == ["A", "2", "3", "4", "5", "6", "7", "8", "9", "10"]
    assert (view["row_title"], view["column_title"]) == ("player sum", "dealer showing")
    assert view["marks"] == {"stick": "S", "hit": "H"}
    cells = view["cells"]
    assert cells[bj.state_index(21, 1, True)] == [0, 0, 0]
    assert cells[bj.state_index(12, 10, False)] == [1, 9, 9]
    assert cells[bj.state_index(15, 6, True)] == [0, 6, 5]
    assert cells[bj.NATURAL0:] == [None] * 11
    m = bj.blackjack()
    assert (m.name, m.view, m.action_labels) == ("blackjack", "panels", ("stick", "hit"))
    assert m.view_options == view and m.state_labels == names


def test_the_books_policy_sticks_only_on_20_or_21():
    pi = bj.policies()["stick_20"]
    for s, name in enumerate(bj.labels()[:bj.END]):
        assert pi[s].tolist() == ([1.0, 0.0] if name[0] >= 20 else [0.0, 1.0]), name
    assert pi[bj.END].tolist() == [0.5, 0.5] and not pi.flags.writeable
    assert bj.blackjack().policy("stick_20").tolist() == pi.tolist()


def test_a_given_start_is_the_only_start():
    m = bj.blackjack(13, 2, True)
    assert m.start[bj.state_index(13, 2, True)] == 1.0 and m.start.sum() == 1.0
    assert bj.blackjack(21, 10, False).start[99] == 1.0
