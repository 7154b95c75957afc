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
from rl_core.snapshot import Snapshot, WindowSums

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
    # Contextual bandits (S&B 2.9): ``contexts`` k-armed tasks, one drawn uniformly per step;
    # with ``show_context`` the agent is told which (and keeps estimates per task).
    contexts: int = 1
    show_context: bool = True
    values: tuple[tuple[float, ...], ...] | None = None  # fixed q* per task (else drawn)

    def describe(self) -> dict:
        out = {"view": "arms", "view_options": {"k": self.k}, "name": f"testbed:{self.kind}",
               "testbed": self.kind, "k": self.k, "steps": self.steps, "states": None,
               "actions": [str(a + 1) for a in range(self.k)]}
        if self.contexts > 1:
            out.update(view="contexts", contexts=self.contexts,
                       show_context=self.show_context,
                       view_options={"k": self.k, "contexts": self.contexts})
        return out

    @property
    def reward_sd(self) -> float | None:
        """The sd of a reward around q*(A) where it is one number (Gaussian rewards)."""
        return None if self.kind == "bernoulli" else 1.0

    def true_values(self, problems: np.random.Generator, runs: int) -> np.ndarray:
        """q* of every run: (k, runs), or (contexts, k, runs) with several tasks."""
        if self.values is not None:
            q = np.asarray(self.values, dtype=np.float64)[:, :, None]
            return np.ascontiguousarray(np.broadcast_to(q, q.shape[:2] + (runs,)))
        c = self.contexts
        shape = (runs, self.k) if c == 1 else (runs, c, self.k)
        if self.kind == "bernoulli":
            q = problems.random(shape)
        elif self.kind == "nonstationary":
            q = np.full(shape, float(self.mean))  # all equal at the start (Ex. 2.5)
        else:
            q = problems.normal(self.mean, 1.0, shape)
        return np.ascontiguousarray(q.T if c == 1 else q.transpose(1, 2, 0))


class ArmAgent:
    """One method's estimates over all runs, as (k, runs) arrays, and its choices.

    A method overrides ``act`` (the arm of every run at step t), ``learn`` (from the arms
    taken and the rewards) and, for the view, ``arms`` (run 0's estimates)."""

    label = ""
    state: tuple[str, ...] = ("q", "n")  # the arrays that are its estimates (per task)

    def __init__(self, p: SimpleNamespace, runs: int, k: int, gen: np.random.Generator):
        self.p, self.rng, self.k, self.runs = p, gen, k, runs
        self.q = np.full((k, runs), float(getattr(p, "q0", 0.0)))
        self.n = np.zeros((k, runs))
        self.cols = np.arange(runs)

    def argmax(self, x: np.ndarray) -> np.ndarray:
        """The best arm of every run; ties broken uniformly at random (S&B 2.2)."""
        best = x == x.max(axis=0)
        a = x.argmax(axis=0)  # the first best arm
        if np.count_nonzero(best) == self.runs:  # no ties anywhere: the unique best arm
            return a
        # Random keys, the arm index in the low digits: the largest key of a tied arm wins.
        # (Keys are drawn for every run, so the generator's stream does not depend on which
        # runs tie; only the tied runs are looked at.)
        keys = self.rng.integers(0, 1 << 40, best.shape)
        tied = np.flatnonzero(np.count_nonzero(best, axis=0) > 1)
        sub = keys[:, tied] * self.k + np.arange(self.k)[:, None]
        a[tied] = np.where(best[:, tied], sub, -1).max(axis=0) % self.k
        return a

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
    q_star: np.ndarray  # run 0's true values now ((contexts, k) with several tasks)
    agents: tuple[dict, ...]
    context: int | None = None  # run 0's task this step, with several
    per_run: tuple[dict, ...] = ()  # per agent: this step's reward and hit of every run


class PerContext:
    """An agent told the step's task: one set of the inner agent's estimates per task, the
    runs' current task's gathered into the inner agent for its choice and learning, and
    stored back after (so every method works per task unchanged)."""

    def __init__(self, inner: ArmAgent, contexts: int):
        self.inner, self.contexts = inner, contexts
        self.label, self.runs, self.k = inner.label, inner.runs, inner.k
        self.flat = inner.flat
        self.store = {name: np.stack([getattr(inner, name)] * contexts)
                      for name in inner.state}
        self.c = np.zeros(inner.runs, dtype=np.int64)

    def observe(self, c: np.ndarray) -> None:
        self.c = c
        cols = self.inner.cols
        for name, full in self.store.items():
            mine = full[c, :, cols].T if full.ndim == 3 else full[c, cols]
            setattr(self.inner, name, np.ascontiguousarray(mine))

    def act(self, t: int) -> np.ndarray:
        return self.inner.act(t)

    def learn(self, a: np.ndarray, r: np.ndarray) -> None:
        self.inner.learn(a, r)
        cols = self.inner.cols
        for name, full in self.store.items():
            if full.ndim == 3:
                full[self.c, :, cols] = getattr(self.inner, name).T
            else:
                full[self.c, cols] = getattr(self.inner, name)

    def arms(self) -> dict:
        """Run 0's estimates, one dict per task (its lists of one value per arm)."""
        now = {name: getattr(self.inner, name) for name in self.store}
        out = []
        for c in range(self.contexts):
            for name, full in self.store.items():
                setattr(self.inner, name, full[c])
            out.append(self.inner.arms())
        for name, value in now.items():
            setattr(self.inner, name, value)
        return {"tasks": out}


def experiment(testbed: Testbed, agents: Sequence[Callable[..., ArmAgent]], runs: int,
               seed: int) -> Iterator[Step]:
    """Every agent on the same ``runs`` problems for ``testbed.steps`` steps, in lockstep.

    ``agents`` are factories ``(runs, k, generator) -> ArmAgent``. With several tasks
    (``testbed.contexts``) each run draws its task every step (from its own generator, shared
    by the agents), and an agent that is shown it keeps its estimates per task.
    """
    problems = np.random.default_rng([seed, 0])
    noise = np.random.default_rng([seed, 1])
    tasks = np.random.default_rng([seed, 3])
    contexts, k = testbed.contexts, testbed.k
    q_star = testbed.true_values(problems, runs).reshape(contexts, k, runs)
    state = [make(runs, k, np.random.default_rng([seed, 2, i]))
             for i, make in enumerate(agents)]
    if contexts > 1 and testbed.show_context:
        state = [PerContext(agent, contexts) for agent in state]
    bernoulli = testbed.kind == "bernoulli"
    optimal = None
    offset, c = 0, None
    for t in range(1, testbed.steps + 1):
        # One noise draw per run and step, whatever the arm: every agent sees the same noise.
        u = noise.random(runs) if bernoulli else noise.standard_normal(runs)
        if contexts > 1:
            c = tasks.integers(0, contexts, runs)
            offset = c * (k * runs)  # where each run's task starts in the flat q*
        if optimal is None or testbed.kind == "nonstationary":
            optimal = (q_star == q_star.max(axis=1, keepdims=True)).reshape(-1)
        out, per_run = [], []
        for agent in state:
            if isinstance(agent, PerContext):
                agent.observe(c)
            a = agent.act(t)
            flat = agent.flat(a) + offset
            q_a = q_star.reshape(-1)[flat]
            r = (u < q_a).astype(np.float64) if bernoulli else q_a + u
            agent.learn(a, r)
            hits = optimal[flat].astype(np.float64)
            reward, reward_se = mean_se(r)
            hit, hit_se = mean_se(hits)
            out.append({"label": agent.label, "average_reward": reward,
                        "average_reward_se": reward_se, "optimal_action": hit,
                        "optimal_action_se": hit_se, "action": int(a[0]), "reward": float(r[0]),
                        "agent": agent})
            per_run.append({"average_reward": r, "optimal_action": hits})
        shown = q_star[0, :, 0].copy() if contexts == 1 else q_star[:, :, 0].copy()
        yield Step(t, shown, tuple(out), None if c is None else int(c[0]), tuple(per_run))
        if testbed.kind == "nonstationary":
            q_star = q_star + problems.normal(0.0, testbed.walk_sd, q_star.shape)


def bandit_run(agent_class: type[ArmAgent]) -> Callable[[Testbed, SimpleNamespace, int],
                                                        Iterator[Snapshot]]:
    """The registry's ``run`` for a bandit method: one agent, ``p.runs`` runs, a snapshot per
    step (its curves' points and run 0's arms)."""

    def run(testbed: Testbed, p: SimpleNamespace, seed: int) -> Iterator[Snapshot]:
        window = getattr(p, "per_run_window", None)  # a study asks for per-run means
        sums = WindowSums(window) if window else None
        sd = testbed.reward_sd
        for step in experiment(testbed, [lambda *a: agent_class(p, *a)], p.runs, seed):
            me = step.agents[0]
            metrics = {k: me[k] for k in ("average_reward", "average_reward_se",
                                          "optimal_action", "optimal_action_se")}
            if p.runs == 1:
                metrics = {k: v for k, v in metrics.items() if not k.endswith("_se")}
            arms = {"q_star": step.q_star.tolist(), "action": me["action"],
                    "reward": me["reward"], "label": me["label"], **me["agent"].arms()}
            if sd is not None:  # Figure 2.1: each arm's rewards are N(q*(a), sd^2)
                arms["reward_sd"] = sd
            if step.context is not None:
                arms["context"] = step.context
            if sums is not None:
                sums.add(step.t, step.per_run[0])
            last = step.t == testbed.steps
            results = {"outcome": f"finished: {step.t:,} steps"} if last else {}
            if last and sums is not None:
                results["per_run"] = sums.means()
            yield Snapshot(
                kind="step", iteration=step.t, step=step.t, metrics=metrics, arms=arms,
                status="budget_exhausted" if last else None,  # the run's length, as asked
                results=results,
                note=f"Step {step.t}: average reward {me['average_reward']:.3f}, optimal "
                     f"action {100 * me['optimal_action']:.0f}% ({me['label']})")

    return run
