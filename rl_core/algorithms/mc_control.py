"""On-policy first-visit Monte Carlo control for epsilon-soft policies (S&B section 5.4)."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import modelfree as mf
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register
from rl_core.core.snapshot import Snapshot
from rl_core.modelfree.explain import explain_update
from rl_core.modelfree.mc import backward, generate


def mc_control(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
               ) -> Iterator[Snapshot]:
    """The book's box "On-policy first-visit MC control (for epsilon-soft policies)": the
    policy is epsilon-greedy in Q, so it keeps exploring without exploring starts."""
    agent = mf.Learner(mdp, p, gen)
    watch = p.granularity == "step"
    for episode in range(1, p.episodes + 1):
        epsilon = mf.epsilon_at(p, episode)
        # Generate an episode following pi (epsilon-greedy in Q)
        steps, terminated = yield from generate(
            agent, episode, agent.start(), lambda s, e=epsilon: agent.epsilon_greedy(s, e),
            watch=watch)
        yield from backward(agent, steps, episode, per_state=False, first_visit=p.first_visit,
                            watch=watch)
        yield agent.episode_end(episode, sum(r for _, _, r in steps), len(steps), terminated,
                                epsilon=epsilon)


register(Algorithm(
    "mc_control", "On-policy MC control", "first-visit, ε-soft", "S&B 5.4", "mdp",
    (mf.GAMMA, mf.ALPHA, mf.MC_ALPHA_SCHEDULE, mf.EPSILON, mf.EPSILON_SCHEDULE, mf.EPSILON_MIN,
     mf.EPSILON_DECAY, mf.Q0, mf.EPISODES, mf.MAX_STEPS, mf.GRANULARITY, mf.FIRST_VISIT),
    mf.repeat(mc_control), curves=mf.RETURN_CURVES, counters=mf.COUNTERS,
    explain=explain_update, runs=mf.RUNS,
    hidden=mf.HIDDEN, check=mf.check_budget, granularities=("step", "episode"),
    overlays=mf.MC_OVERLAYS))
