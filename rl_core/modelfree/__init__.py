"""What the Monte Carlo and TD methods (S&B chapters 5 and 6) share: their parameters, the
learner's table, epsilon-greedy choices, snapshots, repetitions over runs, and the explanation
of one update. Each algorithm is its own file in ``rl_core/algorithms/``.

The learner keeps Q as Python lists of floats: a tabular step touches one row, and list access
is several times cheaper than numpy scalar indexing, which decides the steps per second.
"""

from __future__ import annotations

import bisect
import functools
import math
import operator
from collections.abc import Callable, Iterator, Mapping
from types import SimpleNamespace
from typing import Any

import numpy as np

from rl_core.core.explain import count, fmt
from rl_core.core.mdp import Sampler, TabularMDP
from rl_core.core.protocol import Curve, Param, ParamError
from rl_core.core.snapshot import Snapshot, WindowSums, readonly, units

GAMMA = Param("gamma", "float", 1.0, "discount factor", lo=0.0, hi=1.0)
ALPHA = Param("alpha", "float", 0.1, "step size (constant schedule)", lo=0.0, hi=1.0,
              lo_open=True)
ALPHA_SCHEDULE = Param("alpha_schedule", "choice", "constant", "step size: constant alpha, or "
                       "1/n per (s, a) (sample averages)", choices=("constant", "1/n"))
EPSILON = Param("epsilon", "float", 0.1, "exploration: probability of a random action",
                lo=0.0, hi=1.0)
EPSILON_SCHEDULE = Param("epsilon_schedule", "choice", "constant", "epsilon over episodes: "
                         "constant, linear or exponential decay down to epsilon_min",
                         choices=("constant", "linear", "exponential"))
EPSILON_MIN = Param("epsilon_min", "float", 0.01, "floor of a decaying epsilon", lo=0.0, hi=1.0)
EPSILON_DECAY = Param("epsilon_decay", "float", 0.5, "linear: fraction of the episodes to reach "
                      "the floor; exponential: factor per episode is (1 - epsilon_decay / 100)",
                      lo=0.0, hi=1.0, lo_open=True)
Q0 = Param("q0", "float", 0.0, "initial value of every Q(s, a): optimistic if high",
           lo=-1e6, hi=1e6)
V0 = Q0.but(help="initial value of every V(s)")
EPISODES = Param("episodes", "int", 200, "episodes to run", lo=1, hi=1_000_000)
MAX_STEPS = Param("max_steps", "int", None, "step limit per episode (a cut is truncation); "
                  "empty: the environment's own", lo=1, hi=1_000_000, nullable=True)
FIRST_VISIT = Param("first_visit", "bool", True, "first-visit (else every-visit) Monte Carlo")
GRANULARITY = Param("granularity", "choice", "episode", "a snapshot per step or per episode",
                    choices=("step", "episode"))
BATCH = Param("batch", "bool", False, "batch updating (S&B 6.3): after each episode, V is what "
              "sweeping every episode so far with a small alpha converges to")
POLICY = Param("policy", "text", "random", "the policy to evaluate: one of the environment's "
               "(random: equiprobable; Blackjack: stick_20)")
RUNS = Param("runs", "int", 1, "independent repetitions; curves are averaged", lo=1, hi=1000)

CONTROL = (GAMMA, ALPHA, ALPHA_SCHEDULE, EPSILON, EPSILON_SCHEDULE, EPSILON_MIN, EPSILON_DECAY,
           Q0, EPISODES, MAX_STEPS, GRANULARITY)
PREDICTION = (GAMMA, ALPHA, ALPHA_SCHEDULE, V0, EPISODES, MAX_STEPS, GRANULARITY, BATCH,
              POLICY)
MC_ALPHA_SCHEDULE = ALPHA_SCHEDULE.but(default="1/n", help="step size: constant alpha, or 1/n "
                                       "per (s, a) (sample averages, as in the book's boxes)")

RETURN_CURVES = (Curve("episode_return", "return", "episode", smooth=True),
                 Curve("episode_length", "steps", "episode", panel="lower"))
# its own panel: an error and a return are not read on one axis
ERROR_CURVES = (Curve("rms_error", "RMS error (vs exact v_pi)", "episode", panel="error"),)
COUNTERS = {"episodes": "iteration", "steps": "step"}
DEFAULT_MAX_STEPS = 10_000


class Batch:
    """Batch updating (S&B section 6.3, Figure 6.2): the episodes seen so far, kept as counts,
    and the values that sweeping them all again and again converges to, for any alpha small
    enough to converge (the book uses 0.001); computed here at that fixed point directly.

    Batch TD(0) sums alpha (R + gamma V(S') - V(S)) over the batch's transitions from each
    state until the sums vanish: V(s) = mean over visits of R + gamma V(S'), the
    certainty-equivalence estimate of the batch's own model (a linear solve). Batch constant-
    alpha MC sums alpha (G - V(S)) over the visits: V(s) = the mean of their returns.
    """

    def __init__(self, n_states: int, gamma: float):
        self.gamma = gamma
        self.n = np.zeros(n_states)  # visits (transitions from s, or returns of s)
        self.total = np.zeros(n_states)  # their rewards (TD) or returns (MC)
        self.next = np.zeros((n_states, n_states))  # TD: non-terminal transitions s -> s'

    def transition(self, s: int, r: float, s_next: int, terminated: bool) -> None:
        self.n[s] += 1
        self.total[s] += r
        if not terminated:
            self.next[s, s_next] += 1

    def visit(self, s: int, g: float) -> None:
        self.n[s] += 1
        self.total[s] += g

    def td_values(self, v: list[float]) -> None:
        """V(s) for the visited states: (I - gamma P) V = r, P and r the batch's means;
        states not visited keep their values."""
        seen = np.flatnonzero(self.n > 0)
        rest = np.flatnonzero(self.n == 0)
        vv = np.asarray(v, dtype=np.float64)
        p = self.next[seen] / self.n[seen, None]
        r = self.total[seen] / self.n[seen] + self.gamma * p[:, rest] @ vv[rest]
        a = np.eye(len(seen)) - self.gamma * p[:, seen]
        x = np.linalg.lstsq(a, r, rcond=None)[0]
        for s, value in zip(seen.tolist(), x.tolist(), strict=True):
            v[s] = value

    def mc_values(self, v: list[float]) -> None:
        for s in np.flatnonzero(self.n > 0).tolist():
            v[s] = self.total[s] / self.n[s]


def check_budget(v, problem, limits) -> None:
    """runs x episodes within the setting RLC_MAX_EPISODES."""
    if v["episodes"] * v["runs"] > limits.max_episodes:
        raise ParamError("episodes", f"runs x episodes = {v['episodes'] * v['runs']} is over "
                         f"the limit of {limits.max_episodes} (RLC_MAX_EPISODES)", v["episodes"])


def check_policy(v, problem, limits, name: str = "policy") -> None:
    """The named policy is one the problem has."""
    if v[name] not in problem.policy_names:
        raise ParamError(name, f"{name} must be one of {', '.join(problem.policy_names)}; got "
                         f"{v[name]!r}", v[name])


def check_prediction(v, problem, limits) -> None:
    """The budget and the policy to evaluate."""
    check_budget(v, problem, limits)
    check_policy(v, problem, limits)


def epsilon_at(p: SimpleNamespace, episode: int) -> float:
    """epsilon for episode 1, 2, ... under the schedule."""
    if p.epsilon_schedule == "constant":
        return p.epsilon
    if p.epsilon_schedule == "linear":
        span = max(1.0, p.epsilon_decay * p.episodes)
        frac = min(1.0, (episode - 1) / span)
        return max(p.epsilon_min, p.epsilon + frac * (p.epsilon_min - p.epsilon))
    return max(p.epsilon_min, p.epsilon * (1 - p.epsilon_decay / 100) ** (episode - 1))


class Learner:
    """A model-free learner's table (Q, or V in column 0) and what every method needs of it:
    the environment's sampler, step sizes, greedy and epsilon-greedy choices, snapshots."""

    def __init__(self, mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator,
                 evaluating: np.ndarray | None = None):
        """``evaluating``: the policy a prediction method evaluates (it learns V, not Q)."""
        self.mdp, self.p, self.evaluating = mdp, p, evaluating
        self.sampler = Sampler(mdp, gen)
        self.env_step, self.start = self.sampler.step, self.sampler.reset
        self.uniform = self.sampler.uniform
        inert = mdp.absorbing.tolist()
        allowed = mdp.allowed.tolist()
        # Absorbing states keep value 0 whatever q0 is: they are never bootstrapped from. An
        # action a state does not allow is worth -inf, so no max ever picks it.
        self.q = [[(0.0 if inert[s] else p.q0) if ok else -np.inf for ok in allowed[s]]
                  for s in range(mdp.n_states)]
        self.v = [0.0 if inert[s] else p.q0 for s in range(mdp.n_states)]  # V(s), prediction
        self.actions = [[a for a, ok in enumerate(row) if ok] for row in allowed]
        self.n = [[0] * mdp.n_actions for _ in range(mdp.n_states)]
        self.returns = [0.0] * mdp.n_states  # sum of the returns seen from s (MC prediction)
        self.limit = p.max_steps or mdp.time_limit or DEFAULT_MAX_STEPS
        self.total = 0  # steps of the episodes finished so far
        self.whole_next = True  # whether the next snapshot must carry the whole tables
        self.constant_alpha = p.alpha if p.alpha_schedule == "constant" else None
        uniform, actions = self.uniform, self.actions

        def tie_break(row: list[float], best: float) -> int:
            ties = [i for i, x in enumerate(row) if x == best]
            return ties[int(uniform() * len(ties))]

        def argmax(row: list[float]) -> int:
            """A greedy action, ties broken at random (as the book does)."""
            best = max(row)
            return row.index(best) if row.count(best) == 1 else tie_break(row, best)

        q = self.q

        def epsilon_greedy(s: int, epsilon: float) -> int:
            """A random allowed action with probability epsilon, else a greedy one."""
            if uniform() < epsilon:
                mine = actions[s]
                return mine[int(uniform() * len(mine))]
            row = q[s]  # argmax(row), inlined: this runs every step
            best = max(row)
            return row.index(best) if row.count(best) == 1 else tie_break(row, best)

        # Closures, not methods: in a tabular learner call overhead is most of a step's cost.
        self.argmax, self.epsilon_greedy = argmax, epsilon_greedy
        if evaluating is not None and not np.array_equal(evaluating, mdp.policy("random")):
            # A prediction method follows the policy it evaluates (stick_20, ...).
            self.random_action = policy_sampler(evaluating, uniform)
        self.marks: dict[str, float] = {}
        self.mark: Callable[[int, int], None] | None = None  # see _watch
        if mdp.indicators:
            self._watch(mdp.indicators)

    def _watch(self, indicators) -> None:
        """Fill the environment's indicator curves: the episode's first action in each
        watched state (wrapping start and step only for environments that declare some)."""
        watched: dict[int, list[tuple[str, int]]] = {}
        for name, (s, a) in indicators.items():
            watched.setdefault(s, []).append((name, a))
        reset, step = self.start, self.env_step
        self.marks = {name: 0.0 for name in indicators}
        self.seen: set[int] = set()

        def start() -> int:
            self.marks = {name: 0.0 for name in indicators}
            self.seen = set()
            return reset()

        def mark(s: int, a: int) -> None:
            if s in watched and s not in self.seen:
                self.seen.add(s)
                for name, wanted in watched[s]:
                    self.marks[name] = 1.0 if a == wanted else 0.0

        def env_step(s: int, a: int):
            mark(s, a)
            return step(s, a)

        self.start, self.env_step, self.mark = start, env_step, mark

    def alpha(self, s: int, a: int) -> float:
        """The step size of this visit of (s, a): alpha, or 1/n(s, a) counting it."""
        self.n[s][a] += 1
        return self.constant_alpha or 1.0 / self.n[s][a]

    def random_action(self, s: int) -> int:
        """An action of the equiprobable random policy."""
        mine = self.actions[s]
        return mine[int(self.uniform() * len(mine))] if len(mine) > 1 else mine[0]

    def expected(self, s: int, epsilon: float) -> float:
        """sum_a pi(a|s) Q(s, a) under the epsilon-greedy policy (S&B eq. 6.9)."""
        row = [self.q[s][a] for a in self.actions[s]]
        return (1 - epsilon) * max(row) + epsilon * sum(row) / len(row)

    # --- snapshots: what a learner sees --------------------------------------------------
    def emit(self, episode: int, t: int, s: int, a: int, r: float, s_next: int,
             terminated: bool, **terms) -> Snapshot:
        """The snapshot of one step: the transition, the row it changed (with ``terms``, the
        update's terms: V(s), or Q(s, .) and its greedy V and pi)."""
        mdp = self.mdp
        rows: dict = {}
        if self.whole_next:  # the run's first snapshot has the whole tables
            self.whole_next = False
            rows = self._tables()
        elif self.evaluating is not None:
            rows = {"v_rows": {s: self.v[s]}} if terms else {}
        elif terms:
            row = tuple(self.q[s])
            best = max(row)
            ties = [x == best for x in row]
            rows = {"q_rows": {s: row}, "v_rows": {s: best},
                    "pi_rows": {s: tuple(x / sum(ties) for x in ties)}}
        return Snapshot(kind="step", iteration=episode, step=self.total + t, updated=(s,),
                        terms={"s": s, "a": a, "r": r, "s_next": s_next,
                               "terminated": terminated, **terms}, **rows,
                        note=f"Episode {episode}, step {t}: {mdp.state_name(s)} "
                             f"{mdp.action_labels[a]} \u2192 {mdp.state_name(s_next)}, "
                             f"reward {fmt(r)}")

    def _tables(self) -> dict:
        """Snapshot fields with the whole tables: V and the evaluated policy for prediction;
        else Q, the greedy policy and V (built on first read)."""
        if self.evaluating is not None:
            return {"v": functools.partial(readonly, self.v.copy()),
                    "pi": self.evaluating}
        flat: list[float] = []
        for row in self.q:
            flat.extend(row)  # one flat copy: the cheapest, and one object for the GC
        mdp, made = self.mdp, []

        def tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            if not made:  # built once, on first read (a closure: functools.cache costs more
                made.append(greedy_tables(flat, mdp))  # to make than this episode's steps)
            return made[0]

        return {"q": lambda: tables()[0], "pi": lambda: tables()[1], "v": lambda: tables()[2]}

    def episode_end(self, episode: int, g: float, length: int, terminated: bool,
                    v: Callable[[], np.ndarray] | None = None, **metrics: float) -> Snapshot:
        """The snapshot of an episode's end: its return and length, and the whole tables
        (a prediction run that keeps V elsewhere gives it as ``v``, built when read)."""
        fields = self._tables() if v is None else {"v": v, "pi": self.evaluating}
        self.whole_next = False
        self.total += length
        metrics = {"episode_return": g, "episode_length": length, **metrics}
        if self.marks:
            metrics.update(self.marks)
            self.marks = dict.fromkeys(self.marks, 0.0)
            self.seen = set()  # the next episode watches its own first actions

        return self.episode_snapshot(episode, g, length, terminated, self.total, metrics, fields)

    def episode_snapshot(self, episode: int, g: float, length: int, terminated: bool,
                         total: int, metrics: dict[str, float], fields: Mapping[str, Any]
                         ) -> Snapshot:
        """The snapshot of an episode's end after ``total`` steps of the run, changing
        nothing (a block of episodes makes its episodes' snapshots when they are read)."""
        def note() -> str:  # read for the frames shown only: most episodes are not
            end = ("reached a terminal state" if terminated
                   else f"was cut at {count(length, 'step')}")
            return f"Episode {episode}: return {fmt(g)} in {count(length, 'step')}; it {end}"

        snap = Snapshot.episode(episode, note, total, metrics, fields)
        if episode == self.p.episodes:  # the run's length, as asked
            return snap.replace(status="budget_exhausted",
                                results={"outcome": f"finished: {count(episode, 'episode')}"})
        return snap


def policy_sampler(pi: np.ndarray, uniform: Callable[[], float]) -> Callable[[int], int]:
    """A function s -> an action drawn from pi(.|s) with the run's uniforms (no draw where
    pi is deterministic)."""
    one: list[int | None] = []
    cums: list[tuple[float, ...]] = []
    acts: list[tuple[int, ...]] = []
    for row in np.asarray(pi):
        keep = np.flatnonzero(row > 0)
        one.append(int(keep[0]) if len(keep) == 1 else None)
        acts.append(tuple(int(a) for a in keep))
        cums.append(tuple(float(c) for c in np.cumsum(row[keep])[:-1]))

    def act(s: int) -> int:
        a = one[s]
        if a is not None:
            return a
        return acts[s][bisect.bisect_right(cums[s], uniform())]

    return act


def greedy_tables(flat: list[float], mdp: TabularMDP
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Q as an array, the greedy policy (ties share it evenly) and V = max_a Q."""
    q = readonly(np.array(flat).reshape(-1, mdp.n_actions), copy=False)
    best_q = q.max(axis=1, keepdims=True)
    best = q >= best_q - 1e-12
    return q, readonly(best / best.sum(axis=1, keepdims=True), copy=False), \
        readonly(best_q[:, 0], copy=False)


def mean_and_se(values: list[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (0 for a single run)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size < 2:
        return float(x.mean()), 0.0
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size))


def repeated(make_run: Callable[[np.random.Generator], Iterator[Snapshot]], runs: int,
             seed: int, window: tuple[int, int | None] | None = None, blocks: bool = False
             ) -> Iterator[Snapshot]:
    """Run 0's snapshots (seed ``seed``), each episode's metrics averaged over ``runs`` runs.

    Run i uses ``numpy.random.default_rng(seed + i)``, so algorithms compared with one seed
    face the same sequence of generators. The other runs advance one episode each time run 0
    finishes one; only run 0 is shown step by step. With ``window`` (first, last episode,
    1-based inclusive; last None: the end), the last snapshot's ``results["per_run"]`` has
    each curve's mean over the window, run by run (what a parameter study averages).
    A run's blocks (Snapshot.block) are kept as they are with ``blocks`` and a single run
    (nothing to average), else taken apart.
    """
    sums = WindowSums(window) if window else None
    main = make_run(np.random.default_rng(seed))
    if runs == 1 and sums is None:
        yield from (main if blocks else units(main))  # nothing to average
        return
    main = units(main)
    others = [units(make_run(np.random.default_rng(seed + i))) for i in range(1, runs)]
    for snap in main:
        if snap.kind != "episode":
            yield snap
            continue
        episodes = [snap] + [next(s for s in run if s.kind == "episode") for run in others]
        if sums is not None:
            sums.add(snap.iteration, {k: [e.metrics[k] for e in episodes]
                                      for k in snap.metrics})
            if snap.status is not None:
                snap = snap.replace(results={**snap.results, "per_run": sums.means()})
        if runs == 1:
            yield snap
            continue
        metrics = {}
        for key in snap.metrics:
            metrics[key], metrics[f"{key}_se"] = mean_and_se([e.metrics[key] for e in episodes])
        yield snap.replace(metrics=metrics)


def repeat(algorithm: Callable[..., Iterator[Snapshot]], blocks: bool = False) -> Callable:
    """The registry's ``run`` for a model-free method: ``p.runs`` runs from ``seed`` (its
    ``run_blocks`` with ``blocks``)."""
    def run(mdp: TabularMDP, p: SimpleNamespace, seed: int) -> Iterator[Snapshot]:
        # A generator: the options are read when the run starts (a study sets its window).
        yield from repeated(lambda gen: algorithm(mdp, p, gen), p.runs, seed,
                            getattr(p, "per_run_window", None), blocks)
    return run


def rms_error(v: list[float] | np.ndarray, exact: np.ndarray | None, live: np.ndarray
              ) -> dict[str, float]:
    """{"rms_error": ...} over the non-terminal states, or nothing without exact values."""
    if exact is None:
        return {}
    getter, target, root_n = _live_values(exact, live)
    # math.dist and itemgetter run in C: this is called once per episode of every run
    return {"rms_error": math.dist(getter(v), target) / root_n}


_LIVE: dict = {}  # (id(exact), id(live)) -> (exact, live, getter, exact's live values, root n)


def _live_values(exact: np.ndarray, live: np.ndarray) -> tuple:
    """(a getter of V's live entries, exact's live entries, sqrt of their number), built once
    per run (the run keeps ``exact`` and ``live``; they are kept here to keep their ids)."""
    key = (id(exact), id(live))
    hit = _LIVE.get(key)
    if hit is None or hit[0] is not exact or hit[1] is not live:
        idx = [int(i) for i in live] or [0]
        getter = operator.itemgetter(*idx) if len(idx) > 1 else (lambda v, i=idx[0]: (v[i],))
        hit = _LIVE[key] = (exact, live, getter, tuple(float(exact[i]) for i in idx),
                            math.sqrt(len(idx)))
        while len(_LIVE) > 16:
            _LIVE.pop(next(iter(_LIVE)))
    return hit[2:]


# --- explaining one update ---------------------------------------------------------------


def replay_update(alg, mdp: TabularMDP, p: SimpleNamespace, seed: int, s: int, upto: int
                   ) -> tuple[Snapshot, dict | None]:
    """Snapshot ``upto`` of the run, and the last update of state ``s`` up to it (its terms).

    At granularity ``episode`` the run is replayed step by step to the end of the episode the
    snapshot shows, so that its updates can be read one by one.
    """
    shown, last = None, None
    for i, snap in enumerate(alg.run(mdp, p, seed), 1):
        shown, last = snap, _update_of(snap, s) or last
        if i >= upto:
            break
    if p.granularity != "step":
        last = None
        for snap in alg.run(mdp, SimpleNamespace(**{**vars(p), "granularity": "step"}), seed):
            if snap.iteration > shown.iteration:
                break
            last = _update_of(snap, s) or last
    return shown, last


def _update_of(snap: Snapshot, s: int) -> dict | None:
    t = snap.terms
    if snap.kind == "step" and t is not None and t.get("s") == s and "target" in t:
        return {"episode": snap.iteration, "step": snap.step, **t}
    return None
