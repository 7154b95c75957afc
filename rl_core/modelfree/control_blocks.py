"""A control method's long run (Figure 5.2 asks for 500,000 episodes) as blocks of episodes
(Snapshot.block): the box's own episodes, one after another, with no snapshot and no copy of Q
per episode. Each episode's changes to Q are journaled (the pairs it visited, their values
after it), so the Q of any episode of a block is rebuilt only if its snapshot is read: a frame
shown, an episode replayed. The box with its snapshot per episode stays the reference
(tests/rl_core/test_control_blocks.py compares them bit for bit)."""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator
from typing import Any

import numpy as np

from rl_core.core.snapshot import Snapshot
from rl_core.modelfree.learner import Learner
from rl_core.modelfree.snapshots import greedy_tables, visits_table

LARGEST = 4096  # episodes in a block; blocks grow 1, 2, 4, ... so the first frame is at once


def finished(steps: Generator[Any, None, Any]) -> Any:
    """The value ``steps`` returns; it must yield nothing (an episode not watched)."""
    try:
        next(steps)
    except StopIteration as stop:
        return stop.value
    raise ValueError("an episode played in a block yielded a snapshot")


def episode_blocks(agent: Learner, episodes: int,
                   play: Callable[[int], tuple[list[tuple], bool]],
                   metrics: Callable[[int], dict[str, float]] | None = None,
                   compiled: ExploringStarts | None = None) -> Iterator[Snapshot]:
    """The run of ``episodes`` episodes, ``play(episode)`` playing each (its steps, each
    starting (S, A, R), and whether it terminated; it updates ``agent.q``), as blocks: each
    episode's return, length and ``metrics(episode)`` as the box's ``episode_end`` gives
    them, its tables when read. Not for an environment with indicators (their marks are
    taken at each episode's end): those runs go episode by episode. With ``compiled``, its
    kernel plays the episodes instead, the same numbers (Q is then its array)."""
    if agent.mark is not None:
        raise ValueError("episode_blocks takes no indicators; run the box")
    q, mdp = agent.q, agent.mdp
    episode, size = 0, 1
    # N(s, a) so far, for the overlay: the journal lists every step's pair (kept here, as a
    # compiled kernel does not count in the box's table)
    counts = np.array(agent.visits, dtype=np.int64)
    while episode < episodes:
        take = min(size, episodes - episode)
        size = min(2 * size, LARGEST)
        if compiled is not None:
            base = compiled.q.ravel().copy()  # Q at the block's start
            where, values, ends, returns, lengths, done = compiled.block(episode + 1,
                                                                         episode + take)
            points: dict[str, list] = {"episode_return": returns, "episode_length": lengths}
            totals = (agent.total + np.cumsum(lengths)).tolist()
            agent.total = totals[-1]
        else:
            base = np.array([x for row in q for x in row])  # Q at the block's start
            where, values, ends, points, done, totals = _journal(agent, play, episode, take)
        if metrics is not None:
            for e in range(episode + 1, episode + take + 1):
                for key, value in metrics(e).items():
                    points.setdefault(key, []).append(value)
        at, changed = np.asarray(where, dtype=np.int64), np.asarray(values)
        seen, counts = counts, counts + np.bincount(at, minlength=counts.size)

        def tables_after(i: int, base=base, at=at, changed=changed, ends=ends):
            """Q, pi and V after the block's episode i: each pair's last value by then."""
            upto = ends[i]
            pairs, last = np.unique(at[:upto][::-1], return_index=True)
            flat = base.copy()
            flat[pairs] = changed[:upto][::-1][last]
            return greedy_tables(flat, mdp)

        def visits_after(i: int, seen=seen, at=at, ends=ends) -> np.ndarray:
            """N(s, a) after the block's episode i."""
            return visits_table(seen + np.bincount(at[:ends[i]], minlength=seen.size),
                                mdp.n_actions)

        def unit(i: int, first=episode, points=points, done=done, totals=totals,
                 tables_after=tables_after, visits_after=visits_after) -> Snapshot:
            made: list = []

            def tables():
                if not made:
                    made.append(tables_after(i))
                return made[0]

            return agent.episode_snapshot(
                first + i + 1, points["episode_return"][i], points["episode_length"][i],
                done[i], totals[i], {k: x[i] for k, x in points.items()},
                {"q": lambda: tables()[0], "pi": lambda: tables()[1],
                 "v": lambda: tables()[2], "visits": lambda: visits_after(i)})

        episode += take
        last = unit(take - 1)
        yield last if take == 1 else Snapshot.block(last, points, unit)


def _journal(agent: Learner, play: Callable[[int], tuple[list[tuple], bool]], episode: int,
             take: int) -> tuple:
    """The box's episodes ``episode + 1 .. episode + take``, each played by ``play`` and
    journaled: the pairs each visited and their values after it (Q itself is not copied),
    where each ends, their curves' points, whether each terminated, the run's steps after
    each."""
    q, n_actions = agent.q, agent.mdp.n_actions
    where: list[int] = []
    values: list[float] = []
    ends: list[int] = []
    returns: list[float] = []
    lengths: list[int] = []
    done: list[bool] = []
    totals: list[int] = []
    note_w, note_v, end, total = where.append, values.append, ends.append, agent.total
    for e in range(episode + 1, episode + take + 1):
        steps, terminated = play(e)
        returns.append(sum([x[2] for x in steps]))  # as the box sums them
        lengths.append(len(steps))
        for x in steps:
            note_w(x[0] * n_actions + x[1])
            note_v(q[x[0]][x[1]])
        end(len(where))
        done.append(terminated)
        total += len(steps)
        totals.append(total)
    agent.total = total
    return where, values, ends, {"episode_return": returns, "episode_length": lengths}, \
        done, totals


class ExploringStarts:
    """Monte Carlo ES's episodes (algorithms/mc_control_es.py, unwatched) played by the
    compiled kernel (compiled.es_kernel) on the run's own generator, a block at a time: the
    box's numbers, its draws taken from the run's Sampler blocks as the box takes them."""

    def __init__(self, agent: Learner):
        from rl_core.modelfree import compiled
        from rl_core.modelfree.lockstep import Draws, World

        mdp, p = agent.mdp, agent.p
        self.compiled = compiled
        world = World(mdp, Draws([0]), 1)
        self.world = compiled.world_arrays(world)
        i64 = np.int64
        self.es_starts = np.flatnonzero(~mdp.absorbing & ~mdp.terminal).astype(i64)
        self.q = np.array(agent.q, dtype=np.float64)  # the box's Q from here on
        self.counts = np.array(agent.n, dtype=i64)
        self.actions = np.ascontiguousarray(np.argsort(~mdp.allowed, axis=1, kind="stable"),
                                            dtype=i64)
        self.n_allowed = np.ascontiguousarray(mdp.allowed.sum(axis=1), dtype=i64)
        self.alpha = float(agent.constant_alpha or 0.0)  # 0: 1/n
        self.gamma, self.limit = float(p.gamma), int(agent.limit)
        self.first_visit = bool(p.first_visit)
        self.rng = agent.sampler.rng
        size = compiled.BLOCK + compiled.SLACK
        self.ubuf, self.zbuf = np.empty(size), np.empty(size if world.sd is not None else 1)
        self.st = np.zeros(12, dtype=i64)  # positions, episode, phase, ... (see es_kernel)
        self.st[4] = 1
        self.ep_s, self.ep_a = np.zeros(self.limit, dtype=i64), np.zeros(self.limit, dtype=i64)
        self.ep_r = np.zeros(self.limit)
        self.first_t = np.full(mdp.n_states * mdp.n_actions, -1, dtype=i64)
        self.where, self.values = np.zeros(1024, dtype=i64), np.zeros(1024)

    def block(self, first: int, last: int) -> tuple:
        """Episodes ``first .. last``: the journal (pairs, values, ends) and each episode's
        return, length and whether it terminated, as lists."""
        compiled, st, n = self.compiled, self.st, last - first + 1
        ends, returns = np.zeros(n, dtype=np.int64), np.zeros(n)
        lengths, done = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=bool)
        st[9], st[11] = 0, first
        while True:
            status = compiled.es_kernel(
                last, self.gamma, self.limit, self.first_visit, self.alpha, *self.world,
                self.es_starts, self.q, self.counts, self.actions, self.n_allowed, self.ubuf,
                self.zbuf, st, self.ep_s, self.ep_a, self.ep_r, self.first_t, self.where,
                self.values, ends, returns, lengths, done)
            if status == 0:
                break
            if status == compiled.NEED_ROOM:  # a longer journal
                self.where = np.concatenate((self.where, np.zeros_like(self.where)))
                self.values = np.concatenate((self.values, np.zeros_like(self.values)))
                continue
            buf, at, draw = ((self.ubuf, 0, self.rng.random) if status == compiled.NEED_U
                             else (self.zbuf, 2, self.rng.standard_normal))
            st[at + 1] = compiled.next_block(buf, int(st[at]), int(st[at + 1]), draw)
            st[at] = 0
        used = int(st[9])
        return (self.where[:used].copy(), self.values[:used].copy(), ends.tolist(),
                returns.tolist(), lengths.tolist(), done.tolist())


def compiled_exploring_starts(agent: Learner) -> ExploringStarts | None:
    """The compiled player of Monte Carlo ES's episodes, where numba is installed."""
    from rl_core.modelfree import lockstep

    return ExploringStarts(agent) if lockstep.compiled_ready() else None


__all__ = ["ExploringStarts", "compiled_exploring_starts", "episode_blocks", "finished"]
