"""k-armed bandits (S&B chapter 2): the testbed and its action-value methods, all runs in lockstep.

A bandit is not an MDP, so it has its own module. Every array is (runs, k): one step of an
experiment advances every run of every agent with a handful of numpy operations.

Randomness: the problems (q* per run, and the non-stationary walk) come from ``seed`` alone, and
so does the reward noise, shared by all agents (common random numbers: one draw per run and step,
added to whichever arm an agent pulls, so each agent's rewards are exactly R ~ N(q*(A), 1), and
two agents differ by their choices, not by luck). Each agent's own
choices use its own generator, derived from ``seed`` and the agent's position.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from rl_core.params import check, param


@dataclass(frozen=True)
class BanditParams:
    testbed: str = param("gaussian", "gaussian: q*(a) ~ N(mean, 1), R ~ N(q*(A), 1); bernoulli: "
                         "R ~ Bernoulli(q*(A)), q* ~ U(0, 1); nonstationary: q* walks (Ex. 2.5)",
                         choices=("gaussian", "bernoulli", "nonstationary"))
    k: int = param(10, "number of arms", lo=2, hi=100)
    runs: int = param(2000, "independent bandit problems, averaged", lo=1, hi=10_000)
    steps: int = param(1000, "time steps per run", lo=1, hi=100_000)
    mean: float = param(0.0, "mean of the true values q*(a) (Figure 2.5 uses +4)", lo=-100,
                        hi=100)
    walk_sd: float = param(0.01, "non-stationary: sd of each q*(a)'s random-walk step", lo=0.0,
                           hi=10.0)
    every: int = param(1, "a snapshot every N steps (the last step always)", lo=1, hi=100_000)

    def __post_init__(self) -> None:
        check(self)


@dataclass(frozen=True)
class AgentParams:
    method: str = param("epsilon_greedy", "the action-value method",
                        choices=("epsilon_greedy", "ucb", "gradient_bandit", "thompson"))
    epsilon: float = param(0.1, "epsilon-greedy: probability of a random arm", lo=0.0, hi=1.0)
    alpha: float | None = param(None, "step size; empty means sample averages (gradient "
                                "bandit: default 0.1)", lo=0.0, hi=1.0, lo_open=True,
                                nullable=True)
    q0: float = param(0.0, "initial estimate Q1(a) (optimistic if high)", lo=-1e3, hi=1e3)
    c: float = param(2.0, "UCB: degree of exploration", lo=0.0, hi=100.0)
    baseline: bool = param(True, "gradient bandit: use the average reward as baseline")
    label: str = field(default="", metadata={"help": "name shown in legends"})

    def __post_init__(self) -> None:
        check(self)

    def name(self) -> str:
        if self.label:
            return self.label
        step = "" if self.alpha is None else f", \u03b1 = {self.alpha:g}"
        if self.method == "epsilon_greedy":
            q0 = f", Q1 = {self.q0:g}" if self.q0 else ""
            return ("greedy" if self.epsilon == 0 else f"\u03b5 = {self.epsilon:g}") + q0 + step
        if self.method == "ucb":
            return f"UCB, c = {self.c:g}"
        if self.method == "gradient_bandit":
            alpha = 0.1 if self.alpha is None else self.alpha
            return f"gradient, \u03b1 = {alpha:g}" + ("" if self.baseline else ", no baseline")
        return "Thompson sampling (beyond the book)"


@dataclass(frozen=True)
class BanditSnapshot:
    """One step of a bandit experiment: per agent, averages over runs and run 0's details."""

    step: int
    note: str
    agents: tuple[dict, ...]
    q_star: np.ndarray  # run 0's true values now
    status: str | None = None


class _Agent:
    """One method's state over all runs, stored (k, runs): reductions over arms then run over
    k contiguous rows, which measured several times faster than row-wise reductions."""

    def __init__(self, p: AgentParams, runs: int, k: int, rng: np.random.Generator):
        self.p, self.rng, self.k, self.runs = p, rng, k, runs
        self.q = np.full((k, runs), float(p.q0))
        self.n = np.zeros((k, runs))
        self.h = np.zeros((k, runs))  # gradient bandit preferences
        self.r_bar = np.zeros(runs)
        self.t = 0
        self.beta_a = np.ones((k, runs))  # Thompson: Beta(1, 1) priors
        self.beta_b = np.ones((k, runs))
        self.cols = np.arange(runs)
        self.first = np.arange(k, 0, -1)[:, None]  # weights that make max() find the first arm
        self.pi: np.ndarray | None = None
        self.bonus: np.ndarray | None = None

    def _argmax_random_ties(self, x: np.ndarray) -> np.ndarray:
        """The best arm of every run; ties broken uniformly at random (S&B 2.2)."""
        best = x == x.max(axis=0)
        if np.count_nonzero(best) == self.runs:  # no ties anywhere: the unique best arm
            return self.k - (best * self.first).max(axis=0)
        # Random keys, the arm index in the low digits: the largest key of a tied arm wins.
        keys = self.rng.integers(0, 1 << 40, best.shape) * self.k + np.arange(self.k)[:, None]
        return np.where(best, keys, -1).max(axis=0) % self.k

    def act(self, t: int) -> np.ndarray:
        p = self.p
        if p.method == "epsilon_greedy":
            a = self._argmax_random_ties(self.q)
            if p.epsilon > 0:
                explore = self.rng.random(self.runs) < p.epsilon
                a[explore] = self.rng.integers(0, self.k, int(np.count_nonzero(explore)))
            return a
        if p.method == "ucb":
            # S&B eq. 2.10; an untried arm (N = 0) counts as maximising.
            self.bonus = np.where(self.n > 0, p.c * np.sqrt(np.log(t) / np.maximum(self.n, 1)),
                                  np.inf)
            return self._argmax_random_ties(self.q + self.bonus)
        if p.method == "gradient_bandit":
            z = np.exp(self.h - self.h.max(axis=0))
            self.pi = z / z.sum(axis=0)  # soft-max, S&B eq. 2.11
            u = self.rng.random(self.runs)
            a = np.zeros(self.runs, dtype=np.int64)
            cum = np.zeros(self.runs)
            for i in range(self.k - 1):  # inverse-CDF draw, arm by arm
                cum += self.pi[i]
                a += cum < u
            return a
        theta = self.rng.beta(self.beta_a, self.beta_b)  # Thompson: a draw from the posterior
        return self._argmax_random_ties(theta)

    def learn(self, a: np.ndarray, r: np.ndarray) -> None:
        p = self.p
        flat = a * self.runs + self.cols  # (a, run) in the flattened (k, runs) arrays
        n = self.n.reshape(-1)
        n[flat] += 1
        if p.method == "gradient_bandit":
            alpha = 0.1 if p.alpha is None else p.alpha
            self.t += 1
            if p.baseline:
                self.r_bar += (r - self.r_bar) / self.t  # average reward up to and including t
            advantage = r - self.r_bar  # baseline 0 without it
            # S&B eq. 2.12: H(a) -= alpha (R - baseline) pi(a) for every arm, then
            # H(A) += alpha (R - baseline) for the arm taken (completing 1 - pi(A)).
            self.h -= alpha * advantage * self.pi
            self.h.reshape(-1)[flat] += alpha * advantage
            return
        q = self.q.reshape(-1)
        if p.method == "thompson":
            self.beta_a.reshape(-1)[flat] += r
            self.beta_b.reshape(-1)[flat] += 1 - r
            q[flat] = self.beta_a.reshape(-1)[flat] / (self.beta_a.reshape(-1)[flat]
                                                       + self.beta_b.reshape(-1)[flat])
            return
        step = 1.0 / n[flat] if p.alpha is None else p.alpha
        q[flat] += step * (r - q[flat])  # S&B eq. 2.3 (sample average) / 2.5 (constant)

    def run0(self) -> dict:
        out = {"Q": self.q[:, 0].tolist(), "N": self.n[:, 0].tolist()}
        if self.p.method == "ucb" and self.bonus is not None:
            out["ucb_bonus"] = [None if not np.isfinite(b) else float(b)
                                for b in self.bonus[:, 0]]
        if self.p.method == "gradient_bandit":
            out["H"] = self.h[:, 0].tolist()
            out["pi"] = (self.pi[:, 0].tolist() if self.pi is not None
                         else [1.0 / self.k] * self.k)
        return out


def _mean_se(x: np.ndarray) -> tuple[float, float]:
    """Mean and standard error over runs, from two dot products."""
    n = x.size
    mean = float(x.sum()) / n
    if n < 2:
        return mean, 0.0
    var = max(0.0, (float(x @ x) - n * mean * mean) / (n - 1))
    return mean, (var / n) ** 0.5


def experiment(p: BanditParams, agents: Sequence[AgentParams], seed: int
               ) -> Iterator[BanditSnapshot]:
    """Run every agent on the same ``runs`` problems for ``steps`` steps, in lockstep."""
    if not agents:
        raise ValueError("an experiment needs at least one agent")
    if p.testbed != "bernoulli" and any(a.method == "thompson" for a in agents):
        raise ValueError("thompson needs the bernoulli testbed (Beta posteriors)")
    problems = np.random.default_rng([seed, 0])
    noise = np.random.default_rng([seed, 1])
    if p.testbed == "bernoulli":
        q_star = problems.random((p.runs, p.k))
    elif p.testbed == "nonstationary":
        q_star = np.full((p.runs, p.k), float(p.mean))  # all equal at the start (Ex. 2.5)
    else:
        q_star = problems.normal(p.mean, 1.0, (p.runs, p.k))
    state = [_Agent(a, p.runs, p.k, np.random.default_rng([seed, 2, i]))
             for i, a in enumerate(agents)]
    q_star = np.ascontiguousarray(q_star.T)  # (k, runs), like the agents' arrays
    cols = np.arange(p.runs)
    optimal = None
    for t in range(1, p.steps + 1):
        # One noise draw per run and step, whatever the arm: every agent sees the same noise.
        if p.testbed == "bernoulli":
            u = noise.random(p.runs)
        else:
            u = noise.standard_normal(p.runs)
        if optimal is None or p.testbed == "nonstationary":
            optimal = (q_star == q_star.max(axis=0)).reshape(-1)
        report = t % p.every == 0 or t == p.steps
        out = []
        for agent in state:
            a = agent.act(t)
            flat = a * p.runs + cols
            q_a = q_star.reshape(-1)[flat]
            r = (u < q_a).astype(np.float64) if p.testbed == "bernoulli" else q_a + u
            agent.learn(a, r)
            if report:
                hit = optimal[flat].astype(np.float64)
                reward_mean, reward_se = _mean_se(r)
                hit_mean, hit_se = _mean_se(hit)
                out.append({
                    "label": agent.p.name(), "average_reward": reward_mean,
                    "average_reward_se": reward_se, "optimal_action": hit_mean,
                    "optimal_action_se": hit_se, "action": int(a[0]), "reward": float(r[0]),
                    **agent.run0()})
        if report:
            lead = max(out, key=lambda o: o["average_reward"])
            yield BanditSnapshot(
                step=t, agents=tuple(out), q_star=q_star[:, 0].copy(),
                status="budget_exhausted" if t == p.steps else None,
                note=f"Step {t}: best average reward {lead['average_reward']:.3f} "
                     f"({lead['label']}), optimal action {100 * lead['optimal_action']:.0f}%")
        if p.testbed == "nonstationary":
            q_star = q_star + problems.normal(0.0, p.walk_sd, q_star.shape)
