"""Bandits against chapter 2's findings; tolerances come from standard errors over runs."""

from types import SimpleNamespace

import numpy as np
import pytest

from rl_core.algorithms.epsilon_greedy import EpsilonGreedy
from rl_core.algorithms.gradient_bandit import GradientBandit
from rl_core.algorithms.thompson import Thompson
from rl_core.algorithms.ucb import UCB
from rl_core.bandits import Testbed as Bandit  # not "Test...": pytest would collect it
from rl_core.bandits import experiment
from rl_core.core.protocol import ParamError, algorithms, options

ALGORITHMS = algorithms()
CLASSES = {"epsilon_greedy": EpsilonGreedy, "ucb": UCB, "gradient_bandit": GradientBandit,
           "thompson": Thompson}
LIMITS = SimpleNamespace(max_cells=10_000, max_episodes=10**9, max_runs_x_steps=10**9,
                         max_sweeps=100_000)


def agent(method="epsilon_greedy", **given):
    """A factory ``(runs, k, generator) -> ArmAgent`` of a registered method's class."""
    p = options(ALGORITHMS[method].params, **given)
    return lambda runs, k, gen: CLASSES[method](p, runs, k, gen)


def run(testbed, agents, runs, seed, arms_at=()):
    """The experiment's steps, each agent's dict without its (shared, mutable) agent object;
    with ``arms_at``, run 0's arms (N, Q, ...) at those steps, read while the run is there."""
    steps, arms = [], {}
    for step in experiment(testbed, agents, runs, seed):
        if step.t in arms_at:
            arms[step.t] = [a["agent"].arms() for a in step.agents]
        steps.append(SimpleNamespace(t=step.t, q_star=step.q_star, agents=tuple(
            {k: v for k, v in a.items() if k != "agent"} for a in step.agents)))
    return (steps, arms) if arms_at else steps


def curves(snaps, i, key):
    return np.array([s.agents[i][key] for s in snaps])


def test_incremental_update_equals_sample_average():
    greedy = agent(epsilon=0.0)(3, 4, np.random.default_rng(0))
    fixed = agent(epsilon=0.0, alpha=0.1)(3, 4, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    rewards = {(run, arm): [] for run in range(3) for arm in range(4)}
    for _ in range(50):
        a = rng.integers(0, 4, 3)
        r = rng.normal(size=3)
        for run in range(3):
            rewards[run, a[run]].append(r[run])
        greedy.learn(a, r)
        fixed.learn(a, r)
    for (run, arm), rs in rewards.items():
        expected = np.mean(rs) if rs else 0.0  # S&B eq. 2.3: the average of the rewards
        assert greedy.q[arm, run] == pytest.approx(expected, abs=1e-12)
        assert greedy.n[arm, run] == len(rs)
        weighted = 0.0  # S&B eq. 2.5: Q <- Q + alpha (R - Q), from Q1 = 0
        for x in rs:
            weighted += 0.1 * (x - weighted)
        assert fixed.q[arm, run] == pytest.approx(weighted, abs=1e-12)
    # Greedy acts on what it learned: every run's arm is its best estimate.
    assert np.array_equal(greedy.act(51), greedy.q.argmax(axis=0))
    assert greedy.arms() == {"Q": greedy.q[:, 0].tolist(), "N": greedy.n[:, 0].tolist()}


def test_greedy_breaks_ties_at_random():
    arms = agent(epsilon=0.0)(4000, 4, np.random.default_rng(0)).act(1)  # all Q1 equal
    counts = np.bincount(arms, minlength=4)
    expected = 1000
    chi2 = ((counts - expected) ** 2 / expected).sum()
    assert chi2 < 16.3, counts  # 3 degrees of freedom; P(chi2 > 16.3) = 0.001


@pytest.fixture(scope="module")
def figure_2_2():
    agents = [agent(epsilon=0.0), agent(epsilon=0.01), agent(epsilon=0.1)]
    return run(Bandit(steps=1000), agents, runs=2000, seed=0)


def test_figure_2_2_epsilon_beats_greedy(figure_2_2):
    greedy = curves(figure_2_2, 0, "average_reward")[-100:]
    eps = curves(figure_2_2, 2, "average_reward")[-100:]
    se = np.hypot(curves(figure_2_2, 0, "average_reward_se")[-100:].mean(),
                  curves(figure_2_2, 2, "average_reward_se")[-100:].mean()) / 10
    # Book: about 1.05 against 1.4; require the gap to be many standard errors wide.
    assert eps.mean() - greedy.mean() > max(0.2, 10 * se)


def test_figure_2_2_greedy_finds_the_best_arm_in_about_a_third_of_runs(figure_2_2):
    last = figure_2_2[-1].agents[0]
    # "about one-third of the tasks"; the fraction's standard error over 2000 runs is ~0.011,
    # and reading the book's figure adds a few points: 1/3 +- 0.08.
    assert abs(last["optimal_action"] - 1 / 3) < 0.08
    assert 0.005 < last["optimal_action_se"] < 0.02
    assert figure_2_2[-1].t == 1000 and len(figure_2_2) == 1000
    assert [a["label"] for a in figure_2_2[-1].agents] == ["greedy", "ε = 0.01", "ε = 0.1"]


def test_registered_run_ends_with_budget_exhausted_and_matches_the_experiment():
    alg = ALGORITHMS["epsilon_greedy"]
    p = options(alg.params + (alg.runs,), epsilon=0.1, runs=50)
    testbed = Bandit(steps=20)
    snaps = list(alg.run(testbed, p, 4))
    steps = run(testbed, [agent(epsilon=0.1)], runs=50, seed=4)
    assert len(snaps) == 20 and snaps[-1].status == "budget_exhausted"
    assert all(s.status is None for s in snaps[:-1])
    assert snaps[-1].results["outcome"] == "finished: 20 steps"
    for snap, step in zip(snaps, steps, strict=True):
        me = step.agents[0]
        assert snap.step == snap.iteration == step.t
        assert snap.metrics == {k: me[k] for k in ("average_reward", "average_reward_se",
                                                   "optimal_action", "optimal_action_se")}
        assert snap.arms["q_star"] == step.q_star.tolist() and snap.arms["action"] == me["action"]
    assert len(snaps[-1].arms["Q"]) == len(snaps[-1].arms["N"]) == 10


def test_ucb_spikes_at_step_11():
    snaps, arms = run(Bandit(steps=20), [agent("ucb", c=2.0)], runs=2000, seed=0,
                      arms_at=(10, 11))
    r = curves(snaps, 0, "average_reward")
    se = curves(snaps, 0, "average_reward_se")
    # Steps 1-10 try each arm once; at step 11 every run picks its best-looking arm.
    assert r[10] > r[9] + 10 * se[10] and r[10] > r[11]
    assert arms[10][0]["N"] == [1.0] * 10 and sum(arms[11][0]["N"]) == 11
    assert all(b is not None for b in arms[11][0]["bonus"])  # every arm tried: finite bonuses


def test_optimistic_greedy_starts_worse_and_ends_better_figure_2_3():
    agents = [agent(epsilon=0.0, q0=5.0, alpha=0.1), agent(epsilon=0.1, alpha=0.1)]
    snaps = run(Bandit(steps=1000), agents, runs=2000, seed=1)
    opt, real = curves(snaps, 0, "optimal_action"), curves(snaps, 1, "optimal_action")
    se = 0.5 / np.sqrt(2000) / np.sqrt(20)  # a fraction's largest standard error, 20-step mean
    assert opt[20:40].mean() < real[20:40].mean() - 3 * se  # exploring by disappointment
    assert opt[-100:].mean() > real[-100:].mean() + 3 * se


def test_gradient_bandit_baseline_matters_figure_2_5():
    agents = [agent("gradient_bandit", alpha=0.1),
              agent("gradient_bandit", alpha=0.1, baseline=False)]
    snaps, arms = run(Bandit(steps=500, mean=4.0), agents, runs=1000, seed=0, arms_at=(500,))
    with_b, without = curves(snaps, 0, "optimal_action"), curves(snaps, 1, "optimal_action")
    assert with_b[-100:].mean() > without[-100:].mean() + 0.15
    pi = arms[500][0]["pi"]
    assert len(pi) == 10 and abs(sum(pi) - 1) < 1e-9
    assert len(arms[500][0]["H"]) == 10


def test_nonstationary_constant_alpha_beats_sample_averages_exercise_2_5():
    agents = [agent(epsilon=0.1), agent(epsilon=0.1, alpha=0.1)]
    every = run(Bandit(kind="nonstationary", steps=10_000), agents, runs=300, seed=0)
    snaps = [s for s in every if s.t % 50 == 0]  # every 50th step, as a page thins it
    avg, const = curves(snaps, 0, "average_reward")[-20:], curves(snaps, 1, "average_reward")[-20:]
    se = np.hypot(curves(snaps, 0, "average_reward_se")[-20:].mean(),
                  curves(snaps, 1, "average_reward_se")[-20:].mean()) / np.sqrt(20)
    assert const.mean() > avg.mean() + 5 * se
    assert len(snaps) == 200
    # The true values walk: all equal at the start, apart by the end.
    assert np.ptp(every[0].q_star) == 0 and np.ptp(every[-1].q_star) > 0


def test_thompson_on_bernoulli_and_rejected_elsewhere():
    snaps = run(Bandit(kind="bernoulli", steps=300), [agent("thompson"), agent(epsilon=0.1)],
                runs=500, seed=0)
    assert curves(snaps, 0, "optimal_action")[-50:].mean() > 0.5
    assert "beyond the book" in snaps[0].agents[0]["label"]
    assert set(curves(snaps, 0, "reward")) <= {0.0, 1.0}  # Bernoulli rewards
    check = ALGORITHMS["thompson"].check
    check({"runs": 500}, Bandit(kind="bernoulli"), LIMITS)  # allowed
    for kind in ("gaussian", "nonstationary"):
        with pytest.raises(ParamError, match="bernoulli") as e:
            check({"runs": 500}, Bandit(kind=kind), LIMITS)
        assert e.value.param == "testbed"


def test_same_seed_same_problems_and_curves():
    agents = [agent(epsilon=0.1), agent("ucb")]
    a = run(Bandit(steps=30), agents, runs=50, seed=7)
    b = run(Bandit(steps=30), agents, runs=50, seed=7)
    c = run(Bandit(steps=30), agents, runs=50, seed=8)
    assert [s.agents for s in a] == [s.agents for s in b]
    assert [s.agents for s in a] != [s.agents for s in c]
    # The problems depend on the seed only, not on which agents are in the experiment.
    alone = run(Bandit(steps=30), agents[1:], runs=50, seed=7)
    assert np.array_equal(alone[0].q_star, a[0].q_star)


def test_ties_go_to_each_tied_arm_alike_wherever_they_are():
    """Kills: ties to the first (or last) best arm, a tied arm skipped, a lower arm taken.
    Q = (0, 1, 0, 1, 1) in every run: arms 1, 3 and 4 each a third of the time, 0 and 2 never;
    with Q = (2, 0, 2, 0, 0) arms 0 and 2 half each; with no tie, the best arm always."""
    runs = 30_000
    greedy = agent(epsilon=0.0)(runs, 5, np.random.default_rng(0))
    for q, share in (((0, 1, 0, 1, 1), (0, 1 / 3, 0, 1 / 3, 1 / 3)),
                     ((2, 0, 2, 0, 0), (0.5, 0, 0.5, 0, 0)),
                     ((0, 0, 0, 3, 1), (0, 0, 0, 1, 0))):
        greedy.q[:] = np.array(q, dtype=float)[:, None]
        counts = np.bincount(greedy.act(1), minlength=5) / runs
        for got, p in zip(counts, share, strict=True):
            assert abs(got - p) < 5 * np.sqrt(p * (1 - p) / runs) + 1e-12, counts
    # A mix of rows: each run's own ties only.
    greedy.q[:] = 0.0
    greedy.q[1, ::2] = 1.0  # even runs: arm 1 alone; odd runs: all five tie
    a = greedy.act(1)
    assert np.all(a[::2] == 1) and len(set(a[1::2].tolist())) == 5


@pytest.mark.parametrize("method, name, values, testbed", [
    ("epsilon_greedy", "epsilon", (0.0, 0.1, 0.5), Bandit(steps=60)),
    ("epsilon_greedy", "q0", (0.0, 5.0), Bandit(steps=60)),
    ("epsilon_greedy", "alpha", (0.1, 0.5), Bandit(kind="nonstationary", steps=60)),
    ("epsilon_greedy", "epsilon", (0.05, 0.3), Bandit(kind="bernoulli", k=4, steps=60)),
    ("ucb", "c", (0.0, 1.0, 4.0), Bandit(steps=60)),
    ("gradient_bandit", "alpha", (0.1, 4.0), Bandit(steps=60, mean=4.0)),
    ("ucb", "c", (0.5, 2.0), Bandit(k=3, steps=60, contexts=3)),
])
def test_a_study_side_by_side_is_exactly_each_value_alone(method, name, values, testbed):
    """Kills: values sharing one agent's draws wrongly (a copy's stream shifted by another's
    choices), problems or noise not repeated per copy, a parameter read as one number. Every
    value's per-run window means equal, bit for bit, those of its own run with the seed."""
    alg = ALGORITHMS[method]
    p = options(alg.params + (alg.runs,), runs=40)
    p.per_run_window = "5:50"
    p.per_value = (name, values)
    last = list(alg.run(testbed, p, 3))[-1]
    assert last.status == "budget_exhausted" and len(last.results["per_value"]) == len(values)
    for x, together in zip(values, last.results["per_value"], strict=True):
        alone = options(alg.params + (alg.runs,), runs=40, **{name: x})
        alone.per_run_window = "5:50"
        per_run = list(alg.run(testbed, alone, 3))[-1].results["per_run"]
        for key in ("average_reward", "optimal_action"):
            assert np.array_equal(together[key], per_run[key]), (x, key)
    # Not a test that cannot fail: the values do differ.
    first, second = last.results["per_value"][:2]
    assert not np.array_equal(first["average_reward"], second["average_reward"])


def test_a_large_study_goes_a_few_values_at_a_time_with_the_same_numbers(monkeypatch):
    """Kills: a group of values after the first on other problems, or its values misplaced.
    The first value goes alone (its point at once), the others together, or with room for
    two values of 40 runs x 10 arms at a time, as 1 + 2 + 2."""
    alg = ALGORITHMS["epsilon_greedy"]
    values = (0.0, 0.05, 0.1, 0.2, 0.4)

    def per_value():
        p = options(alg.params + (alg.runs,), runs=40)
        p.per_run_window, p.per_value = "1:", ("epsilon", values)
        snaps = list(alg.run(Bandit(steps=30), p, 9))
        # the first value's point is there after its own 30 steps, before the others run
        assert [len(s.results.get("per_value", ())) for s in snaps[28:31]] == [0, 1, 0]
        return len(snaps), snaps[-1].results["per_value"]

    n_all, together = per_value()
    from rl_core import bandits

    monkeypatch.setattr(bandits, "STUDY_BLOCK", 2 * 40 * 10)
    n_groups, grouped = per_value()
    assert (n_all, n_groups) == (60, 90) and len(grouped) == 5
    for a, b in zip(together, grouped, strict=True):
        assert np.array_equal(a["average_reward"], b["average_reward"])
        assert np.array_equal(a["optimal_action"], b["optimal_action"])


def test_thompson_refuses_a_testbed_without_bernoulli_rewards_and_a_budget_past_the_limit():
    """Kills: the check skipping the budget or naming another parameter or value."""
    check = ALGORITHMS["thompson"].check
    limits = SimpleNamespace(max_runs_x_steps=1000)
    check({"runs": 10}, Bandit(kind="bernoulli", steps=100), limits)  # within: no error
    with pytest.raises(ParamError) as e:
        check({"runs": 10}, Bandit(kind="gaussian", steps=10), limits)
    assert (e.value.param, e.value.value) == ("testbed", "gaussian")
    assert str(e.value) == "thompson needs testbed=bernoulli (Beta posteriors)"
    with pytest.raises(ParamError) as e:
        check({"runs": 11}, Bandit(kind="bernoulli", steps=100), limits)
    assert (e.value.param, e.value.value) == ("steps", 100)


def test_the_gradient_bandit_shows_run_0s_counts_preferences_and_soft_max_policy():
    alg = ALGORITHMS["gradient_bandit"]
    last = list(alg.run(Bandit(k=4, steps=25), options(alg.params + (alg.runs,), runs=3),
                        1))[-1]
    arms = last.arms
    h = np.asarray(arms["H"])
    assert sum(arms["N"]) == 25 and len(arms["N"]) == 4 and np.ptp(h) > 0
    np.testing.assert_allclose(arms["pi"], np.exp(h) / np.exp(h).sum(), rtol=1e-12)
