"""Off-policy Monte Carlo control by weighted importance sampling (S&B section 5.7)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import modelfree as mf
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register
from rl_core.core.snapshot import Snapshot
from rl_core.modelfree.control_blocks import episode_blocks


def mc_off_policy_control(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
                          ) -> Iterator[Snapshot]:
    """The book's box "Off-policy MC control, for estimating pi ≈ pi*": the target policy is
    greedy in Q; each episode follows b, epsilon-greedy in Q at the episode's start (soft,
    so it covers pi); backwards, C(S, A) <- C + W, Q(S, A) <- Q + W / C [G - Q], and the pass
    stops at the first action the greedy policy would not take (its weight would be 0)."""
    agent = mf.Learner(mdp, p, gen)  # its step sizes unused: the step size is W / C
    play = weighted_episodes(agent)
    for episode in range(1, p.episodes + 1):
        steps, terminated = play(episode)
        yield agent.episode_end(episode, sum(x[2] for x in steps), len(steps), terminated,
                                epsilon=mf.epsilon_at(p, episode))


def weighted_episodes(agent: mf.Learner) -> Callable[[int], tuple[list, bool]]:
    """One episode of the box and its backward pass: it returns the steps (S, A, R, b(A|S))
    and whether the episode terminated."""
    mdp, p, q, visits, n_a = agent.mdp, agent.p, agent.q, agent.visits, agent.mdp.n_actions
    behave = mf.soft_behaviour(q, agent.actions, agent.uniform)  # b, epsilon-greedy in Q
    c = [[0.0] * mdp.n_actions for _ in range(mdp.n_states)]

    def play(episode: int) -> tuple[list, bool]:
        epsilon = mf.epsilon_at(p, episode)
        # Generate an episode using b (epsilon-greedy), keeping b(A_t|S_t) of each step
        s, steps, terminated = agent.start(), [], False
        while len(steps) < agent.limit:
            a, b_prob = behave(s, epsilon)
            s_next, r, terminated = agent.env_step(s, a)
            steps.append((s, a, r, b_prob))
            visits[s * n_a + a] += 1  # the actions taken, for the overlay
            if terminated:
                break
            s = s_next
        g, w = 0.0, 1.0
        for s, a, r, b_prob in reversed(steps):  # Loop for each step, t = T-1, ..., 0
            g = p.gamma * g + r  # G <- gamma G + R_{t+1}
            c[s][a] += w  # C(S_t, A_t) <- C + W
            q[s][a] += w / c[s][a] * (g - q[s][a])  # Q <- Q + W / C [G - Q]
            if q[s][a] != max(q[s]):  # pi(S_t) = argmax_a Q(S_t, a); if A_t != pi(S_t):
                break  # exit the inner loop (the greedy policy has weight 0 from here)
            w /= b_prob  # W <- W / b(A_t|S_t): pi(A_t|S_t) is 1
        return steps, terminated

    return play


def mc_off_policy_control_blocks(mdp: TabularMDP, p: SimpleNamespace,
                                 gen: np.random.Generator) -> Iterator[Snapshot]:
    """The box's run as blocks of episodes (control_blocks.py)."""
    if mdp.indicators:
        yield from mc_off_policy_control(mdp, p, gen)
        return
    agent = mf.Learner(mdp, p, gen)
    yield from episode_blocks(agent, p.episodes, weighted_episodes(agent),
                              lambda episode: {"epsilon": mf.epsilon_at(p, episode)})


register(Algorithm(
    "mc_off_policy_control", "Off-policy MC control", "weighted importance sampling, "
    "epsilon-soft behaviour", "S&B 5.7", "mdp",
    (mf.GAMMA, mf.EPSILON, mf.EPSILON_SCHEDULE, mf.EPSILON_MIN, mf.EPSILON_DECAY, mf.Q0,
     mf.EPISODES, mf.MAX_STEPS),
    mf.repeat(mc_off_policy_control),
    run_blocks=mf.repeat(mc_off_policy_control_blocks, blocks=True),
    curves=mf.RETURN_CURVES, counters=mf.COUNTERS,
    runs=mf.RUNS, hidden=mf.HIDDEN, check=mf.check_budget, granularities=("episode",),
    overlays=mf.MC_OVERLAYS))
