"""Off-policy Monte Carlo prediction's every run at once (S&B sections 5.5-5.6, Figures 5.3 and
5.4): the episodes of b simulated side by side for all runs, and each run's estimate of the start
state's value, rho_{0:T-1} G_0 averaged (ordinary) or rho-weighted (weighted) over its episodes.
Run 0's episodes come out step by step for the box in
``rl_core/algorithms/mc_off_policy_prediction.py``."""

from __future__ import annotations

from collections.abc import Iterator
from functools import partial
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core.core.explain import count
from rl_core.core.mdp import TabularMDP
from rl_core.core.snapshot import Snapshot, readonly
from rl_core.modelfree.params import DEFAULT_MAX_STEPS
from rl_core.modelfree.snapshots import visits_table

MAX_RUNS_SHOWN = 20  # per-run estimate curves offered in the result (Figure 5.4 shows ten)
CHUNK = 50_000  # trajectories generated together (episodes x runs)
Step = tuple[int, int, float]  # S_t, A_t, R_{t+1}


def ratios(pi: np.ndarray, b: np.ndarray) -> np.ndarray:
    """pi(a|s) / b(a|s), 0 where b never acts (b covers pi: checked before the run)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b > 0, pi / b, 0.0)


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


class Runs:
    """Every run's episodes of b and its estimate of v_pi(S_0) after each, ``CHUNK``
    trajectories at a time; :meth:`episodes` gives run 0's episodes one by one, with the
    curves' points after each (the estimate averaged over runs, and its squared error)."""

    def __init__(self, mdp: TabularMDP, p: SimpleNamespace, pi: np.ndarray, b: np.ndarray,
                 ratio: np.ndarray, gen: np.random.Generator):
        self.mdp, self.p, self.pi, self.gen = mdp, p, pi, gen
        exact_v = dp.exact_values(mdp, pi, p.gamma)
        self.exact = None if exact_v is None else float(mdp.start @ exact_v)
        self.sampling = Sampling(mdp, b, ratio, p.gamma)
        self.limit = p.max_steps or mdp.time_limit or DEFAULT_MAX_STEPS
        self.per_run: list[np.ndarray] = []

    def episodes(self) -> Iterator[tuple[int, list[Step], dict[str, float]]]:
        """(episode, run 0's steps, the curves' points after it) for every episode."""
        p, runs, exact = self.p, self.p.runs, self.exact
        weighted = p.sampling == "weighted"
        # every run's running sums over episodes: sum of rho G, and of rho (weighted) or count
        sum_wg, sum_w = np.zeros(runs), np.zeros(runs)
        shown = min(runs, MAX_RUNS_SHOWN)
        chunk = max(1, CHUNK // runs)
        done = 0
        while done < p.episodes:
            m = min(chunk, p.episodes - done)
            rho, g0, kept = self.sampling.run(m * runs, self.gen, self.limit, runs)
            steps0: list[list] = [[] for _ in range(m)]  # run 0's episodes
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
            self.per_run.append(est[:, :shown])
            mean = est.mean(axis=1)
            se = est.std(axis=1, ddof=1) / np.sqrt(runs) if runs > 1 else np.zeros(m)
            if exact is not None:
                sq = (est - exact) ** 2
                sq_mean = sq.mean(axis=1)
                sq_se = sq.std(axis=1, ddof=1) / np.sqrt(runs) if runs > 1 else np.zeros(m)
            for i in range(m):
                metrics = {"estimate": float(mean[i]), "estimate_se": float(se[i])}
                if exact is not None:
                    metrics.update(squared_error=float(sq_mean[i]),
                                   squared_error_se=float(sq_se[i]))
                yield done + i + 1, steps0[i], metrics
            done += m

    def snapshot(self, episode: int, metrics: dict[str, float], v: list[float],
                 visits: list[int]) -> Snapshot:
        """The snapshot of an episode's end: the curves' points, run 0's V and visits (flat
        N(s, a); both built when read) and, at the last, every shown run's estimates and
        the exact value."""
        exact, last = self.exact, episode == self.p.episodes
        results = {}
        if last:
            results = {"outcome": f"finished: {count(episode, 'episode')}",
                       "estimate_runs": np.concatenate(self.per_run).T.tolist(),
                       "exact_value": exact}
        return Snapshot(
            kind="episode", iteration=episode, step=None, metrics=metrics,
            v=partial(readonly, v.copy()), pi=readonly(self.pi, copy=False),
            visits=partial(visits_table, visits.copy(), self.mdp.n_actions),
            status="budget_exhausted" if last else None, results=results,
            note=(f"Episode {episode:,}: estimate of the start value {metrics['estimate']:.4f}"
                  + (f" (exact {exact:.4f})" if exact is not None else "")).replace(
                      "-", "\u2212"))
