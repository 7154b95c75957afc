"""First-visit (or every-visit) Monte Carlo prediction (S&B section 5.1), of the equiprobable
random policy."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core import modelfree as mf
from rl_core.algorithms._explain_update import explain_update
from rl_core.algorithms._mc import backward, generate, returns
from rl_core.mdp import TabularMDP
from rl_core.protocol import Algorithm, register
from rl_core.snapshot import Snapshot, readonly


def mc_prediction(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
                  ) -> Iterator[Snapshot]:
    """The book's box "First-visit MC prediction, for estimating V ≈ v_pi" (every-visit with
    ``first_visit`` off; a constant alpha instead of averages with ``alpha_schedule``)."""
    pi = readonly(mdp.policy(p.policy))
    agent = mf.Learner(mdp, p, gen, evaluating=pi)
    exact = dp.exact_values(mdp, pi, p.gamma)
    live = np.flatnonzero(~mdp.absorbing & ~mdp.terminal)
    watch = p.granularity == "step"
    batch = mf.Batch(mdp.n_states, p.gamma) if p.batch else None  # S&B 6.3
    for episode in range(1, p.episodes + 1):
        # Generate an episode following pi: S0, A0, R1, S1, A1, R2, ..., S_{T-1}, A_{T-1}, R_T
        steps, terminated = yield from generate(agent, episode, agent.start(),
                                                agent.random_action, watch=watch)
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
    mf.repeat(mc_prediction), curves=mf.ERROR_CURVES + mf.RETURN_CURVES, counters=mf.COUNTERS,
    explain=explain_update, prediction=True,
    runs=mf.RUNS, check=mf.check_prediction, granularities=("step", "episode")))
