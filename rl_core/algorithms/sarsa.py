"""Sarsa: on-policy TD control (S&B section 6.4)."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import modelfree as mf
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register
from rl_core.core.snapshot import Snapshot
from rl_core.modelfree.explain import explain_update


def sarsa(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator) -> Iterator[Snapshot]:
    """The book's box "Sarsa (on-policy TD control) for estimating Q ≈ q*"."""
    agent = mf.Learner(mdp, p, gen, of_next="Q(S′, A′)", td=True)
    q, policy, watch = agent.q, agent.epsilon_greedy, p.granularity == "step"
    # what the overlays show: N(s, a) (flat, at s * n_a + a) and each state's last TD error
    visits, n_a, td_error = agent.visits, mdp.n_actions, agent.td_error
    for episode in range(1, p.episodes + 1):  # Loop for each episode:
        epsilon = mf.epsilon_at(p, episode)
        s = agent.start()  # Initialize S
        a = policy(s, epsilon)  # Choose A from S using the epsilon-greedy policy
        g, t, terminated = 0.0, 0, False
        while t < agent.limit:  # Loop for each step of episode:
            s_next, r, terminated = agent.env_step(s, a)  # Take action A, observe R, S'
            visits[s * n_a + a] += 1
            t, g = t + 1, g + r
            a_next = policy(s_next, epsilon)  # Choose A' from S' (epsilon-greedy)
            bootstrap = 0.0 if terminated else q[s_next][a_next]  # terminal: no bootstrap
            target = r + p.gamma * bootstrap
            alpha, old = agent.alpha(s, a), q[s][a]
            delta = target - old  # the TD error
            q[s][a] = old + alpha * delta  # S&B eq. 6.7
            td_error[s] = delta
            if watch:
                yield agent.td_update(episode, t, s, a, r, s_next, terminated, target, old,
                                      alpha, bootstrap, a_next=a_next, epsilon=epsilon)
            s, a = s_next, a_next  # S <- S'; A <- A'
            if terminated:
                break
        yield agent.episode_end(episode, g, t, terminated, epsilon=epsilon)

def lockstep_update(L, rows, s, a, r, s_next, terminated, epsilon, a_next) -> None:
    """The box's update for many runs at once (modelfree/lockstep.py): target
    R + gamma Q(S', A'), A' chosen before it; no bootstrap at a terminal state."""
    bootstrap = np.where(terminated, 0.0, L.q[rows, s_next, a_next])
    L.update(L.q, rows, s, a, r + L.p.gamma * bootstrap, L.alpha(rows, s, a))


register(Algorithm(
    "sarsa", "Sarsa", "on-policy TD control", "S&B 6.4", "mdp", mf.CONTROL, mf.repeat(
        sarsa, lockstep=mf.Update(lockstep_update, on_policy=True, target="next_action")),
    curves=mf.RETURN_CURVES, counters=mf.COUNTERS, explain=explain_update, runs=mf.RUNS,
    hidden=mf.HIDDEN, check=mf.check_budget, granularities=("step", "episode"),
    overlays=mf.TD_OVERLAYS))
