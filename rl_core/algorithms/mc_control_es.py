"""Monte Carlo ES, exploring starts (S&B section 5.3)."""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import modelfree as mf
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register
from rl_core.core.snapshot import Snapshot
from rl_core.modelfree.control_blocks import (
    compiled_exploring_starts,
    episode_blocks,
    finished,
)
from rl_core.modelfree.explain import explain_update
from rl_core.modelfree.mc import backward, generate


def mc_control_es(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
                  ) -> Iterator[Snapshot]:
    """The book's box "Monte Carlo ES (Exploring Starts), for estimating pi ≈ pi*": every
    episode starts from a random state-action pair, then follows the greedy policy.

    A greedy policy may never reach a terminal state; the step limit cuts such episodes.
    """
    agent = mf.Learner(mdp, p, gen)
    play = exploring_starts(agent, p.granularity == "step")
    for episode in range(1, p.episodes + 1):
        steps, terminated = yield from play(episode)
        yield agent.episode_end(episode, sum(r for _, _, r in steps), len(steps), terminated)


def exploring_starts(agent: mf.Learner, watch: bool
                     ) -> Callable[[int], Generator[Snapshot, None, tuple[list, bool]]]:
    """One episode of the box: its steps as snapshots when watched; it returns the steps
    and whether the episode terminated."""
    mdp, p = agent.mdp, agent.p
    starts = np.flatnonzero(~mdp.absorbing & ~mdp.terminal).tolist()

    def play(episode: int) -> Generator[Snapshot, None, tuple[list, bool]]:
        s0 = starts[int(agent.uniform() * len(starts))]  # Choose S0 and A0 randomly, such
        a0 = agent.random_action(s0)  # that every pair has probability > 0
        # Generate an episode from S0, A0, following pi (greedy in Q)
        steps, terminated = yield from generate(agent, episode, s0,
                                                lambda s: agent.argmax(agent.q[s]), a0,
                                                watch=watch)
        yield from backward(agent, steps, episode, per_state=False, first_visit=p.first_visit,
                            watch=watch)
        return steps, terminated

    return play


def mc_control_es_blocks(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
                         ) -> Iterator[Snapshot]:
    """The box's run shown episode by episode, as blocks of episodes (control_blocks.py)."""
    if p.granularity == "step" or mdp.indicators:
        yield from mc_control_es(mdp, p, gen)
        return
    agent = mf.Learner(mdp, p, gen)
    play = exploring_starts(agent, watch=False)
    yield from episode_blocks(agent, p.episodes, lambda episode: finished(play(episode)),
                              compiled=compiled_exploring_starts(agent))


register(Algorithm(
    "mc_control_es", "Monte Carlo ES", "exploring starts, greedy policy", "S&B 5.3", "mdp",
    (mf.GAMMA, mf.ALPHA, mf.MC_ALPHA_SCHEDULE, mf.Q0, mf.EPISODES, mf.MAX_STEPS,
     mf.FIRST_VISIT, mf.GRANULARITY),
    mf.repeat(mc_control_es), run_blocks=mf.repeat(mc_control_es_blocks, blocks=True),
    curves=mf.RETURN_CURVES, counters=mf.COUNTERS, explain=explain_update, runs=mf.RUNS,
    hidden=mf.HIDDEN, check=mf.check_budget, granularities=("step", "episode"),
    overlays=mf.MC_OVERLAYS))
