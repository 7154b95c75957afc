"""Off-policy Monte Carlo prediction by importance sampling (S&B sections 5.5-5.6), ordinary or
weighted, incremental."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import modelfree as mf
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, Curve, Param, ParamError, register
from rl_core.core.snapshot import Snapshot
from rl_core.modelfree import importance

SAMPLING = Param("sampling", "choice", "ordinary", "importance sampling: ordinary (the average of "
                 "rho G, eq. 5.5) or weighted (rho-weighted average, eq. 5.6)",
                 choices=("ordinary", "weighted"))
BEHAVIOUR = mf.POLICY.but(name="behaviour", default="random", help="the behaviour policy b that "
                          "generates the episodes (a policy the environment names)")
TARGET = mf.POLICY.but(help="the target policy pi whose values are estimated")
EPISODES = mf.EPISODES.but(default=10_000)


def mc_off_policy_prediction(mdp: TabularMDP, p: SimpleNamespace, seed: int
                             ) -> Iterator[Snapshot]:
    """Estimate v_pi from episodes of b. Run 0 keeps the book's incremental table for every
    state (first visits, S&B section 5.6 with V for Q): backwards, G <- gamma G + R_{t+1},
    W <- W pi(A_t|S_t) / b(A_t|S_t); ordinary: V(S_t) <- V + (W G - V) / N(S_t); weighted:
    C(S_t) <- C + W, V(S_t) <- V + W / C (G - V). The curves follow each run's estimate of the
    start state's value, rho_{0:T-1} G_0 averaged (ordinary) or rho-weighted (weighted) over
    episodes, which for a fixed start state is run 0's V(S_0) (every run at once:
    ``importance.Runs``)."""
    pi, b = mdp.policy(p.policy), mdp.policy(p.behaviour)
    ratio = importance.ratios(pi, b)  # pi(a|s) / b(a|s); b covers pi (checked)
    runs = importance.Runs(mdp, p, pi, b, ratio, np.random.default_rng(seed))
    weighted, ratio_l = p.sampling == "weighted", ratio.tolist()
    v, n_or_c = [0.0] * mdp.n_states, [0.0] * mdp.n_states  # run 0's table
    visits = [0] * (mdp.n_states * mdp.n_actions)  # run 0's N(s, a), for the overlay
    for episode, steps, metrics in runs.episodes():  # run 0's episodes of b
        g, big_w, first = 0.0, 1.0, {}
        for t, (s, a, _) in enumerate(steps):
            first.setdefault(s, t)
            visits[s * mdp.n_actions + a] += 1
        for t in range(len(steps) - 1, -1, -1):  # Loop for each step, t = T-1, ..., 0
            s, a, r = steps[t]
            g = p.gamma * g + r  # G <- gamma G + R_{t+1}
            big_w *= ratio_l[s][a]  # W <- W pi(A_t|S_t) / b(A_t|S_t)
            if first[s] != t:
                continue  # not the first visit of S_t in this episode
            if weighted:
                if big_w == 0.0:
                    continue  # a zero weight changes nothing
                n_or_c[s] += big_w  # C(S_t) <- C(S_t) + W
                v[s] += big_w / n_or_c[s] * (g - v[s])
            else:
                n_or_c[s] += 1  # N(S_t) <- N(S_t) + 1: zero weights count too
                v[s] += (big_w * g - v[s]) / n_or_c[s]
        yield runs.snapshot(episode, metrics, v, visits)


def check(v, problem, limits) -> None:
    mf.check_budget(v, problem, limits)
    mf.check_policy(v, problem, limits)
    mf.check_policy(v, problem, limits, name="behaviour")
    pi, b = problem.policy(v["policy"]), problem.policy(v["behaviour"])
    uncovered = np.argwhere((pi > 0) & (b == 0) & ~problem.absorbing[:, None])
    if uncovered.size:
        s, a = uncovered[0]
        raise ParamError("behaviour", f"the behaviour policy {v['behaviour']} never takes "
                         f"{problem.action_labels[a]} in {problem.state_name(s)}, which the "
                         f"target policy {v['policy']} takes (coverage, S&B section 5.5)",
                         v["behaviour"])


register(Algorithm(
    "mc_off_policy_prediction", "Off-policy MC prediction", "importance sampling: ordinary or "
    "weighted", "S&B 5.6", "mdp",
    (mf.GAMMA, SAMPLING, TARGET, BEHAVIOUR, EPISODES, mf.MAX_STEPS),
    mc_off_policy_prediction,
    curves=(Curve("estimate", "estimate of v(start)", "episode", log_x=True,
                  runs=True),
            Curve("squared_error", "squared error", "episode", panel="lower",
                  log_x=True)),
    counters={"episodes": "iteration"}, prediction=True, runs=mf.RUNS, check=check,
    granularities=("episode",),
    overlays=mf.MC_OVERLAYS))
