"""k-armed bandits (S&B chapter 2): the testbed, and running action-value methods on it with
all runs in lockstep. Each method is its own file in ``rl_core/algorithms/`` (an
:class:`ArmAgent`); this module has none.

A bandit is not an MDP, so it has its own problem. Every array is (k, runs): one step of an
experiment advances every run of every agent with a handful of numpy operations.

Randomness: the problems (q* per run, and the non-stationary walk) come from ``seed`` alone, and
so does the reward noise, shared by all agents (common random numbers: one draw per run and step,
added to whichever arm an agent pulls, so each agent's rewards are exactly R ~ N(q*(A), 1), and
two agents differ by their choices, not by luck). Each agent's own choices use its own
generator, derived from ``seed`` and the agent's position.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from rl_core.protocol import Curve, Param, ParamError
from rl_core.snapshot import Snapshot

RUNS = Param("runs", "int", 2000, "independent bandit problems, averaged", lo=1, hi=10_000)
EPSILON = Param("epsilon", "float", 0.1, "probability of a random arm", lo=0.0, hi=1.0)
ALPHA = Param("alpha", "float", None, "step size; empty means sample averages", lo=0.0, hi=1.0,
              lo_open=True, nullable=True)
Q0 = Param("q0", "float", 0.0, "initial estimate Q1(a) (optimistic if high)", lo=-1e3, hi=1e3)
CURVES = (Curve("average_reward", "average reward", "step"),
          Curve("optimal_action", "% optimal action", "step", panel="lower", percent=True))
COUNTERS = {"steps": "step"}


def check_budget(v, testbed, limits) -> None:
    """runs x steps within the setting RLC_MAX_RUNS_X_STEPS."""
    if testbed is not None and v["runs"] * testbed.steps > limits.max_runs_x_steps:
        raise ParamError("steps", f"runs x steps = {v['runs'] * testbed.steps} is over the "
                         f"limit of {limits.max_runs_x_steps} (RLC_MAX_RUNS_X_STEPS)",
                         testbed.steps)


@dataclass(frozen=True)
class Testbed:
    """A k-armed testbed: how its true values q*(a) are drawn and how rewards follow them.

    ``gaussian``: q*(a) ~ N(mean, 1), R ~ N(q*(A), 1) (S&B 2.3); ``bernoulli``: q*(a) ~ U(0, 1),
    R ~ Bernoulli(q*(A)); ``nonstationary``: all q*(a) start at ``mean`` and take independent
    N(0, walk_sd) steps after every step (Exercise 2.5).
    """

    kind: str = "gaussian"
    k: int = 10
    steps: int = 1000
    mean: float = 0.0
    walk_sd: float = 0.01

    def describe(self) -> dict:
        return {"view": "arms", "view_options": {"k": self.k}, "name": f"testbed:{self.kind}",
                "testbed": self.kind, "k": self.k, "steps": self.steps, "states": None,
                "actions": [str(a + 1) for a in range(self.k)]}

    def true_values(self, problems: np.random.Generator, runs: int) -> np.ndarray:
        """q* of every run, (k, runs)."""
        if self.kind == "bernoulli":
            q = problems.random((runs, self.k))
        elif self.kind == "nonstationary":
            q = np.full((runs, self.k), float(self.mean))  # all equal at the start (Ex. 2.5)
        else:
            q = problems.normal(self.mean, 1.0, (runs, self.k))
        return np.ascontiguousarray(q.T)


class ArmAgent:
    """One method's estimates over all runs, as (k, runs) arrays, and its choices.

    A method overrides ``act`` (the arm of every run at step t), ``learn`` (from the arms
    taken and the rewards) and, for the view, ``arms`` (run 0's estimates)."""

    label = ""

    def __init__(self, p: SimpleNamespace, runs: int, k: int, gen: np.random.Generator):
        self.p, self.rng, self.k, self.runs = p, gen, k, runs
        self.q = np.full((k, runs), float(getattr(p, "q0", 0.0)))
        self.n = np.zeros((k, runs))
        self.cols = np.arange(runs)
        self.first = np.arange(k, 0, -1)[:, None]  # weights that make max() find the first arm

    def argmax(self, x: np.ndarray) -> np.ndarray:
        """The best arm of every run; ties broken uniformly at random (S&B 2.2)."""
        best = x == x.max(axis=0)
        if np.count_nonzero(best) == self.runs:  # no ties anywhere: the unique best arm
            return self.k - (best * self.first).max(axis=0)
        # Random keys, the arm index in the low digits: the largest key of a tied arm wins.
        keys = self.rng.integers(0, 1 << 40, best.shape) * self.k + np.arange(self.k)[:, None]
        return np.where(best, keys, -1).max(axis=0) % self.k

    def flat(self, a: np.ndarray) -> np.ndarray:
        """Indexes of (a, run) in the flattened (k, runs) arrays."""
        return a * self.runs + self.cols

    def count(self, a: np.ndarray) -> np.ndarray:
        """N(A) += 1 for the arms taken; returns their flat indexes."""
        flat = self.flat(a)
        self.n.reshape(-1)[flat] += 1
        return flat

    def act(self, t: int) -> np.ndarray:
        raise NotImplementedError

    def learn(self, a: np.ndarray, r: np.ndarray) -> None:
        raise NotImplementedError

    def arms(self) -> dict:
        return {"Q": self.q[:, 0].tolist(), "N": self.n[:, 0].tolist()}


def mean_se(x: np.ndarray) -> tuple[float, float]:
    """Mean and standard error over runs, from two dot products."""
    n = x.size
    mean = float(x.sum()) / n
    if n < 2:
        return mean, 0.0
    var = max(0.0, (float(x @ x) - n * mean * mean) / (n - 1))
    return mean, (var / n) ** 0.5


@dataclass(frozen=True)
class Step:
    """One step of an experiment: per agent its averages over runs and run 0's details."""

    t: int
    q_star: np.ndarray  # run 0's true values now
    agents: tuple[dict, ...]


def experiment(testbed: Testbed, agents: Sequence[Callable[..., ArmAgent]], runs: int,
               seed: int) -> Iterator[Step]:
    """Every agent on the same ``runs`` problems for ``testbed.steps`` steps, in lockstep.

    ``agents`` are factories ``(runs, k, generator) -> ArmAgent``.
    """
    problems = np.random.default_rng([seed, 0])
    noise = np.random.default_rng([seed, 1])
    q_star = testbed.true_values(problems, runs)
    state = [make(runs, testbed.k, np.random.default_rng([seed, 2, i]))
             for i, make in enumerate(agents)]
    bernoulli = testbed.kind == "bernoulli"
    optimal = None
    for t in range(1, testbed.steps + 1):
        # One noise draw per run and step, whatever the arm: every agent sees the same noise.
        u = noise.random(runs) if bernoulli else noise.standard_normal(runs)
        if optimal is None or testbed.kind == "nonstationary":
            optimal = (q_star == q_star.max(axis=0)).reshape(-1)
        out = []
        for agent in state:
            a = agent.act(t)
            flat = agent.flat(a)
            q_a = q_star.reshape(-1)[flat]
            r = (u < q_a).astype(np.float64) if bernoulli else q_a + u
            agent.learn(a, r)
            reward, reward_se = mean_se(r)
            hit, hit_se = mean_se(optimal[flat].astype(np.float64))
            out.append({"label": agent.label, "average_reward": reward,
                        "average_reward_se": reward_se, "optimal_action": hit,
                        "optimal_action_se": hit_se, "action": int(a[0]), "reward": float(r[0]),
                        "agent": agent})
        yield Step(t, q_star[:, 0].copy(), tuple(out))
        if testbed.kind == "nonstationary":
            q_star = q_star + problems.normal(0.0, testbed.walk_sd, q_star.shape)


def bandit_run(agent_class: type[ArmAgent]) -> Callable[[Testbed, SimpleNamespace, int],
                                                        Iterator[Snapshot]]:
    """The registry's ``run`` for a bandit method: one agent, ``p.runs`` runs, a snapshot per
    step (its curves' points and run 0's arms)."""

    def run(testbed: Testbed, p: SimpleNamespace, seed: int) -> Iterator[Snapshot]:
        for step in experiment(testbed, [lambda *a: agent_class(p, *a)], p.runs, seed):
            me = step.agents[0]
            metrics = {k: me[k] for k in ("average_reward", "average_reward_se",
                                          "optimal_action", "optimal_action_se")}
            if p.runs == 1:
                metrics = {k: v for k, v in metrics.items() if not k.endswith("_se")}
            arms = {"q_star": step.q_star.tolist(), "action": me["action"],
                    "reward": me["reward"], "label": me["label"], **me["agent"].arms()}
            last = step.t == testbed.steps
            yield Snapshot(
                kind="step", iteration=step.t, step=step.t, metrics=metrics, arms=arms,
                status="budget_exhausted" if last else None,  # the run's length, as asked
                results={"outcome": f"finished: {step.t:,} steps"} if last else {},
                note=f"Step {step.t}: average reward {me['average_reward']:.3f}, optimal "
                     f"action {100 * me['optimal_action']:.0f}% ({me['label']})")

    return run
