"""Bandits against chapter 2's findings; tolerances come from standard errors over runs."""

import numpy as np
import pytest

from rl_core.bandits import AgentParams, BanditParams, _Agent, experiment


def curves(snaps, i, key):
    return np.array([s.agents[i][key] for s in snaps])


def test_incremental_update_equals_sample_average():
    agent = _Agent(AgentParams(epsilon=0.0), runs=3, k=4, rng=np.random.default_rng(0))
    rng = np.random.default_rng(1)
    rewards = {(run, arm): [] for run in range(3) for arm in range(4)}
    for _ in range(50):
        a = rng.integers(0, 4, 3)
        r = rng.normal(size=3)
        for run in range(3):
            rewards[run, a[run]].append(r[run])
        agent.learn(a, r)
    for (run, arm), rs in rewards.items():
        expected = np.mean(rs) if rs else 0.0
        assert agent.q[arm, run] == pytest.approx(expected, abs=1e-12)


@pytest.fixture(scope="module")
def figure_2_2():
    agents = [AgentParams(epsilon=0.0), AgentParams(epsilon=0.01), AgentParams(epsilon=0.1)]
    return list(experiment(BanditParams(runs=2000, steps=1000), agents, seed=0))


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
    assert figure_2_2[-1].status == "budget_exhausted" and len(figure_2_2) == 1000


def test_ucb_spikes_at_step_11():
    snaps = list(experiment(BanditParams(runs=2000, steps=20),
                            [AgentParams(method="ucb", c=2.0)], seed=0))
    r = curves(snaps, 0, "average_reward")
    se = curves(snaps, 0, "average_reward_se")
    # Steps 1-10 try each arm once; at step 11 every run picks its best-looking arm.
    assert r[10] > r[9] + 10 * se[10] and r[10] > r[11]
    assert snaps[9].agents[0]["N"] == [1.0] * 10


def test_optimistic_greedy_starts_worse_and_ends_better_figure_2_3():
    agents = [AgentParams(epsilon=0.0, q0=5.0, alpha=0.1), AgentParams(epsilon=0.1, alpha=0.1)]
    snaps = list(experiment(BanditParams(runs=2000, steps=1000), agents, seed=1))
    opt, real = curves(snaps, 0, "optimal_action"), curves(snaps, 1, "optimal_action")
    se = 0.5 / np.sqrt(2000) / np.sqrt(20)  # a fraction's largest standard error, 20-step mean
    assert opt[20:40].mean() < real[20:40].mean() - 3 * se  # exploring by disappointment
    assert opt[-100:].mean() > real[-100:].mean() + 3 * se


def test_gradient_bandit_baseline_matters_figure_2_5():
    agents = [AgentParams(method="gradient_bandit", alpha=0.1),
              AgentParams(method="gradient_bandit", alpha=0.1, baseline=False)]
    snaps = list(experiment(BanditParams(runs=1000, steps=500, mean=4.0), agents, seed=0))
    with_b, without = curves(snaps, 0, "optimal_action"), curves(snaps, 1, "optimal_action")
    assert with_b[-100:].mean() > without[-100:].mean() + 0.15
    pi = snaps[-1].agents[0]["pi"]
    assert len(pi) == 10 and abs(sum(pi) - 1) < 1e-9


def test_nonstationary_constant_alpha_beats_sample_averages_exercise_2_5():
    agents = [AgentParams(epsilon=0.1), AgentParams(epsilon=0.1, alpha=0.1)]
    snaps = list(experiment(BanditParams(testbed="nonstationary", runs=300, steps=10_000,
                                         every=50), agents, seed=0))
    avg, const = curves(snaps, 0, "average_reward")[-20:], curves(snaps, 1, "average_reward")[-20:]
    se = np.hypot(curves(snaps, 0, "average_reward_se")[-20:].mean(),
                  curves(snaps, 1, "average_reward_se")[-20:].mean()) / np.sqrt(20)
    assert const.mean() > avg.mean() + 5 * se
    assert len(snaps) == 200


def test_thompson_on_bernoulli_and_rejected_elsewhere():
    snaps = list(experiment(BanditParams(testbed="bernoulli", runs=500, steps=300),
                            [AgentParams(method="thompson"), AgentParams(epsilon=0.1)], seed=0))
    assert curves(snaps, 0, "optimal_action")[-50:].mean() > 0.5
    assert "beyond the book" in snaps[0].agents[0]["label"]
    with pytest.raises(ValueError, match="bernoulli"):
        list(experiment(BanditParams(), [AgentParams(method="thompson")], seed=0))


def test_same_seed_same_problems_and_curves():
    agents = [AgentParams(epsilon=0.1), AgentParams(method="ucb")]
    a = list(experiment(BanditParams(runs=50, steps=30), agents, seed=7))
    b = list(experiment(BanditParams(runs=50, steps=30), agents, seed=7))
    c = list(experiment(BanditParams(runs=50, steps=30), agents, seed=8))
    assert [s.agents for s in a] == [s.agents for s in b]
    assert [s.agents for s in a] != [s.agents for s in c]
    # The problems depend on the seed only, not on which agents are in the experiment.
    alone = list(experiment(BanditParams(runs=50, steps=30), agents[1:], seed=7))
    assert np.array_equal(alone[0].q_star, a[0].q_star)
