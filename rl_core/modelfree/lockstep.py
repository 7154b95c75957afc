"""TD control, and TD(0) prediction (with batch updating), over many runs in lockstep: every
run advanced together, one numpy operation per time step across runs (each run in its own
episode; a run that ends an episode starts its next one at once), as the bandit testbed does;
for control, the compiled kernel (compiled.py) makes the same numbers run by run where numba
is installed.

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
(the largest run allowed, 1000 runs of 1000 episodes on a 100x100 grid, in the compiled
engine: Q-learning with a constant alpha peaked at 584 MB resident, Double Q-learning with 1/n
at 1.5 GB; the same runs one by one as Python lists peaked at 9.8 GB).
Below ``runs.LOCKSTEP_RUNS`` runs the box goes one run after another: a numpy step costs about
as much as 30 to 50 of its steps. With the compiled kernel, control goes through it from one
run: run 0's overlays (visits, TD errors) are counted there as its box counts them, so a lab's
run of one streams the box's frames byte for byte, at a quarter of the box's CPU.
"""

from __future__ import annotations

import collections
import functools
import importlib.util
import threading
import weakref
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from rl_core.core.mdp import Sampler, TabularMDP
from rl_core.core.protocol import first_alone
from rl_core.core.snapshot import Snapshot, WindowSums, readonly
from rl_core.modelfree.params import DEFAULT_MAX_STEPS, epsilon_at
from rl_core.modelfree.snapshots import Snapshots, greedy_tables, td_errors, visits_table
from rl_core.modelfree.table import Table, constant_alpha, initial_q

BLOCK = Sampler.BLOCK
AHEAD = 64  # episodes run 0 may finish before the slowest run finishes them


@dataclass(frozen=True)
class Update:
    """An algorithm's TD update for the engine: ``step(L, rows, s, a, r, s_next, terminated,
    epsilon, a_next)`` updates ``L.q`` (and ``L.estimates``) for the runs ``rows`` after each
    took A in S and saw R, S'; ``on_policy``: A' is chosen from S' before the update (Sarsa)
    and taken next, else A is chosen at the top of each step; ``estimates``: how many extra
    copies of Q the method keeps (Double Q-learning's Q1 and Q2), in ``L.estimates``;
    ``target``: the same update by name for the compiled kernel (compiled.TARGETS:
    ``next_action``, ``max``, ``expected``, ``double``), None if it has none."""

    step: Callable[..., None]
    on_policy: bool = False
    estimates: int = 0
    target: str | None = None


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


_WORLDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _world_tables(mdp: TabularMDP) -> tuple:
    """What ``World`` reads of ``mdp`` to step it, made once per model (every run of a class
    on one world shares them; nothing writes them)."""
    found = _WORLDS.get(mdp)
    if found is not None:
        return found
    keep = mdp.prob > 0
    n_out = keep.sum(axis=2).reshape(-1)
    order = np.argsort(~keep, axis=2, kind="stable")  # each row's outcomes first
    cum = np.take_along_axis(np.cumsum(mdp.prob, axis=2), order, 2).reshape(len(n_out), -1)
    # Sampler bisects the cumulative sums of all outcomes but the last: the others never
    # count (+inf), so the number of those <= u is the outcome's index.
    cum[np.arange(cum.shape[1])[None, :] >= n_out[:, None] - 1] = np.inf
    sd = None if mdp.reward_sd is None else mdp.reward_sd.reshape(-1)
    start = np.flatnonzero(mdp.start > 0)
    # indicators: per watched state, its names and wanted actions
    watched: dict[int, list] = {}
    for name, (s, a) in mdp.indicators.items():
        watched.setdefault(s, []).append((name, a))
    found = _WORLDS[mdp] = (
        cum, order.reshape(len(n_out), -1), mdp.next_state.reshape(len(n_out), -1),
        mdp.reward.reshape(len(n_out), -1).astype(np.float64),
        mdp.terminated.reshape(len(n_out), -1), n_out > 1,
        sd if sd is not None and sd.any() else None, start, np.cumsum(mdp.start[start])[:-1],
        watched)
    return found


class World:
    """The environment's start and step for many runs at once, drawing as ``Sampler`` does:
    no draw where a row has one outcome (or the start one state), else the outcome whose
    cumulative probability bisects the uniform; reward noise N(0, sd^2) where sd > 0. With
    the environment's indicators (the first action taken in a watched state, per episode)."""

    def __init__(self, mdp: TabularMDP, draws: Draws, runs: int):
        self.draws, self.n_actions = draws, mdp.n_actions
        (self.cum, self.order, self.next_state, self.reward, self.terminated, self.stochastic,
         self.sd, self.starts, self.start_cum, self.watched) = _world_tables(mdp)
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
        one = initial_q(mdp, p.q0)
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
    for shown, columns, (flat, length, term, *overlays) in _advance(mdp, [p] * runs, seed,
                                                                    update):
        total0 += length
        yield _shown(snaps, mdp, shown, flat, length, term, total0, columns, sums, runs,
                     overlays)


SIDE_BY_SIDE = ("alpha", "epsilon")  # what a study may vary across the runs of one engine
LANES = 1000  # runs one engine takes in a study (each keeps a block of uniforms: 32 kB)


def study(mdp: TabularMDP, p: SimpleNamespace, seed: int, update: Update,
          window: tuple[int, int | None], name: str, values: list[float]
          ) -> Iterator[Snapshot]:
    """A parameter study of ``name`` (one of SIDE_BY_SIDE) over ``values`` in lockstep:
    ``p.runs`` runs per value, each exactly the run ``lockstep`` (and the box) makes of that
    value with this seed: the first value alone (its point comes at once), then as many at a
    time as keep within LANES runs. A snapshot per episode of the slowest run (for the
    caller's stop and time checks); the last one's results hold ``per_value``: per value,
    each run's mean of every curve over ``window``, as ``repeated`` gives it in
    ``per_run``; the last snapshot of each group of values holds those finished so far."""
    runs, per_value = p.runs, []
    for chunk in first_alone(values, max(1, LANES // runs)):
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
                       if final else {"per_value": list(per_value)} if done else {})
            yield Snapshot(kind="step", iteration=episode, step=episode,
                           status="budget_exhausted" if final else None, results=results,
                           note=f"Episode {episode:,} at {name} = {shown}")


# The compiled kernels (compiled.py) where numba is installed and the method declares a target
COMPILED = importlib.util.find_spec("numba") is not None
CHUNK = 16  # the most episodes the kernel runs in one call (blocks grow 1, 2, 4, ...)


def _advance(mdp: TabularMDP, lanes: list[SimpleNamespace], seed: int, update: Update,
             keep: bool = True) -> Iterator[tuple[int, dict[str, np.ndarray], tuple]]:
    """The engine: one run per entry of ``lanes`` (its options: they differ at most in
    alpha and epsilon), run i of each value from ``default_rng(seed + i % runs)``. Yields,
    for each episode every run has finished, its number, each metric's column over the runs
    and (with ``keep``) run 0's (flat Q, length, terminated) at its end. The compiled kernel
    (compiled.py) makes the same numbers where it can, else one numpy step across runs."""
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
    if compiled_ready() and update.target is not None:
        from rl_core.modelfree.compiled import Lanes  # imports numba: not with rl_core

        lanes_ = Lanes(world, L, update, eps_of, limit, episodes, p.gamma, draws.rngs)
        yield from _compiled(lanes_, names, episodes, keep)
        return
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
                if keep and fin[0] == 0:  # (no overlays: the numpy steps do not count them)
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


_LOADING: threading.Thread | None = None  # the thread loading the kernels, while it does


def compiled_ready() -> bool:
    """Whether the compiled kernels serve this run: numba is installed and no other thread
    is loading them still (``warm_in_background``). Meanwhile a run takes the numpy engine or
    the box, the same numbers, rather than wait for a first install's compile (20-40 s)."""
    loading = _LOADING
    return COMPILED and (loading is None or loading is threading.current_thread())


def warm_in_background() -> threading.Thread:
    """``warm`` in a thread of its own, started; runs do not wait for it (compiled_ready)."""
    global _LOADING
    thread = threading.Thread(target=warm, name="warm-kernel", daemon=True)
    _LOADING = thread
    thread.start()
    return thread


def warm() -> float:
    """Load the compiled kernels (from numba's cache, or compile them once) with tiny runs,
    so that no student's run pays for it; its seconds (0 without numba)."""
    import time

    import rl_core
    from rl_core.core.protocol import ALGORITHMS, load, options

    global _LOADING
    if not COMPILED:
        return 0.0
    t0 = time.perf_counter()
    try:
        load()
        world = rl_core.make_gridworld("cliff")
        alg = ALGORITHMS["q_learning"]
        for snap in alg.run(world, options(alg.params, runs=2, episodes=1), 0):
            _ = snap.pi  # run 0's greedy tables, from their kernel too
        alg = ALGORITHMS["mc_control_es"]  # and Monte Carlo ES's (control_blocks.py)
        for _ in alg.blocks(world, options(alg.params, runs=1, episodes=2, max_steps=5), 0):
            pass
    finally:
        if _LOADING is threading.current_thread():
            _LOADING = None
    return time.perf_counter() - t0


def _compiled(lanes, names: tuple[str, ...], episodes: int, keep: bool
              ) -> Iterator[tuple[int, dict[str, np.ndarray], tuple]]:
    """``_advance``'s yields from the compiled kernel (``lanes``, a compiled.Lanes): every
    run through a chunk of episodes (run 0 one episode at a time with ``keep``, its Q and its
    overlays, the visits and the TD errors, copied at each end), then the chunk's episodes
    one by one."""
    n = lanes.q.shape[0]
    columns = {"episode_return": lanes.out_return, "episode_length": lanes.out_length,
               "epsilon": lanes.out_epsilon,
               **{name: lanes.out_marks[i] for i, name in enumerate(lanes.mark_names)}}
    shown, size = 0, 1
    while shown < episodes:
        until = min(episodes, shown + size)
        size = min(2 * size, CHUNK)
        ends = []
        if keep:
            for e in range(shown + 1, until + 1):
                lanes.run(0, 1, e)
                ends.append((lanes.q[0].ravel().copy(), int(lanes.out_length[0, e - 1]),
                             bool(lanes.out_terminated[0, e - 1]), lanes.visits.copy(),
                             lanes.td_error.copy()))
        first = 1 if keep else 0  # with ``keep``, run 0 is through already
        if first < n:
            lanes.run(first, n, until)
        for e in range(shown + 1, until + 1):
            yield (e, {name: columns[name][:, e - 1] for name in names},
                   ends[e - shown - 1] if keep else None)
        shown = until


@functools.cache
def _kernel_tables() -> Callable:
    """compiled.greedy_tables (imported when a kernel's Q first needs it: it imports numba;
    then at hand, not imported again at every frame)."""
    from rl_core.modelfree.compiled import greedy_tables

    return greedy_tables


def _shown(snaps: Snapshots, mdp: TabularMDP, episode: int, flat: list[float] | np.ndarray,
           length: int, terminated: bool, total: int, columns: dict[str, np.ndarray],
           sums: WindowSums | None, runs: int, overlays: list | tuple = ()) -> Snapshot:
    """Episode ``episode``'s snapshot: run 0's tables then (and its ``overlays``, the
    visits and TD errors, where the kernel counted them), the metrics over the runs (as
    ``repeated`` averages them)."""
    made: list = []

    def tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not made:  # the kernel's Q comes as an array: its compiled greedy_tables, the same
            if isinstance(flat, np.ndarray):
                made.append(_kernel_tables()(flat, mdp.n_actions))
            else:
                made.append(greedy_tables(flat, mdp))
        return made[0]

    fields = {"q": lambda: tables()[0], "pi": lambda: tables()[1], "v": lambda: tables()[2]}
    if overlays and overlays[0] is not None:  # as the box's Snapshots.overlays gives them
        visits, td_error = overlays
        fields["visits"] = functools.partial(visits_table, visits, mdp.n_actions)
        fields["td_error"] = functools.partial(td_errors, td_error)
    return _episode_of_runs(snaps, episode, columns, length, terminated, total, fields, sums,
                            runs)


def _episode_of_runs(snaps: Snapshots, episode: int, columns: dict[str, np.ndarray],
                     length: int, terminated: bool, total: int, fields: dict,
                     sums: WindowSums | None, runs: int) -> Snapshot:
    """Run 0's snapshot of episode ``episode`` (its ``fields``, ``length`` steps, ``total``
    in all), the metrics' ``columns`` averaged over the runs, as ``repeated`` makes it."""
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
    from rl_core.modelfree.runs import mean_and_se  # (runs imports this module)

    metrics = {}
    for key, values in lists.items():
        metrics[key], metrics[f"{key}_se"] = mean_and_se(values)
    return snap.replace(metrics=metrics)


class Following:
    """The action of pi, the policy a prediction method evaluates, for many runs at once,
    drawing as ``policies.following`` does: the equiprobable policy's k-th allowed action,
    k = int(u n) (no draw where one action is allowed), else pi's own outcome whose
    cumulative probability bisects u (no draw where pi is deterministic)."""

    def __init__(self, mdp: TabularMDP, pi: np.ndarray, draws: Draws):
        self.draws = draws
        self.equiprobable = np.array_equal(pi, mdp.policy("random"))
        if self.equiprobable:
            self.actions = np.argsort(~mdp.allowed, axis=1, kind="stable")
            self.count = mdp.allowed.sum(axis=1)
            self.drawn = self.count > 1
        else:
            keep = pi > 0
            self.actions = np.argsort(~keep, axis=1, kind="stable")
            n = keep.sum(axis=1)
            cum = np.take_along_axis(np.cumsum(np.where(keep, pi, 0.0), axis=1),
                                     self.actions, 1)
            cum[np.arange(cum.shape[1])[None, :] >= n[:, None] - 1] = np.inf
            self.cum, self.drawn = cum, n > 1

    def __call__(self, rows: np.ndarray, s: np.ndarray) -> np.ndarray:
        k = np.zeros(len(rows), dtype=np.intp)
        drawn = self.drawn[s]
        if drawn.any():
            u, ss = self.draws.uniform(rows[drawn]), s[drawn]
            k[drawn] = ((u * self.count[ss]).astype(np.intp) if self.equiprobable
                        else (self.cum[ss] <= u[:, None]).sum(axis=1))
        return self.actions[s, k]


def td_prediction(mdp: TabularMDP, p: SimpleNamespace, seed: int,
                  window: tuple[int, int | None] | None = None) -> Iterator[Snapshot]:
    """``p.runs`` runs of TD(0) prediction (S&B 6.1; batch updating, 6.3, with ``p.batch``)
    from ``seed`` in lockstep: run i draws from ``default_rng(seed + i)`` exactly what its box
    (algorithms/td0.py) draws, so it is that run number for number; shown as ``repeated``
    shows them (run 0's V after each of its episodes, the metrics over the runs)."""
    from rl_core import dp
    from rl_core.modelfree.batch import Batch
    from rl_core.modelfree.runs import rms_error

    runs, episodes, gamma = p.runs, p.episodes, p.gamma
    pi = readonly(mdp.policy(p.policy))
    draws = Draws([seed + i for i in range(runs)])
    world = World(mdp, draws, runs)
    follow = Following(mdp, pi, draws)
    table = Table(mdp, p.q0, constant_alpha(p))
    v = np.repeat(np.array(table.v, dtype=np.float64)[None], runs, axis=0)
    alpha = constant_alpha(p)
    counts = None if alpha else np.zeros((runs, mdp.n_states), dtype=np.int64)
    batches = [Batch(mdp.n_states, gamma) for _ in range(runs)] if p.batch else None
    exact = dp.exact_values(mdp, pi, gamma)
    live = np.flatnonzero(~mdp.absorbing & ~mdp.terminal)
    limit = p.max_steps or mdp.time_limit or DEFAULT_MAX_STEPS
    names = ("episode_return", "episode_length",
             *(("rms_error",) if exact is not None else ()), *world.marks)
    done = {name: np.zeros((runs, episodes)) for name in names}
    snaps = Snapshots(mdp, table, episodes, pi, None)
    sums = WindowSums(window) if window else None
    waiting: collections.deque = collections.deque()  # run 0's (V, length, terminated)

    everyone = np.arange(runs)
    episode = np.ones(runs, dtype=np.int64)
    t, g = np.zeros(runs, dtype=np.int64), np.zeros(runs)
    s = world.reset(everyone)
    shown, total0 = 0, 0
    while True:
        rows = everyone[episode <= episodes]
        if len(waiting) >= AHEAD and rows.size and rows[0] == 0:
            rows = rows[1:]  # run 0 waits for the others
        if rows.size == 0 and not waiting:
            break
        if rows.size:
            s_now = s[rows]
            a = follow(rows, s_now)  # A <- action given by pi for S
            s_next, r, terminated = world.step(rows, s_now, a)  # Take A, observe R, S'
            t[rows] += 1
            g[rows] += r
            if batches is None:
                bootstrap = np.where(terminated, 0.0, v[rows, s_next])  # terminal: none
                target = r + gamma * bootstrap
                if counts is None:
                    step = alpha
                else:
                    counts[rows, s_now] += 1
                    step = 1.0 / counts[rows, s_now]
                old = v[rows, s_now]
                v[rows, s_now] = old + step * (target - old)  # S&B eq. 6.2
            else:
                for i, (x, rr, y, end) in zip(rows.tolist(), zip(
                        s_now.tolist(), r.tolist(), s_next.tolist(), terminated.tolist(),
                        strict=True), strict=True):
                    batches[i].transition(x, rr, y, end)
            s[rows] = s_next
            ends = terminated | (t[rows] >= limit)
            if ends.any():
                fin = rows[ends]
                k = episode[fin] - 1
                for i in fin.tolist() if batches is not None else ():
                    batches[i].td_values(v[i])  # the batch swept to its fixed point
                done["episode_return"][fin, k] = g[fin]
                done["episode_length"][fin, k] = t[fin]
                if exact is not None:
                    done["rms_error"][fin, k] = [rms_error(v[i].tolist(), exact, live)
                                                 ["rms_error"] for i in fin.tolist()]
                for name, marks in world.marks.items():
                    done[name][fin, k] = marks[fin]
                if fin[0] == 0:
                    waiting.append((v[0].tolist(), int(t[0]), bool(terminated[ends][0])))
                episode[fin] += 1
                t[fin], g[fin] = 0, 0.0
                again = fin[episode[fin] <= episodes]
                if again.size:
                    s[again] = world.reset(again)
        ready = int(episode.min()) - 1
        while shown < ready:
            shown += 1
            values, length, term = waiting.popleft()
            total0 += length
            columns = {name: done[name][:, shown - 1] for name in names}
            fields = {"v": functools.partial(readonly, values), "pi": pi}
            yield _episode_of_runs(snaps, shown, columns, length, term, total0, fields, sums,
                                   runs)
