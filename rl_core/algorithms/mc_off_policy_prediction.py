"""Off-policy Monte Carlo prediction by importance sampling (S&B sections 5.5-5.6), ordinary or
weighted, incremental."""

from __future__ import annotations

from collections.abc import Iterator
from functools import partial
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core import modelfree as mf
from rl_core.core.explain import count
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import Algorithm, Curve, Param, ParamError, register
from rl_core.core.snapshot import Snapshot, readonly

SAMPLING = Param("sampling", "choice", "ordinary", "importance sampling: ordinary (the average of "
                 "rho G, eq. 5.5) or weighted (rho-weighted average, eq. 5.6)",
                 choices=("ordinary", "weighted"))
BEHAVIOUR = mf.POLICY.but(name="behaviour", default="random", help="the behaviour policy b that "
                          "generates the episodes (a policy the environment names)")
TARGET = mf.POLICY.but(help="the target policy pi whose values are estimated")
EPISODES = mf.EPISODES.but(default=10_000)
MAX_RUNS_SHOWN = 20  # per-run estimate curves offered in the result (Figure 5.4 shows ten)
CHUNK = 50_000  # trajectories generated together (episodes x runs)


class Sampling:
    """Episodes of a policy b side by side, vectorised: a step of every episode still going is
    one searchsorted into the model's cumulative probabilities (all rows laid end to end)."""

    def __init__(self, mdp: TabularMDP, b: np.ndarray, ratio: np.ndarray, gamma: float):
        self.mdp, self.ratio, self.gamma = mdp, ratio, gamma
        n_s, n_a, n_k = mdp.prob.shape
        # row r's cumulative probabilities shifted by r: one increasing array for every row;
        # the last slot of a row is exactly r + 1 so round-off never picks a padding slot
        cum_b = np.cumsum(b, axis=1)
        cum_b[np.arange(n_s), n_a - 1 - np.argmax(b[:, ::-1] > 0, axis=1)] = 1.0
        cum_b = np.minimum(cum_b, 1.0)
        self.cum_b = (cum_b + np.arange(n_s)[:, None]).ravel()
        cum_p = np.cumsum(mdp.prob, axis=2)
        last = n_k - 1 - np.argmax(mdp.prob[:, :, ::-1] > 0, axis=2)
        cum_p[np.arange(n_s)[:, None], np.arange(n_a)[None, :], last] = 1.0
        cum_p = np.minimum(cum_p, 1.0)
        self.cum_p = (cum_p + np.arange(n_s * n_a).reshape(n_s, n_a, 1)).ravel()
        self.flat = [x.ravel() for x in (mdp.next_state, mdp.reward, mdp.terminated)]
        self.n_a, self.n_k = n_a, n_k

    def run(self, n: int, gen: np.random.Generator, limit: int, keep_every: int
            ) -> tuple[np.ndarray, np.ndarray, list]:
        """rho_{0:T-1} and G_0 of ``n`` episodes, and the steps (episode, S, A, R) of every
        ``keep_every``-th episode (run 0's), in time order."""
        mdp = self.mdp
        s = gen.choice(mdp.n_states, size=n, p=mdp.start)
        idx = np.arange(n)
        rho, g0 = np.ones(n), np.zeros(n)
        kept: list = []
        discount = 1.0
        ns_f, r_f, t_f = self.flat
        for _ in range(limit):
            m = idx.size
            a = np.searchsorted(self.cum_b, s + gen.random(m), side="right") - s * self.n_a
            row = s * self.n_a + a
            j = np.searchsorted(self.cum_p, row + gen.random(m), side="right")
            r, ends = r_f[j], t_f[j]
            rho[idx] *= self.ratio[s, a]
            g0[idx] += discount * r
            mine = idx % keep_every == 0
            kept.append((idx[mine] // keep_every, s[mine], a[mine], r[mine]))
            go = ~ends
            idx, s = idx[go], ns_f[j][go]
            discount *= self.gamma
            if not idx.size:
                break
        return rho, g0, kept


def mc_off_policy_prediction(mdp: TabularMDP, p: SimpleNamespace, seed: int
                             ) -> Iterator[Snapshot]:
    """Estimate v_pi from episodes of b. Run 0 keeps the book's incremental table for every
    state (first visits, S&B section 5.6 with V for Q): backwards, G <- gamma G + R_{t+1},
    W <- W pi(A_t|S_t) / b(A_t|S_t); ordinary: V(S_t) <- V + (W G - V) / N(S_t); weighted:
    C(S_t) <- C + W, V(S_t) <- V + W / C (G - V). The curves follow each run's estimate of the
    start state's value, rho_{0:T-1} G_0 averaged (ordinary) or rho-weighted (weighted) over
    episodes, which for a fixed start state is run 0's V(S_0)."""
    gen = np.random.default_rng(seed)
    pi, b = mdp.policy(p.policy), mdp.policy(p.behaviour)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(b > 0, pi / b, 0.0)  # pi(a|s) / b(a|s); b covers pi (checked)
    exact_v = dp.exact_values(mdp, pi, p.gamma)
    exact = None if exact_v is None else float(mdp.start @ exact_v)
    runs, weighted = p.runs, p.sampling == "weighted"
    sampling = Sampling(mdp, b, ratio, p.gamma)
    limit = p.max_steps or mdp.time_limit or mf.DEFAULT_MAX_STEPS
    # run 0's table
    v, n_or_c = [0.0] * mdp.n_states, [0.0] * mdp.n_states
    ratio_l = ratio.tolist()
    # every run's running sums over episodes: sum of rho G, and of rho (weighted) or count
    sum_wg, sum_w = np.zeros(runs), np.zeros(runs)
    shown = min(runs, MAX_RUNS_SHOWN)
    per_run: list[np.ndarray] = []
    chunk = max(1, CHUNK // runs)
    done = 0
    while done < p.episodes:
        m = min(chunk, p.episodes - done)
        rho, g0, kept = sampling.run(m * runs, gen, limit, runs)
        steps0: list[list] = [[] for _ in range(m)]  # run 0's episodes: (S_t, A_t, R_{t+1})
        for ep, s_t, a_t, r_t in kept:
            for e, x, y, z in zip(ep.tolist(), s_t.tolist(), a_t.tolist(), r_t.tolist(),
                                  strict=True):
                steps0[e].append((x, y, z))
        wg = (rho * g0).reshape(m, runs)
        w = rho.reshape(m, runs) if weighted else np.ones((m, runs))
        cwg = np.cumsum(wg, axis=0) + sum_wg
        cw = np.cumsum(w, axis=0) + sum_w
        sum_wg, sum_w = cwg[-1], cw[-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            est = np.where(cw > 0, cwg / cw, 0.0)  # (m, runs): each run's estimate
        per_run.append(est[:, :shown])
        mean = est.mean(axis=1)
        se = est.std(axis=1, ddof=1) / np.sqrt(runs) if runs > 1 else np.zeros(m)
        if exact is not None:
            sq = (est - exact) ** 2
            sq_mean = sq.mean(axis=1)
            sq_se = sq.std(axis=1, ddof=1) / np.sqrt(runs) if runs > 1 else np.zeros(m)
        for i in range(m):
            episode = done + i + 1
            steps = steps0[i]
            g, big_w, first = 0.0, 1.0, {}
            for t, (s, _, _) in enumerate(steps):
                first.setdefault(s, t)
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
            metrics = {"estimate": float(mean[i]), "estimate_se": float(se[i])}
            if exact is not None:
                metrics.update(squared_error=float(sq_mean[i]), squared_error_se=float(sq_se[i]))
            last = episode == p.episodes
            results = {}
            if last:
                results = {"outcome": f"finished: {count(episode, 'episode')}",
                           "estimate_runs": np.concatenate(per_run).T.tolist(),
                           "exact_value": exact}
            yield Snapshot(
                kind="episode", iteration=episode, step=None, metrics=metrics,
                v=partial(readonly, v.copy()), pi=readonly(pi, copy=False),
                status="budget_exhausted" if last else None, results=results,
                note=f"Episode {episode}: estimate of the start value {mean[i]:.4f}"
                     + (f" (exact {exact:.4f})" if exact is not None else ""))
        done += m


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
    granularities=("episode",)))
