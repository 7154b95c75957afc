"""The model-free learner's pieces, each pinned by what a box relies on."""

from __future__ import annotations

import numpy as np

from rl_core.core.protocol import ALGORITHMS, load, options
from rl_core.envs.blackjack import blackjack
from rl_core.envs.maximization_bias import maximization_bias
from rl_core.envs.randomwalk import random_walk
from rl_core.modelfree import Learner
from rl_core.modelfree.episodes import Indicators

load()


def test_policy_action_is_the_evaluated_policy_and_random_action_the_equiprobable_one():
    """Kills: td0 following the equiprobable policy when told to evaluate stick_20 (the name
    random_action once hid that), or exploring starts drawn from the evaluated policy."""
    mdp = blackjack()
    pi = mdp.policy("stick_20")
    p = options(ALGORITHMS["td0"].params, policy="stick_20")
    agent = Learner(mdp, p, np.random.default_rng(0), evaluating=pi)
    live = np.flatnonzero(~mdp.absorbing)
    assert all(agent.policy_action(s) == int(pi[s].argmax()) for s in live)
    drawn = {agent.random_action(int(live[0])) for _ in range(200)}
    assert drawn == set(np.flatnonzero(mdp.allowed[live[0]]).tolist())
    td0 = ALGORITHMS["td0"]
    steps = [snap for snap in td0.run(mdp, options(td0.params, runs=1, policy="stick_20",
                                                     episodes=40, granularity="step"), 1)
             if snap.kind == "step"]
    assert steps and all(x.terms["a"] == int(pi[x.terms["s"]].argmax()) for x in steps)
    control = Learner(mdp, options(ALGORITHMS["sarsa"].params), np.random.default_rng(0))
    assert control.policy_action is None  # a control method evaluates no given policy


def test_indicators_mark_each_episodes_first_action_in_a_watched_state():
    ind = Indicators({"left": (0, 1), "right": (0, 0)})
    ind.mark(3, 1)  # not watched
    ind.mark(0, 1)
    ind.mark(0, 0)  # not the first action in state 0 this episode
    assert ind.take() == {"left": 1.0, "right": 0.0}
    assert ind.take() == {"left": 0.0, "right": 0.0}  # a new episode starts unseen


def test_an_environments_indicators_reach_the_episode_curves_through_the_learner():
    mdp = maximization_bias()
    assert mdp.indicators
    snaps = list(ALGORITHMS["q_learning"].run(mdp, options(ALGORITHMS["q_learning"].params,
                                                           runs=1, episodes=30), 2))
    for snap in (s for s in snaps if s.kind == "episode"):
        assert set(mdp.indicators) <= set(snap.metrics)
        assert all(snap.metrics[k] in (0.0, 1.0) for k in mdp.indicators)


def test_an_episode_end_given_v_shows_that_v_with_the_evaluated_policy():
    """episode_end's ``v``: a prediction run that keeps V elsewhere gives it, built when read.
    Kills: the learner's own table shown instead of the V given, V or pi under another name,
    the overlays left out."""
    mdp = random_walk(5)
    pi = mdp.policy("random")
    agent = Learner(mdp, options(ALGORITHMS["td0"].params, runs=1), np.random.default_rng(0),
                    evaluating=pi, td=True)
    kept = np.linspace(0.1, 0.9, mdp.n_states)  # not the table's v0
    read = []
    snap = agent.episode_end(1, 1.0, 3, True, v=lambda: read.append(1) or kept)
    assert not read  # built when read
    assert np.array_equal(snap.v, kept) and read == [1]
    assert snap.pi is pi
    assert snap.visits.shape == (mdp.n_states, mdp.n_actions) and snap.visits.sum() == 0
    assert snap.td_error.shape == (mdp.n_states,)
    assert snap.step == 3 and snap.metrics["episode_length"] == 3
