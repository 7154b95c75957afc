"""TD control over many runs in lockstep: every run advanced together, one numpy operation per
time step across runs (each run in its own episode; a run that ends an episode starts its
next one at once), as the bandit testbed does.

The one-run box (``rl_core/algorithms/*.py``) stays the reference. Each algorithm declares its
update for this engine in a few lines (a :class:`Update`, given to ``modelfree.repeat``); the
engine does what they share: the start and the step of every run's environment, the
epsilon-greedy choices (ties at random), the step sizes and each episode's metrics.

The random streams are laid out as before: run i draws from ``default_rng(seed + i)``, and
from it exactly the uniforms (and reward noises) its own box would draw, in the same order and
in the same blocks of ``Sampler.BLOCK`` (:class:`Draws` keeps a block and a position per run).
So run i in lockstep is run i of the box, number for number, whatever the number of runs, and
the averaged curves and their standard errors (over the runs' own episode values) are the
box's exactly; the tests compare them bit for bit.

Shown, as ``repeated`` shows it: run 0's tables at the end of each of its episodes, with each
episode's metrics averaged over the runs once every run has finished that episode. Run 0 is
held while it is more than ``AHEAD`` episodes ahead of the slowest run, so the copies of its
table waiting to be shown stay bounded.

Memory: every run's table at once, runs x S x A floats, and as many counts for 1/n step sizes
(the largest run allowed, 1000 runs on a 100x100 grid, peaked at 388 MB resident with a
constant alpha and 691 MB with 1/n; the same runs one by one as Python lists peaked at 9.8 GB).
Below ``runs.LOCKSTEP_RUNS`` runs the box goes one run after another: a numpy step costs about
as much as 30 to 50 of its steps.
"""

from __future__ import annotations

import collections
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from rl_core.core.mdp import Sampler, TabularMDP
from rl_core.core.snapshot import Snapshot, WindowSums
from rl_core.modelfree.params import DEFAULT_MAX_STEPS, epsilon_at
from rl_core.modelfree.snapshots import Snapshots, greedy_tables
from rl_core.modelfree.table import Table, constant_alpha

BLOCK = Sampler.BLOCK
AHEAD = 64  # episodes run 0 may finish before the slowest run finishes them


@dataclass(frozen=True)
class Update:
    """An algorithm's TD update for the engine: ``step(L, rows, s, a, r, s_next, terminated,
    epsilon, a_next)`` updates ``L.q`` (and ``L.estimates``) for the runs ``rows`` after each
    took A in S and saw R, S'; ``on_policy``: A' is chosen from S' before the update (Sarsa)
    and taken next, else A is chosen at the top of each step; ``estimates``: how many extra
    copies of Q the method keeps (Double Q-learning's Q1 and Q2), in ``L.estimates``."""

    step: Callable[..., None]
    on_policy: bool = False
    estimates: int = 0


class Draws:
    """Each run's U[0, 1) draws and N(0, 1) draws, from its own generator in blocks of
    ``BLOCK``, each block drawn when the run first needs it: the very numbers, in the very
    order, that the run's own Sampler would give."""

    def __init__(self, seeds: list[int]):
        self.rngs = [np.random.default_rng(s) for s in seeds]
        n = len(seeds)
        self._u = (np.empty((n, BLOCK)), np.full(n, BLOCK))
        self._z: tuple[np.ndarray, np.ndarray] | None = None

    def uniform(self, rows: np.ndarray) -> np.ndarray:
        """One uniform for each run in ``rows`` (distinct run indices)."""
        return self._take(rows, self._u, np.random.Generator.random)

    def normal(self, rows: np.ndarray) -> np.ndarray:
        """One standard normal for each run in ``rows``."""
        if self._z is None:
            n = len(self.rngs)
            self._z = (np.empty((n, BLOCK)), np.full(n, BLOCK))
        return self._take(rows, self._z, np.random.Generator.standard_normal)

    def _take(self, rows: np.ndarray, stream: tuple[np.ndarray, np.ndarray],
              fill: Callable) -> np.ndarray:
        buf, at = stream
        pos = at[rows]
        empty = pos == BLOCK
        if empty.any():
            for r in rows[empty].tolist():
                buf[r] = fill(self.rngs[r], BLOCK)
            pos[empty] = 0
        at[rows] = pos + 1
        return buf[rows, pos]


class World:
    """The environment's start and step for many runs at once, drawing as ``Sampler`` does:
    no draw where a row has one outcome (or the start one state), else the outcome whose
    cumulative probability bisects the uniform; reward noise N(0, sd^2) where sd > 0. With
    the environment's indicators (the first action taken in a watched state, per episode)."""

    def __init__(self, mdp: TabularMDP, draws: Draws, runs: int):
        self.draws, self.n_actions = draws, mdp.n_actions
        keep = mdp.prob > 0
        n_out = keep.sum(axis=2).reshape(-1)
        order = np.argsort(~keep, axis=2, kind="stable")  # each row's outcomes first
        cum = np.take_along_axis(np.cumsum(mdp.prob, axis=2), order, 2).reshape(len(n_out), -1)
        # Sampler bisects the cumulative sums of all outcomes but the last: the others never
        # count (+inf), so the number of those <= u is the outcome's index.
        cum[np.arange(cum.shape[1])[None, :] >= n_out[:, None] - 1] = np.inf
        self.cum, self.order = cum, order.reshape(len(n_out), -1)
        self.next_state = mdp.next_state.reshape(len(n_out), -1)
        self.reward = mdp.reward.reshape(len(n_out), -1).astype(np.float64)
        self.terminated = mdp.terminated.reshape(len(n_out), -1)
        self.stochastic = n_out > 1
        sd = None if mdp.reward_sd is None else mdp.reward_sd.reshape(-1)
        self.sd = sd if sd is not None and sd.any() else None
        start = np.flatnonzero(mdp.start > 0)
        self.starts, self.start_cum = start, np.cumsum(mdp.start[start])[:-1]
        # indicators: per watched state, its names and wanted actions; per run, seen or not
        self.watched = {}
        for name, (s, a) in mdp.indicators.items():
            self.watched.setdefault(s, []).append((name, a))
        self.seen = {s: np.zeros(runs, dtype=bool) for s in self.watched}
        self.marks = {name: np.zeros(runs) for name in mdp.indicators}

    def reset(self, rows: np.ndarray) -> np.ndarray:
        """A start state for each run in ``rows``; their indicators watch a new episode."""
        for seen in self.seen.values():
            seen[rows] = False
        for marks in self.marks.values():
            marks[rows] = 0.0
        if len(self.starts) == 1:
            return np.full(len(rows), self.starts[0])
        u = self.draws.uniform(rows)
        return self.starts[(self.start_cum[None, :] <= u[:, None]).sum(axis=1)]

    def step(self, rows: np.ndarray, s: np.ndarray, a: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(S', R, terminated) of each run in ``rows`` taking ``a`` in ``s``."""
        for ws, named in self.watched.items():
            first = (s == ws) & ~self.seen[ws][rows]
            if first.any():
                self.seen[ws][rows[first]] = True
                for name, wanted in named:
                    self.marks[name][rows[first]] = (a[first] == wanted).astype(np.float64)
        row = s * self.n_actions + a
        j = np.zeros(len(rows), dtype=np.intp)
        st = self.stochastic[row]
        if st.any():
            u = self.draws.uniform(rows[st])
            j[st] = (self.cum[row[st]] <= u[:, None]).sum(axis=1)
        k = self.order[row, j]
        r = self.reward[row, k]
        if self.sd is not None:
            sd = self.sd[row]
            noisy = sd != 0
            if noisy.any():
                r[noisy] = r[noisy] + sd[noisy] * self.draws.normal(rows[noisy])
        return self.next_state[row, k], r, self.terminated[row, k]


class Learners:
    """``runs`` learners' tables side by side: ``q`` (runs, S, A), the visit counts of 1/n
    step sizes, and the choices in them, drawing as ``policies.greedy_choices`` does."""

    def __init__(self, mdp: TabularMDP, p: SimpleNamespace, runs: int, draws: Draws,
                 estimates: int = 0, alphas: np.ndarray | None = None):
        self.p, self.draws = p, draws
        one = np.array(Table(mdp, p.q0, None).q, dtype=np.float64)
        self.q = np.repeat(one[None], runs, axis=0)
        self.estimates = [self.q.copy() for _ in range(estimates)]
        # each run's constant alpha (a study's runs at several values side by side)
        self.alphas = (alphas if alphas is not None or not constant_alpha(p)
                       else np.full(runs, float(constant_alpha(p))))
        self.n = None if self.alphas is not None else np.zeros(self.q.shape, dtype=np.int64)
        self.allowed = mdp.allowed
        self.n_allowed = mdp.allowed.sum(axis=1)
        # each state's allowed actions first, in order (the box's actions[s])
        self.actions = np.argsort(~mdp.allowed, axis=1, kind="stable")

    def uniform(self, rows: np.ndarray) -> np.ndarray:
        return self.draws.uniform(rows)

    def argmax(self, rows: np.ndarray, values: np.ndarray) -> np.ndarray:
        """A greedy action in each row of ``values`` (one per run in ``rows``): the only
        best, else one of the tied best drawn with the run's next uniform."""
        best = values.max(axis=1, keepdims=True)
        ties = values == best
        count = ties.sum(axis=1)
        out = ties.argmax(axis=1)
        tied = count > 1
        if tied.any():
            out[tied] = self._pick(ties[tied], count[tied], self.uniform(rows[tied]))
        return out

    @staticmethod
    def _pick(ties: np.ndarray, count: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The k-th tied action, k = int(u * count), as ``ties[int(uniform() * len(ties))]``."""
        k = (u * count).astype(np.intp)
        return (np.cumsum(ties, axis=1) > k[:, None]).argmax(axis=1)

    def epsilon_greedy(self, rows: np.ndarray, s: np.ndarray, epsilon: np.ndarray
                       ) -> np.ndarray:
        """An allowed action at random with probability epsilon, else a greedy one in Q."""
        explore = self.uniform(rows) < epsilon
        values = self.rows_of(self.q, rows, s)
        ties = values == values.max(axis=1, keepdims=True)
        count = ties.sum(axis=1)
        out = ties.argmax(axis=1)
        second = np.flatnonzero(explore | (count > 1))  # a random action or a tie: a draw
        if second.size:
            u = self.uniform(rows[second])
            ss = s[second]
            random = self.actions[ss, (u * self.n_allowed[ss]).astype(np.intp)]
            out[second] = np.where(explore[second], random,
                                   self._pick(ties[second], count[second], u))
        return out

    def rows_of(self, q: np.ndarray, rows: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Q(s, .) of each run in ``rows`` (``q[rows, s]``, gathered along one axis)."""
        n, states, actions = q.shape
        return q.reshape(n * states, actions).take(rows * states + s, axis=0)

    def expected(self, rows: np.ndarray, s: np.ndarray, epsilon: np.ndarray) -> np.ndarray:
        """sum_a pi(a|s) Q(s, a) under epsilon-greedy, summed as ``Table.expected`` sums."""
        values = self.rows_of(self.q, rows, s)
        allowed = self.allowed[s]
        total = np.zeros(len(rows))
        for j in range(values.shape[1]):  # in order, as Python's sum
            total = total + np.where(allowed[:, j], values[:, j], 0.0)
        return (1 - epsilon) * values.max(axis=1) + epsilon * total / self.n_allowed[s]

    def alpha(self, rows: np.ndarray, s: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Each run's step size for this visit of (s, a): alpha, or 1/n(s, a) counting it."""
        if self.n is None:
            return self.alphas[rows]
        self.n[rows, s, a] += 1
        return 1.0 / self.n[rows, s, a]

    def update(self, q: np.ndarray, rows: np.ndarray, s: np.ndarray, a: np.ndarray,
               target: np.ndarray, alpha: np.ndarray) -> None:
        """Q(S, A) <- Q(S, A) + alpha (target - Q(S, A)) in table ``q``."""
        _, states, actions = q.shape
        at, flat = (rows * states + s) * actions + a, q.reshape(-1)
        old = flat[at]
        flat[at] = old + alpha * (target - old)


def lockstep(mdp: TabularMDP, p: SimpleNamespace, seed: int, update: Update,
             window: tuple[int, int | None] | None = None) -> Iterator[Snapshot]:
    """``p.runs`` runs of a TD control method from ``seed`` in lockstep: the snapshots
    ``repeated`` makes of the same runs stepped one by one (see the module's docstring)."""
    runs, episodes = p.runs, p.episodes
    snaps = Snapshots(mdp, Table(mdp, p.q0, None), episodes, None, None)
    sums = WindowSums(window) if window else None
    total0 = 0
    for shown, columns, (flat, length, term) in _advance(mdp, [p] * runs, seed, update):
        total0 += length
        yield _shown(snaps, mdp, shown, flat, length, term, total0, columns, sums, runs)


SIDE_BY_SIDE = ("alpha", "epsilon")  # what a study may vary across the runs of one engine
LANES = 1000  # runs one engine takes in a study (each keeps a block of uniforms: 32 kB)


def study(mdp: TabularMDP, p: SimpleNamespace, seed: int, update: Update,
          window: tuple[int, int | None], name: str, values: list[float]
          ) -> Iterator[Snapshot]:
    """A parameter study of ``name`` (one of SIDE_BY_SIDE) over ``values`` in lockstep:
    ``p.runs`` runs per value, each exactly the run ``lockstep`` (and the box) makes of that
    value with this seed, as many values at a time as keep within LANES runs. A snapshot per
    episode of the slowest run (for the caller's stop and time checks); the last one's
    results hold ``per_value``: per value, each run's mean of every curve over ``window``,
    as ``repeated`` gives it in ``per_run``."""
    runs, per_value = p.runs, []
    group = max(1, LANES // runs)
    for at in range(0, len(values), group):
        chunk = values[at:at + group]
        lanes = [SimpleNamespace(**{**vars(p), name: x}) for x in chunk for _ in range(runs)]
        sums = WindowSums(window)
        shown = ", ".join(f"{x:g}" for x in chunk)
        for episode, columns, _ in _advance(mdp, lanes, seed, update, keep=False):
            sums.add(episode, columns)
            done = episode == p.episodes
            if done:
                means = sums.means()
                per_value += [{k: v[i * runs:(i + 1) * runs] for k, v in means.items()}
                              for i in range(len(chunk))]
            final = done and len(per_value) == len(values)
            results = ({"outcome": f"finished: {episode:,} episodes at each of "
                                   f"{len(values)} values", "per_value": per_value}
                       if final else {})
            yield Snapshot(kind="step", iteration=episode, step=episode,
                           status="budget_exhausted" if final else None, results=results,
                           note=f"Episode {episode:,} at {name} = {shown}")


def _advance(mdp: TabularMDP, lanes: list[SimpleNamespace], seed: int, update: Update,
             keep: bool = True) -> Iterator[tuple[int, dict[str, np.ndarray], tuple]]:
    """The engine: one run per entry of ``lanes`` (its options: they differ at most in
    alpha and epsilon), run i of each value from ``default_rng(seed + i % runs)``. Yields,
    for each episode every run has finished, its number, each metric's column over the runs
    and (with ``keep``) run 0's (flat Q, length, terminated) at its end."""
    p, n = lanes[0], len(lanes)
    runs, episodes = p.runs, p.episodes
    draws = Draws([seed + i % runs for i in range(n)])
    world = World(mdp, draws, n)
    alphas = (np.array([float(constant_alpha(x)) for x in lanes]) if constant_alpha(p)
              else None)
    L = Learners(mdp, p, n, draws, update.estimates, alphas)
    limit = p.max_steps or mdp.time_limit or DEFAULT_MAX_STEPS
    schedules: dict[float, list[float]] = {}  # each epsilon's, by episode (from 1)
    for x in lanes:
        if x.epsilon not in schedules:
            schedules[x.epsilon] = [0.0] + [epsilon_at(x, e) for e in range(1, episodes + 1)]
    eps_of = np.array([schedules[x.epsilon] for x in lanes])
    names = ("episode_return", "episode_length", "epsilon", *world.marks)
    done = {name: np.zeros((n, episodes)) for name in names}

    everyone = np.arange(n)
    episode = np.ones(n, dtype=np.int64)  # each run's episode (1-based)
    t, g = np.zeros(n, dtype=np.int64), np.zeros(n)
    s = world.reset(everyone)
    a = (L.epsilon_greedy(everyone, s, eps_of[everyone, episode]) if update.on_policy
         else np.zeros(n, dtype=np.intp))
    waiting: collections.deque = collections.deque()  # run 0's (q, steps, terminated)
    shown = 0
    while True:
        rows = everyone[episode <= episodes]
        if keep and len(waiting) >= AHEAD and rows.size and rows[0] == 0:
            rows = rows[1:]  # run 0 waits for the others
        if rows.size == 0 and not waiting:
            break
        if rows.size:
            s_now, eps = s[rows], eps_of[rows, episode[rows]]
            a_now = a[rows] if update.on_policy else L.epsilon_greedy(rows, s_now, eps)
            s_next, r, terminated = world.step(rows, s_now, a_now)
            t[rows] += 1
            g[rows] += r
            a_next = L.epsilon_greedy(rows, s_next, eps) if update.on_policy else None
            update.step(L, rows, s_now, a_now, r, s_next, terminated, eps, a_next)
            s[rows] = s_next
            if update.on_policy:
                a[rows] = a_next
            ends = terminated | (t[rows] >= limit)
            if ends.any():
                fin = rows[ends]
                k = episode[fin] - 1
                for name, value in (("episode_return", g[fin]), ("episode_length", t[fin]),
                                    ("epsilon", eps[ends])):
                    done[name][fin, k] = value
                for name, marks in world.marks.items():
                    done[name][fin, k] = marks[fin]
                if keep and fin[0] == 0:
                    waiting.append((L.q[0].ravel().tolist(), int(t[0]), bool(terminated[0])))
                episode[fin] += 1
                t[fin], g[fin] = 0, 0.0
                again = fin[episode[fin] <= episodes]
                if again.size:
                    s[again] = world.reset(again)
                    if update.on_policy:
                        a[again] = L.epsilon_greedy(again, s[again],
                                                    eps_of[again, episode[again]])
        ready = int(episode.min()) - 1  # episodes every run has finished
        while shown < ready:
            shown += 1
            yield (shown, {name: done[name][:, shown - 1] for name in names},
                   waiting.popleft() if keep else None)


def _shown(snaps: Snapshots, mdp: TabularMDP, episode: int, flat: list[float], length: int,
           terminated: bool, total: int, columns: dict[str, np.ndarray],
           sums: WindowSums | None, runs: int) -> Snapshot:
    """Episode ``episode``'s snapshot: run 0's tables then, the metrics over the runs (as
    ``repeated`` averages them)."""
    from rl_core.modelfree.runs import mean_and_se

    made: list = []

    def tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not made:
            made.append(greedy_tables(flat, mdp))
        return made[0]

    fields = {"q": lambda: tables()[0], "pi": lambda: tables()[1], "v": lambda: tables()[2]}
    lists = {name: col.astype(np.int64).tolist() if name == "episode_length" else col.tolist()
             for name, col in columns.items()}
    mine = {name: values[0] for name, values in lists.items()}
    snap = snaps.episode_snapshot(episode, mine["episode_return"], length, terminated, total,
                                  mine, fields)
    if sums is not None:
        sums.add(episode, lists)
        if snap.status is not None:
            snap = snap.replace(results={**snap.results, "per_run": sums.means()})
    if runs == 1:
        return snap
    metrics = {}
    for key, values in lists.items():
        metrics[key], metrics[f"{key}_se"] = mean_and_se(values)
    return snap.replace(metrics=metrics)
