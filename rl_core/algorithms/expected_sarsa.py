"""Expected Sarsa (S&B section 6.6), the expectation taken under the epsilon-greedy policy."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import modelfree as mf
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register
from rl_core.core.snapshot import Snapshot
from rl_core.modelfree.explain import explain_update


def expected_sarsa(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
                   ) -> Iterator[Snapshot]:
    """Q-learning's loop with the max replaced by the expectation of Q(S', .) under the
    epsilon-greedy policy (S&B eq. 6.9); the action is chosen at the top of the loop."""
    agent = mf.Learner(mdp, p, gen, of_next="Σₐ π(a|S′) Q(S′, a)", td=True)
    q, policy, watch = agent.q, agent.epsilon_greedy, p.granularity == "step"
    # what the overlays show: N(s, a) (flat, at s * n_a + a) and each state's last TD error
    visits, n_a, td_error = agent.visits, mdp.n_actions, agent.td_error
    for episode in range(1, p.episodes + 1):
        epsilon = mf.epsilon_at(p, episode)
        s = agent.start()  # Initialize S
        g, t, terminated = 0.0, 0, False
        while t < agent.limit:
            a = policy(s, epsilon)  # Choose A from S using the epsilon-greedy policy
            s_next, r, terminated = agent.env_step(s, a)  # Take action A, observe R, S'
            visits[s * n_a + a] += 1
            t, g = t + 1, g + r
            # sum_a pi(a|S') Q(S', a); terminal: no bootstrap
            bootstrap = 0.0 if terminated else agent.expected(s_next, epsilon)
            target = r + p.gamma * bootstrap
            alpha, old = agent.alpha(s, a), q[s][a]
            delta = target - old  # the TD error
            q[s][a] = old + alpha * delta  # S&B eq. 6.9
            td_error[s] = delta
            if watch:
                yield agent.td_update(episode, t, s, a, r, s_next, terminated, target, old,
                                      alpha, bootstrap, epsilon=epsilon)
            s = s_next
            if terminated:
                break
        yield agent.episode_end(episode, g, t, terminated, epsilon=epsilon)

def lockstep_update(L, rows, s, a, r, s_next, terminated, epsilon, a_next) -> None:
    """The box's update for many runs at once (modelfree/lockstep.py): target
    R + gamma sum_a pi(a|S') Q(S', a), no bootstrap at a terminal state."""
    bootstrap = np.where(terminated, 0.0, L.expected(rows, s_next, epsilon))
    L.update(L.q, rows, s, a, r + L.p.gamma * bootstrap, L.alpha(rows, s, a))


register(Algorithm(
    "expected_sarsa", "Expected Sarsa", "the expectation under ε-greedy", "S&B 6.6",
    "mdp", mf.CONTROL, mf.repeat(expected_sarsa,
                                  lockstep=mf.Update(lockstep_update, target="expected")),
    curves=mf.RETURN_CURVES,
    counters=mf.COUNTERS, explain=explain_update, runs=mf.RUNS,
    hidden=mf.HIDDEN, check=mf.check_budget,
    granularities=("step", "episode"),
    overlays=mf.TD_OVERLAYS))
