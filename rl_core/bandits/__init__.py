"""k-armed bandits (S&B chapter 2): the testbed, and running action-value methods on it with
all runs in lockstep. Each method is its own file in ``rl_core/algorithms/`` (an
:class:`ArmAgent`); this module has none.

A bandit is not an MDP, so it has its own problem. Every array is (k, runs): one step of an
experiment advances every run of every agent with a handful of numpy operations.

Randomness: the problems (q* per run, and the non-stationary walk) come from ``seed`` alone, and
so does the reward noise, shared by all agents (common random numbers: one draw per run and step,
added to whichever arm an agent pulls, so each agent's rewards are exactly R ~ N(q*(A), 1), and
two agents differ by their choices, not by luck). Each agent's own choices use its own
generator, derived from ``seed`` and the agent's position, and every draw it makes has a shape
that does not depend on what it has learned (one uniform per run for a tie, and so on).

That last rule lets a parameter study run all its values side by side as one agent
(``copies``): an agent whose parameter is one value per column, its generator's draws repeated
for every copy, on the problems and noise repeated likewise. Copy i's numbers are then exactly
those of a run alone at value i with the same seed, and the study pays one step's Python
overhead for all its values (:func:`study_run`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from rl_core.core.protocol import (
    PER_RUN_WINDOW,
    Curve,
    Param,
    ParamError,
    first_alone,
    per_run_window,
)
from rl_core.core.snapshot import Snapshot, WindowSums
from rl_core.core.view import layout

RUNS = Param("runs", "int", 2000, "independent bandit problems, averaged", lo=1, hi=10_000)
EPSILON = Param("epsilon", "float", 0.1, "probability of a random arm", lo=0.0, hi=1.0,
                symbol="ε")
ALPHA = Param("alpha", "float", None, "step size; empty means sample averages", lo=0.0, hi=1.0,
              lo_open=True, nullable=True, symbol="α")
Q0 = Param("q0", "float", 0.0, "initial estimate Q₁(a) (optimistic if high)", lo=-1e3, hi=1e3,
           symbol="Q₁")
CURVES = (Curve("average_reward", "average reward", "step"),
          Curve("optimal_action", "% optimal action", "step", panel="lower", percent=True))
COUNTERS = {"steps": "step"}
HIDDEN = (PER_RUN_WINDOW,)  # a study's window: each run's means over it (see ``bandit_run``)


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
        out["layout"] = layout(out["view"], None)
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
    taken and the rewards) and, for the view, ``arms`` (run 0's estimates). ``columns`` names
    the parameters it reads in a way that also takes one value per run (a numpy array over
    the columns), so a study can put several values side by side; ``copies`` says how many
    such blocks of runs there are (their draws are the same, see :meth:`uniform`)."""

    label = ""
    state: tuple[str, ...] = ("q", "n")  # the arrays that are its estimates (per task)
    columns: tuple[str, ...] = ()

    def __init__(self, p: SimpleNamespace, runs: int, k: int, gen: np.random.Generator,
                 copies: int = 1):
        self.p, self.rng, self.k, self.runs, self.copies = p, gen, k, runs, copies
        self.q = np.empty((k, runs))
        self.q[:] = getattr(p, "q0", 0.0)  # Q1(a): a number, or one per run
        self.n = np.zeros((k, runs))
        self.cols = np.arange(runs)
        rank = np.uint8 if k < 256 else np.int64
        self._rank = np.arange(k, 0, -1, dtype=rank)[:, None]
        # Scratch arrays of every step, kept: allocating (k, runs) arrays anew each step costs
        # more than the arithmetic on them (the allocator hands their pages back and forth).
        self._best = np.empty((k, runs), dtype=bool)
        self._ranked = np.empty((k, runs), dtype=rank)
        self._cumulative: np.ndarray | None = None  # draw's, made on its first call

    def uniform(self, rows: int | None = None) -> np.ndarray:
        """Uniform draws on [0, 1): one per run, or ``(rows, runs)``; with several copies the
        generator draws one block and every copy gets it."""
        n = self.runs // self.copies
        u = self.rng.random(n if rows is None else (rows, n))
        return np.concatenate((u,) * self.copies, axis=-1) if self.copies > 1 else u

    def argmax(self, x: np.ndarray) -> np.ndarray:
        """The best arm of every run; ties broken uniformly at random (S&B 2.2).

        One uniform w per run is drawn every time, tie or not (so the draws never depend on
        the estimates); a run whose m best arms tie takes the j-th of them, j = floor(m w).
        (numpy's argmax along the arms is slow on (k, runs) arrays: the first best arm is
        read off a comparison with the maximum instead.)"""
        w = self.uniform()
        best = np.equal(x, x.max(axis=0), out=self._best)
        b = best.view(np.uint8)
        ranked = np.multiply(b, self._rank, out=self._ranked)
        a = self.k - ranked.max(axis=0).astype(np.intp)  # the first best arm
        if np.count_nonzero(best) > self.runs:  # some runs tie
            m = b.sum(axis=0)
            tied = np.flatnonzero(m > 1)
            m = m[tied]
            j = np.minimum((w[tied] * m).astype(np.intp), m - 1)
            # The j-th (from 0) best arm: the number of arms before it, whose running count
            # of best arms is at most j.
            a[tied] = np.count_nonzero(np.cumsum(best[:, tied], axis=0) <= j, axis=0)
        return a

    def draw(self, weights: np.ndarray, total: np.ndarray) -> np.ndarray:
        """An arm of every run, drawn with probability ``weights / total`` (one uniform per
        run): by the inverse CDF, A is the number of arms whose cumulative weight is below
        u total (summed arm by arm: numpy's cumsum along the arms is slow on (k, runs)
        arrays)."""
        u = self.uniform() * total
        if self._cumulative is None:  # scratch arrays, kept from step to step
            self._cumulative = np.empty((self.k - 1, self.runs))
            self._below = np.empty((self.k - 1, self.runs), dtype=bool)
        cumulative = self._cumulative
        cumulative[0] = weights[0]
        for i in range(1, self.k - 1):
            np.add(cumulative[i - 1], weights[i], out=cumulative[i])
        below = np.less(cumulative, u, out=self._below)
        return below.view(np.uint8).sum(axis=0, dtype=np.intp)

    def flat(self, a: np.ndarray) -> np.ndarray:
        """Indexes of (a, run) in the flattened (k, runs) arrays."""
        return a * self.runs + self.cols

    def count(self, a: np.ndarray) -> np.ndarray:
        """N(A) += 1 for the arms taken; returns their flat indexes (``self.n_a``: the new
        N(A) of every run)."""
        flat = self.flat(a)
        n = self.n.reshape(-1)
        self.n_a = n[flat] + 1
        n[flat] = self.n_a
        return flat

    def act(self, t: int) -> np.ndarray:
        raise NotImplementedError

    def learn(self, a: np.ndarray, r: np.ndarray) -> None:
        raise NotImplementedError

    def arms(self) -> dict:
        return {"Q": self.q[:, 0].tolist(), "N": self.n[:, 0].tolist()}


class ActionValues(ArmAgent):
    """A method whose estimates are action values learnt incrementally, as epsilon-greedy and
    UCB learn: N(A) <- N(A) + 1, Q(A) <- Q(A) + step [R - Q(A)], the step 1/N(A) (sample
    averages, S&B eq. 2.3) or a constant alpha (eq. 2.5); the method chooses (``act``)."""

    def learn(self, a: np.ndarray, r: np.ndarray) -> None:
        flat = self.count(a)  # N(A) <- N(A) + 1
        q = self.q.reshape(-1)
        step = 1.0 / self.n_a if self.p.alpha is None else self.p.alpha
        q_a = q[flat]
        q[flat] = q_a + step * (r - q_a)  # S&B eq. 2.3 (sample average) / 2.5 (constant alpha)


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
        self.runs, self.k = inner.runs, inner.k
        self.flat = inner.flat
        self.store = {name: np.stack([getattr(inner, name)] * contexts)
                      for name in inner.state}
        self.c = np.zeros(inner.runs, dtype=np.int64)

    @property
    def label(self) -> str:
        return self.inner.label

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


def lockstep(testbed: Testbed, agents: Sequence[Callable[..., ArmAgent]], runs: int,
             seed: int, copies: int = 1
             ) -> Iterator[tuple[int, np.ndarray, np.ndarray | None, list[tuple]]]:
    """Every agent on the same ``runs`` problems for ``testbed.steps`` steps, in lockstep.

    ``agents`` are factories ``(columns, k, generator, copies) -> ArmAgent``; each agent has
    ``runs * copies`` columns, copy i's problems, noise and tasks being the same as copy 0's.
    Yields ``(t, q*, tasks, [(agent, arms, rewards, hits) per agent])`` per step (arrays over
    the columns; q* is (contexts, k, columns), tasks None with one task). With several tasks
    (``testbed.contexts``) each run draws its task every step (from its own generator, shared
    by the agents), and an agent that is shown it keeps its estimates per task.
    """
    problems = np.random.default_rng([seed, 0])
    noise = np.random.default_rng([seed, 1])
    tasks = np.random.default_rng([seed, 3])
    contexts, k, cols = testbed.contexts, testbed.k, runs * copies

    def tiled(x: np.ndarray) -> np.ndarray:  # the last axis (runs) repeated for every copy
        return np.concatenate((x,) * copies, axis=-1) if copies > 1 else x

    base = testbed.true_values(problems, runs).reshape(contexts, k, runs)
    q_star = tiled(base)
    state = [make(cols, k, np.random.default_rng([seed, 2, i]), copies)
             for i, make in enumerate(agents)]
    if contexts > 1 and testbed.show_context:
        state = [PerContext(agent, contexts) for agent in state]
    bernoulli = testbed.kind == "bernoulli"
    best = None
    offset, c, task = 0, None, None
    for t in range(1, testbed.steps + 1):
        # One noise draw per run and step, whatever the arm: every agent sees the same noise.
        u = tiled(noise.random(runs) if bernoulli else noise.standard_normal(runs))
        if contexts > 1:
            c = tiled(tasks.integers(0, contexts, runs))
            offset = c * (k * cols)  # where each run's task starts in the flat q*
            task = c * cols + np.arange(cols)  # the run's task in (contexts, columns)
        if best is None or testbed.kind == "nonstationary":
            best = q_star.max(axis=1).reshape(-1)  # max_a q*(a) of every task and run
        out = []
        for agent in state:
            if isinstance(agent, PerContext):
                agent.observe(c)
            a = agent.act(t)
            flat = agent.flat(a) + offset
            q_a = q_star.reshape(-1)[flat]
            r = (u < q_a).astype(np.float64) if bernoulli else q_a + u
            agent.learn(a, r)
            top = best if contexts == 1 else best[task]
            out.append((agent, a, r, (q_a == top).astype(np.float64)))  # an optimal arm?
        yield t, q_star, c, out
        if testbed.kind == "nonstationary":
            base = base + problems.normal(0.0, testbed.walk_sd, base.shape)
            q_star = tiled(base)


def experiment(testbed: Testbed, agents: Sequence[Callable[..., ArmAgent]], runs: int,
               seed: int) -> Iterator[Step]:
    """Every agent on the same ``runs`` problems (:func:`lockstep`), each step reduced to the
    agents' averages over runs (with standard errors) and run 0's details.

    ``agents`` are factories ``(runs, k, generator) -> ArmAgent``."""
    makers = [lambda n, k, gen, copies, make=make: make(n, k, gen) for make in agents]
    shown = None
    for t, q_star, c, outcome in lockstep(testbed, makers, runs, seed):
        if shown is None or testbed.kind == "nonstationary":
            shown = q_star[0, :, 0].copy() if testbed.contexts == 1 else q_star[:, :, 0].copy()
        out, per_run = [], []
        for agent, a, r, hits in outcome:
            reward, reward_se = mean_se(r)
            hit, hit_se = mean_se(hits)
            out.append({"label": agent.label, "average_reward": reward,
                        "average_reward_se": reward_se, "optimal_action": hit,
                        "optimal_action_se": hit_se, "action": int(a[0]), "reward": float(r[0]),
                        "agent": agent})
            per_run.append({"average_reward": r, "optimal_action": hits})
        yield Step(t, shown, tuple(out), None if c is None else int(c[0]), tuple(per_run))


STUDY_BLOCK = 400_000  # at most this many elements (3.2 MB) in a (k, columns) array of a study


def study_run(agent_class: type[ArmAgent], testbed: Testbed, p: SimpleNamespace, seed: int,
              window: tuple[int, int | None], name: str, values: Sequence[float]
              ) -> Iterator[Snapshot]:
    """A parameter study of ``name`` over ``values`` in lockstep: one agent whose columns are
    ``p.runs`` runs per value (copies sharing the problems, the noise and the agent's draws,
    so each value's runs are exactly those of its own run with this seed); the first value
    alone (its point comes at once), then as many at a time as keep its arrays within
    ``STUDY_BLOCK`` elements. A snapshot per step (for the caller's stop and time checks);
    the last one's results hold ``per_value``: per value, each run's mean of every curve
    over ``window``; the last snapshot of each group of values holds those finished so far."""
    runs, first, last = p.runs, *window
    group = max(1, STUDY_BLOCK // (runs * testbed.k))
    per_value: list[dict] = []
    for chunk in first_alone(list(values), group):
        copies, shown = len(chunk), ", ".join(f"{x:g}" for x in chunk)
        side_by_side = SimpleNamespace(**{**vars(p), name: np.repeat(np.asarray(
            chunk, dtype=np.float64), runs)})
        make = [lambda cols, k, gen, copies, q=side_by_side: agent_class(q, cols, k, gen,
                                                                          copies)]
        sums = {"average_reward": np.zeros(runs * copies),
                "optimal_action": np.zeros(runs * copies)}
        count = 0
        for t, _, _, ((_, _, r, hits),) in lockstep(testbed, make, runs, seed, copies):
            if t >= first and (last is None or t <= last):
                count += 1
                sums["average_reward"] += r
                sums["optimal_action"] += hits
            done = t == testbed.steps
            if done:
                per_value += [{key: s[i * runs:(i + 1) * runs] / count
                               for key, s in sums.items()} if count else {}
                              for i in range(copies)]
            final = done and len(per_value) == len(values)
            results = ({"outcome": f"finished: {t:,} steps at each of {len(values)} values",
                        "per_value": per_value} if final
                       else {"per_value": list(per_value)} if done else {})
            yield Snapshot(kind="step", iteration=t, step=t, status="budget_exhausted" if final
                           else None, results=results,
                           note=f"Step {t:,} at {name} = {shown}")


def bandit_run(agent_class: type[ArmAgent]) -> Callable[[Testbed, SimpleNamespace, int],
                                                        Iterator[Snapshot]]:
    """The registry's ``run`` for a bandit method: one agent, ``p.runs`` runs, a snapshot per
    step (its curves' points and run 0's arms).

    A study passes ``per_run_window`` (PER_RUN_WINDOW, "first:last": the last results then
    hold ``per_run``, each run's mean of every curve over that window) and may set
    ``p.per_value = (name, values)``: if ``name`` is one of the method's ``columns``, every
    value runs at once (:func:`study_run`) and the last results hold ``per_value`` instead,
    one ``per_run`` per value."""

    def run(testbed: Testbed, p: SimpleNamespace, seed: int) -> Iterator[Snapshot]:
        window = per_run_window(p)  # a study's
        sweep = getattr(p, "per_value", None)
        if window and sweep is not None and sweep[0] in agent_class.columns:
            yield from study_run(agent_class, testbed, p, seed, window, *sweep)
            return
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
                note=f"Step {step.t:,}: average reward "
                     f"{me['average_reward']:.3f}".replace("-", "\u2212") + ", optimal "
                     f"action {100 * me['optimal_action']:.0f}% ({me['label']})")

    return run
