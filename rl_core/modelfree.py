"""What Monte Carlo and TD methods share: parameters, schedules, epsilon-greedy, snapshots.

The learners keep Q as Python lists of floats: a tabular step touches one row, and list access
is several times cheaper than numpy scalar indexing, which decides the steps per second.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from rl_core.mdp import Sampler, TabularMDP
from rl_core.params import check, param
from rl_core.snapshot import Snapshot, cell_name, sealed


@dataclass(frozen=True)
class ModelFreeParams:
    gamma: float = param(1.0, "discount factor", lo=0.0, hi=1.0)
    alpha: float = param(0.1, "step size (constant schedule)", lo=0.0, hi=1.0, lo_open=True)
    alpha_schedule: str = param("constant", "step size: constant alpha, or 1/n per (s, a)",
                                choices=("constant", "1/n"))
    epsilon: float = param(0.1, "exploration: probability of a random action", lo=0.0, hi=1.0)
    epsilon_schedule: str = param("constant", "epsilon over episodes: constant, linear or "
                                  "exponential decay down to epsilon_min",
                                  choices=("constant", "linear", "exponential"))
    epsilon_min: float = param(0.01, "floor of a decaying epsilon", lo=0.0, hi=1.0)
    epsilon_decay: float = param(0.5, "linear: fraction of the episodes to reach the floor; "
                                 "exponential: factor per episode is (1 - epsilon_decay / 100)",
                                 lo=0.0, hi=1.0, lo_open=True)
    q0: float = param(0.0, "initial value of every Q(s, a) (or V(s)): optimistic if high",
                      lo=-1e6, hi=1e6)
    episodes: int = param(200, "episodes to run", lo=1, hi=1_000_000)
    max_steps: int | None = param(None, "step limit per episode (a cut is truncation); "
                                  "default: the environment's own", lo=1, hi=1_000_000,
                                  nullable=True)
    first_visit: bool = param(True, "Monte Carlo: first-visit (else every-visit)")
    granularity: str = param("episode", "a snapshot per step or per episode",
                             choices=("step", "episode"))

    def __post_init__(self) -> None:
        check(self)

    def epsilon_at(self, episode: int) -> float:
        """epsilon for episode 1, 2, ... under the schedule."""
        if self.epsilon_schedule == "constant":
            return self.epsilon
        if self.epsilon_schedule == "linear":
            span = max(1.0, self.epsilon_decay * self.episodes)
            frac = min(1.0, (episode - 1) / span)
            return max(self.epsilon_min, self.epsilon + frac * (self.epsilon_min - self.epsilon))
        return max(self.epsilon_min, self.epsilon * (1 - self.epsilon_decay / 100) ** (episode - 1))


@dataclass(frozen=True)
class MCParams(ModelFreeParams):
    alpha_schedule: str = param("1/n", "step size: constant alpha, or 1/n per (s, a) "
                                "(sample averages, as in the book's boxes)",
                                choices=("constant", "1/n"))


DEFAULT_MAX_STEPS = 10_000


def step_limit(mdp: TabularMDP, p: ModelFreeParams) -> int:
    """The episode step limit: the parameter, or the environment's own (FrozenLake 100/200)."""
    if p.max_steps is not None:
        return p.max_steps
    if mdp.name == "frozenlake:4x4":
        return 100
    if mdp.name == "frozenlake:8x8":
        return 200
    return DEFAULT_MAX_STEPS


class Tabular:
    """Q (or V) as lists, with visit counts for 1/n step sizes."""

    def __init__(self, mdp: TabularMDP, p: ModelFreeParams, rng: np.random.Generator):
        self.mdp, self.p = mdp, p
        self.sampler = Sampler(mdp, rng)
        self.n_actions = mdp.n_actions
        inert = mdp.absorbing.tolist()
        # Absorbing states keep value 0 whatever q0 is: their value is never bootstrapped from.
        self.q = [[0.0 if inert[s] else p.q0] * mdp.n_actions for s in range(mdp.n_states)]
        self.n = [[0] * mdp.n_actions for _ in range(mdp.n_states)]
        self.limit = step_limit(mdp, p)

        uniform, n_actions = self.sampler.uniform, mdp.n_actions

        def tie_break(row: list[float], best: float) -> int:
            ties = [i for i, x in enumerate(row) if x == best]
            return ties[int(uniform() * len(ties))]

        def argmax(row: list[float]) -> int:
            """A greedy action, ties broken at random (as the book does)."""
            best = max(row)
            return row.index(best) if row.count(best) == 1 else tie_break(row, best)

        def epsilon_greedy(row: list[float], epsilon: float) -> int:
            if uniform() < epsilon:
                return int(uniform() * n_actions)
            best = max(row)  # argmax(row), inlined: this is the hottest line of a run
            return row.index(best) if row.count(best) == 1 else tie_break(row, best)

        # Closures, not methods: in a tabular learner call overhead is most of a step's cost.
        self.argmax, self.epsilon_greedy = argmax, epsilon_greedy
        self.constant_alpha = p.alpha if p.alpha_schedule == "constant" else None

    def step_size(self, s: int, a: int) -> float:
        """alpha, or 1/n(s, a) counting this visit."""
        self.n[s][a] += 1
        return self.constant_alpha or 1.0 / self.n[s][a]

    def random_action(self) -> int:
        return self.sampler.integers(self.n_actions) if self.n_actions > 1 else 0

    # --- what a learner sees --------------------------------------------------------------
    def step_snapshot(self, episode: int, t: int, total: int, s: int, a: int, r: float,
                      s_next: int, terminated: bool, target: float | None = None,
                      old: float | None = None, row: int | None = None, note: str = "",
                      **extra) -> Snapshot:
        transition = {"s": s, "a": a, "r": r, "s_next": s_next, "terminated": terminated}
        if target is not None:
            transition.update(target=target, error=target - old, old=old,
                              row=self.q[s if row is None else row][:])
        transition.update(extra)
        return Snapshot(kind="step", iteration=episode, step=total, updated=(s,),
                        transition=transition, note=note or (
                            f"Episode {episode}, step {t}: {cell_name(self.mdp, s)} "
                            f"{self.mdp.action_labels[a]} \u2192 {cell_name(self.mdp, s_next)}, "
                            f"reward {r:g}"))

    def episode_snapshot(self, episode: int, total: int, g: float, length: int,
                         terminated: bool, status: str | None, v: np.ndarray | None = None,
                         **metrics: float) -> Snapshot:
        if v is None:
            flat: list[float] = []
            for row in self.q:
                flat.extend(row)  # one flat copy: the cheapest, and one object for the GC
            greedy = functools.cache(functools.partial(greedy_arrays, flat, self.n_actions))
            # Computed on first read (see snapshot.Derived): most are read only for metrics.
            q, pi, v = (lambda: greedy()[0]), (lambda: greedy()[1]), (lambda: greedy()[2])
        else:
            q = pi = None  # prediction: the policy is given, only V is learned
        end = "reached a terminal state" if terminated else f"was cut at {length} steps"
        return Snapshot(
            kind="episode", iteration=episode, step=total, v=v, q=q, pi=pi, status=status,
            metrics={"episode_return": g, "episode_length": length, "total_steps": total,
                     **metrics},
            note=f"Episode {episode}: return {g:.3g} in {length} steps; it {end}")


def greedy_arrays(flat: list[float], n_actions: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Q as an array, the greedy policy (ties share it evenly) and V derived from Q under it."""
    q = sealed(np.array(flat).reshape(-1, n_actions))
    best_q = q.max(axis=1, keepdims=True)
    best = q >= best_q - 1e-12
    return q, sealed(best / best.sum(axis=1, keepdims=True)), sealed(best_q[:, 0])


def finished(episode: int, p: ModelFreeParams) -> str | None:
    """The run's status after ``episode``: budget_exhausted at the last one."""
    return "budget_exhausted" if episode == p.episodes else None
