"""What makes each algorithm itself: every update is recomputed here from the book's equation.

Each model-free test watches a run step by step on a tiny MDP and keeps its own table, updated
from the transition the snapshot reports with the book's update (eq. 6.2, 6.7, 6.8, 6.9, 6.10,
the first-visit average of section 5.1); every value the run shows must be that number. Each DP
test replays the sweeps by hand (eq. 4.5 or 4.10, one array or two) and the improvements
(eq. 4.9). Each bandit test sets an agent's estimates by hand and checks its next choice or
update against eq. 2.3, 2.5, 2.10, 2.12 or the Beta posterior. So a defining line replaced by a
sibling's (a max for an expectation, one table for two, every-visit for first-visit, ...) fails
a named test; see each test's docstring.
"""

from itertools import islice

import numpy as np
import pytest

import rl_core
from rl_core.algorithms.double_q_learning import double_q_learning
from rl_core.algorithms.epsilon_greedy import EpsilonGreedy
from rl_core.algorithms.expected_sarsa import expected_sarsa
from rl_core.algorithms.gradient_bandit import GradientBandit
from rl_core.algorithms.mc_control import mc_control
from rl_core.algorithms.mc_control_es import mc_control_es
from rl_core.algorithms.mc_prediction import mc_prediction
from rl_core.algorithms.modified_policy_iteration import modified_policy_iteration
from rl_core.algorithms.policy_evaluation import policy_evaluation
from rl_core.algorithms.policy_iteration import policy_iteration
from rl_core.algorithms.q_learning import q_learning
from rl_core.algorithms.sarsa import sarsa
from rl_core.algorithms.td0 import td0
from rl_core.algorithms.thompson import Thompson
from rl_core.algorithms.ucb import UCB
from rl_core.algorithms.value_iteration import value_iteration
from rl_core.core.mdp import from_model, to_model
from rl_core.core.protocol import algorithms, options
from rl_core.envs.frozenlake import frozenlake

ALGORITHMS = algorithms()
GAMMA, ALPHA = 0.9, 0.5
TOL = 1e-12


def chain():
    """Two states and a terminal one. In 0, left bumps into a wall (S' = S, reward -1) and right
    moves to 1 (reward 0); in 1, left goes back to 0 (reward -2) and right ends the episode
    (reward +1). Deterministic, so every transition a run reports can be checked."""
    model = {0: {0: [(1.0, 0, -1.0, False)], 1: [(1.0, 1, 0.0, False)]},
             1: {0: [(1.0, 0, -2.0, False)], 1: [(1.0, 2, 1.0, True)]},
             2: {0: [(1.0, 2, 0.0, True)], 1: [(1.0, 2, 0.0, True)]}}
    return from_model(model, start=[1.0, 0.0, 0.0], action_labels=("left", "right"))


def params(alg, **given):
    return options(ALGORITHMS[alg.__name__].params, **given)


def watch(alg, mdp, seed, **given):
    """The run's snapshots, one per step (and per update for Monte Carlo)."""
    p = params(alg, granularity="step", gamma=GAMMA, **given)
    return list(alg(mdp, p, np.random.default_rng(seed)))


def row(snap, s, table="q"):
    """The row of ``s`` the snapshot shows: its partial rows, or its whole table (the run's
    first snapshot)."""
    rows = snap.q_rows if table == "q" else snap.v_rows
    if s in rows:
        return np.asarray(rows[s], dtype=float)
    return np.asarray((snap.q if table == "q" else snap.v)[s], dtype=float)


def check_transition(mdp, t):
    s, a = t["s"], t["a"]
    assert (t["s_next"], t["r"], t["terminated"]) == (
        mdp.next_state[s, a, 0], mdp.reward[s, a, 0], mdp.terminated[s, a, 0])


def best(x):
    """The actions tied for the best value of row ``x``."""
    x = np.asarray(x, dtype=float)
    return set(np.flatnonzero(x >= x.max() - 1e-12).tolist())


def check_episodes(snaps, n_episodes):
    """Each episode's snapshot: its number, its return (the sum of its rewards, gamma aside, as
    the curves show) and its length, whether it ended in a terminal state."""
    rewards, number = [], 0
    for snap in snaps:
        if snap.kind == "step" and "g" not in snap.terms and (
                "target" in snap.terms or "bootstrap" not in snap.terms):
            rewards.append(snap.terms["r"])
        elif snap.kind == "episode":
            number += 1
            assert snap.iteration == number
            assert snap.metrics["episode_return"] == pytest.approx(sum(rewards), abs=TOL)
            assert snap.metrics["episode_length"] == len(rewards)
            rewards = []
    assert number == n_episodes


# --- TD control: the bootstrap of each method ---------------------------------------------


def expectation(q_row, epsilon):
    """sum_a pi(a|S') Q(S', a) under epsilon-greedy (S&B eq. 6.9): the greedy share 1 - eps
    plus eps spread evenly over the actions."""
    return (1 - epsilon) * max(q_row) + epsilon * float(np.mean(q_row))


def replay_td_control(mdp, snaps, bootstrap, epsilon):
    """Keep Q by the book's update from each reported step; every shown row must equal it.
    ``bootstrap(q, step_terms, next_terms)`` is the method's value of S'. With epsilon = 0 each
    action must be greedy in the Q of the moment it was chosen. Returns the steps checked."""
    q = np.zeros((mdp.n_states, mdp.n_actions))
    steps = [s for s in snaps if s.kind == "step"]
    for i, snap in enumerate(steps):
        t = snap.terms
        s, a = t["s"], t["a"]
        check_transition(mdp, t)
        nxt = steps[i + 1].terms if i + 1 < len(steps) else None
        if epsilon == 0 and "a_next" not in t:
            assert a in best(q[s]), (i, q[s], a)  # chosen from Q with the last update in
        boot = 0.0 if t["terminated"] else bootstrap(q, t, nxt)
        target = t["r"] + GAMMA * boot
        assert t["bootstrap"] == pytest.approx(boot, abs=TOL)
        assert t["target"] == pytest.approx(target, abs=TOL)
        assert t["old"] == pytest.approx(q[s, a], abs=TOL)
        assert t["alpha"] == ALPHA
        assert t["error"] == pytest.approx(target - q[s, a], abs=TOL)
        q[s, a] += ALPHA * (target - q[s, a])
        assert row(snap, s) == pytest.approx(q[s], abs=TOL), i
    return steps


@pytest.mark.parametrize("epsilon", [0.0, 0.3])
def test_q_learning_bootstraps_from_the_max_eq_6_8(epsilon):
    """Kills: the max replaced by the expectation or by Q(S', A'); no bootstrap; the action
    chosen before the update (with epsilon = 0, a bump into the wall makes it differ)."""
    mdp = chain()
    snaps = watch(q_learning, mdp, 1, alpha=ALPHA, epsilon=epsilon, episodes=30, max_steps=30)
    steps = replay_td_control(mdp, snaps, lambda q, t, nxt: q[t["s_next"]].max(), epsilon)
    assert len(steps) > 60
    check_episodes(snaps, 30)


@pytest.mark.parametrize("epsilon", [0.0, 0.3])
def test_expected_sarsa_bootstraps_from_the_expectation_eq_6_9(epsilon):
    """Kills: the expectation replaced by a max (they differ once Q(S', .) differs and
    epsilon > 0), by a plain mean, or by Q(S', A')."""
    mdp = chain()
    snaps = watch(expected_sarsa, mdp, 2, alpha=ALPHA, epsilon=epsilon, episodes=30,
                  max_steps=30)
    gaps = []

    def bootstrap(q, t, nxt):
        gaps.append(q[t["s_next"]].max() - expectation(q[t["s_next"]], epsilon))
        return expectation(q[t["s_next"]], epsilon)

    replay_td_control(mdp, snaps, bootstrap, epsilon)
    if epsilon:
        assert max(gaps) > 0.1  # the case a max would get wrong did happen


@pytest.mark.parametrize("epsilon", [0.0, 0.3])
def test_sarsa_bootstraps_from_the_next_action_eq_6_7(epsilon):
    """Kills: Q(S', A') replaced by max_a Q(S', a); A' not being the action taken next; A'
    chosen after the update instead of before it (Sarsa's box)."""
    mdp = chain()
    snaps = watch(sarsa, mdp, 3, alpha=ALPHA, epsilon=epsilon, episodes=30, max_steps=30)
    q_before = {}

    def bootstrap(q, t, nxt):
        if epsilon == 0:  # A' is greedy in the Q before this step's update
            assert t["a_next"] in best(q[t["s_next"]])
        if nxt is not None and nxt["s"] == t["s_next"]:
            assert nxt["a"] == t["a_next"]  # the action Sarsa committed to is the one taken
        q_before[len(q_before)] = q[t["s_next"]].max() - q[t["s_next"], t["a_next"]]
        return q[t["s_next"], t["a_next"]]

    replay_td_control(mdp, snaps, bootstrap, epsilon)
    if epsilon:
        assert max(q_before.values()) > 0.1  # A' was not the greedy action at least once


def test_double_q_learning_keeps_two_tables_eq_6_10():
    """Kills: one table for two (the bootstrap from the same estimate that picks the action),
    always updating the same estimate, the shown Q not being (Q1 + Q2) / 2, and choosing
    actions greedy in one estimate only."""
    mdp = chain()
    for epsilon, seed in ((0.0, 4), (0.3, 5)):
        snaps = watch(double_q_learning, mdp, seed, alpha=ALPHA, epsilon=epsilon, episodes=60,
                      max_steps=30)
        q = {1: np.zeros((3, 2)), 2: np.zeros((3, 2))}
        mine_counts = {1: 0, 2: 0}
        differ = 0
        for snap in (s for s in snaps if s.kind == "step"):
            t = snap.terms
            s, a, s2 = t["s"], t["a"], t["s_next"]
            check_transition(mdp, t)
            if epsilon == 0:
                assert a in best(q[1][s] + q[2][s])  # greedy in Q1 + Q2
            mine = t["updated_estimate"]
            mine_counts[mine] += 1
            qa, qb = q[mine], q[3 - mine]
            if t["terminated"]:
                boot = 0.0
            else:
                # one estimate picks the action, the other evaluates it (ties: any of them)
                candidates = [qb[s2, b] for b in best(qa[s2])]
                assert min(abs(t["bootstrap"] - c) for c in candidates) <= TOL, (candidates, t)
                boot = t["bootstrap"]
                differ += abs(boot - qa[s2].max()) > 0.05
            target = t["r"] + GAMMA * boot
            assert t["target"] == pytest.approx(target, abs=TOL)
            assert t["old"] == pytest.approx(qa[s, a], abs=TOL)
            assert t["error"] == pytest.approx(target - qa[s, a], abs=TOL)
            qa[s, a] += ALPHA * (target - qa[s, a])
            assert row(snap, s) == pytest.approx((q[1][s] + q[2][s]) / 2, abs=TOL)
        n = sum(mine_counts.values())
        # Each estimate is updated with probability 1/2: within 5 standard errors.
        assert abs(mine_counts[1] / n - 0.5) < 5 * 0.5 / np.sqrt(n), mine_counts
        assert differ > 0  # one table would have bootstrapped from its own max here


def test_td0_bootstraps_from_v_of_the_next_state_eq_6_2():
    """Kills: the bootstrap removed (target R only), gamma or alpha dropped, and V(S) moved
    from another state's value."""
    mdp = chain()
    snaps = watch(td0, mdp, 6, alpha=ALPHA, episodes=30, max_steps=30)
    v = np.zeros(3)
    actions = []
    for i, snap in enumerate(s for s in snaps if s.kind == "step"):
        t = snap.terms
        s = t["s"]
        check_transition(mdp, t)
        actions.append(t["a"])
        boot = 0.0 if t["terminated"] else v[t["s_next"]]
        target = t["r"] + GAMMA * boot
        assert (t["bootstrap"], t["target"], t["old"], t["alpha"]) == pytest.approx(
            (boot, target, v[s], ALPHA), abs=TOL)
        v[s] += ALPHA * (target - v[s])
        assert row(snap, s, "v") == pytest.approx(v[s], abs=TOL), i
    # The evaluated policy is the equiprobable one: both actions about half the time.
    n = len(actions)
    assert abs(np.mean(actions) - 0.5) < 5 * 0.5 / np.sqrt(n)
    last = snaps[-1]
    assert last.kind == "episode" and last.v == pytest.approx(v, abs=TOL)
    check_episodes(snaps, 30)
    # The RMS error over the two non-terminal states, against v_pi by a linear solve.
    pi = np.full((3, 2), 0.5)
    gp, r = mdp.transition_matrix(pi, GAMMA)
    exact = np.linalg.solve(np.eye(3) - gp, r)
    assert last.metrics["rms_error"] == pytest.approx(
        np.sqrt(np.mean((v[:2] - exact[:2]) ** 2)), abs=1e-9)


def test_td0_first_update_by_hand():
    """One hand-computed episode: the first two steps on the 5-state random walk (Example 6.2)
    from V = 0.5, alpha = 0.1, gamma = 1: a step into another non-terminal state leaves V(C) at
    0.5 + 0.1 (0 + 0.5 - 0.5) = 0.5; without the bootstrap it would fall to 0.45."""
    from rl_core.envs.randomwalk import random_walk

    mdp = random_walk(5)
    p = params(td0, granularity="step", alpha=0.1, q0=0.5, gamma=1.0, episodes=1)
    first = next(iter(td0(mdp, p, np.random.default_rng(0))))
    t = first.terms
    assert not t["terminated"]
    assert t["target"] == 0.5 and first.v[t["s"]] == 0.5


# --- Monte Carlo: returns, first visits, exploring starts -----------------------------------


def replay_mc(mdp, snaps, *, per_state, first_visit):
    """Keep V or Q by the book's box from each episode's reported steps: G <- gamma G + R
    backwards, and the (first-)visits averaged (alpha = 1/n). Checks every update snapshot and
    every episode's whole table; returns the episodes as lists of (s, a, r)."""
    table = np.zeros(mdp.n_states) if per_state else np.zeros((mdp.n_states, mdp.n_actions))
    n = np.zeros_like(table)
    episodes, steps, updates = [], [], []
    for snap in snaps:
        t = snap.terms
        if snap.kind == "step" and "g" not in t:  # a step of the episode being generated
            check_transition(mdp, t)
            steps.append((t["s"], t["a"], t["r"]))
        elif snap.kind == "step":
            updates.append(snap)
        else:  # the episode's end: the book's backward pass over its steps
            expected = []
            g = 0.0
            keys = [s if per_state else (s, a) for s, a, _ in steps]
            for i in range(len(steps) - 1, -1, -1):
                s, a, r = steps[i]
                g = GAMMA * g + r
                key = keys[i]
                if first_visit and key in keys[:i]:
                    continue
                old = table[key]
                n[key] += 1
                table[key] = old + (g - old) / n[key]
                expected.append((s, a, g, old, table[key]))
            assert len(updates) == len(expected), (len(updates), len(expected))
            for u, (s, a, g, old, new) in zip(updates, expected, strict=True):
                assert (u.terms["s"], u.terms["g"], u.terms["old"]) == pytest.approx(
                    (s, g, old), abs=TOL)
                if per_state:
                    assert u.v_rows[s] == pytest.approx(new, abs=TOL)
                else:
                    assert u.terms["a"] == a and u.q_rows[s][a] == pytest.approx(new, abs=TOL)
            shown = snap.v if per_state else snap.q
            assert np.asarray(shown) == pytest.approx(table, abs=TOL)
            episodes.append(steps)
            steps, updates = [], []
    return episodes


@pytest.mark.parametrize("first_visit", [True, False])
def test_mc_prediction_averages_first_or_every_visit_returns(first_visit):
    """Kills: first-visit replaced by every-visit (or the reverse), the return not discounted
    or accumulated forwards, and the 1/n average replaced by another step size."""
    mdp = chain()
    snaps = watch(mc_prediction, mdp, 7, episodes=40, max_steps=30, first_visit=first_visit)
    episodes = replay_mc(mdp, snaps, per_state=True, first_visit=first_visit)
    # The case that tells them apart happened: a state visited twice in one episode.
    assert any(len({s for s, _, _ in e}) < len(e) for e in episodes)


def test_mc_prediction_first_visit_by_hand():
    """One hand-computed episode: 0 -left-> 0 -right-> 1 -right-> end (rewards -1, 0, +1) with
    gamma = 0.9: G from the second visit of 0 is 0 + 0.9 * 1 = 0.9, from the first
    -1 + 0.9 * 0.9 = -0.19. First-visit V(0) = -0.19; every-visit (0.9 - 0.19) / 2 = 0.355."""
    mdp = chain()
    for seed in range(200):
        snaps = watch(mc_prediction, mdp, seed, episodes=1)
        path = [(s.terms["s"], s.terms["a"]) for s in snaps if s.kind == "step"
                and "g" not in s.terms]
        if path == [(0, 0), (0, 1), (1, 1)]:
            break
    else:
        pytest.fail("no seed gave the episode")
    assert snaps[-1].v[0] == pytest.approx(-0.19) and snaps[-1].v[1] == pytest.approx(1.0)
    every = watch(mc_prediction, mdp, seed, episodes=1, first_visit=False)
    assert every[-1].v[0] == pytest.approx(0.355)


@pytest.mark.parametrize("first_visit", [True, False])
def test_mc_control_es_starts_anywhere_then_follows_the_greedy_policy(first_visit):
    """Kills: exploring starts removed (S0 from the start distribution, or A0 greedy), the
    policy after A0 not greedy in Q, and first-visit replaced by every-visit."""
    mdp = chain()
    snaps = watch(mc_control_es, mdp, 8, episodes=60, max_steps=20, first_visit=first_visit)
    episodes = replay_mc(mdp, snaps, per_state=False, first_visit=first_visit)
    starts = {(e[0][0], e[0][1]) for e in episodes}
    assert starts == {(0, 0), (0, 1), (1, 0), (1, 1)}  # every pair, though only 0 is a start
    # After A0, every action is greedy in the Q of the episode's start (Q changes only at its
    # end): replay Q episode by episode.
    q = np.zeros((3, 2))
    n = np.zeros((3, 2))
    for e in episodes:
        for s, a, _ in e[1:]:
            assert a in best(q[s]), (e, q)
        g, keys = 0.0, [(s, a) for s, a, _ in e]
        for i in range(len(e) - 1, -1, -1):
            g = GAMMA * g + e[i][2]
            if first_visit and keys[i] in keys[:i]:
                continue
            n[keys[i]] += 1
            q[keys[i]] += (g - q[keys[i]]) / n[keys[i]]
    if first_visit:
        assert any(len(set(e)) < len(e) for e in ([(s, a) for s, a, _ in e] for e in episodes))


def test_mc_control_starts_at_the_start_and_explores_epsilon_soft():
    """Kills: exploration removed (greedy actions only), exploring starts where there are none,
    and first-visit replaced by every-visit."""
    mdp = chain()
    epsilon = 0.4
    snaps = watch(mc_control, mdp, 9, episodes=80, max_steps=20, epsilon=epsilon)
    episodes = replay_mc(mdp, snaps, per_state=False, first_visit=True)
    assert {e[0][0] for e in episodes} == {0}  # every episode starts in the start state
    q, n = np.zeros((3, 2)), np.zeros((3, 2))
    greedy_share = []
    for e in episodes:
        greedy_share += [a in best(q[s]) for s, a, _ in e]
        g, keys = 0.0, [(s, a) for s, a, _ in e]
        for i in range(len(e) - 1, -1, -1):
            g = GAMMA * g + e[i][2]
            if keys[i] not in keys[:i]:
                n[keys[i]] += 1
                q[keys[i]] += (g - q[keys[i]]) / n[keys[i]]
    # With two actions a non-greedy one is taken with probability eps / 2 (less where tied).
    m = len(greedy_share)
    off = 1 - np.mean(greedy_share)
    assert 0 < off <= epsilon / 2 + 5 * np.sqrt(0.2 * 0.8 / m), (off, m)
    assert off > epsilon / 2 - 5 * np.sqrt(0.2 * 0.8 / m) - 0.1


# --- Dynamic programming: sweeps and improvements by hand ------------------------------------


def q_by_hand(model, v, s, gamma):
    """q(s, a) = sum p(s', r|s, a) [r + gamma V(s')], no bootstrap past a terminal (eq. 4.6)."""
    return np.array([sum(p * (r + (0.0 if done else gamma * v[s2])) for p, s2, r, done in
                         model[s][a]) for a in sorted(model[s])])


def sweep_by_hand(model, v, gamma, in_place, pi=None):
    """One sweep in state order: the expectation under pi (eq. 4.5) or, without pi, the max
    (eq. 4.10); in place reads the values this sweep has already written."""
    new = v.copy()
    for s in range(len(v)):
        q = q_by_hand(model, new if in_place else v, s, gamma)
        new[s] = q.max() if pi is None else float(pi[s] @ q)
    return new


def greedy_by_hand(model, v, gamma):
    """The greedy policy, ties sharing it evenly (policy improvement, eq. 4.9)."""
    q = np.array([q_by_hand(model, v, s, gamma) for s in range(len(v))])
    top = q >= q.max(axis=1, keepdims=True) - 1e-9 * (1 + np.abs(q).max())
    return top / top.sum(axis=1, keepdims=True)


def replay_dp(mdp, snaps, gamma, in_place, pi=None, maximum=False):
    """Every sweep's V and every improvement's policy, recomputed by hand from the last ones."""
    model = to_model(mdp)
    v = np.zeros(mdp.n_states)
    kinds = []
    for snap in snaps:
        kinds.append(snap.kind)
        if snap.kind == "sweep":
            new = sweep_by_hand(model, v, gamma, in_place, None if maximum else pi)
            assert snap.v == pytest.approx(new, abs=1e-10), len(kinds)
            assert snap.metrics["delta"] == pytest.approx(np.abs(new - v).max(), abs=1e-10)
            v = new
        elif snap.kind == "improvement":
            pi = greedy_by_hand(model, v, gamma)
            assert snap.pi == pytest.approx(pi, abs=1e-12), len(kinds)
    return v, pi, kinds


def dp_params(**given):
    return options(ALGORITHMS["modified_policy_iteration"].params, **given)


def slippery():
    return frozenlake("4x4", slippery=True)


@pytest.mark.parametrize("in_place", [False, True])
@pytest.mark.parametrize("granularity", ["sweep", "state"])
def test_policy_evaluation_sweeps_in_place_or_from_the_old_array(in_place, granularity):
    """Kills: in place replaced by two arrays (or the reverse), the expectation under pi by a
    max, gamma dropped, the stop at theta."""
    for mdp, gamma in ((rl_core.make_gridworld("sb-4x4"), 1.0), (slippery(), 0.9)):
        p = dp_params(gamma=gamma, in_place=in_place, granularity=granularity, theta=1e-4)
        snaps = list(policy_evaluation(mdp, p))
        pi = np.full((mdp.n_states, mdp.n_actions), 1 / mdp.n_actions)
        v, _, kinds = replay_dp(mdp, snaps, gamma, in_place, pi=pi)
        assert snaps[-1].status == "converged" and snaps[-1].metrics["delta"] < 1e-4
        assert kinds.count("sweep") > 1
        if granularity == "state":
            # Each backup shows the value the book's loop writes there, in state order.
            model, w = to_model(mdp), np.zeros(mdp.n_states)
            w_old = w.copy()
            for snap in snaps:
                if snap.kind == "backup":
                    (s, value), = snap.v_rows.items()
                    w[s] = float(pi[s] @ q_by_hand(model, w if in_place else w_old, s, gamma))
                    assert value == pytest.approx(w[s], abs=1e-10)
                else:
                    assert snap.v == pytest.approx(w, abs=1e-10)
                    w_old = w.copy()


def test_in_place_first_sweep_by_hand():
    """Example 4.1, first sweep (eq. 4.5, gamma = 1): with two arrays every non-terminal state
    becomes -1; in place, state 2 already reads the new V(1) = -1 through its left action:
    V(2) = -1 + 0.25 V(1) = -1.25."""
    mdp = rl_core.make_gridworld("sb-4x4")
    two = next(s for s in policy_evaluation(mdp, dp_params()) if s.kind == "sweep")
    one = next(s for s in policy_evaluation(mdp, dp_params(in_place=True)) if s.kind == "sweep")
    assert two.v[1] == two.v[2] == -1.0
    assert one.v[1] == -1.0 and one.v[2] == -1.25


@pytest.mark.parametrize("in_place", [False, True])
def test_value_iteration_sweeps_take_the_max_eq_4_10(in_place):
    """Kills: the max replaced by the expectation, in place by two arrays, the final policy
    not greedy in V."""
    mdp, gamma = slippery(), 0.9
    p = dp_params(gamma=gamma, in_place=in_place, theta=1e-8)
    snaps = list(value_iteration(mdp, p, np.random.default_rng(0)))
    v, _, _ = replay_dp(mdp, snaps, gamma, in_place, maximum=True)
    assert snaps[-1].status == "converged"
    assert snaps[-1].pi == pytest.approx(greedy_by_hand(to_model(mdp), v, gamma), abs=1e-12)
    # v* of FrozenLake 4x4 (slippery, gamma 0.9) at the start state, by a linear solve of the
    # greedy policy: the max's fixed point, not the random policy's.
    gp, r = mdp.transition_matrix(snaps[-1].pi, gamma)
    exact = np.linalg.solve(np.eye(mdp.n_states) - gp, r)
    assert v[0] == pytest.approx(exact[0], abs=1e-6) and v[0] > 0.06


def test_policy_iteration_evaluates_then_improves_eq_4_9():
    """Kills: the improvement step skipped (the policy stays uniform), the improvement not
    greedy, evaluation stopped after one sweep, the stop when the policy is stable."""
    for mdp, gamma in ((rl_core.make_gridworld("sb-4x4"), 1.0), (slippery(), 0.9)):
        p = dp_params(gamma=gamma, theta=1e-10)
        # At most 2000 snapshots: a mutant that never stabilises fails instead of hanging.
        snaps = list(islice(policy_iteration(mdp, p, np.random.default_rng(0)), 2000))
        pi0 = np.full((mdp.n_states, mdp.n_actions), 1 / mdp.n_actions)
        v, pi, kinds = replay_dp(mdp, snaps, gamma, False, pi=pi0)
        assert kinds[-1] == "improvement" and snaps[-1].status == "policy_stable"
        assert kinds.count("improvement") >= 2
        # Between improvements, evaluation runs to theta: more than one sweep each time.
        assert "improvement" not in kinds[:2]
        # The stable policy is optimal: V satisfies the Bellman optimality equation.
        model = to_model(mdp)
        assert sweep_by_hand(model, v, gamma, False) == pytest.approx(v, abs=1e-8)


@pytest.mark.parametrize("k", [1, 3])
def test_modified_policy_iteration_makes_k_sweeps_between_improvements(k):
    """Kills: k ignored (one sweep, or evaluation to theta), the first policy not greedy in
    V = 0, the stop when the first sweep after an improvement changes less than theta."""
    mdp, gamma = slippery(), 0.9
    p = dp_params(gamma=gamma, k=k, theta=1e-8)
    snaps = list(islice(modified_policy_iteration(mdp, p, np.random.default_rng(0)), 5000))
    model = to_model(mdp)
    pi0 = greedy_by_hand(model, np.zeros(mdp.n_states), gamma)
    v, _, kinds = replay_dp(mdp, snaps, gamma, False, pi=pi0)
    runs = "".join("s" if x == "sweep" else "i" for x in kinds).split("i")
    assert all(len(r) == k for r in runs[:-1]), runs[:5]
    assert 1 <= len(runs[-1]) <= k and len(runs) > 2
    assert snaps[-1].status == "converged" and snaps[-1].metrics["delta"] < 1e-8
    assert sweep_by_hand(model, v, gamma, False) == pytest.approx(v, abs=1e-7)


# --- Bandits: one choice or one update by hand ------------------------------------------------


def bandit(cls, name, runs, k, seed=0, **given):
    p = options(ALGORITHMS[name].params, **given)
    return cls(p, runs, k, np.random.default_rng(seed))


def test_epsilon_greedy_explores_with_probability_epsilon():
    """Kills: exploration removed, explored arms not uniform over all k, greedy not the argmax.
    With Q = (1, 0, 0, 0) a run takes a non-greedy arm with probability eps (k - 1) / k."""
    runs, k, eps = 40_000, 4, 0.2
    agent = bandit(EpsilonGreedy, "epsilon_greedy", runs, k, epsilon=eps)
    agent.q[0] = 1.0
    a = agent.act(1)
    se = np.sqrt(eps / k * (1 - eps / k) / runs)
    for arm in range(1, k):  # each other arm eps / k of the time
        assert abs(np.mean(a == arm) - eps / k) < 5 * se
    greedy = bandit(EpsilonGreedy, "epsilon_greedy", runs, k, epsilon=0.0)
    greedy.q[2] = 1.0
    assert np.all(greedy.act(1) == 2)


def test_epsilon_greedy_sample_average_and_constant_step_eq_2_3_and_2_5():
    """Kills: the incremental average's 1/n replaced (or n not counted), the constant alpha
    ignored. Rewards 1 then 3: the average gives 1, 2; alpha = 0.5 from 0 gives 0.5, 1.75."""
    average = bandit(EpsilonGreedy, "epsilon_greedy", 1, 3)
    constant = bandit(EpsilonGreedy, "epsilon_greedy", 1, 3, alpha=0.5)
    for r, mean, step in ((1.0, 1.0, 0.5), (3.0, 2.0, 1.75)):
        for agent in (average, constant):
            agent.learn(np.array([1]), np.array([r]))
        assert average.arms()["Q"] == [0.0, mean, 0.0]
        assert constant.arms()["Q"] == [0.0, step, 0.0]
    assert average.arms()["N"] == [0.0, 2.0, 0.0]


def test_ucb_adds_the_bonus_c_sqrt_ln_t_over_n_eq_2_10():
    """Kills: the bonus removed, ln t or the square root or N(a) dropped, c ignored, untried
    arms not first. t is the run's step, 1 + its pulls so far. Q = (0, 1), c = 2: with
    N = (1, 4), t = 6 and the bonuses 2 sqrt(ln 6) = 2.68 and 2 sqrt(ln 6 / 4) = 1.34 make
    arm 0 worth 2.68 against 2.34; with N = (4, 16), t = 21: 1.74 against 1.87, arm 1."""
    agent = bandit(UCB, "ucb", 1, 2, c=2.0)
    agent.q[:, 0] = [0.0, 1.0]
    agent.n[:, 0] = [4.0, 16.0]
    assert agent.act(21)[0] == 1
    agent.n[:, 0] = [1.0, 4.0]
    assert agent.act(6)[0] == 0
    assert agent.arms()["bonus"] == pytest.approx([2 * np.sqrt(np.log(6)),
                                                   2 * np.sqrt(np.log(6) / 4)])
    assert bandit(UCB, "ucb", 1, 2, c=0.0).act(3)[0] in (0, 1)
    zero = bandit(UCB, "ucb", 1, 2, c=0.0)
    zero.q[:, 0], zero.n[:, 0] = [0.0, 1.0], [1.0, 4.0]
    assert zero.act(3)[0] == 1  # without exploration the value alone decides
    untried = bandit(UCB, "ucb", 1, 3, c=2.0)
    untried.q[:, 0], untried.n[:, 0] = [5.0, 0.0, 9.0], [3.0, 0.0, 3.0]
    assert untried.act(7)[0] == 1 and untried.arms()["bonus"][1] is None


def test_gradient_bandit_moves_preferences_against_the_baseline_eq_2_12():
    """Kills: the baseline removed (or not the running average including R_t), the soft-max
    (eq. 2.11) replaced, the update of the other arms dropped. By hand, k = 3, alpha = 0.1:
    step 1 takes reward 1 (baseline 1: no change); step 2 takes reward 4 on arm a (baseline
    2.5): H(a) = 0.1 * 1.5 * (1 - 1/3) = 0.1, the others -0.1 * 1.5 / 3 = -0.05. Without the
    baseline step 1 already gives H(a1) = 0.1 (1 - 1/3) = 1/15."""
    with_b = bandit(GradientBandit, "gradient_bandit", 1, 3, alpha=0.1)
    a1 = with_b.act(1)
    with_b.learn(a1, np.array([1.0]))
    assert with_b.arms()["H"] == [0.0, 0.0, 0.0]
    a2 = with_b.act(2)
    assert with_b.arms()["pi"] == pytest.approx([1 / 3] * 3)
    with_b.learn(a2, np.array([4.0]))
    expected = [-0.05] * 3
    expected[int(a2[0])] = 0.1
    assert with_b.arms()["H"] == pytest.approx(expected)
    without = bandit(GradientBandit, "gradient_bandit", 1, 3, alpha=0.1, baseline=False)
    a = without.act(1)
    without.learn(a, np.array([1.0]))
    h = [-0.1 / 3] * 3
    h[int(a[0])] = 0.1 * (1 - 1 / 3)
    assert without.arms()["H"] == pytest.approx(h)


def test_gradient_bandit_draws_from_the_soft_max_eq_2_11():
    """Kills: the draw not following pi (an inverse-CDF step off by one, the max taken)."""
    runs = 40_000
    agent = bandit(GradientBandit, "gradient_bandit", runs, 3, alpha=0.1)
    agent.h[:] = np.array([1.0, 0.0, -1.0])[:, None]
    a = agent.act(1)
    pi = np.exp([1.0, 0.0, -1.0]) / np.exp([1.0, 0.0, -1.0]).sum()
    assert agent.arms()["pi"] == pytest.approx(pi)
    for arm in range(3):
        assert abs(np.mean(a == arm) - pi[arm]) < 5 * np.sqrt(pi[arm] * (1 - pi[arm]) / runs)


def test_thompson_updates_the_beta_posterior_and_samples_from_it():
    """Kills: the posterior update removed (or wins and losses swapped), acting greedily on
    the mean instead of sampling. After a win on arm 0 and a loss on arm 1 the posteriors are
    Beta(2, 1) and Beta(1, 2): means 2/3 and 1/3, and P(theta0 > theta1) = 5/6 exactly."""
    runs = 40_000
    agent = bandit(Thompson, "thompson", runs, 2)
    agent.learn(np.zeros(runs, dtype=np.int64), np.ones(runs))
    agent.learn(np.ones(runs, dtype=np.int64), np.zeros(runs))
    arms = agent.arms()
    assert arms["Q"] == pytest.approx([2 / 3, 1 / 3]) and arms["N"] == [1.0, 1.0]
    share = np.mean(agent.act(3) == 0)
    assert abs(share - 5 / 6) < 5 * np.sqrt(5 / 36 / runs), share
