"""First-visit (or every-visit) Monte Carlo prediction (S&B section 5.1) of a named policy
(the equiprobable random one, or an environment's own: Blackjack's stick_20)."""

from __future__ import annotations

import functools
from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core import modelfree as mf
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register
from rl_core.core.snapshot import Snapshot, readonly
from rl_core.modelfree.blocks import in_blocks
from rl_core.modelfree.explain import explain_update
from rl_core.modelfree.mc import backward, replay, returns


def mc_prediction(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator,
                  blocks: bool = False) -> Iterator[Snapshot]:
    """The book's box "First-visit MC prediction, for estimating V ≈ v_pi" (every-visit with
    ``first_visit`` off; a constant alpha instead of averages with ``alpha_schedule``).
    With ``blocks``, a run shown episode by episode may yield blocks (Snapshot.block)."""
    pi = readonly(mdp.policy(p.policy))
    agent = mf.Learner(mdp, p, gen, evaluating=pi)
    exact = dp.exact_values(mdp, pi, p.gamma)
    live = np.flatnonzero(~mdp.absorbing & ~mdp.terminal)
    watch = p.granularity == "step"
    if not (watch or p.batch or mdp.indicators):  # shown episode by episode: the fast path,
        yield from in_blocks(agent, pi, exact, live, blocks)  # this box a block at a time
        return
    batch = mf.Batch(mdp.n_states, p.gamma) if p.batch else None  # S&B 6.3
    episodes = agent.sampler.episodes(pi, agent.limit)  # pi is fixed: simulated in blocks
    for episode in range(1, p.episodes + 1):
        # Generate an episode following pi: S0, A0, R1, S1, A1, R2, ..., S_{T-1}, A_{T-1}, R_T
        steps, terminated = yield from replay(agent, episode, next(episodes), watch=watch)
        if batch is None:
            yield from backward(agent, steps, episode, per_state=True,
                                first_visit=p.first_visit, watch=watch)
        else:  # keep the episode's returns; V becomes their means (the batch's fixed point)
            for s, g in returns(steps, p.gamma, p.first_visit):
                batch.visit(s, g)
            batch.mc_values(agent.v)
        yield agent.episode_end(episode, sum(r for _, _, r in steps), len(steps), terminated,
                                **mf.rms_error(agent.v, exact, live))


register(Algorithm(
    "mc_prediction", "Monte Carlo prediction", "averages of returns of a named policy",
    "S&B 5.1", "mdp",
    (mf.GAMMA, mf.ALPHA, mf.MC_ALPHA_SCHEDULE, mf.V0, mf.EPISODES, mf.MAX_STEPS, mf.BATCH,
     mf.GRANULARITY, mf.FIRST_VISIT, mf.POLICY),
    mf.repeat(mc_prediction), run_blocks=mf.repeat(
        functools.partial(mc_prediction, blocks=True), blocks=True),
    curves=mf.ERROR_CURVES + mf.RETURN_CURVES, counters=mf.COUNTERS,
    explain=explain_update, prediction=True,
    runs=mf.RUNS, hidden=mf.HIDDEN, check=mf.check_prediction, granularities=("step", "episode"),
    overlays=mf.MC_OVERLAYS))
