"""Model-free learning against the book's findings (Figures 6.2, 6.3, 6.4) and exact values."""

import numpy as np
import pytest

import rl_core
from rl_core import modelfree as mf
from rl_core.algorithms.double_q_learning import double_q_learning
from rl_core.algorithms.expected_sarsa import expected_sarsa
from rl_core.algorithms.mc_control import mc_control
from rl_core.algorithms.mc_control_es import mc_control_es
from rl_core.algorithms.mc_prediction import mc_prediction
from rl_core.algorithms.policy_evaluation import policy_evaluation
from rl_core.algorithms.q_learning import q_learning
from rl_core.algorithms.sarsa import sarsa
from rl_core.algorithms.td0 import td0
from rl_core.algorithms.value_iteration import value_iteration
from rl_core.core.protocol import algorithms, options
from rl_core.dp import PARAMS as DP_PARAMS
from rl_core.dp import TIES
from rl_core.envs.frozenlake import frozenlake
from rl_core.envs.randomwalk import random_walk
from rl_core.modelfree import repeated

ALGORITHMS = algorithms()
CONTROL = [sarsa, q_learning, expected_sarsa, double_q_learning, mc_control, mc_control_es]


def params(alg, **given):
    """The options of a registered model-free algorithm (by function), over its defaults."""
    return options(ALGORITHMS[alg.__name__].params, **given)


def greedy_path_length(mdp, q, limit=200):
    """Steps the deterministic greedy policy takes from the start to a terminal state."""
    s = int(np.flatnonzero(mdp.start)[0])
    for n in range(1, limit + 1):
        a = int(np.argmax(q[s]))
        if mdp.terminated[s, a, 0]:
            return n
        s = int(mdp.next_state[s, a, 0])
    return None


def episodes(alg, mdp, p, seed):
    return [s for s in alg(mdp, p, np.random.default_rng(seed)) if s.kind == "episode"]


def test_windy_sarsa_episodes_by_step_8000_like_figure_6_3():
    mdp = rl_core.make_gridworld("windy")
    p = params(sarsa, alpha=0.5, epsilon=0.1, episodes=400)
    # An episode snapshot's ``step`` is the time steps of the run so far (Figure 6.3's x).
    done = [sum(e.step <= 8000 for e in episodes(sarsa, mdp, p, seed)) for seed in range(10)]
    # Figure 6.3 (one run) reaches about 170 episodes at step 8000. Single runs here spread with
    # a standard deviation of about 12 episodes, so the mean of 10 runs must lie within two
    # single-run deviations of the book's reading: 170 +- 25.
    assert 145 <= np.mean(done) <= 195, done


def test_episode_step_counts_the_runs_time_steps():
    mdp = rl_core.make_gridworld("windy")
    eps = episodes(sarsa, mdp, params(sarsa, alpha=0.5, episodes=20), 0)
    lengths = [e.metrics["episode_length"] for e in eps]
    assert [e.step for e in eps] == np.cumsum(lengths).tolist()
    assert [e.iteration for e in eps] == list(range(1, 21))


def test_windy_q_learning_greedy_path_is_optimal():
    mdp = rl_core.make_gridworld("windy")
    p = params(q_learning, alpha=0.5, epsilon=0.1, episodes=300)
    for seed in range(3):
        assert greedy_path_length(mdp, episodes(q_learning, mdp, p, seed)[-1].q) == 15


def test_cliff_sarsa_safer_online_than_q_learning_figure_6_4():
    mdp = rl_core.make_gridworld("cliff")

    def late_returns(alg):
        p = params(alg, alpha=0.5, epsilon=0.1, episodes=300)
        snaps = [s for s in repeated(lambda rng: alg(mdp, p, rng), 20, 0) if s.kind == "episode"]
        return np.array([s.metrics["episode_return"] for s in snaps[-100:]]), snaps

    sarsa_r, _ = late_returns(sarsa)
    q_r, q_snaps = late_returns(q_learning)
    # The book: Sarsa about -25, Q-learning about -50 per episode late in training. Each value
    # here is a mean over 20 runs; the gap must exceed ten times its standard error.
    gap, se = sarsa_r.mean() - q_r.mean(), np.hypot(sarsa_r.std() / 10, q_r.std() / 10)
    assert gap > 10 and gap > 10 * se, (sarsa_r.mean(), q_r.mean())
    assert "episode_return_se" in q_snaps[-1].metrics and "runs" not in q_snaps[-1].metrics
    assert q_snaps[-1].status == "budget_exhausted"
    # Q-learning's greedy path runs along the edge of the cliff: up, 11 right, down.
    assert greedy_path_length(mdp, q_snaps[-1].q) == 13


def test_repeated_averages_runs_seeded_seed_plus_i():
    mdp = rl_core.make_gridworld("cliff")
    p = params(q_learning, alpha=0.5, episodes=10)
    runs, seed = 4, 3
    averaged = [s for s in repeated(lambda rng: q_learning(mdp, p, rng), runs, seed)
                if s.kind == "episode"]
    alone = [episodes(q_learning, mdp, p, seed + i) for i in range(runs)]
    assert len(averaged) == 10
    for n, snap in enumerate(averaged):
        for key in ("episode_return", "episode_length"):
            x = np.array([run[n].metrics[key] for run in alone])
            assert snap.metrics[key] == pytest.approx(x.mean())
            assert snap.metrics[f"{key}_se"] == pytest.approx(x.std(ddof=1) / np.sqrt(runs))
        # Run 0's own tables and notes: only the metrics are averaged.
        assert np.array_equal(snap.q, alone[0][n].q) and snap.note == alone[0][n].note
    # The registry's run does the same for p.runs.
    reg = ALGORITHMS["q_learning"]
    p_runs = options(reg.params + (reg.runs,), alpha=0.5, episodes=10, runs=runs)
    assert [dict(s.metrics) for s in reg.run(mdp, p_runs, seed) if s.kind == "episode"] == [
        dict(s.metrics) for s in averaged]
    single = [s for s in repeated(lambda rng: q_learning(mdp, p, rng), 1, seed)]
    assert not any(k.endswith("_se") for k in single[-1].metrics)


def test_td_beats_mc_on_the_random_walk_figure_6_2():
    mdp = random_walk(5)
    p_td = params(td0, alpha=0.1, q0=0.5, episodes=100)
    p_mc = params(mc_prediction, alpha=0.02, alpha_schedule="constant", q0=0.5, episodes=100)

    def rms_curve(alg, p):
        snaps = [s for s in repeated(lambda rng: alg(mdp, p, rng), 100, 0) if s.kind == "episode"]
        return np.array([s.metrics["rms_error"] for s in snaps]), snaps[-1]

    td_rms, td_last = rms_curve(td0, p_td)
    mc_rms, mc_last = rms_curve(mc_prediction, p_mc)
    assert td_rms[0] > td_rms[-1] and mc_rms[0] > mc_rms[-1]  # both approach v_pi
    assert td_rms[-1] < 0.1 and mc_rms[-1] < 0.12  # Figure 6.2 (right) at episode 100
    assert td_rms.mean() < mc_rms.mean()
    assert td_last.v[0] == td_last.v[-1] == 0.0  # terminals stay at 0 whatever q0 is
    assert mc_last.v[0] == mc_last.v[-1] == 0.0


@pytest.mark.parametrize("alg", [td0, mc_prediction])
def test_prediction_rms_error_is_against_the_true_values_i_over_n_plus_1(alg):
    mdp = random_walk(5)
    v_true = np.arange(1, 6) / 6  # Example 6.2: 1/6, ..., 5/6
    p = params(alg, alpha=0.1, alpha_schedule="constant", q0=0.5, episodes=20)
    eps = episodes(alg, mdp, p, 0)
    for e in eps:
        rms = np.sqrt(np.mean((e.v[1:6] - v_true) ** 2))
        assert e.metrics["rms_error"] == pytest.approx(rms, abs=1e-12)
        assert np.array_equal(e.pi, np.ones((7, 1)))  # the policy evaluated (one action)
    assert eps[-1].status == "budget_exhausted"
    assert eps[-1].results["outcome"] == "finished: 20 episodes"


def test_frozenlake_q_learning_reaches_goal_about_as_often_as_optimal():
    mdp = frozenlake("4x4")
    gamma = 0.99
    exact = options(DP_PARAMS + (TIES,), gamma=1.0, theta=1e-12, max_sweeps=100_000)

    def success(pi):  # P(reach the goal) of pi, exactly from the model (reward 1 at the goal)
        snap = list(policy_evaluation(mdp, exact, pi=pi))[-1]
        assert snap.status == "converged"
        return snap.v[0]

    vi = options(DP_PARAMS + (TIES,), gamma=gamma, theta=1e-12, max_sweeps=100_000)
    optimal = list(value_iteration(mdp, vi, np.random.default_rng(0)))[-1].pi
    best = success(optimal)
    assert best == pytest.approx(0.8235, abs=1e-3)  # the optimum of FrozenLake 4x4
    learned_success = []
    for seed in range(5):
        q = episodes(q_learning, mdp, params(q_learning, gamma=gamma, episodes=5000), seed)[-1].q
        learned = np.zeros_like(q)
        learned[np.arange(16), q.argmax(axis=1)] = 1.0
        learned_success.append(success(learned))
    # 5000 episodes at alpha = 0.1 leave Q noisy by a few hundredths, so states whose best
    # actions differ by less than that may pick the second best: single runs give 0.71-0.82
    # (an outlier near 0.5 is possible) against 0.82 for the optimum. The mean of five runs
    # must lie within 0.05 of the optimal policy's probability, and no run above it.
    assert best - 0.05 <= np.mean(learned_success), learned_success
    assert max(learned_success) <= best + 1e-9, learned_success


@pytest.mark.parametrize("alg", CONTROL + [td0, mc_prediction])
def test_same_seed_same_stream_other_seed_other_stream(alg):
    mdp = rl_core.make_gridworld("cliff")
    p = params(alg, episodes=5, granularity="step", max_steps=200)

    def stream(seed):
        return [(s.kind, s.note, None if s.v is None else s.v.tobytes(),
                 tuple(sorted((s.terms or {}).items())), tuple(sorted(s.q_rows.items())),
                 tuple(sorted(s.v_rows.items())))
                for s in alg(mdp, p, np.random.default_rng(seed))]

    assert stream(3) == stream(3)
    assert stream(3) != stream(4)


@pytest.mark.parametrize("alg", CONTROL)
def test_snapshots_show_transition_target_and_episode_summary(alg):
    mdp = rl_core.make_gridworld("sb-4x4")
    snaps = list(alg(mdp, params(alg, episodes=3, granularity="step", max_steps=50),
                     np.random.default_rng(0)))
    steps = [s for s in snaps if s.kind == "step"]
    updates = [s for s in steps if "target" in s.terms]
    assert updates and {"s", "a", "r", "target", "error", "old", "alpha"} <= set(updates[0].terms)
    # The run's first snapshot has the whole tables; later steps only the rows they changed.
    assert steps[0].q is not None and steps[0].q.shape == (16, 4)
    assert all(s.q is None and s.pi is None for s in steps[1:])
    for snap in updates:
        t = snap.terms
        assert snap.updated == (t["s"],)
        row = snap.q[t["s"]] if snap is steps[0] else snap.q_rows[t["s"]]
        assert len(row) == 4
        if alg is not double_q_learning:  # it shows (Q1 + Q2) / 2, not the estimate updated
            assert row[t["a"]] == pytest.approx(t["old"] + t["alpha"] * t["error"])
        assert t["error"] == pytest.approx(t["target"] - t["old"])
        if snap is not steps[0]:
            assert snap.v_rows[t["s"]] == max(row)
            if snap.pi_rows:  # TD steps give the greedy row (Monte Carlo's do not)
                assert sum(snap.pi_rows[t["s"]]) == pytest.approx(1.0)
    last = snaps[-1]
    assert last.kind == "episode" and last.status == "budget_exhausted"
    assert last.results["outcome"] == "finished: 3 episodes"
    assert {"episode_return", "episode_length"} <= set(last.metrics)
    assert last.q.shape == (16, 4) and np.allclose(last.pi.sum(axis=1), 1.0)
    assert all(s.status is None for s in snaps[:-1])


@pytest.mark.parametrize("alg", [q_learning, expected_sarsa])
def test_action_is_chosen_at_the_top_of_the_loop_from_the_updated_q(alg):
    # The book's order for Q-learning and Expected Sarsa: after Q(S, A) is updated and S <- S',
    # the next A is chosen from the updated Q. On the windy grid's walls S' = S often, so an
    # action chosen before the update would show up as a non-greedy choice below.
    mdp = rl_core.make_gridworld("windy")
    p = params(alg, epsilon=0.0, alpha=0.5, episodes=5, granularity="step", max_steps=300)
    q, prev, bumps = None, None, 0
    for snap in alg(mdp, p, np.random.default_rng(0)):
        if snap.kind != "step":
            prev = None  # a new episode starts from the start state
            continue
        t = snap.terms
        if prev is not None:
            assert t["s"] == prev["s_next"]
            assert q[t["s"], t["a"]] == q[t["s"]].max(), (snap.note, q[t["s"]])
            bumps += prev["s_next"] == prev["s"]
        if q is None:
            q = np.array(snap.q)
        for s, row in snap.q_rows.items():
            q[s] = row
        prev = t
    assert bumps > 0  # the check above met the case where the order matters


def test_sarsa_takes_the_action_it_bootstrapped_from():
    mdp = rl_core.make_gridworld("windy")
    p = params(sarsa, alpha=0.5, episodes=5, granularity="step", max_steps=300)
    prev = None
    for snap in sarsa(mdp, p, np.random.default_rng(0)):
        if snap.kind == "step" and prev is not None:
            assert (snap.terms["s"], snap.terms["a"]) == (prev["s_next"], prev["a_next"])
        prev = snap.terms if snap.kind == "step" else None


@pytest.mark.parametrize("alg", CONTROL)
def test_episode_arrays_read_late_are_those_of_their_episode(alg):
    # Episode snapshots build Q, pi and V only when read; read after the run has gone on,
    # they must still be the episode's own (a copy taken then), read-only and stable.
    mdp = rl_core.make_gridworld("cliff")
    p = params(alg, alpha=0.5, episodes=30)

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
    p = params(q_learning, episodes=1, max_steps=1, q0=10.0, gamma=0.5, alpha=1.0, epsilon=0.0,
               granularity="step")
    step, episode = list(q_learning(mdp, p, np.random.default_rng(0)))
    assert not step.terms["terminated"]
    assert step.terms["target"] == pytest.approx(-1.0 + 0.5 * 10.0)
    assert episode.metrics["episode_length"] == 1 and "cut" in episode.note


def test_terminal_transition_does_not_bootstrap():
    mdp = rl_core.make_gridworld(map="SG", step_reward=-1.0)
    p = params(q_learning, episodes=1, q0=10.0, alpha=1.0, epsilon=0.0, granularity="step")
    steps = [s for s in q_learning(mdp, p, np.random.default_rng(0)) if s.kind == "step"]
    final = steps[-1].terms
    assert final["terminated"] and final["target"] == -1.0 and final["bootstrap"] == 0.0


def test_epsilon_schedules_decay_to_the_floor():
    lin = params(sarsa, epsilon=0.5, epsilon_schedule="linear", epsilon_min=0.05,
                 epsilon_decay=0.5, episodes=100)
    assert mf.epsilon_at(lin, 1) == 0.5 and mf.epsilon_at(lin, 51) == pytest.approx(0.05)
    assert mf.epsilon_at(lin, 26) == pytest.approx(0.5 - 0.45 * 25 / 50)
    exp = params(sarsa, epsilon=0.5, epsilon_schedule="exponential", epsilon_min=0.05,
                 epsilon_decay=1.0)
    assert mf.epsilon_at(exp, 2) == pytest.approx(0.5 * 0.99)
    assert mf.epsilon_at(exp, 10_000) == 0.05
    # a linear decay over one episode (decay x episodes = 1) is at the floor from episode 2;
    # a floor above the start holds from episode 1 and stays there after the decay's end
    short = params(sarsa, epsilon=0.5, epsilon_schedule="linear", epsilon_min=0.05,
                   epsilon_decay=0.01, episodes=100)
    assert mf.epsilon_at(short, 1) == 0.5 and mf.epsilon_at(short, 2) == 0.05
    up = params(sarsa, epsilon=0.1, epsilon_schedule="linear", epsilon_min=0.3,
                epsilon_decay=0.5, episodes=10)
    assert [mf.epsilon_at(up, e) for e in (1, 6, 10)] == [0.3, 0.3, 0.3]
    # The episodes report the epsilon they used.
    eps = episodes(sarsa, rl_core.make_gridworld("sb-4x4"),
                   params(sarsa, epsilon=0.5, epsilon_schedule="linear", epsilon_min=0.05,
                          epsilon_decay=0.5, episodes=10, max_steps=20), 0)
    assert [e.metrics["epsilon"] for e in eps] == [mf.epsilon_at(
        params(sarsa, epsilon=0.5, epsilon_schedule="linear", epsilon_min=0.05,
               epsilon_decay=0.5, episodes=10), n) for n in range(1, 11)]


def looping_frozenlake(preset):
    """Non-slippery FrozenLake whose ice pays 0.1 a step: the greedy policy learns to stay on
    the ice forever, so only the step limit ends its episodes."""
    return frozenlake(preset, slippery=False, reward_schedule=(1, -1, 0.1))


@pytest.mark.parametrize("alg", [sarsa, q_learning])
@pytest.mark.parametrize("preset, limit", [("4x4", 100), ("8x8", 200)])
def test_frozenlake_default_step_limit_is_gymnasiums(alg, preset, limit):
    mdp = looping_frozenlake(preset)
    assert mdp.time_limit == limit
    p = params(alg, episodes=30, epsilon=0.0, alpha=0.5)
    lengths = [e.metrics["episode_length"] for e in episodes(alg, mdp, p, 0)]
    assert max(lengths) == limit and lengths[-20:] == [limit] * 20, lengths
    cut = episodes(alg, mdp, p, 0)[-1]
    assert f"cut at {limit} steps" in cut.note
    # max_steps overrides the environment's own limit, below or above it.
    for max_steps in (37, limit + 50):
        p = params(alg, episodes=30, epsilon=0.0, alpha=0.5, max_steps=max_steps)
        lengths = [e.metrics["episode_length"] for e in episodes(alg, mdp, p, 0)]
        assert max(lengths) == max_steps and lengths[-20:] == [max_steps] * 20, lengths


def test_frozenlake_random_episodes_stay_within_the_limit():
    mdp = frozenlake("4x4")
    snaps = episodes(sarsa, mdp, params(sarsa, episodes=50, epsilon=1.0), 0)
    assert max(s.metrics["episode_length"] for s in snaps) <= 100


def test_without_an_environment_limit_episodes_are_cut_at_10000():
    mdp = rl_core.make_gridworld(map="S.", step_reward=-1.0)  # no goal: nothing ends
    assert mdp.time_limit is None
    lengths = [e.metrics["episode_length"]
               for e in episodes(q_learning, mdp, params(q_learning, episodes=2), 0)]
    assert lengths == [mf.DEFAULT_MAX_STEPS] * 2 == [10_000] * 2


@pytest.mark.parametrize("given", [
    {}, {"first_visit": False}, {"alpha_schedule": "constant", "alpha": 0.05},
    {"gamma": 0.9, "first_visit": False}])
def test_mc_prediction_by_blocks_learns_what_step_by_step_learns(given):
    """Shown per episode, MC prediction learns a block of episodes at a time; shown per step,
    one update at a time. The episodes and V must be the same bit for bit, the RMS error
    (kept up to date per update in blocks, summed whole per episode step by step) within
    round-off. The 4x4 gridworld revisits states, so every-visit differs from first-visit."""
    mdp = rl_core.make_gridworld("sb-4x4")

    def ends(granularity):
        p = params(mc_prediction, episodes=300, granularity=granularity, **given)
        return [s for s in mc_prediction(mdp, p, np.random.default_rng(11))
                if s.kind == "episode"]

    blocks, steps = ends("episode"), ends("step")
    assert len(blocks) == len(steps) == 300
    for a, b in zip(blocks, steps, strict=True):
        assert np.array_equal(a.v, b.v) and a.step == b.step and a.note == b.note
        assert a.metrics["episode_return"] == b.metrics["episode_return"]
        assert a.metrics["episode_length"] == b.metrics["episode_length"]
        assert a.metrics["rms_error"] == pytest.approx(b.metrics["rms_error"], abs=1e-12)
    assert blocks[-1].status == steps[-1].status == "budget_exhausted"
    every = params(mc_prediction, episodes=300, first_visit=not given.get("first_visit", True))
    other = list(mc_prediction(mdp, every, np.random.default_rng(11)))[-1]
    assert not np.array_equal(other.v, blocks[-1].v)  # the option changes what is learned
