"""Model-free runs as a learner reads them: each step's terms and note, each episode's summary
(every TD and Monte Carlo method), the equation the explain panel shows for each TD method, and
batch TD(0)'s fixed point (S&B chapters 5 and 6).

Runs go through the registry (``ALGORITHMS[name].run``); every number is checked against the
transitions the run reports or a hand computation, not against one seed's stream.
"""

from __future__ import annotations

import numpy as np
import pytest

import rl_core
from rl_core.core.explain import fmt, paren
from rl_core.core.mdp import from_model
from rl_core.core.protocol import algorithms, options
from rl_core.envs.randomwalk import random_walk

ALGORITHMS = algorithms()
GAMMA, ALPHA, Q0 = 0.9, 0.5, 5.0
TD_CONTROL = ["sarsa", "q_learning", "expected_sarsa", "double_q_learning"]
# What the explain panel writes for the bootstrap of each method (S&B eq. 6.2, 6.7-6.10).
OF_NEXT = {"td0": "V(S′)", "sarsa": "Q(S′, A′)", "q_learning": "maxₐ Q(S′, a)",
           "expected_sarsa": "Σₐ π(a|S′) Q(S′, a)"}


def paying_end():
    """The two-state chain with an end that is not absorbing: in 0, left bumps into a wall
    (reward -1) and right moves to 1 (0); in 1, left goes back to 0 (-2) and right ends the
    episode in 2 (+1). State 2's own self-loop pays 1, so 2 is terminal but not absorbing:
    its table entries start at q0 like any other's, and only the ``terminated`` flag says
    that there is nothing to bootstrap from."""
    model = {0: {0: [(1.0, 0, -1.0, False)], 1: [(1.0, 1, 0.0, False)]},
             1: {0: [(1.0, 0, -2.0, False)], 1: [(1.0, 2, 1.0, True)]},
             2: {0: [(1.0, 2, 1.0, True)], 1: [(1.0, 2, 1.0, True)]}}
    return from_model(model, start=[1.0, 0.0, 0.0], action_labels=("left", "right"))


def run(name, mdp, seed=0, **given):
    alg = ALGORITHMS[name]
    return list(alg.run(mdp, options(alg.params + (alg.runs,), **given), seed))


def linear_epsilon(episode):
    """epsilon 0.5 falling linearly to 0.1 over the first half of 10 episodes (span 5)."""
    return 0.5 + min(1.0, (episode - 1) / 5) * (0.1 - 0.5)


def check_episode_bookkeeping(snaps, n_episodes, max_steps):
    """Each step's snapshot carries its episode's number and its step (the run's count and
    the episode's own in the note); a Monte Carlo update after the episode's steps, the
    episode's number, the run's step count at its end and its count n of updates of that
    value; each episode's snapshot its return,
    length and how it ended. Returns the episodes' step terms."""
    episodes, steps, total, visits = [], [], 0, {}
    for snap in snaps:
        if snap.kind == "step" and "g" in snap.terms:  # Monte Carlo's backward pass
            u = snap.terms
            assert snap.iteration == len(episodes) + 1 and snap.step == total + len(steps)
            assert snap.note.startswith(f"Episode {snap.iteration}, t = ")
            # n counts the updates of V(s), or of Q(s, a), so far (1/n is the step size)
            key = u["s"] if u["table"] == "V" else (u["s"], u["a"])
            visits[key] = visits.get(key, 0) + 1
            assert u["n"] == visits[key] and u["target"] == u["g"]
            continue
        if snap.kind == "step":
            t = snap.terms
            steps.append(t)
            assert snap.iteration == len(episodes) + 1
            assert snap.step == total + len(steps)
            assert snap.note.startswith(f"Episode {snap.iteration}, step {len(steps)}: ")
            assert snap.note.endswith(f", reward {fmt(t['r'])}")
            continue
        number, g, n = len(episodes) + 1, sum(t["r"] for t in steps), len(steps)
        assert snap.kind == "episode" and snap.iteration == number
        assert snap.metrics["episode_return"] == pytest.approx(g, abs=1e-12)
        assert snap.metrics["episode_length"] == n and snap.step == total + n
        if steps[-1]["terminated"]:
            end = "it reached a terminal state"
        else:  # cut by the step limit, at exactly the limit
            assert n == max_steps
            end = f"it was cut at {max_steps} step" + ("s" if max_steps != 1 else "")
        steps_taken = f"{n} step" + ("s" if n != 1 else "")
        assert snap.note == f"Episode {number}: return {fmt(g)} in {steps_taken}; {end}"
        assert (snap.status == "budget_exhausted") == (number == n_episodes)
        episodes.append(steps)
        total, steps = total + n, []
    assert len(episodes) == n_episodes and not steps
    return episodes


@pytest.mark.parametrize("name", ["mc_prediction", "mc_control", "mc_control_es"])
def test_monte_carlo_steps_updates_and_episodes_report_what_happened(name):
    """As for TD below, for the Monte Carlo methods: the generated steps, then the backward
    updates, then the episode's summary (with the schedule's epsilon for on-policy control)."""
    mdp = paying_end()
    snaps = run(name, mdp, seed=3, granularity="step", gamma=GAMMA, q0=Q0, episodes=10,
                max_steps=6, **({"epsilon": 0.5, "epsilon_schedule": "linear",
                                 "epsilon_min": 0.1, "epsilon_decay": 0.5}
                                if name == "mc_control" else {}))
    episodes = check_episode_bookkeeping(snaps, 10, 6)
    assert any(s[-1]["terminated"] for s in episodes)  # both endings happened
    assert any(not s[-1]["terminated"] for s in episodes)
    if name == "mc_control":
        ends = [s for s in snaps if s.kind == "episode"]
        assert [e.metrics["epsilon"] for e in ends] == pytest.approx(
            [linear_epsilon(i) for i in range(1, 11)], abs=1e-15)


@pytest.mark.parametrize("name", TD_CONTROL)
def test_td_control_steps_and_episodes_report_what_happened(name):
    """Episodes numbered from 1, each step's count, returns, lengths, cuts at exactly
    max_steps, the schedule's epsilon in each step and episode, alpha, error = target - old,
    and a terminated step's target is R alone although Q of the end state is q0 = 5."""
    mdp = paying_end()
    snaps = run(name, mdp, seed=3, granularity="step", gamma=GAMMA, alpha=ALPHA, q0=Q0,
                epsilon=0.5, epsilon_schedule="linear", epsilon_min=0.1, epsilon_decay=0.5,
                episodes=10, max_steps=6)
    episodes = check_episode_bookkeeping(snaps, 10, 6)
    ends = [s for s in snaps if s.kind == "episode"]
    for number, (steps, end) in enumerate(zip(episodes, ends, strict=True), 1):
        eps = linear_epsilon(number)
        assert end.metrics["epsilon"] == pytest.approx(eps, abs=1e-15)
        for t in steps:
            assert t["epsilon"] == pytest.approx(eps, abs=1e-15)
            assert t["alpha"] == ALPHA and t["error"] == t["target"] - t["old"]
            if t["terminated"]:
                assert t["bootstrap"] == 0.0 and t["target"] == t["r"] == 1.0
    assert any(s[-1]["terminated"] for s in episodes)  # both endings happened
    assert any(not s[-1]["terminated"] for s in episodes)
    assert np.asarray(ends[-1].q)[2].tolist() == [Q0, Q0]  # never updated, never used


@pytest.mark.parametrize("name", TD_CONTROL + ["td0"])
def test_the_explain_panel_writes_the_books_update(name):
    """The equation over the explain panel is the method's own (eq. 6.2, 6.7, 6.8, 6.9,
    6.10), and the TD target line is R + gamma x the bootstrap with its numbers."""
    mdp = paying_end()
    alg = ALGORITHMS[name]
    given = {"granularity": "step", "gamma": GAMMA, "alpha": ALPHA, "episodes": 3,
             "max_steps": 6}
    snaps = run(name, mdp, seed=1, **given)
    p = options(alg.params + (alg.runs,), **given)
    last = max(i for i, s in enumerate(snaps, 1) if s.kind == "step"
               and s.terms["s"] == 0 and not s.terms["terminated"])
    u = snaps[last - 1].terms
    out = alg.explain(alg, mdp, p, 1, 0, last)
    table = "V(S)" if name == "td0" else f"Q(S, {mdp.action_labels[u['a']]})"
    if name == "double_q_learning":
        k = u["updated_estimate"]
        of_next = f"Q{3 - k}(S′, argmaxₐ Q{k}(S′, a))"  # the other estimate evaluates
    else:
        of_next = OF_NEXT[name]
    assert u["of_next"] == of_next
    assert out["equation"] == f"{table} ← {table} + α [R + γ {of_next} − {table}]"
    target = next(line for line in out["lines"] if line["name"] == "TD target")
    assert target["expression"].startswith(f"R + γ × {of_next}")
    assert target["expression"].endswith(f"= {fmt(u['r'])} + 0.9 × {paren(u['bootstrap'])}")
    assert target["value"] == u["target"] == u["r"] + GAMMA * u["bootstrap"]


@pytest.mark.parametrize("seed", [0, 1])
def test_double_q_names_the_estimate_it_updates_and_the_one_it_evaluates_with(seed):
    """updated_estimate is 1 or 2, about half the time each, and the bootstrap's name is the
    other estimate's value of this estimate's argmax."""
    snaps = run("double_q_learning", paying_end(), seed=seed, granularity="step", episodes=20,
                max_steps=6)
    ks = [s.terms["updated_estimate"] for s in snaps if s.kind == "step"]
    assert set(ks) == {1, 2}
    for snap in snaps:
        if snap.kind == "step":
            k = snap.terms["updated_estimate"]
            assert snap.terms["of_next"] == f"Q{3 - k}(S′, argmaxₐ Q{k}(S′, a))"


def test_td0_steps_episodes_and_a_terminal_that_is_not_bootstrapped():
    """TD(0) of the random policy: bookkeeping as for control, the table named V, and the
    end state's V stays at V0 = 5 but is never a target's bootstrap."""
    snaps = run("td0", paying_end(), seed=2, granularity="step", gamma=GAMMA, alpha=ALPHA,
                q0=Q0, episodes=8, max_steps=6)
    episodes = check_episode_bookkeeping(snaps, 8, 6)
    for t in (t for steps in episodes for t in steps):
        assert t["table"] == "V" and t["alpha"] == ALPHA
        assert t["error"] == t["target"] - t["old"]
        if t["terminated"]:
            assert t["bootstrap"] == 0.0 and t["target"] == 1.0
    assert snaps[-1].v[2] == Q0


@pytest.mark.parametrize("name", ["td0", "mc_prediction"])
def test_prediction_rms_error_is_over_the_states_that_can_be_left(name):
    """The RMS error averages over non-terminal, non-wall states only: on S#./..G (a wall,
    and the goal) over the other four cells, against v_pi by a linear solve."""
    mdp = rl_core.make_gridworld(map="S#./..G", step_reward=-1.0)
    ends = [s for s in run(name, mdp, seed=0, gamma=GAMMA, alpha=0.2, episodes=5)
            if s.kind == "episode"]
    pi = mdp.policy("random")
    gp, r = mdp.transition_matrix(pi, GAMMA)
    exact = np.linalg.solve(np.eye(mdp.n_states) - gp, r)
    live = [s for s in range(mdp.n_states)
            if mdp.cell_kinds[s] not in ("wall", "goal")]
    assert len(live) == 4
    for e in ends:
        v = np.asarray(e.v)
        assert e.metrics["rms_error"] == pytest.approx(
            np.sqrt(np.mean((v[live] - exact[live]) ** 2)), rel=1e-12)


def test_exploring_starts_are_every_state_that_can_be_left():
    """Monte Carlo ES starts each episode in a state that is neither a wall nor terminal,
    chosen uniformly: on S#./..G all four such cells, about a quarter of the episodes each."""
    mdp = rl_core.make_gridworld(map="S#./..G", step_reward=-1.0)
    snaps = run("mc_control_es", mdp, seed=0, granularity="step", episodes=200, max_steps=20)
    firsts, new = [], True
    for snap in snaps:
        if snap.kind == "step" and "g" not in snap.terms and new:
            firsts.append(snap.terms["s"])
        new = snap.kind == "episode"
    assert len(firsts) == 200
    counts = np.bincount(firsts, minlength=mdp.n_states)
    assert counts[1] == counts[5] == 0  # the wall and the goal
    for s in (0, 2, 3, 4):  # binomial(200, 1/4): sd 6.1, within 4 sd
        assert abs(counts[s] - 50) < 4 * np.sqrt(200 * 0.25 * 0.75), counts


@pytest.mark.parametrize("mdp, v0", [(random_walk(5), [0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.0]),
                                     (paying_end(), [0.5, 0.5, 0.5])])
def test_batch_td0_is_the_certainty_equivalence_fixed_point(mdp, v0):
    """Batch TD(0) (S&B 6.3, Figure 6.2): during an episode V does not move (each step's
    target uses the V the last episode left); after it, V solves V(s) = mean over the batch's
    transitions from s of R + gamma V(S') (0 after a terminated one) for every state seen,
    and V0 stays for states never left. Kills: the batch ignored (incremental TD instead),
    transitions recorded without their reward, next state or termination (the end state of
    ``paying_end`` keeps V0 = 0.5, which a terminated transition must not bootstrap from)."""
    snaps = run("td0", mdp, seed=5, batch=True, granularity="step", alpha=0.1, q0=0.5,
                episodes=15, max_steps=8)
    seen: dict[int, list[tuple[float, int, bool]]] = {}
    v = np.array(v0)  # V0 except on absorbing states
    live = np.flatnonzero(~mdp.terminal)
    for snap in snaps:
        if snap.kind == "step":
            t = snap.terms
            boot = 0.0 if t["terminated"] else v[t["s_next"]]
            assert (t["old"], t["bootstrap"]) == (v[t["s"]], boot)
            assert t["target"] == t["r"] + boot
            seen.setdefault(t["s"], []).append((t["r"], t["s_next"], t["terminated"]))
            continue
        v = np.asarray(snap.v, dtype=float)
        for s in live:
            if s not in seen:
                assert v[s] == 0.5
                continue
            backed = np.mean([r + (0.0 if end else v[s2]) for r, s2, end in seen[s]])
            assert v[s] == pytest.approx(backed, abs=1e-10), (snap.iteration, s)
    assert sorted(seen) == live.tolist()


@pytest.mark.parametrize("name", ["mc_control", "mc_control_es"])
def test_monte_carlo_control_updates_name_the_pair_its_count_and_the_greedy_row(name):
    """Each backward update of Q(S_t, A_t), replayed from the episode's steps (first visits,
    alpha = 1/n): its note names the pair and the old and new values, n counts the pair's
    visits, and the row shown is Q(S_t, .) with V = its max and the greedy policy sharing the
    ties. The explain panel writes the update of Q(S, A) towards G."""
    mdp = paying_end()
    alg = ALGORITHMS[name]
    given = {"granularity": "step", "gamma": GAMMA, "episodes": 12, "max_steps": 6}
    snaps = run(name, mdp, seed=2, **given)
    labels = mdp.action_labels
    q, n = np.zeros((3, 2)), np.zeros((3, 2), dtype=int)
    steps, pending = [], []
    for snap in snaps:
        t = snap.terms
        if snap.kind == "step" and "g" not in t:
            steps.append((t["s"], t["a"], t["r"]))
        elif snap.kind == "step":
            pending.append(snap)
        else:
            g, expected = 0.0, []
            for i in range(len(steps) - 1, -1, -1):
                s, a, r = steps[i]
                g = GAMMA * g + r
                if (s, a) in [(x, y) for x, y, _ in steps[:i]]:
                    continue
                n[s, a] += 1
                old = q[s, a]
                q[s, a] += (g - old) / n[s, a]
                expected.append((i, s, a, g, old, q[s].copy(), n[s, a]))
            assert len(pending) == len(expected)
            for u, (i, s, a, g, old, row, count) in zip(pending, expected, strict=True):
                assert (u.terms["s"], u.terms["a"], u.terms["n"]) == (s, a, count)
                assert u.terms["table"] == "Q" and u.terms["g"] == pytest.approx(g, abs=1e-12)
                assert u.note == (f"Episode {snap.iteration}, t = {i}: return G = {fmt(g)}; "
                                  f"Q({s}, {labels[a]}) {fmt(old)} \u2192 {fmt(row[a])}")
                assert u.q_rows[s] == pytest.approx(row, abs=1e-12)
                assert u.v_rows[s] == pytest.approx(row.max(), abs=1e-12)
                top = row == row.max()
                assert u.pi_rows[s] == pytest.approx(top / top.sum())
            steps, pending = [], []
    assert n.max() >= 2  # some pair was averaged over more than one visit
    last = max(i for i, s in enumerate(snaps, 1) if s.kind == "step" and "g" in s.terms
               and s.terms["s"] == 0)
    u = snaps[last - 1].terms
    out = alg.explain(alg, mdp, options(alg.params + (alg.runs,), **given), 2, 0, last)
    pair = f"Q(S, {labels[u['a']]})"
    assert out["equation"] == f"{pair} ← {pair} + α [G − {pair}]"
    assert f"(visit {u['n']}; with α = 1/n this is the running average" in out["context"]
