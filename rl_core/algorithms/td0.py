"""Tabular TD(0) prediction (S&B section 6.1) of a named policy (the equiprobable random one,
or an environment's own: Blackjack's stick_20)."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core import modelfree as mf
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, register
from rl_core.core.snapshot import Snapshot, readonly
from rl_core.modelfree.explain import explain_update
from rl_core.modelfree.lockstep import td_prediction


def td0(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator) -> Iterator[Snapshot]:
    """The book's box "Tabular TD(0) for estimating v_pi", pi the named policy. Each episode
    reports its RMS error against the exact v_pi, where that exists."""
    pi = readonly(mdp.policy(p.policy))
    agent = mf.Learner(mdp, p, gen, evaluating=pi, of_next="V(S′)", td=True)
    v = agent.v  # V(s), starting at q0 (terminal states at 0)
    # what the overlays show: N(s, a) (flat, at s * n_a + a) and each state's last TD error
    visits, n_a, td_error = agent.visits, mdp.n_actions, agent.td_error
    exact = dp.exact_values(mdp, pi, p.gamma)
    live = np.flatnonzero(~mdp.absorbing & ~mdp.terminal)
    batch = mf.Batch(mdp.n_states, p.gamma) if p.batch else None  # S&B 6.3
    for episode in range(1, p.episodes + 1):
        s = agent.start()  # Initialize S
        g, t, terminated = 0.0, 0, False
        while t < agent.limit:  # Loop for each step of episode
            a = agent.policy_action(s)  # A <- action given by pi for S
            s_next, r, terminated = agent.env_step(s, a)  # Take action A, observe R, S'
            visits[s * n_a + a] += 1
            t += 1
            g += r
            bootstrap = 0.0 if terminated else v[s_next]  # terminal: no bootstrap
            target = r + p.gamma * bootstrap
            alpha, old = agent.alpha(s, 0), v[s]
            delta = target - old  # the TD error (S&B eq. 6.5)
            td_error[s] = delta
            if batch is None:
                v[s] = old + alpha * delta  # S&B eq. 6.2
            else:
                batch.transition(s, r, s_next, terminated)  # learnt from after the episode
            if p.granularity == "step":
                yield agent.td_update(episode, t, s, a, r, s_next, terminated, target, old,
                                      alpha, bootstrap)
            s = s_next  # S <- S'
            if terminated:
                break
        if batch is not None:
            batch.td_values(v)  # sweep the whole batch until V converges (its fixed point)
        yield agent.episode_end(episode, g, t, terminated, **mf.rms_error(v, exact, live))


register(Algorithm(
    "td0", "TD(0)", "TD prediction of a named policy", "S&B 6.1", "mdp",
    mf.PREDICTION, mf.repeat(td0, many=td_prediction),
    curves=mf.ERROR_CURVES + mf.RETURN_CURVES, counters=mf.COUNTERS, explain=explain_update,
    prediction=True, runs=mf.RUNS,
    hidden=mf.HIDDEN, check=mf.check_prediction, granularities=("step", "episode"),
    overlays=mf.TD_OVERLAYS))
