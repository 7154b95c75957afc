"""Monte Carlo updates as a learner reads them: each backward step's terms (G, target, error,
old value, alpha, the visit count n), its note, the explain panel built from them, batch
updating, and off-policy control's weighted importance-sampling update (S&B 5.1, 5.7, 6.3).

Everything goes through the registry (``ALGORITHMS[name].run``) and is checked against numbers
computed by hand or recomputed here from the episode the run reports, never against a seed's
particular random stream.
"""

from __future__ import annotations

import numpy as np
import pytest

from rl_core.core.mdp import from_model
from rl_core.core.protocol import algorithms, options
from rl_core.envs.randomwalk import random_walk

ALGORITHMS = algorithms()
MC = ALGORITHMS["mc_prediction"]


def run(alg, mdp, seed=0, **given):
    p = options(alg.params + (alg.runs,), **given)
    return list(alg.run(mdp, p, seed))


def loop():
    """A <-> B under one action: A -> B pays 1, B -> A pays 2, no terminal state. Cut after 5
    steps an episode is always A, B, A, B, A with rewards 1, 2, 1, 2, 1: both states are
    visited more than once, with no randomness at all. With gamma = 1/2,
    v(A) = 1 + v(B) / 2 and v(B) = 2 + v(A) / 2: v = (8/3, 10/3)."""
    model = {0: {0: [(1.0, 1, 1.0, False)]}, 1: {0: [(1.0, 0, 2.0, False)]}}
    return from_model(model, start=[1.0, 0.0], action_labels=("go",), state_labels=("A", "B"))


# The returns of the cut episode, backwards with gamma = 1/2 (exact in binary):
# G_4 = 1, G_3 = 2 + 1/2 = 2.5, G_2 = 1 + 1.25 = 2.25, G_1 = 2 + 1.125 = 3.125,
# G_0 = 1 + 1.5625 = 2.5625.
G = {4: 1.0, 3: 2.5, 2: 2.25, 1: 3.125, 0: 2.5625}
STATE_AT = {4: 0, 3: 1, 2: 0, 1: 1, 0: 0}
LOOP = {"gamma": 0.5, "max_steps": 5, "granularity": "step"}


def updates(snaps):
    """The backward pass's snapshots: those whose terms carry a return."""
    return [s for s in snaps if s.kind == "step" and "g" in (s.terms or {})]


def test_first_visit_updates_only_the_earliest_visit_with_its_return():
    """First-visit on the loop: of the five steps only t = 1 (B) and t = 0 (A) update, with
    G_1 = 3.125 and G_0 = 2.5625; the second identical episode averages the same return again
    (n = 2, alpha = 1/2, error 0). Every-visit would update five times."""
    snaps = run(MC, loop(), episodes=2, **LOOP)
    ups = updates(snaps)
    assert len(ups) == 4
    expected = [  # (episode, s, G, old, alpha, n)
        (1, 1, 3.125, 0.0, 1.0, 1), (1, 0, 2.5625, 0.0, 1.0, 1),
        (2, 1, 3.125, 3.125, 0.5, 2), (2, 0, 2.5625, 2.5625, 0.5, 2)]
    for snap, (episode, s, g, old, alpha, n) in zip(ups, expected, strict=True):
        t = snap.terms
        assert snap.iteration == episode and snap.updated == (s,)
        assert (t["s"], t["g"], t["target"], t["old"], t["alpha"], t["n"]) == (
            s, g, g, old, alpha, n)
        assert t["error"] == g - old and t["table"] == "V"
        assert snap.v_rows == {s: old + alpha * (g - old)}
        assert snap.step == 5 * episode  # the update comes after the episode's 5 steps
    assert ups[0].note == "Episode 1, t = 1: return G = 3.125; V(B) 0 \u2192 3.125"
    last = snaps[-1]
    assert last.kind == "episode" and list(last.v) == [2.5625, 3.125]
    exact = np.array([8 / 3, 10 / 3])
    assert last.metrics["rms_error"] == pytest.approx(
        np.sqrt(np.mean((last.v - exact) ** 2)), rel=1e-12)
    assert last.metrics["episode_return"] == 7.0 and last.metrics["episode_length"] == 5
    assert "cut at 5 steps" in last.note


def test_every_visit_averages_all_five_returns_in_backward_order():
    """Every-visit on the loop, each update by hand (alpha = 1/n):
    t=4 V(A) 0 -> 1; t=3 V(B) 0 -> 2.5; t=2 V(A) 1 + (2.25 - 1)/2 = 1.625;
    t=1 V(B) 2.5 + (3.125 - 2.5)/2 = 2.8125; t=0 V(A) 1.625 + (2.5625 - 1.625)/3 = 1.9375,
    the mean of A's returns (1 + 2.25 + 2.5625) / 3."""
    snaps = run(MC, loop(), episodes=1, first_visit=False, **LOOP)
    ups = updates(snaps)
    news = [1.0, 2.5, 1.625, 2.8125, 1.9375]
    olds = [0.0, 0.0, 1.0, 2.5, 1.625]
    ns = [1, 1, 2, 2, 3]
    assert len(ups) == 5
    for i, (snap, t_step) in enumerate(zip(ups, [4, 3, 2, 1, 0], strict=True)):
        t, s = snap.terms, STATE_AT[t_step]
        assert (t["s"], t["g"], t["old"], t["n"]) == (s, G[t_step], olds[i], ns[i])
        assert t["alpha"] == pytest.approx(1 / ns[i], rel=1e-15)
        assert t["error"] == G[t_step] - olds[i]
        assert snap.v_rows[s] == pytest.approx(news[i], rel=1e-15)
        assert f"t = {t_step}: return G = " in snap.note
    # A learner reads four significant digits: 2.8125 -> 2.812, 1.9375 -> 1.938.
    assert ups[3].note.endswith("V(B) 2.5 \u2192 2.812")
    assert ups[4].note == "Episode 1, t = 0: return G = 2.562; V(A) 1.625 \u2192 1.938"
    assert list(snaps[-1].v) == pytest.approx([1.9375, 2.8125], rel=1e-15)


def test_constant_alpha_moves_a_fixed_fraction_towards_each_return():
    """alpha = 1/2, every-visit: V(A) 0 -> 0.5 -> 1.375 -> 1.96875 and V(B) 0 -> 1.25 ->
    2.1875; n still counts the visits (1, 1, 2, 2, 3)."""
    snaps = run(MC, loop(), episodes=1, first_visit=False, alpha_schedule="constant",
                alpha=0.5, **LOOP)
    ups = updates(snaps)
    assert [u.terms["alpha"] for u in ups] == [0.5] * 5
    assert [u.terms["n"] for u in ups] == [1, 1, 2, 2, 3]
    assert [next(iter(u.v_rows.values())) for u in ups] == [0.5, 1.25, 1.375, 2.1875, 1.96875]


@pytest.mark.parametrize("first_visit, v", [(True, [2.5625, 3.125]),
                                             (False, [1.9375, 2.8125])])
def test_batch_mc_is_the_mean_of_the_returns_whatever_alpha(first_visit, v):
    """Batch updating (S&B 6.3) with a constant alpha = 0.1: V is the mean of the batch's
    (first-)visit returns, not 0.1 of the way to them."""
    snaps = run(MC, loop(), episodes=3, first_visit=first_visit, batch=True,
                alpha_schedule="constant", alpha=0.1, **LOOP)
    assert not updates(snaps)  # no incremental update in batch mode
    ends = [s for s in snaps if s.kind == "episode"]
    for end in ends:
        assert list(end.v) == pytest.approx(v, rel=1e-15)


def reported_episodes(snaps):
    """Each episode's steps (s, a, r, s', terminated) as the run reports them, and the episode's
    own snapshot."""
    out, steps = [], []
    for snap in snaps:
        if snap.kind == "step" and "g" not in snap.terms:
            t = snap.terms
            steps.append((t["s"], t["a"], t["r"], t["s_next"], t["terminated"]))
        elif snap.kind == "episode":
            out.append((steps, snap))
            steps = []
    return out


@pytest.mark.parametrize("first_visit", [True, False])
def test_batch_mc_on_the_random_walk_is_the_mean_of_all_returns_so_far(first_visit):
    """Figure 6.2's batch MC: after each episode V(s) is the mean of every (first-)visit
    return of s in all episodes so far (gamma = 1: the episode's final reward); a state never
    visited keeps V0 = 0.5."""
    mdp = random_walk(5)
    snaps = run(MC, mdp, seed=4, episodes=12, batch=True, first_visit=first_visit, q0=0.5,
                alpha_schedule="constant", alpha=0.01, granularity="step")
    returns: dict[int, list[float]] = {}
    for steps, end in reported_episodes(snaps):
        g, seen = 0.0, []
        for t in range(len(steps) - 1, -1, -1):
            s, _, r, _, _ = steps[t]
            g += r
            if first_visit and s in [x[0] for x in steps[:t]]:
                continue
            seen.append((s, g))
        for s, g in seen:
            returns.setdefault(s, []).append(g)
        for s in range(1, 6):
            want = np.mean(returns[s]) if s in returns else 0.5
            assert end.v[s] == pytest.approx(want, abs=1e-12), (end.iteration, s)
    assert len(returns) == 5  # every state was visited by the end
    if not first_visit:  # revisits happened, so every-visit means differ from first-visit's
        assert any(len(v) > 12 for v in returns.values())


def test_the_explain_panel_reads_a_monte_carlo_update():
    """The explain panel of V(A) after the every-visit episode: the return 2.5625 of visit 3,
    error 0.9375, alpha 1/3, new value 1.9375, and v_pi(A) = 8/3 from the model."""
    mdp = loop()
    p = options(MC.params + (MC.runs,), episodes=1, first_visit=False, **LOOP)
    n_snaps = len(run(MC, mdp, episodes=1, first_visit=False, **LOOP))
    out = MC.explain(MC, mdp, p, 0, 0, n_snaps)
    lines = {line["name"]: line["value"] for line in out["lines"]}
    assert lines["return G"] == 2.5625 and lines["error"] == 0.9375
    assert lines["step size α"] == pytest.approx(1 / 3)
    assert lines["new V(S)"] == pytest.approx(1.9375)
    assert lines["exact v_π(S)"] == pytest.approx(8 / 3)
    assert out["equation"] == "V(S) ← V(S) + α [G − V(S)]"
    assert "G = 2.5625 (visit 3; with α = 1/n this is the running average" in out["context"]


# --- off-policy Monte Carlo control (S&B 5.7) ------------------------------------------------


def two_choices():
    """Two decisions, each between x and y, rewards that name the choice: in 0, x pays 1 and y
    pays 2 (both go to 1); in 1, x pays 4 or 64 and y pays 8 or 32 (even odds; both end the
    episode). An episode's return tells which actions it took and what they paid; the noisy
    second rewards make the greedy action in 1 change now and then."""
    model = {0: {0: [(1.0, 1, 1.0, False)], 1: [(1.0, 1, 2.0, False)]},
             1: {0: [(0.5, 2, 4.0, True), (0.5, 2, 64.0, True)],
                 1: [(0.5, 2, 8.0, True), (0.5, 2, 32.0, True)]},
             2: {0: [(1.0, 2, 0.0, True)], 1: [(1.0, 2, 0.0, True)]}}
    return from_model(model, start=[1.0, 0.0, 0.0], action_labels=("x", "y"))


def b_prob(q_row, a, epsilon):
    """b(a|s) of the epsilon-greedy behaviour: epsilon/|A| plus (1 - epsilon) shared by the
    greedy actions."""
    best = [i for i, x in enumerate(q_row) if x == max(q_row)]
    return epsilon / len(q_row) + ((1 - epsilon) / len(best) if a in best else 0.0)


def off_policy_by_hand(episodes, epsilons, gamma):
    """The book's box over the decoded episodes: C <- C + W, Q <- Q + W/C (G - Q), stop at an
    action that is not greedy, W <- W / b(A|S). Returns Q after each episode, and how often
    the behaviour's action was greedy when chosen (where one action was best), and how often
    an action explored (not greedy when chosen) became greedy by its update, so that its
    weight 1/b(A|S) = |A| / epsilon carried the pass on."""
    q, c = np.zeros((3, 2)), np.zeros((3, 2))
    out, greedy, explored_on = [], [], 0
    for steps, epsilon in zip(episodes, epsilons, strict=True):
        probs = [b_prob(list(q[s]), a, epsilon) for s, a, _ in steps]  # b of the episode's Q
        chosen = [(q[s, a] == q[s].max(), (q[s] == q[s].max()).sum() == 1) for s, a, _ in steps]
        greedy += [(epsilon, was) for was, unique in chosen if unique]
        g, w = 0.0, 1.0
        for (s, a, r), b, (was, _) in zip(reversed(steps), reversed(probs), reversed(chosen),
                                          strict=True):
            g = gamma * g + r
            c[s, a] += w
            q[s, a] += w / c[s, a] * (g - q[s, a])
            if q[s, a] != q[s].max():
                break
            explored_on += not was
            w /= b
        out.append(q.copy())
    return out, greedy, explored_on


def decode(ret):
    """The steps (s, a, r) of an episode of ``two_choices`` from its return."""
    for r1 in (1.0, 2.0):
        for r2 in (4.0, 64.0, 8.0, 32.0):
            if r1 + r2 == ret:
                return [(0, int(r1 == 2.0), r1), (1, int(r2 in (8.0, 32.0)), r2)]
    raise AssertionError(ret)


OFF = ALGORITHMS["mc_off_policy_control"]


def test_off_policy_control_first_episode_by_hand():
    """From Q = 0 every action is greedy (b = 1/2 each, whatever epsilon). Say the episode
    is 0 -x-> 1 -y-> end, rewards 1 and 8, gamma = 1/2. Backwards: t = 1: G = 8, C(1,y) = 1,
    Q(1,y) = 0 + 1/1 (8 - 0) = 8, greedy, W = 1 / (1/2) = 2; t = 0: G = 1 + 4 = 5,
    C(0,x) = 2, Q(0,x) = 0 + 2/2 (5 - 0) = 5."""
    mdp = two_choices()
    for seed in range(100):
        ends = run(OFF, mdp, seed=seed, episodes=1, gamma=0.5, epsilon=0.5)
        if ends[0].metrics["episode_return"] == 9.0:
            break
    else:
        pytest.fail("no seed gave the episode x (1), y (8)")
    q = np.asarray(ends[0].q)
    assert q[1, 1] == 8.0 and q[0, 0] == 5.0
    assert q[0, 1] == q[1, 0] == 0.0
    assert ends[0].note == "Episode 1: return 9 in 2 steps; it reached a terminal state"


def test_off_policy_control_is_the_weighted_importance_sampling_box():
    """Every episode's Q against the box recomputed from the episodes the run reports, with
    epsilon decaying from 1 to 0.2 (so b, and the weights, change from episode to episode):
    the weight W grows by 1/b only while the action taken is greedy, C accumulates W, and the
    step is W / C; and the actions follow b. Kills: W multiplied by b, C not accumulated, the
    stop at a non-greedy action removed, b(A|S) of the wrong action share, epsilon not the
    schedule's, actions drawn from another policy than the b the weights assume."""
    mdp = two_choices()
    given = {"gamma": 0.5, "epsilon": 1.0, "epsilon_schedule": "linear", "epsilon_min": 0.2,
             "epsilon_decay": 0.5, "episodes": 160}
    ends = run(OFF, mdp, seed=1, **given)
    assert [e.iteration for e in ends] == list(range(1, 161))
    epsilons = [max(0.2, 1.0 + min(1.0, (k - 1) / 80) * (0.2 - 1.0)) for k in range(1, 161)]
    assert [e.metrics["epsilon"] for e in ends] == pytest.approx(epsilons, abs=1e-15)
    episodes = [decode(e.metrics["episode_return"]) for e in ends]
    for e in ends:
        assert e.metrics["episode_length"] == 2 and e.note.endswith("reached a terminal state")
    hand, greedy, explored_on = off_policy_by_hand(episodes, epsilons, 0.5)
    for i, (e, q) in enumerate(zip(ends, hand, strict=True)):
        assert np.asarray(e.q)[:2] == pytest.approx(q[:2], rel=1e-12, abs=1e-12), i
    # The episodes cover the cases: each action in each state, an explored action that went
    # on to carry the weight back (its b is epsilon / 2, not the greedy share).
    firsts = [ep[0][1] for ep in episodes]
    seconds = [ep[1][1] for ep in episodes]
    assert 0 < sum(firsts) < 160 and 0 < sum(seconds) < 160
    assert explored_on > 0
    # While epsilon is near 1 the behaviour is near uniform: each action about half the time.
    assert abs(np.mean(firsts[:20]) - 0.5) < 4 * 0.5 / np.sqrt(20)
    # Once epsilon is 0.2 the behaviour is greedy with probability 0.9 (binomial, 4 sd).
    late = [was for eps, was in greedy if eps == 0.2]
    assert len(late) > 100
    assert abs(np.mean(late) - 0.9) < 4 * np.sqrt(0.9 * 0.1 / len(late))
    assert ends[-1].status == "budget_exhausted"
    assert ends[-1].results["outcome"] == "finished: 160 episodes"


def test_off_policy_control_with_tied_greedy_actions_at_the_start():
    """Constant epsilon = 0.5: in the first episodes both actions are greedy (Q = 0), so
    b(A|S) = 0.25 + 0.5 / 2 = 0.5 for either, and those episodes' weights enter the later
    weighted averages; Q after every episode is the box's, recomputed by hand."""
    mdp = two_choices()
    ends = run(OFF, mdp, seed=4, gamma=0.5, epsilon=0.5, episodes=40)
    episodes = [decode(e.metrics["episode_return"]) for e in ends]
    hand, _, _ = off_policy_by_hand(episodes, [0.5] * 40, 0.5)
    for i, (e, q) in enumerate(zip(ends, hand, strict=True)):
        assert np.asarray(e.q)[:2] == pytest.approx(q[:2], rel=1e-12, abs=1e-12), i


def test_off_policy_control_breaks_greedy_ties_at_random():
    """With Q = 0 both actions are greedy; with epsilon = 0 the first action is still either,
    about half the time each over 60 seeds (binomial: at least 15 of each, 4 sd)."""
    mdp = two_choices()
    firsts = [decode(run(OFF, mdp, seed=seed, episodes=1, epsilon=0.0)[0]
                     .metrics["episode_return"])[0][1] for seed in range(60)]
    assert 15 <= sum(firsts) <= 45


def test_off_policy_control_episodes_cut_at_the_step_limit():
    """max_steps = 1 cuts every episode after its first step: length 1, not terminated, and
    Q(0, A_0) is the average of its first rewards alone (G = R_1; W stays 1 in one step)."""
    mdp = two_choices()
    ends = run(OFF, mdp, seed=0, episodes=30, epsilon=0.5, max_steps=1)
    for e in ends:
        assert e.metrics["episode_length"] == 1
        assert e.note.endswith("it was cut at 1 step")
    q = np.asarray(ends[-1].q)
    assert q[0, 0] in (0.0, 1.0) and q[0, 1] in (0.0, 2.0) and q[1].tolist() == [0.0, 0.0]
    assert {e.metrics["episode_return"] for e in ends} == {1.0, 2.0}


# --- off-policy prediction's checks (S&B 5.5: coverage) -------------------------------------


def check_off_policy(policy, behaviour, episodes=10, runs=1, max_episodes=10**6):
    from rl_core.envs.one_state import one_state

    alg = ALGORITHMS["mc_off_policy_prediction"]
    values = {"policy": policy, "behaviour": behaviour, "episodes": episodes, "runs": runs}
    alg.check(values, one_state(), type("Limits", (), {"max_episodes": max_episodes})())


@pytest.mark.parametrize("policy, behaviour", [("left", "random"), ("left", "left"),
                                                ("random", "random")])
def test_off_policy_prediction_accepts_a_behaviour_that_covers_the_target(policy, behaviour):
    """b covers pi when b(a|s) > 0 wherever pi(a|s) > 0: a b that is pi itself does too."""
    check_off_policy(policy, behaviour)


def test_off_policy_prediction_refuses_what_its_checks_name():
    """Coverage (naming the action and the state b never takes), unknown policy names, and
    runs x episodes over the limit, each a ParamError naming its parameter."""
    from rl_core.core.protocol import ParamError

    with pytest.raises(ParamError) as e:
        check_off_policy("random", "left")
    assert (e.value.param, e.value.value) == ("behaviour", "left")
    assert e.value.message == ("the behaviour policy left never takes right in s, which the "
                               "target policy random takes (coverage, S&B section 5.5)")
    for policy, behaviour, param in (("nope", "random", "policy"),
                                     ("left", "nope", "behaviour")):
        with pytest.raises(ParamError) as e:
            check_off_policy(policy, behaviour)
        assert e.value.param == param and "must be one of random, left" in e.value.message
    with pytest.raises(ParamError) as e:
        check_off_policy("left", "random", episodes=600, runs=2, max_episodes=1000)
    assert e.value.param == "episodes" and "1200 is over the limit of 1000" in e.value.message
