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
                   metrics: Callable[[int], dict[str, float]] | None = None
                   ) -> Iterator[Snapshot]:
    """The run of ``episodes`` episodes, ``play(episode)`` playing each (its steps, each
    starting (S, A, R), and whether it terminated; it updates ``agent.q``), as blocks: each
    episode's return, length and ``metrics(episode)`` as the box's ``episode_end`` gives
    them, its tables when read. Not for an environment with indicators (their marks are
    taken at each episode's end): those runs go episode by episode."""
    if agent.mark is not None:
        raise ValueError("episode_blocks takes no indicators; run the box")
    q, mdp, n_actions = agent.q, agent.mdp, agent.mdp.n_actions
    episode, size = 0, 1
    while episode < episodes:
        take = min(size, episodes - episode)
        size = min(2 * size, LARGEST)
        base = np.array([x for row in q for x in row])  # Q at the block's start
        seen = np.array(agent.visits)  # and the visits
        where: list[int] = []  # the pairs each episode may have changed, their values
        values: list[float] = []  # after it (journaled: the box's Q itself is not copied)
        ends: list[int] = []
        returns: list[float] = []
        lengths: list[int] = []
        points: dict[str, list] = {"episode_return": returns, "episode_length": lengths}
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
        if metrics is not None:
            for e in range(episode + 1, episode + take + 1):
                for key, value in metrics(e).items():
                    points.setdefault(key, []).append(value)
        at, changed = np.array(where, dtype=np.int64), np.array(values)

        def tables_after(i: int, base=base, at=at, changed=changed, ends=ends):
            """Q, pi and V after the block's episode i: each pair's last value by then."""
            upto = ends[i]
            pairs, last = np.unique(at[:upto][::-1], return_index=True)
            flat = base.copy()
            flat[pairs] = changed[:upto][::-1][last]
            return greedy_tables(flat, mdp)

        def visits_after(i: int, seen=seen, at=at, ends=ends) -> np.ndarray:
            """N(s, a) after the block's episode i: the journal lists every step's pair."""
            return visits_table(seen + np.bincount(at[:ends[i]], minlength=seen.size),
                                n_actions)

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


__all__ = ["episode_blocks", "finished"]
