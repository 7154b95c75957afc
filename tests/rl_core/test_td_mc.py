"""Model-free learning against the book's findings (Figures 6.2, 6.3, 6.4) and exact values."""

import numpy as np
import pytest

import rl_core
from rl_core.dp import DPParams, policy_evaluation, value_iteration
from rl_core.environments import frozenlake, random_walk, random_walk_true_values
from rl_core.experiment import repeated
from rl_core.mc import mc_control, mc_control_es, mc_prediction
from rl_core.modelfree import MCParams, ModelFreeParams
from rl_core.td import double_q_learning, expected_sarsa, q_learning, sarsa, td0

CONTROL = [sarsa, q_learning, expected_sarsa, double_q_learning, mc_control, mc_control_es]


def greedy_path_length(mdp, q, limit=200):
    """Steps the deterministic greedy policy takes from the start to a terminal state."""
    s = int(np.flatnonzero(mdp.start)[0])
    for n in range(1, limit + 1):
        a = int(np.argmax(q[s]))
        if mdp.terminated[s, a, 0]:
            return n
        s = int(mdp.next_state[s, a, 0])
    return None


def episodes(alg, mdp, params, seed, **kw):
    return [s for s in alg(mdp, params, np.random.default_rng(seed), **kw) if s.kind == "episode"]


def test_windy_sarsa_episodes_by_step_8000_like_figure_6_3():
    mdp = rl_core.make_gridworld("windy")
    p = ModelFreeParams(alpha=0.5, epsilon=0.1, episodes=400)
    done = [sum(e.metrics["total_steps"] <= 8000 for e in episodes(sarsa, mdp, p, seed))
            for seed in range(10)]
    # Figure 6.3 (one run) reaches about 170 episodes at step 8000. Single runs here spread with
    # a standard deviation of about 12 episodes, so the mean of 10 runs must lie within two
    # single-run deviations of the book's reading: 170 +- 25.
    assert 145 <= np.mean(done) <= 195, done


def test_windy_q_learning_greedy_path_is_optimal():
    mdp = rl_core.make_gridworld("windy")
    p = ModelFreeParams(alpha=0.5, epsilon=0.1, episodes=300)
    for seed in range(3):
        assert greedy_path_length(mdp, episodes(q_learning, mdp, p, seed)[-1].q) == 15


def test_cliff_sarsa_safer_online_than_q_learning_figure_6_4():
    mdp = rl_core.make_gridworld("cliff")
    p = ModelFreeParams(alpha=0.5, epsilon=0.1, episodes=300)

    def late_returns(alg):
        snaps = [s for s in repeated(lambda rng: alg(mdp, p, rng), 20, 0) if s.kind == "episode"]
        return np.array([s.metrics["episode_return"] for s in snaps[-100:]]), snaps

    sarsa_r, _ = late_returns(sarsa)
    q_r, q_snaps = late_returns(q_learning)
    # The book: Sarsa about -25, Q-learning about -50 per episode late in training. Each value
    # here is a mean over 20 runs; the gap must exceed ten times its standard error.
    gap, se = sarsa_r.mean() - q_r.mean(), np.hypot(sarsa_r.std() / 10, q_r.std() / 10)
    assert gap > 10 and gap > 10 * se, (sarsa_r.mean(), q_r.mean())
    assert q_snaps[-1].metrics["runs"] == 20 and "episode_return_se" in q_snaps[-1].metrics
    # Q-learning's greedy path runs along the edge of the cliff: up, 11 right, down.
    assert greedy_path_length(mdp, q_snaps[-1].q) == 13


def test_td_beats_mc_on_the_random_walk_figure_6_2():
    mdp, v_true = random_walk(5), random_walk_true_values(5)
    p_td = ModelFreeParams(alpha=0.1, q0=0.5, episodes=100)
    p_mc = MCParams(alpha=0.02, alpha_schedule="constant", q0=0.5, episodes=100)

    def rms_curve(alg, p):
        snaps = [s for s in repeated(lambda rng: alg(mdp, p, rng, v_true=v_true), 100, 0)
                 if s.kind == "episode"]
        return np.array([s.metrics["rms_error"] for s in snaps]), snaps[-1]

    td_rms, td_last = rms_curve(td0, p_td)
    mc_rms, mc_last = rms_curve(mc_prediction, p_mc)
    assert td_rms[0] > td_rms[-1] and mc_rms[0] > mc_rms[-1]  # both approach v_pi
    assert td_rms[-1] < 0.1 and mc_rms[-1] < 0.12  # Figure 6.2 (right) at episode 100
    assert td_rms.mean() < mc_rms.mean()
    assert td_last.v[0] == td_last.v[-1] == 0.0  # terminals stay at 0 whatever q0 is


def test_frozenlake_q_learning_reaches_goal_about_as_often_as_optimal():
    mdp = frozenlake("4x4")
    gamma = 0.99

    def success(pi):  # P(reach the goal) of pi, exactly from the model (reward 1 at the goal)
        snap = list(policy_evaluation(mdp, DPParams(gamma=1.0, theta=1e-12, max_sweeps=100_000),
                                      np.random.default_rng(0), pi=pi))[-1]
        assert snap.status == "converged"
        return snap.v[0]

    optimal = list(value_iteration(mdp, DPParams(gamma=gamma, theta=1e-12, max_sweeps=100_000),
                                   np.random.default_rng(0)))[-1].pi
    q = episodes(q_learning, mdp, ModelFreeParams(gamma=gamma, episodes=5000), 0)[-1].q
    learned = np.zeros_like(q)
    learned[np.arange(16), q.argmax(axis=1)] = 1.0
    # 5000 episodes at alpha = 0.1 leave Q noisy by a few hundredths, so states whose best
    # actions differ by less than that may pick the second best; seeds 0-4 give 0.78-0.82
    # against 0.82 for the optimum. Allow 0.05 below the optimal policy's probability.
    assert success(optimal) - 0.05 <= success(learned) <= success(optimal) + 1e-9


@pytest.mark.parametrize("alg", CONTROL + [td0, mc_prediction])
def test_same_seed_same_stream_other_seed_other_stream(alg):
    mdp = rl_core.make_gridworld("cliff")
    p = MCParams(episodes=5, granularity="step", max_steps=200)

    def stream(seed):
        return [(s.kind, s.note, None if s.v is None else s.v.tobytes())
                for s in alg(mdp, p, np.random.default_rng(seed))]

    assert stream(3) == stream(3)
    assert stream(3) != stream(4)


@pytest.mark.parametrize("alg", CONTROL)
def test_snapshots_show_transition_target_and_episode_summary(alg):
    mdp = rl_core.make_gridworld("sb-4x4")
    snaps = list(alg(mdp, MCParams(episodes=3, granularity="step", max_steps=50),
                     np.random.default_rng(0)))
    steps = [s for s in snaps if s.kind == "step" and "target" in s.transition]
    assert steps and {"s", "a", "r", "target", "error", "row"} <= set(steps[0].transition)
    last = snaps[-1]
    assert last.kind == "episode" and last.status == "budget_exhausted"
    assert {"episode_return", "episode_length"} <= set(last.metrics)
    assert last.q.shape == (16, 4) and np.allclose(last.pi.sum(axis=1), 1.0)


@pytest.mark.parametrize("alg", CONTROL)
def test_episode_arrays_read_late_are_those_of_their_episode(alg):
    # Episode snapshots build Q, pi and V only when read; read after the run has gone on,
    # they must still be the episode's own (a copy taken then), read-only and stable.
    mdp = rl_core.make_gridworld("cliff")
    p = ModelFreeParams(alpha=0.5, episodes=30)

    def arrays(snap):
        return snap.q.copy(), snap.pi.copy(), snap.v.copy()

    at_once = [arrays(s) for s in alg(mdp, p, np.random.default_rng(1))]
    later = list(alg(mdp, p, np.random.default_rng(1)))
    assert len({a[0].tobytes() for a in at_once}) > 1  # Q does change between episodes
    for snap, (q, pi, v) in zip(later, at_once, strict=True):
        assert np.array_equal(snap.q, q) and np.array_equal(snap.pi, pi)
        assert np.array_equal(snap.v, v) and snap.v is snap.v
        with pytest.raises(ValueError):
            snap.q[0, 0] = 1.0
        with pytest.raises(AttributeError):
            snap.v = None


def test_a_time_limit_cut_is_truncation_and_bootstraps():
    # A corridor S . . G with optimistic Q: cut after one step, the update must still use
    # gamma * max Q(s') (it is not a terminal transition).
    mdp = rl_core.make_gridworld(map="S..G", step_reward=-1.0)
    p = ModelFreeParams(episodes=1, max_steps=1, q0=10.0, gamma=0.5, alpha=1.0, epsilon=0.0,
                        granularity="step")
    step, episode = list(q_learning(mdp, p, np.random.default_rng(0)))
    assert step.transition["target"] == pytest.approx(-1.0 + 0.5 * 10.0)
    assert episode.metrics["episode_length"] == 1 and "cut" in episode.note


def test_terminal_transition_does_not_bootstrap():
    mdp = rl_core.make_gridworld(map="SG", step_reward=-1.0)
    p = ModelFreeParams(episodes=1, q0=10.0, alpha=1.0, epsilon=0.0, granularity="step")
    steps = [s for s in q_learning(mdp, p, np.random.default_rng(0)) if s.kind == "step"]
    final = steps[-1].transition
    assert final["terminated"] and final["target"] == -1.0


def test_epsilon_schedules_decay_to_the_floor():
    lin = ModelFreeParams(epsilon=0.5, epsilon_schedule="linear", epsilon_min=0.05,
                          epsilon_decay=0.5, episodes=100)
    assert lin.epsilon_at(1) == 0.5 and lin.epsilon_at(51) == pytest.approx(0.05)
    exp = ModelFreeParams(epsilon=0.5, epsilon_schedule="exponential", epsilon_min=0.05,
                          epsilon_decay=1.0)
    assert exp.epsilon_at(2) == pytest.approx(0.5 * 0.99) and exp.epsilon_at(10_000) == 0.05


def test_frozenlake_default_step_limit_is_gymnasiums():
    mdp = frozenlake("4x4")
    snaps = episodes(sarsa, mdp, ModelFreeParams(episodes=50, epsilon=1.0), 0)
    assert max(s.metrics["episode_length"] for s in snaps) <= 100
