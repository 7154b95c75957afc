"""The model-free family's pieces (rl_core/modelfree/*.py) one at a time, each against numbers
worked out by hand: the table and its step sizes, the choices and their draws, the episodes'
limit, the snapshots' rows and notes, the repetitions' means, Monte Carlo's returns. Fast, so
benchmarks/mutation.py runs them for every mutant of these files."""

from __future__ import annotations

import collections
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
    # the overlays before any step: no action taken, no TD error yet
    assert table.visits == [0] * 9 and table.td_error == [0.0, 0.0, 0.0]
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
    three = policies.policy_sampler(np.array([[0.2, 0.3, 0.5]]), draws(0.1, 0.4, 0.6, 0.99))
    assert [three(0) for _ in range(4)] == [0, 1, 2, 2]  # cumulative 0.2, 0.5 (then 1)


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


# -- snapshots.py --------------------------------------------------------------------------


def control_snapshots(episodes: int = 3):
    from rl_core.modelfree.snapshots import Snapshots

    mdp = chain()
    table = Table(mdp, 0.0, None)
    return mdp, table, Snapshots(mdp, table, episodes, None, None, of_next="max Q")


def test_a_steps_snapshot_has_the_whole_tables_first_then_the_row_it_changed():
    mdp, table, snaps = control_snapshots()
    first = snaps.emit(1, 1, 0, 1, 5.0, 2, True, target=5.0)
    assert first.q.tolist() == table.q and first.q_rows == {}  # the whole tables, once
    assert first.note == "Episode 1, step 1: 0 a1 \u2192 2, reward 5"
    assert (first.kind, first.iteration, first.step, first.updated) == ("step", 1, 1, (0,))
    assert first.terms == {"s": 0, "a": 1, "r": 5.0, "s_next": 2, "terminated": True,
                           "target": 5.0}
    table.q[1] = [2.0, 4.0, 4.0]
    snaps.total = 10  # steps of the episodes before this one
    later = snaps.emit(2, 3, 1, 2, -1.0, 2, True, target=-1.0)
    assert later.q is None and later.step == 13
    assert later.q_rows == {1: (2.0, 4.0, 4.0)} and later.v_rows == {1: 4.0}
    assert later.pi_rows == {1: (0.0, 0.5, 0.5)}  # ties share the greedy policy
    assert later.note == "Episode 2, step 3: 1 a2 \u2192 2, reward \u22121"
    bare = snaps.emit(2, 4, 1, 0, 2.0, 2, True)  # a step without an update: no rows
    assert bare.q_rows == {} and bare.v_rows == {} and bare.pi_rows == {}


def test_a_td_updates_snapshot_carries_its_terms():
    _, _, snaps = control_snapshots()
    snap = snaps.td_update(1, 2, 0, 0, 1.0, 1, False, 1.9, 0.5, 0.25, 1.0, epsilon=0.1)
    assert snap.terms == {"s": 0, "a": 0, "r": 1.0, "s_next": 1, "terminated": False,
                          "target": 1.9, "error": pytest.approx(1.4), "old": 0.5,
                          "alpha": 0.25, "bootstrap": 1.0, "of_next": "max Q",
                          "epsilon": 0.1}


def test_a_prediction_steps_snapshot_shows_v_and_the_evaluated_policy():
    from rl_core.modelfree.snapshots import Snapshots

    mdp = chain()
    table = Table(mdp, 0.0, None)
    pi = mdp.policy("random")
    snaps = Snapshots(mdp, table, 2, pi, None)
    first = snaps.td_update(1, 1, 0, 0, 1.0, 1, False, 1.0, 0.0, 0.5, 0.0)
    assert first.terms["table"] == "V" and first.v.tolist() == [0.0, 0.0, 0.0]
    assert first.pi is pi
    table.v[0] = 0.5
    later = snaps.td_update(1, 2, 0, 0, 1.0, 1, False, 1.0, 0.5, 0.5, 0.0)
    assert later.v_rows == {0: 0.5} and later.q_rows == {} and later.v is None


def test_an_episodes_end_counts_its_steps_and_says_how_it_ended():
    mdp, table, snaps = control_snapshots(episodes=2)
    table.q[0] = [1.0, 1.0, -np.inf]
    end = snaps.episode_end(1, 5.0, 1, True, epsilon=0.1)
    assert end.kind == "episode" and end.iteration == 1 and end.step == 1
    assert end.note == "Episode 1: return 5 in 1 step; it reached a terminal state"
    assert dict(end.metrics) == {"episode_return": 5.0, "episode_length": 1, "epsilon": 0.1}
    assert end.status is None and end.results == {}
    assert end.pi[0].tolist() == [0.5, 0.5, 0.0] and end.v.tolist() == [1.0, 0.0, 0.0]
    table.q[0][0] = 9.0  # the episode's tables are its own, not the table's later values
    assert end.q[0, 0] == 1.0
    last = snaps.episode_end(2, -0.5, 7, False)
    assert last.step == 8 and snaps.total == 8
    assert last.note == "Episode 2: return \u22120.5 in 7 steps; it was cut at 7 steps"
    assert last.status == "budget_exhausted"
    assert last.results == {"outcome": "finished: 2 episodes"}
    step = snaps.emit(3, 1, 0, 0, 1.0, 1, False, target=1.0)
    assert step.q is None  # after an episode's end only changed rows


def test_greedy_tables_share_the_policy_among_ties_and_v_is_the_max():
    from rl_core.modelfree.snapshots import greedy_tables

    mdp = chain()
    q, pi, v = greedy_tables([1.0, 2.0, -np.inf, 3.0, 3.0, 3.0 - 1e-13, 0.0, 0.0, 0.0], mdp)
    assert q.shape == (3, 3) and q[1, 0] == 3.0
    assert pi.tolist() == [[0.0, 1.0, 0.0], [1 / 3, 1 / 3, 1 / 3], [1 / 3, 1 / 3, 1 / 3]]
    assert v.tolist() == [2.0, 3.0, 0.0]
    with pytest.raises(ValueError):
        pi[0, 0] = 1.0


# -- episodes.py ---------------------------------------------------------------------------


def test_an_episodes_limit_is_max_steps_else_the_environments_else_ten_thousand():
    from rl_core.modelfree.episodes import Episodes

    mdp = chain()
    p = options(ALGORITHMS["sarsa"].params)
    gen = np.random.default_rng(0)
    assert Episodes(mdp, p, gen).limit == 10_000
    assert Episodes(mdp, options(ALGORITHMS["sarsa"].params, max_steps=7), gen).limit == 7
    timed = from_model({0: {0: [(1.0, 0, 1.0, False)]}}, start=[1.0], action_labels=("a",),
                       time_limit=30)
    assert Episodes(timed, p, gen).limit == 30
    assert Episodes(timed, options(ALGORITHMS["sarsa"].params, max_steps=5), gen).limit == 5
    assert Episodes(mdp, p, gen).indicators is None


# -- runs.py -------------------------------------------------------------------------------


def test_mean_and_standard_error_of_the_mean():
    from rl_core.modelfree.runs import mean_and_se

    assert mean_and_se([3.0]) == (3.0, 0.0)
    assert mean_and_se([1.0, 3.0]) == (2.0, pytest.approx(1.0))  # sqrt(2) / sqrt(2)
    mean, se = mean_and_se([1.0, 2.0, 3.0, 6.0])
    assert mean == 3.0  # sample sd sqrt(14 / 3), over sqrt(4)
    assert se == pytest.approx(np.sqrt(14 / 3) / 2, abs=1e-12)


def test_rms_error_over_the_live_states_against_the_exact_values():
    from rl_core.modelfree.runs import rms_error

    exact, live = np.array([0.0, 1.0, 0.5, 9.0]), np.array([0, 2])
    assert rms_error([0.5, 0.0, 0.2, 0.0], None, live) == {}
    got = rms_error([0.5, 0.0, 0.2, 0.0], exact, live)["rms_error"]
    assert got == pytest.approx(np.sqrt((0.5 ** 2 + 0.3 ** 2) / 2), abs=1e-12)
    one = np.array([2])
    assert rms_error([0.5, 0.0, 0.2, 0.0], exact, one)["rms_error"] == pytest.approx(0.3)
    # another run's exact values (the same shape, other numbers) are not the cached ones
    other = np.array([1.0, 1.0, 1.0, 1.0])
    assert rms_error([0.5, 0.0, 0.2, 0.0], other, live)["rms_error"] == pytest.approx(
        np.sqrt((0.5 ** 2 + 0.8 ** 2) / 2), abs=1e-12)
    for _ in range(20):  # many runs' values: each one's own
        fresh, where = np.random.default_rng(0).random(4), np.array([1, 3])
        assert rms_error([0.0] * 4, fresh, where)["rms_error"] == pytest.approx(
            np.sqrt((fresh[1] ** 2 + fresh[3] ** 2) / 2), abs=1e-12)


def box_and_update(name: str):
    from tests.rl_core.test_lockstep import box_and_update

    return box_and_update(name)


def test_repeat_at_step_granularity_goes_step_by_step_even_for_many_runs():
    """``repeat`` is called here, not at the registry's import, so that mutation testing
    sees this test reach the run it makes."""
    from rl_core.modelfree.runs import repeat

    box, update = box_and_update("q_learning")
    run = repeat(box, lockstep=update)
    p = options(ALGORITHMS["q_learning"].params, runs=100, episodes=2, alpha=0.5,
                alpha_schedule="constant", granularity="step")
    snaps = list(run(chain(), p, 0))
    kinds = [s.kind for s in snaps]
    assert kinds.count("episode") == 2 and kinds.count("step") >= 2
    assert snaps[-1].metrics["episode_return_se"] >= 0.0
    assert [s.iteration for s in snaps if s.kind == "episode"] == [1, 2]


def test_repeat_many_runs_are_the_box_s_runs_and_one_run_is_the_box():
    from rl_core.modelfree.runs import repeat, repeated

    box, update = box_and_update("sarsa")
    run = repeat(box, lockstep=update)
    p = options(ALGORITHMS["sarsa"].params, runs=100, episodes=2, alpha=0.5,
                alpha_schedule="constant")
    got = list(run(chain(), p, 5))
    want = list(repeated(lambda gen: box(chain(), p, gen), 100, 5))
    assert [s.metrics for s in got] == [s.metrics for s in want]
    assert got[-1].status == "budget_exhausted" and got[-1].q.tolist() == want[-1].q.tolist()
    one = options(ALGORITHMS["sarsa"].params, runs=1, episodes=2)
    alone = list(run(chain(), one, 5))
    assert [s.metrics for s in alone] == [s.metrics for s in box(chain(), one,
                                                                   np.random.default_rng(5))]
    assert "episode_return_se" not in alone[-1].metrics


def test_repeat_runs_a_study_of_alpha_side_by_side_with_its_per_value_means():
    from rl_core.modelfree import lockstep
    from rl_core.modelfree.runs import COMPILED_RUNS, LOCKSTEP_RUNS, lockstep_from, repeat

    box, update = box_and_update("sarsa")
    run = repeat(box, lockstep=update)
    params = ALGORITHMS["sarsa"].params + ALGORITHMS["sarsa"].hidden
    p = options(params, runs=50, episodes=3, alpha_schedule="constant", per_run_window="2:3")
    p.per_value = ("alpha", [0.1, 0.9])
    snaps = list(run(chain(), p, 0))
    # compute: the first value alone (its point at once), then the other; the first group's
    # last snapshot lists the value finished so far
    assert [s.iteration for s in snaps] == [1, 2, 3] * 2
    assert [len(s.results.get("per_value", ())) for s in snaps] == [0, 0, 1, 0, 0, 2]
    assert np.array_equal(snaps[2].results["per_value"][0]["episode_return"],
                          snaps[-1].results["per_value"][0]["episode_return"])
    per_value = snaps[-1].results["per_value"]
    assert len(per_value) == 2 and len(per_value[0]["episode_return"]) == 50
    for x, got in zip((0.1, 0.9), per_value, strict=True):
        one = options(params, runs=50, episodes=3, alpha_schedule="constant", alpha=x,
                      per_run_window="2:3")
        want = list(run(chain(), one, 0))[-1].results["per_run"]
        assert np.array_equal(got["episode_return"], want["episode_return"])
    # compute: where the compiled kernel runs (numba), a study goes side by side from 2 runs
    # in all (lockstep_from), else from LOCKSTEP_RUNS; not alpha nor epsilon: one value alone
    least = lockstep_from(update)
    assert least == (COMPILED_RUNS if lockstep.COMPILED else LOCKSTEP_RUNS)
    for runs, sweep in ((2, ("alpha", [0.1, 0.9])), (50, ("gamma", [0.5, 0.9]))):
        few = options(params, runs=runs, episodes=3, alpha_schedule="constant",
                      per_run_window="2:3")
        few.per_value = sweep  # 4 runs in all, or a parameter the engine cannot vary
        last = list(run(chain(), few, 0))[-1]
        side = sweep[0] == "alpha" and 2 * runs >= least
        assert ("per_value" in last.results) == side and ("per_run" in last.results) != side


# -- mc.py ---------------------------------------------------------------------------------


def test_returns_are_discounted_backwards_and_first_visit_keeps_the_earliest():
    from rl_core.modelfree.mc import returns

    steps = [(0, 0, 1.0), (1, 0, 2.0), (0, 1, 4.0)]  # state 0 visited at t = 0 and t = 2
    # G_2 = 4, G_1 = 2 + 0.5 * 4 = 4, G_0 = 1 + 0.5 * 4 = 3
    assert returns(steps, 0.5, first_visit=False) == [(0, 4.0), (1, 4.0), (0, 3.0)]
    assert returns(steps, 0.5, first_visit=True) == [(1, 4.0), (0, 3.0)]
    assert returns([], 0.5, first_visit=True) == []


def test_generate_stops_at_the_limit_or_the_terminal_and_chooses_after_the_first_action():
    from rl_core.modelfree.control_blocks import finished
    from rl_core.modelfree.learner import Learner
    from rl_core.modelfree.mc import generate

    mdp = chain()
    agent = Learner(mdp, options(ALGORITHMS["mc_control"].params, max_steps=5),
                    np.random.default_rng(0))
    chosen = []

    def loop(s: int) -> int:  # 0 -a0-> 1 -a1-> 0 -a0-> ...: never ends
        chosen.append(s)
        return 1 if s == 1 else 0

    steps, terminated = finished(generate(agent, 1, 0, loop))
    assert steps == [(0, 0, 1.0), (1, 1, 0.0), (0, 0, 1.0), (1, 1, 0.0), (0, 0, 1.0)]
    # the action after the cut's state is chosen too (a draw the box's stream counts on)
    assert not terminated and chosen == [0, 1, 0, 1, 0, 1]
    chosen.clear()
    steps, terminated = finished(generate(agent, 1, 0, loop, first_action=1))
    assert (steps, terminated, chosen) == ([(0, 1, 5.0)], True, [])
    watched = generate(agent, 4, 1, loop, first_action=0, watch=True)
    snap = next(watched)
    assert snap.note == "Episode 4, step 1: 1 a0 \u2192 2, reward 2" and snap.terms["terminated"]
    with pytest.raises(StopIteration) as stop:
        next(watched)
    assert stop.value.value == ([(1, 0, 2.0)], True)


def test_replay_gives_a_recorded_episodes_steps_with_their_next_states():
    from rl_core.modelfree.learner import Learner
    from rl_core.modelfree.mc import replay

    agent = Learner(chain(), options(ALGORITHMS["mc_prediction"].params),
                    np.random.default_rng(0), evaluating=chain().policy("random"))
    recorded = ([(0, 0, 1.0), (1, 0, 2.0)], 2, True)
    watched = replay(agent, 3, recorded, watch=True)
    first, second = next(watched), next(watched)
    assert (first.terms["s_next"], first.terms["terminated"]) == (1, False)
    assert (second.terms["s_next"], second.terms["terminated"]) == (2, True)
    assert second.note == "Episode 3, step 2: 1 a0 \u2192 2, reward 2"
    with pytest.raises(StopIteration) as stop:
        next(watched)
    assert stop.value.value == (recorded[0], True)
    from rl_core.modelfree.control_blocks import finished

    assert finished(replay(agent, 3, recorded)) == (recorded[0], True)  # not watched
    cut = replay(agent, 1, ([(0, 0, 1.0)], 1, False), watch=True)
    assert next(cut).terms["terminated"] is False  # cut: its last step does not terminate


# -- explain.py ----------------------------------------------------------------------------


def line_world() -> TabularMDP:
    """0 -go-> 1 (reward 1), 1 -go-> terminal 2 (reward 2): one allowed action, no draws."""
    end = [(1.0, 2, 0.0, True)]
    model = {0: {0: [(1.0, 1, 1.0, False)], 1: end}, 1: {0: [(1.0, 2, 2.0, True)], 1: end},
             2: {0: end, 1: end}}
    allowed = np.array([[True, False], [True, False], [True, True]])
    return from_model(model, start=[1.0, 0.0, 0.0], action_labels=("go", "x"),
                      allowed=allowed, name="line")


def explain(name: str, s: int, upto: int, **given):
    alg = ALGORITHMS[name]
    p = options(alg.params + (alg.runs,), **{"gamma": 0.9, "alpha": 0.5, "episodes": 2,
                                              **given})
    out = alg.explain(alg, line_world(), p, 0, s, upto)
    adds_up(out)
    return out


def adds_up(out: dict) -> None:
    """Every line's arithmetic, redone from the numbers as written, gives the line's text to
    its last digit at the explanation's one number of decimals (the edges branch writes them
    so), and the text is the value at those decimals; the panel's value is the last update's."""
    texts = [line["text"] for line in out["lines"] if "text" in line]
    d = max((len(t.partition(".")[2]) for t in texts), default=0)
    for line in out["lines"]:
        if "text" not in line:
            continue
        text = line["text"].replace("\u2212", "-").replace(",", "")
        assert abs(float(text) - line["value"]) <= 0.5 * 10.0 ** -d * (1 + 1e-9), line
        sums = line["expression"].split(" = ")[-1]
        if any(c.isdigit() for c in sums):  # "1 + 0.9 × 1", "1.9 − 0.5", "1/n = 1/3"
            redone = eval(sums.replace("×", "*").replace("\u2212", "-"), {"__builtins__": {}})
            assert abs(redone - float(text)) <= 0.5 * 10.0 ** -d * (1 + 1e-9), line
    if out["value"] is not None:
        assert out["value"]["text"] == out["lines"][3]["text"]


def test_the_explain_panel_of_a_q_learning_update_by_hand():
    """Episode 1: Q(0) <- 0.5 (target 1 + 0.9 x 0), Q(1) <- 1 (target 2, terminal); episode
    2's first update: target 1 + 0.9 x 1 = 1.9, error 1.4, new 0.5 + 0.5 x 1.4 = 1.2."""
    out = explain("q_learning", 0, 2, epsilon=0.0, alpha_schedule="constant")
    assert out["heading"] == "Q-learning (S&B 6.5), episode 2"
    assert out["state_name"] == "0" and out["table"] is None and out["shown"] is None
    assert out["note"] == "Episode 2: return 3 in 2 steps; it reached a terminal state"
    assert out["equation"] == "Q(S, go) ← Q(S, go) + α [R + γ maxₐ Q(S′, a) − Q(S, go)]"
    assert out["context"] == ("In 0 the agent took go, got R = 1 and landed in 1 "
                              "(episode 2, step 3).")
    assert out["lines"] == [  # edges: each number's text at the explanation's decimals
        {"name": "TD target", "expression": "R + γ × maxₐ Q(S′, a) = 1 + 0.9 × 1",
         "value": pytest.approx(1.9), "text": "1.9"},
        {"name": "TD error δ", "expression": "target − Q(S, go) = 1.9 − 0.5",
         "value": pytest.approx(1.4), "text": "1.4"},
        {"name": "step size α", "expression": "constant", "value": 0.5, "text": "0.5"},
        {"name": "new Q(S, go)", "expression": "0.5 + 0.5 × 1.4", "value": pytest.approx(1.2),
         "text": "1.2"}]
    assert out["value"] == {"name": "new Q(S, go)", "value": pytest.approx(1.2), "text": "1.2"}
    assert out["numbers"] == {"episode": 2.0, "step": 3.0, "s": 0.0, "a": 0.0, "r": 1.0,
                              "s_next": 1.0, "target": pytest.approx(1.9),
                              "error": pytest.approx(1.4), "old": 0.5, "alpha": 0.5,
                              "bootstrap": 1.0, "epsilon": 0.0}
    assert out["update"]["terminated"] is False


def test_the_explain_panel_brackets_a_negative_number_below_one_after_an_operator():
    """q0 = -0.3: episode 1's update of state 0 bootstraps from Q(1) = -0.3, target
    1 + 0.9 x (-0.3) = 0.73, error 0.73 - (-0.3) = 1.03, new -0.3 + 0.5 x 1.03 = 0.215: a
    negative term after an operator is bracketed, also when it rounds to 0 units."""
    out = explain("q_learning", 0, 1, epsilon=0.0, alpha_schedule="constant", q0=-0.3)
    assert [(x["expression"], x["text"]) for x in out["lines"]] == [
        ("R + γ × maxₐ Q(S′, a) = 1 + 0.9 × (−0.3)", "0.73"),
        ("target − Q(S, go) = 0.73 − (−0.3)", "1.03"), ("constant", "0.5"),
        ("−0.3 + 0.5 × 1.03", "0.215")]


def test_the_explain_panel_of_a_terminal_update_and_of_a_state_not_updated_yet():
    out = explain("sarsa", 1, 1, epsilon=0.0, alpha_schedule="1/n", granularity="step")
    assert out["message"] == "No update of this state has happened yet in this run."
    assert out["lines"] == [] and out["value"] is None and out["shown"] is None
    assert (out["context"], out["equation"], out["table"]) == ("", "", None)
    assert out["note"] == "Episode 1, step 1: 0 go \u2192 1, reward 1"
    assert out["heading"] == "Sarsa (S&B 6.4), episode 1, step 1"
    out = explain("sarsa", 1, 2, epsilon=0.0, alpha_schedule="1/n", granularity="step")
    assert out["context"] == ("In 1 the agent took go, got R = 2 and landed in 2, which ends "
                              "the episode (no bootstrap) (episode 1, step 2).")
    assert out["lines"][0] == {"name": "TD target", "expression": "R", "value": 2.0,
                               "text": "2"}
    # edges: 1/n names its n (this was the state's first update)
    assert out["lines"][2] == {"name": "step size α", "expression": "1/n = 1/1", "value": 1.0,
                               "text": "1"}
    assert out["value"] == {"name": "new Q(S, go)", "value": 2.0, "text": "2"}


def test_the_explain_panel_of_td0_adds_the_exact_value_of_the_policy():
    out = explain("td0", 0, 2, alpha_schedule="constant")
    assert out["equation"] == "V(S) ← V(S) + α [R + γ V(S′) − V(S)]"
    assert out["lines"][-1] == {"name": "exact v_π(S)",  # 1 + 0.9 x 2; new V(0) is 1.2
                                "expression": "of random, solving the model; error −1.6",
                                "value": pytest.approx(2.8)}
    assert out["value"] == {"name": "new V(S)", "value": pytest.approx(1.2), "text": "1.2"}


def test_the_explain_panel_of_a_monte_carlo_update_reads_the_return_and_its_visit():
    out = explain("mc_prediction", 0, 2)  # G = 1 + 0.9 x 2 = 2.8 each episode, alpha 1/n
    assert out["equation"] == "V(S) ← V(S) + α [G − V(S)]"
    assert out["context"] == ("In episode 2 the return from this visit of 0 was G = 2.8 "
                              "(visit 2; with α = 1/n this is the running average of "
                              "returns).")
    assert out["lines"][:4] == [  # edges: texts at one number of decimals, 1/n with its n
        {"name": "return G", "expression": "G ← γG + R, backwards", "value": pytest.approx(2.8),
         "text": "2.8"},
        {"name": "error", "expression": "target − V(S) = 2.8 − 2.8", "value": 0.0, "text": "0"},
        {"name": "step size α", "expression": "1/n = 1/2", "value": 0.5, "text": "0.5"},
        {"name": "new V(S)", "expression": "2.8 + 0.5 × 0", "value": pytest.approx(2.8),
         "text": "2.8"}]
    assert out["lines"][4]["expression"] == "of random, solving the model; error 0"


# -- params.py -----------------------------------------------------------------------------


def test_the_budget_and_the_policy_checks_name_the_parameter_and_say_why():
    from types import SimpleNamespace

    from rl_core.core.protocol import ParamError
    from rl_core.modelfree.params import check_budget, check_policy, check_prediction

    limits = SimpleNamespace(max_episodes=100)
    problem = SimpleNamespace(policy_names=("random", "stick_20"))
    check_budget({"episodes": 50, "runs": 2}, problem, limits)  # 100: at the limit
    with pytest.raises(ParamError) as err:
        check_budget({"episodes": 51, "runs": 2}, problem, limits)
    assert (err.value.param, err.value.value) == ("episodes", 51)
    assert err.value.message == ("runs x episodes = 102 is over the limit of 100 "
                                 "(RLC_MAX_EPISODES)")
    check_policy({"policy": "stick_20"}, problem, limits)
    with pytest.raises(ParamError) as err:
        check_policy({"policy": "stick_21"}, problem, limits)
    assert (err.value.param, err.value.value) == ("policy", "stick_21")
    assert err.value.message == "policy must be one of random, stick_20; got 'stick_21'"
    with pytest.raises(ParamError) as err:
        check_policy({"target": "greedy"}, problem, limits, name="target")
    assert err.value.param == "target" and err.value.message.startswith("target must be")
    good = {"episodes": 10, "runs": 1, "policy": "random"}
    check_prediction(good, problem, limits)
    for bad, name in (({**good, "episodes": 101}, "episodes"), ({**good, "policy": "x"},
                                                                "policy")):
        with pytest.raises(ParamError) as err:
            check_prediction(bad, problem, limits)
        assert err.value.param == name


def test_the_explain_panel_names_sarsas_next_action_and_writes_alpha_to_its_decimals():
    out = explain("sarsa", 0, 1, epsilon=0.0, alpha_schedule="constant", granularity="step")
    assert out["lines"][0] == {"name": "TD target",
                               "expression": "R + γ × Q(S′, A′) (a′ = go) = 1 + 0.9 × 0",
                               "value": 1.0, "text": "1"}
    # TD(0), alpha 1/n: V(0) = 1, then 1.9 (alpha 1/2), then 1.9 + (1/3)(2.8 - 1.9) = 2.2;
    # edges: alpha 1/3 to the explanation's decimals (four significant digits, 0.3333), its
    # n named, and 2.2 written short (it is exact at those decimals)
    out = explain("td0", 0, 3, alpha_schedule="1/n", episodes=3)
    assert out["lines"][2] == {"name": "step size α", "expression": "1/n = 1/3",
                               "value": pytest.approx(1 / 3), "text": "0.3333"}
    assert out["lines"][3] == {"name": "new V(S)", "expression": "1.9 + 0.3333 × 0.9",
                               "value": pytest.approx(2.2), "text": "2.2"}
    assert out["lines"][4]["expression"] == "of random, solving the model; error −0.6"


# -- episodes.py: the indicators watched through start and step ----------------------------


def test_episodes_watch_the_first_action_in_a_watched_state_through_start_and_step():
    import dataclasses

    from rl_core.modelfree.episodes import Episodes

    mdp = dataclasses.replace(chain(), indicators={"a1_first": (1, 1)})
    episodes = Episodes(mdp, options(ALGORITHMS["sarsa"].params), np.random.default_rng(0))
    assert episodes.start() == 0
    assert episodes.env_step(0, 1) == (2, 5.0, True)  # state 1 not visited: no mark
    assert episodes.indicators.take() == {"a1_first": 0.0}
    for a, want in ((1, 1.0), (0, 0.0)):
        assert episodes.start() == 0
        episodes.env_step(0, 0)
        episodes.env_step(1, a)  # the first action in state 1 this episode
        episodes.env_step(0, 0)
        episodes.env_step(1, 1 - a)  # a later one does not count
        assert episodes.indicators.marks == {"a1_first": want}
    episodes.indicators.marks["a1_first"] = 1.0
    episodes.start()  # a new episode starts unmarked
    assert episodes.indicators.marks == {"a1_first": 0.0}


# -- batch.py ------------------------------------------------------------------------------


def test_batch_td_bootstraps_from_a_state_the_batch_never_left_at_its_current_value():
    from rl_core.modelfree.batch import Batch

    batch = Batch(4, 0.5)
    batch.transition(0, 1.0, 1, False)  # 0 -> 1, and 1 never left: V(1) stays 4
    batch.transition(0, 3.0, 3, True)  # 0 -> terminal: no bootstrap
    batch.transition(2, 0.0, 0, False)
    v = [0.0, 4.0, 0.0, 9.0]
    batch.td_values(v)
    # V(0) = mean(1 + 0.5 x 4, 3 + 0) = 3; V(2) = 0 + 0.5 V(0) = 1.5
    assert v == pytest.approx([3.0, 4.0, 1.5, 9.0], abs=1e-12)



def test_batch_solve_is_exact_elimination_with_row_swaps_and_least_squares_when_singular():
    from fractions import Fraction

    from rl_core.modelfree.batch import solve

    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 5, 6, 6):
        a = rng.integers(-4, 5, (n, n)).astype(float)
        a[0, 0] = 0.0  # the first column's pivot is another row's
        if n == 1 or abs(np.linalg.det(a)) < 1:
            a += 9 * np.eye(n)
        b = rng.integers(-9, 10, n).astype(float)
        # the exact solution, by Cramer's rule over the rationals
        m = [[Fraction(int(x)) for x in row] for row in a]
        det = _det(m)
        exact = [float(_det([row[:j] + [Fraction(int(b[i]))] + row[j + 1:]
                             for i, row in enumerate(m)]) / det) for j in range(n)]
        assert solve(a, b) == pytest.approx(exact, rel=1e-12, abs=1e-12)
    # a small pivot taken as it stands would lose five digits of x0 (x = (1 - 1e-11, 1 + 1e-11))
    x = solve(np.array([[1e-11, 1.0], [1.0, 1.0]]), np.array([1.0, 2.0]))
    assert x == pytest.approx([1 / (1 - 1e-11), (1 - 2e-11) / (1 - 1e-11)], rel=1e-14)
    a0 = np.array([[1.0, -1.0], [-1.0, 1.0]])  # singular: the least-squares solution
    np.testing.assert_allclose(solve(a0, np.array([2.0, -2.0])), [1.0, -1.0])
    a1 = np.array([[2.0, 1.0], [4.0, 3.0]])  # solve leaves its arguments as they were
    b1 = np.array([1.0, 1.0])
    assert solve(a1, b1).tolist() == [1.0, -1.0]
    assert a1.tolist() == [[2.0, 1.0], [4.0, 3.0]] and b1.tolist() == [1.0, 1.0]
    # integers (counts) are solved in floats, neither truncated nor refused
    assert solve(a1.astype(np.int64), b1).tolist() == [1.0, -1.0]
    assert solve(a1, b1.astype(np.int64)).tolist() == [1.0, -1.0]


def _det(m):
    if len(m) == 1:
        return m[0][0]
    return sum((-1) ** j * m[0][j] * _det([row[:j] + row[j + 1:] for row in m[1:]])
               for j in range(len(m)))

# -- importance.py -------------------------------------------------------------------------


def two_starts() -> TabularMDP:
    """Start in 0 or 1 (1/2 each); terminals 2, 3, 4; rows with one, two and three outcomes
    (so padded rows), and 1 -a2-> 0 going on (reward 7)."""
    def end(s):
        return {a: [(1.0, s, 0.0, True)] for a in range(3)}

    model = {0: {0: [(0.4, 2, 1.0, True), (0.6, 3, 2.0, True)], 1: [(1.0, 4, 3.0, True)],
                 2: [(1.0, 2, 9.0, True)]},
             1: {0: [(1.0, 2, 8.0, True)],
                 1: [(0.5, 2, 4.0, True), (0.25, 3, 5.0, True), (0.25, 4, 6.0, True)],
                 2: [(1.0, 0, 7.0, False)]},
             2: end(2), 3: end(3), 4: end(4)}
    return from_model(model, start=[0.5, 0.5, 0.0, 0.0, 0.0], action_labels=("x", "y", "z"))


def test_the_behaviour_policys_episodes_draw_each_row_as_b_and_the_model_say():
    """40,000 episodes: each first step's (S, A, R) frequency within 5 standard errors
    (at most 0.0024) of 1/2 b(A|S) p(R|S, A); rho and G_0 recomputed from the steps."""
    from rl_core.modelfree.importance import Sampling, ratios

    mdp = two_starts()
    b = np.array([[0.3, 0.7, 0.0], [0.0, 0.25, 0.75]] + [[1 / 3] * 3] * 3)
    pi = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]] + [[1 / 3] * 3] * 3)
    ratio = ratios(pi, b)
    assert ratio[:2].tolist() == [[1 / 0.3, 0.0, 0.0], [0.0, 0.0, 1 / 0.75]]
    n = 40_000
    rho, g0, kept = Sampling(mdp, b, ratio, 0.5).run(n, np.random.default_rng(3), 10, 1)
    ep, s, a, r = kept[0]
    assert ep.tolist() == list(range(n))
    want = {(0, 0, 1.0): 0.06, (0, 0, 2.0): 0.09, (0, 1, 3.0): 0.35, (1, 1, 4.0): 0.0625,
            (1, 1, 5.0): 0.03125, (1, 1, 6.0): 0.03125, (1, 2, 7.0): 0.375}
    seen = collections.Counter(zip(s.tolist(), a.tolist(), r.tolist(), strict=True))
    assert set(seen) == set(want)
    for key, p in want.items():
        assert abs(seen[key] / n - p) < 0.012, key
    # each episode's rho_{0:T-1} and G_0 = sum_t 0.5^t R_{t+1}, from its own steps
    my_rho, my_g = np.ones(n), np.zeros(n)
    for t, (ep_t, s_t, a_t, r_t) in enumerate(kept):
        my_rho[ep_t] *= ratio[s_t, a_t]
        my_g[ep_t] += 0.5 ** t * r_t
    assert np.allclose(rho, my_rho, rtol=1e-12, atol=0) and np.allclose(g0, my_g, atol=1e-12)
    assert len(kept) == 2  # 1 -z-> 0 goes on for one more step
    assert sorted(kept[1][0].tolist()) == np.flatnonzero((s == 1) & (a == 2)).tolist()
    _, _, every_third = Sampling(mdp, b, ratio, 0.5).run(30, np.random.default_rng(3), 10, 3)
    assert every_third[0][0].tolist() == list(range(10))  # episodes 0, 3, ..., 27 as 0..9


def test_only_the_last_off_policy_snapshot_ends_the_run():
    from rl_core.envs.one_state import one_state

    alg = ALGORITHMS["mc_off_policy_prediction"]
    snaps = list(alg.run(one_state(), options(alg.params, runs=1, sampling="weighted",
                                              policy="left", episodes=4), 0))
    assert [s.status for s in snaps] == [None, None, None, "budget_exhausted"]
    assert [s.step for s in snaps] == [None] * 4


def test_a_replayed_episode_marks_its_first_action_in_a_watched_state():
    """Monte Carlo prediction replays the sampler's episodes: the % left curve of Example 6.7
    is 1 exactly when the episode's first action in A was left."""
    from rl_core.envs.maximization_bias import maximization_bias

    mdp = maximization_bias()
    (name, (watched, wanted)), = mdp.indicators.items()
    alg = ALGORITHMS["mc_prediction"]
    snaps = list(alg.run(mdp, options(alg.params, runs=1, episodes=30, granularity="step"),
                         4))
    first, marks = {}, []
    for snap in snaps:
        if snap.kind == "step" and "g" not in snap.terms:  # the episode's own steps
            if snap.terms["s"] == watched:
                first.setdefault(snap.iteration, snap.terms["a"])
        elif snap.kind == "episode":
            marks.append((snap.metrics[name], float(first.get(snap.iteration) == wanted)))
    assert len(marks) == 30 and {m for m, _ in marks} == {0.0, 1.0}
    assert all(m == want for m, want in marks)


def test_one_run_without_a_window_keeps_its_blocks_only_when_asked():
    import functools

    from rl_core.algorithms.mc_prediction import mc_prediction
    from rl_core.envs.randomwalk import random_walk
    from rl_core.modelfree.runs import repeated

    mdp = random_walk()
    p = options(ALGORITHMS["mc_prediction"].params, runs=1, episodes=40)
    run = functools.partial(mc_prediction, mdp, p, blocks=True)
    assert {s.span for s in repeated(run, 1, 0)} == {1}  # taken apart
    kept = list(repeated(run, 1, 0, blocks=True))
    assert max(s.span for s in kept) > 1 and sum(s.span for s in kept) == 40


def test_one_run_with_a_window_has_its_per_run_means_and_no_standard_errors():
    from rl_core.algorithms.sarsa import sarsa
    from rl_core.modelfree.runs import repeated

    p = options(ALGORITHMS["sarsa"].params, runs=1, episodes=4, granularity="step")
    snaps = list(repeated(lambda gen: sarsa(chain(), p, gen), 1, 0, (2, 4)))
    episodes = [s for s in snaps if s.kind == "episode"]
    assert [s.iteration for s in episodes] == [1, 2, 3, 4] and len(snaps) > 4
    assert all(not any(k.endswith("_se") for k in s.metrics) for s in episodes)
    returns = [s.metrics["episode_return"] for s in episodes]
    assert episodes[-1].results["per_run"]["episode_return"] == [
        pytest.approx(np.mean(returns[1:]))]


def test_rms_error_of_a_world_with_no_live_state_is_zero():
    from rl_core.modelfree.runs import rms_error

    assert rms_error([0.0], np.zeros(1), np.array([], dtype=np.int64)) == {"rms_error": 0.0}


def test_rms_error_is_not_fooled_by_a_new_array_at_an_old_address():
    """The cache is keyed by the arrays' ids; a freed array's id is often given to the next
    one, with other values."""
    from rl_core.modelfree.runs import rms_error

    live = np.array([0, 1])
    for i in range(50):
        exact = np.full(2, float(i))  # often at the address the last one freed
        assert rms_error([0.0, 0.0], exact, live)["rms_error"] == pytest.approx(float(i))
        other = np.array([1]) if i % 2 else np.array([0])
        assert rms_error([0.0, 3.0], exact, other)["rms_error"] == pytest.approx(
            abs(float(i) - (3.0 if i % 2 else 0.0)))


def test_repeat_keeps_one_runs_blocks_when_asked_and_a_windows_means_in_lockstep():
    import functools

    from rl_core.algorithms.mc_prediction import mc_prediction
    from rl_core.envs.randomwalk import random_walk
    from rl_core.modelfree.runs import repeat

    p = options(ALGORITHMS["mc_prediction"].params, runs=1, episodes=40)
    run = repeat(functools.partial(mc_prediction, blocks=True), blocks=True)
    assert max(s.span for s in run(random_walk(), p, 0)) > 1
    box, update = box_and_update("sarsa")
    params = ALGORITHMS["sarsa"].params + ALGORITHMS["sarsa"].hidden
    q = options(params, runs=100, episodes=3, alpha_schedule="constant", per_run_window="2:3")
    last = list(repeat(box, lockstep=update)(chain(), q, 0))[-1]
    assert len(last.results["per_run"]["episode_return"]) == 100


def test_control_blocks_say_what_they_refuse():
    from rl_core.envs.maximization_bias import maximization_bias
    from rl_core.modelfree.control_blocks import episode_blocks, finished
    from rl_core.modelfree.learner import Learner

    agent = Learner(maximization_bias(), options(ALGORITHMS["mc_control_es"].params),
                    np.random.default_rng(0))
    with pytest.raises(ValueError, match="^episode_blocks takes no indicators; run the box$"):
        next(episode_blocks(agent, 3, lambda e: ([], True)))

    def watched():
        yield "a snapshot"
        return [], True

    with pytest.raises(ValueError, match="^an episode played in a block yielded a snapshot$"):
        finished(watched())


def test_the_explain_panel_at_episode_granularity_replays_the_same_run():
    """The run replayed step by step is the one shown (its seed), up to the shown episode's
    end, not beyond; a state never updated says so."""
    alg = ALGORITHMS["q_learning"]
    given = dict(epsilon=0.5, alpha=0.5, alpha_schedule="constant", episodes=6)
    p = options(alg.params + (alg.runs,), **given)
    steps = [s for s in alg.run(chain(), options(alg.params + (alg.runs,), **given,
                                                 granularity="step"), 3) if s.kind == "step"]
    for episode in (2, 3):
        want = [s for s in steps if s.iteration <= episode and s.terms["s"] == 0][-1]
        got = alg.explain(alg, chain(), p, 3, 0, episode)["update"]
        assert (got["episode"], got["step"], got["target"], got["old"]) == (
            want.iteration, want.step, want.terms["target"], want.terms["old"])
    out = alg.explain(alg, chain(), p, 3, 2, 2)  # the terminal state: never updated
    assert out["message"] == "No update of this state has happened yet in this run."


def test_a_behaviour_that_skips_actions_is_sampled_from_its_own_positive_entries():
    """b = (1/2, 0, 0, 1/2, 0) over five actions: only actions 0 and 3, half each
    (4,000 episodes of one step: SE 0.008)."""
    from rl_core.modelfree.importance import Sampling, ratios

    end = {a: [(1.0, 1, 0.0, True)] for a in range(5)}
    mdp = from_model({0: {a: [(1.0, 1, float(a), True)] for a in range(5)}, 1: end},
                     start=[1.0, 0.0], action_labels=tuple("abcde"))
    b = np.array([[0.5, 0.0, 0.0, 0.5, 0.0], [0.2] * 5])
    _, _, kept = Sampling(mdp, b, ratios(b, b), 1.0).run(4000, np.random.default_rng(1), 3, 1)
    actions = np.bincount(kept[0][2], minlength=5) / 4000
    assert actions[[1, 2, 4]].tolist() == [0.0, 0.0, 0.0] and abs(actions[0] - 0.5) < 0.04
