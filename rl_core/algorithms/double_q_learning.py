"""Double Q-learning (S&B section 6.7): two estimates, each evaluates the other's argmax."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import modelfree as mf
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register
from rl_core.core.snapshot import Snapshot
from rl_core.modelfree.explain import explain_update


def double_q_learning(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
                      ) -> Iterator[Snapshot]:
    """The book's box "Double Q-learning, for estimating Q1 ≈ Q2 ≈ q*". What a learner sees
    (the table, arrows and V) is the average of the two estimates, (Q1 + Q2) / 2."""
    agent = mf.Learner(mdp, p, gen, td=True)
    # what the overlays show: N(s, a) (flat, at s * n_a + a) and each state's last TD error
    visits, n_a, td_error = agent.visits, mdp.n_actions, agent.td_error
    q1, q2 = [row[:] for row in agent.q], [row[:] for row in agent.q]
    shown, watch = agent.q, p.granularity == "step"
    for episode in range(1, p.episodes + 1):
        epsilon = mf.epsilon_at(p, episode)
        s = agent.start()  # Initialize S
        g, t, terminated = 0.0, 0, False
        while t < agent.limit:
            a = agent.epsilon_greedy(s, epsilon)  # epsilon-greedy in Q1 + Q2 (shown = their mean)
            s_next, r, terminated = agent.env_step(s, a)  # Take action A, observe R, S'
            visits[s * n_a + a] += 1
            t, g = t + 1, g + r
            first = agent.uniform() < 0.5  # With probability 0.5: update Q1, else Q2
            qa, qb = (q1, q2) if first else (q2, q1)
            if terminated:
                bootstrap = 0.0  # terminal: no bootstrap
            else:
                a_star = agent.argmax(qa[s_next])  # one estimate picks the action ...
                bootstrap = qb[s_next][a_star]  # ... the other evaluates it
            target = r + p.gamma * bootstrap
            alpha, old = agent.alpha(s, a), qa[s][a]
            delta = target - old  # the TD error of the estimate updated
            qa[s][a] = old + alpha * delta  # S&B eq. 6.10
            td_error[s] = delta
            shown[s][a] = (q1[s][a] + q2[s][a]) / 2
            if watch:
                mine = 1 if first else 2
                yield agent.td_update(episode, t, s, a, r, s_next, terminated, target, old,
                                      alpha, bootstrap, updated_estimate=mine, epsilon=epsilon,
                                      of_next=f"Q{3 - mine}(S′, argmaxₐ Q{mine}(S′, a))")
            s = s_next
            if terminated:
                break
        yield agent.episode_end(episode, g, t, terminated, epsilon=epsilon)

def lockstep_update(L, rows, s, a, r, s_next, terminated, epsilon, a_next) -> None:
    """The box's update for many runs at once (modelfree/lockstep.py): each run's coin
    picks the estimate to update, which picks the action the other one evaluates."""
    q1, q2 = L.estimates
    first = L.uniform(rows) < 0.5  # With probability 0.5: update Q1, else Q2
    bootstrap = np.zeros(len(rows))
    for mine, qa, qb in ((first, q1, q2), (~first, q2, q1)):
        live = mine & ~terminated  # terminal: no bootstrap
        if live.any():
            a_star = L.argmax(rows[live], qa[rows[live], s_next[live]])
            bootstrap[live] = qb[rows[live], s_next[live], a_star]
    target, alpha = r + L.p.gamma * bootstrap, L.alpha(rows, s, a)
    for mine, qa in ((first, q1), (~first, q2)):
        L.update(qa, rows[mine], s[mine], a[mine], target[mine], alpha[mine])
    L.q[rows, s, a] = (q1[rows, s, a] + q2[rows, s, a]) / 2


register(Algorithm(
    "double_q_learning", "Double Q-learning", "two estimates, no maximisation bias", "S&B 6.7",
    "mdp", mf.CONTROL, mf.repeat(double_q_learning,
                                  lockstep=mf.Update(lockstep_update, estimates=2,
                                                    target="double")),
    curves=mf.RETURN_CURVES,
    counters=mf.COUNTERS, explain=explain_update, runs=mf.RUNS,
    hidden=mf.HIDDEN, check=mf.check_budget,
    granularities=("step", "episode"),
    overlays=mf.TD_OVERLAYS))
