"""The model-free family's pieces (rl_core/modelfree/*.py) one at a time, each against numbers
worked out by hand: the table and its step sizes, the choices and their draws, the episodes'
limit, the snapshots' rows and notes, the repetitions' means, Monte Carlo's returns. Fast, so
benchmarks/mutation.py runs them for every mutant of these files."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rl_core.core.mdp import TabularMDP, from_model
from rl_core.core.protocol import ALGORITHMS, load, options
from rl_core.modelfree import policies
from rl_core.modelfree.table import Table, constant_alpha

load()


def chain() -> TabularMDP:
    """0 -a0-> 1 (reward 1), 0 -a1-> terminal 2 (reward 5); 1 -a0-> terminal 2 (reward 2),
    1 -a1-> 0 (reward 0), 1 -a2-> terminal 2 (reward -1); state 0 does not allow a2."""
    end = [(1.0, 2, 0.0, True)]
    model = {0: {0: [(1.0, 1, 1.0, False)], 1: [(1.0, 2, 5.0, True)], 2: end},
             1: {0: [(1.0, 2, 2.0, True)], 1: [(1.0, 0, 0.0, False)],
                 2: [(1.0, 2, -1.0, True)]},
             2: {0: end, 1: end, 2: end}}
    allowed = np.array([[True, True, False], [True, True, True], [True, True, True]])
    return from_model(model, start=[1.0, 0.0, 0.0], action_labels=("a0", "a1", "a2"),
                      allowed=allowed, name="chain")


def draws(*values: float):
    """A uniform that gives ``values`` in turn (and fails if asked for more)."""
    return iter(values).__next__


# -- table.py ------------------------------------------------------------------------------


def test_the_table_starts_at_q0_absorbing_states_at_zero_forbidden_actions_at_minus_inf():
    mdp = chain()
    table = Table(mdp, 3.0, None)
    assert table.q == [[3.0, 3.0, -np.inf], [3.0, 3.0, 3.0], [0.0, 0.0, 0.0]]
    assert table.v == [3.0, 3.0, 0.0]
    assert table.actions == [[0, 1], [0, 1, 2], [0, 1, 2]]
    assert table.n == [[0, 0, 0]] * 3 and table.returns == [0.0, 0.0, 0.0]
    table.n[0][1] = 5
    assert table.n[1] == [0, 0, 0]  # one count per row, not one row shared


def test_a_constant_step_size_or_one_over_n_counting_this_visit():
    table = Table(chain(), 0.0, None)
    assert [table.alpha(1, 2) for _ in range(4)] == [1.0, 1 / 2, 1 / 3, 1 / 4]
    assert table.alpha(0, 1) == 1.0 and table.n[1][2] == 4 and table.n[0][1] == 1
    fixed = Table(chain(), 0.0, 0.25)
    assert [fixed.alpha(1, 2) for _ in range(3)] == [0.25] * 3
    assert fixed.n[1][2] == 3  # visits are counted under a constant alpha too


def test_constant_alpha_is_alpha_only_under_the_constant_schedule():
    p = options(ALGORITHMS["sarsa"].params, alpha=0.3, alpha_schedule="constant")
    assert constant_alpha(p) == 0.3
    assert constant_alpha(options(ALGORITHMS["sarsa"].params, alpha_schedule="1/n")) is None
    assert constant_alpha(options(ALGORITHMS["mc_off_policy_control"].params)) is None


def test_expected_is_the_epsilon_greedy_mean_over_the_allowed_actions():
    table = Table(chain(), 0.0, None)
    table.q[0][:2] = [1.0, 3.0]
    table.q[1] = [1.0, 2.0, 6.0]
    assert table.expected(0, 0.2) == pytest.approx(0.8 * 3.0 + 0.2 * 2.0, abs=1e-12)
    assert table.expected(1, 0.5) == pytest.approx(0.5 * 6.0 + 0.5 * 3.0, abs=1e-12)
    assert table.expected(1, 0.0) == 6.0


# -- policies.py ---------------------------------------------------------------------------


def test_argmax_takes_the_only_best_without_a_draw_and_ties_by_the_uniform():
    argmax, _ = policies.greedy_choices([], [], draws())
    assert argmax([1.0, 3.0, 2.0]) == 1  # draws() is empty: a draw would fail
    for u, want in ((0.0, 1), (0.49, 1), (0.5, 2), (0.99, 2)):
        argmax, _ = policies.greedy_choices([], [], draws(u))
        assert argmax([1.0, 3.0, 3.0, -np.inf]) == want
    argmax, _ = policies.greedy_choices([], [], draws(0.7))
    assert argmax([4.0, 4.0, 4.0]) == 2  # int(0.7 * 3)


def test_epsilon_greedy_explores_below_epsilon_among_the_states_allowed_actions():
    q = [[1.0, 3.0, -np.inf], [2.0, 2.0, 0.0]]
    actions = [[0, 1], [0, 1, 2]]
    # explore: the first uniform below epsilon, the second picks the allowed action
    for u, want in ((0.0, 0), (0.49, 0), (0.51, 1), (0.99, 1)):
        _, eg = policies.greedy_choices(q, actions, draws(0.05, u))
        assert eg(0, 0.1) == want
    _, eg = policies.greedy_choices(q, actions, draws(0.05, 0.9))
    assert eg(1, 0.1) == 2  # int(0.9 * 3)
    # exploit: the first uniform at or above epsilon; the only best takes no second draw
    _, eg = policies.greedy_choices(q, actions, draws(0.1))
    assert eg(0, 0.1) == 1
    for u, want in ((0.2, 0), (0.6, 1)):  # a tie: the second uniform breaks it
        _, eg = policies.greedy_choices(q, actions, draws(0.5, u))
        assert eg(1, 0.1) == want


def test_epsilon_greedy_frequencies_match_epsilon():
    """1 - epsilon + epsilon / |A| for the best action: 20,000 draws, SE below 0.003."""
    q = [[0.0, 1.0, 0.0, 0.0]]
    gen = np.random.default_rng(1)
    _, eg = policies.greedy_choices(q, [[0, 1, 2, 3]], lambda: float(gen.random()))
    counts = np.bincount([eg(0, 0.4) for _ in range(20_000)], minlength=4) / 20_000
    assert abs(counts[1] - 0.7) < 0.015 and np.all(abs(counts[[0, 2, 3]] - 0.1) < 0.012)


def test_the_equiprobable_policy_draws_only_where_several_actions_are_allowed():
    act = policies.equiprobable([[3], [0, 2, 4]], draws(0.0, 0.5, 0.99))
    assert act(0) == 3  # no draw
    assert [act(1), act(1), act(1)] == [0, 2, 4]


def test_a_policy_sampler_draws_from_the_states_own_row():
    pi = np.array([[0.5, 0.5, 0.0], [0.0, 0.25, 0.75], [0.0, 0.0, 1.0]])
    act = policies.policy_sampler(pi, draws(0.3, 0.3, 0.2, 0.25, 0.5, 0.999))
    assert act(2) == 2  # deterministic: no draw
    assert act(0) == 0 and act(1) == 2  # u = 0.3 in each row's own cumulative sums
    assert act(1) == 1  # u = 0.2 < 0.25
    assert act(1) == 2  # u = 0.25: bisect right, pi's mass [0, 0.25) is action 1
    assert act(0) == 1 and act(0) == 1


def test_following_uses_the_equiprobable_draws_only_for_the_random_policy():
    mdp = chain()
    actions = Table(mdp, 0.0, None).actions
    act = policies.following(mdp.policy("random"), mdp, actions, draws(0.9))
    assert act(0) == 1  # int(0.9 * 2) over state 0's allowed actions
    pi = np.array([[0.0, 1.0, 0.0], [0.2, 0.0, 0.8], [1.0, 0.0, 0.0]])
    act = policies.following(pi, mdp, actions, draws(0.1, 0.3))
    assert [act(0), act(1), act(1)] == [1, 0, 2]


def test_soft_behaviour_gives_its_action_and_its_probability_under_b():
    q = [[1.0, 3.0, 3.0, 0.0]]
    mine = [[0, 1, 2, 3]]
    # exploit (second uniform 0.5 >= epsilon 0.2): the tie broken by the third uniform
    behave = policies.soft_behaviour(q, mine, draws(0.5, 0.9))
    assert behave(0, 0.2) == (2, pytest.approx(0.2 / 4 + 0.8 / 2))
    # explore (0.1 < 0.2): an action at random, its probability as any other one's
    behave = policies.soft_behaviour(q, mine, draws(0.1, 0.99))
    assert behave(0, 0.2) == (3, pytest.approx(0.2 / 4))
    behave = policies.soft_behaviour(q, mine, draws(0.3, 0.1))
    assert behave(0, 0.2) == (1, pytest.approx(0.2 / 4 + 0.8 / 2))


def test_soft_behaviour_probabilities_sum_to_one():
    q = [[1.0, 3.0, 3.0, 0.0]]
    probs = {}
    for u1, u2 in itertools.product(np.linspace(0.01, 0.99, 25), repeat=2):
        a, b = policies.soft_behaviour(q, [[0, 1, 2, 3]], draws(u1, u2))(0, 0.2)
        probs[a] = b
    assert sorted(probs) == [0, 1, 2, 3] and sum(probs.values()) == pytest.approx(1.0)
