"""Temporal-difference learning (S&B chapter 6): TD(0), Sarsa, Q-learning, Expected Sarsa,
Double Q-learning. Each algorithm is one generator that reads like the book's boxed pseudocode.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from rl_core.mdp import TabularMDP
from rl_core.modelfree import ModelFreeParams, Tabular, finished
from rl_core.snapshot import Snapshot, frozen

TDParams = ModelFreeParams


def td0(mdp: TabularMDP, p: TDParams, rng: np.random.Generator,
        v_true: np.ndarray | None = None) -> Iterator[Snapshot]:
    """Tabular TD(0) prediction of the equiprobable random policy (S&B 6.1).

    With ``v_true`` each episode reports the RMS error over non-terminal states.
    """
    agent = Tabular(mdp, p, rng)
    v = [row[0] for row in agent.q]  # one value per state, starting at q0 (terminals at 0)
    n = [0] * mdp.n_states
    live = np.flatnonzero(~mdp.absorbing & ~mdp.terminal)
    total = 0
    for episode in range(1, p.episodes + 1):
        s = agent.sampler.reset()
        g, t, terminated = 0.0, 0, False
        while t < agent.limit:
            a = agent.random_action()
            s_next, r, terminated = agent.sampler.step(s, a)
            t, total = t + 1, total + 1
            g += r
            boot = 0.0 if terminated else v[s_next]  # terminal: no bootstrap
            td_target = r + p.gamma * boot
            n[s] += 1
            alpha = 1.0 / n[s] if p.alpha_schedule == "1/n" else p.alpha
            old = v[s]
            v[s] += alpha * (td_target - v[s])  # S&B eq. 6.2
            if p.granularity == "step":
                snap = agent.step_snapshot(episode, t, total, s, a, r, s_next, terminated)
                snap.transition.update(target=td_target, error=td_target - old, old=old,
                                       alpha=alpha, value=v[s], bootstrap=boot)
                yield snap
            s = s_next
            if terminated:
                break
        metrics = {}
        if v_true is not None:
            metrics["rms_error"] = float(np.sqrt(np.mean((np.array(v)[live] - v_true[live]) ** 2)))
        snap = agent.episode_snapshot(episode, total, g, t, terminated, finished(episode, p),
                                      v=frozen(np.array(v)), **metrics)
        yield snap


def _control(mdp: TabularMDP, p: TDParams, rng: np.random.Generator, method: str
             ) -> Iterator[Snapshot]:
    """Sarsa, Q-learning and Expected Sarsa differ only in their TD target."""
    agent = Tabular(mdp, p, rng)
    q, n_actions, gamma, limit = agent.q, mdp.n_actions, p.gamma, agent.limit
    env_step, policy, watch = agent.sampler.step, agent.epsilon_greedy, p.granularity == "step"
    constant_alpha, step_size = agent.constant_alpha, agent.step_size
    is_q_learning, is_sarsa = method == "q_learning", method == "sarsa"
    total = 0
    for episode in range(1, p.episodes + 1):
        epsilon = p.epsilon_at(episode)
        s = agent.sampler.reset()
        a = policy(q[s], epsilon)
        g, t, terminated = 0.0, 0, False
        while t < limit:
            s_next, r, terminated = env_step(s, a)
            t += 1
            g += r
            a_next = policy(q[s_next], epsilon)
            # The target is r + gamma * boot; the three differ only in the value of s'.
            if terminated:
                boot = 0.0  # terminal: no bootstrap
            elif is_q_learning:
                boot = max(q[s_next])  # S&B eq. 6.8
            elif is_sarsa:
                boot = q[s_next][a_next]  # S&B eq. 6.7
            else:  # expected_sarsa, S&B eq. 6.9: the expectation under epsilon-greedy
                row = q[s_next]
                boot = (1 - epsilon) * max(row) + epsilon * sum(row) / n_actions
            td_target = r + gamma * boot
            alpha = constant_alpha or step_size(s, a)
            old = q[s][a]
            q[s][a] = old + alpha * (td_target - old)
            if watch:
                yield agent.step_snapshot(episode, t, total + t, s, a, r, s_next, terminated,
                                          target=td_target, old=old, alpha=alpha,
                                          epsilon=epsilon, bootstrap=boot, a_next=a_next)
            s, a = s_next, a_next
            if terminated:
                break
        total += t
        # A cut at the step limit is truncation: the last update above bootstrapped from s'.
        yield agent.episode_snapshot(episode, total, g, t, terminated, finished(episode, p),
                                     epsilon=epsilon)


def sarsa(mdp: TabularMDP, p: TDParams, rng: np.random.Generator) -> Iterator[Snapshot]:
    """Sarsa: on-policy TD control (S&B 6.4)."""
    return _control(mdp, p, rng, "sarsa")


def q_learning(mdp: TabularMDP, p: TDParams, rng: np.random.Generator) -> Iterator[Snapshot]:
    """Q-learning: off-policy TD control (S&B 6.5)."""
    return _control(mdp, p, rng, "q_learning")


def expected_sarsa(mdp: TabularMDP, p: TDParams, rng: np.random.Generator
                   ) -> Iterator[Snapshot]:
    """Expected Sarsa (S&B 6.6), the expectation taken under the epsilon-greedy policy."""
    return _control(mdp, p, rng, "expected_sarsa")


def double_q_learning(mdp: TabularMDP, p: TDParams, rng: np.random.Generator
                      ) -> Iterator[Snapshot]:
    """Double Q-learning (S&B 6.7): two estimates, each evaluates the other's argmax."""
    agent = Tabular(mdp, p, rng)
    q1 = agent.q
    q2 = [row[:] for row in q1]
    total = 0
    for episode in range(1, p.episodes + 1):
        epsilon = p.epsilon_at(episode)
        s = agent.sampler.reset()
        g, t, terminated = 0.0, 0, False
        while t < agent.limit:
            both = [x + y for x, y in zip(q1[s], q2[s], strict=True)]
            a = agent.epsilon_greedy(both, epsilon)  # behave on Q1 + Q2
            s_next, r, terminated = agent.sampler.step(s, a)
            t, total = t + 1, total + 1
            g += r
            first = agent.sampler.uniform() < 0.5
            qa, qb = (q1, q2) if first else (q2, q1)
            if terminated:
                boot = 0.0  # terminal: no bootstrap
            else:
                a_star = agent.argmax(qa[s_next])  # one estimate picks, the other evaluates
                boot = qb[s_next][a_star]
            td_target = r + p.gamma * boot
            alpha = agent.step_size(s, a)
            old = qa[s][a]
            qa[s][a] += alpha * (td_target - qa[s][a])
            if p.granularity == "step":
                snap = agent.step_snapshot(episode, t, total, s, a, r, s_next, terminated,
                                           epsilon=epsilon, updated_estimate=1 if first else 2,
                                           bootstrap=boot)
                snap.transition.update(target=td_target, error=td_target - old, old=old,
                                       alpha=alpha, row=[(x + y) / 2 for x, y in
                                                         zip(q1[s], q2[s], strict=True)])
                yield snap
            s = s_next
            if terminated:
                break
        # What a learner sees is the average of the two estimates.
        agent.q = [[(x + y) / 2 for x, y in zip(r1, r2, strict=True)] for r1, r2 in zip(q1, q2,
                                                                                 strict=True)]
        yield agent.episode_snapshot(episode, total, g, t, terminated, finished(episode, p),
                                     epsilon=epsilon)
        agent.q = q1
