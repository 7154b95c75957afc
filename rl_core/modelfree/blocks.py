"""Monte Carlo prediction of a fixed policy a block of episodes at a time (Figure 5.1 asks for
500,000): the fast path of ``rl_core/algorithms/mc_prediction.py``, whose box it reproduces bit
for bit (tests/rl_core/test_blocks.py)."""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator

import numpy as np

from rl_core.core.snapshot import Snapshot, readonly, units
from rl_core.modelfree.learner import Learner
from rl_core.modelfree.snapshots import visits_table


def updates(s: np.ndarray, g: np.ndarray, v: np.ndarray, n: np.ndarray,
             returns: np.ndarray, alpha: float | None, dense: int | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """The updates of states ``s`` towards returns ``g``, in that order: each one's old and
    new V(S_t); ``v``, the visit counts ``n`` and the returns' sums change in place.

    Each state's updates are sequential (the k-th uses the (k-1)-th's V) but different
    states' are independent, so every state's k-th update is made at once, for k = 1, 2, ...,
    with the box's own arithmetic in the box's order (V is the same bit for bit): in a grid
    of a row per state when it is small (at most ``dense`` cells: by default 8 per update
    and 65,536 more), else by gathering each k's updates."""
    if not len(s):
        return np.empty(0), np.empty(0)
    by_state = np.argsort(s, kind="stable")  # each state's updates, in order
    ordered = s[by_state]
    starts = np.flatnonzero(np.r_[True, ordered[1:] != ordered[:-1]])
    states = ordered[starts]
    sizes = np.diff(np.r_[starts, len(ordered)])
    group = np.repeat(np.arange(len(states)), sizes)
    rank = np.arange(len(ordered)) - starts[group]  # k - 1 of each update
    g_sorted, seen = g[by_state], n[states].copy()
    width = int(sizes.max())
    first = returns[states] if alpha is None else v[states]
    if len(states) * (width + 1) <= (8 * len(s) + 65_536 if dense is None else dense):
        grid = np.zeros((len(states), width + 1))
        grid[:, 0], grid[group, rank + 1] = first, g_sorted
        if alpha is None:  # V(S_t) <- average(Returns(S_t)): running sums (a sequential
            grid = np.cumsum(grid, axis=1)  # accumulation along each row), over counts
            news = grid[group, rank + 1] / (seen[group] + rank + 1)
        else:  # V(S_t) <- V(S_t) + alpha (G_t - V(S_t)), column after column
            for k in range(1, width + 1):
                grid[:, k] = grid[:, k - 1] + alpha * (grid[:, k] - grid[:, k - 1])
            news = grid[group, rank + 1]
        x = grid[np.arange(len(states)), sizes]
    else:
        by_rank = np.argsort(rank, kind="stable")
        bounds = np.r_[0, np.cumsum(np.bincount(rank, minlength=width))]
        news, x = np.empty(len(ordered)), first.copy()
        for k in range(width):
            at = by_rank[bounds[k]:bounds[k + 1]]  # every state's (k+1)-th update
            rows = group[at]
            if alpha is None:
                x[rows] = x[rows] + g_sorted[at]
                news[at] = x[rows] / (seen[rows] + (k + 1))
            else:
                x[rows] = x[rows] + alpha * (g_sorted[at] - x[rows])
                news[at] = x[rows]
    olds = np.empty(len(ordered))
    olds[starts] = v[states]
    later = np.flatnonzero(rank > 0)
    olds[later] = news[later - 1]
    if alpha is None:
        returns[states] = x
    v[states], n[states] = news[starts + sizes - 1], seen + sizes
    old, new = np.empty(len(s)), np.empty(len(s))
    old[by_state], new[by_state] = olds, news
    return old, new


def in_blocks(agent: Learner, pi: np.ndarray, exact: np.ndarray | None, live: np.ndarray,
              blocks: bool = True) -> Iterator[Snapshot]:
    """The run's snapshots from :func:`blocked`: blocks (Snapshot.block) with ``blocks``,
    else taken apart, one snapshot per episode."""
    snapshots = blocked(agent, pi, exact, live)
    return snapshots if blocks else units(snapshots)


def blocked(agent: Learner, pi: np.ndarray, exact: np.ndarray | None, live: np.ndarray
            ) -> Iterator[Snapshot]:
    """MC prediction's box for a run shown episode by episode (Figure 5.1 asks for 500,000), a block
    of episodes at a time: the episodes come simulated side by side (``Sampler.blocks``: the
    very episodes ``replay`` gives one by one), their returns are computed for the whole
    block at once, each state's updates V(S_t) <- V(S_t) + alpha (G_t - V(S_t)) run in the
    box's order (episode by episode, t = T-1, ..., 0) with backward()'s arithmetic, so V is
    the same bit for bit, and the RMS error after each episode follows from the updates'
    changes to the squared error. An episode's V is built only if its snapshot is read.
    """
    p, mdp = agent.p, agent.mdp
    v, n = np.array(agent.v), np.zeros(mdp.n_states, dtype=np.int64)
    visits = np.array(agent.visits, dtype=np.int64)  # N(s, a), flat, for the overlay
    returns = np.zeros(mdp.n_states)  # sums of the returns seen (the 1/n schedule's averages)
    alpha = agent.constant_alpha
    is_live = np.zeros(mdp.n_states, dtype=bool)
    is_live[live] = True
    if exact is not None:
        squared = math.fsum(((v[live] - exact[live]) ** 2).tolist())
    episode = 0
    for block in agent.sampler.blocks(pi, agent.limit):
        who, t, s, a, r = block.flat()
        # each step's episode and pair, for the visits (before first-visit keeps some)
        steps_of, pairs = who, s * mdp.n_actions + a
        rewards = np.bincount(who, weights=r, minlength=block.n).tolist()  # each return
        # G_t of every step, all episodes at once, from each episode's end backwards
        g_next, g = np.zeros(block.n), [np.empty(0)] * len(block.columns)
        for k in range(len(block.columns) - 1, -1, -1):
            alive, _, _, r_k = block.columns[k]
            g_next[alive] = p.gamma * g_next[alive] + r_k
            g[k] = g_next[alive]
        g = np.concatenate(g) if g else np.zeros(0)
        if p.first_visit:  # the earliest step of each (episode, state): flat is in time order
            first = np.unique(who * mdp.n_states + s, return_index=True)[1]
            who, t, s, g = who[first], t[first], s[first], g[first]
        order = np.lexsort((-t, who))  # the box's order: by episode, t = T-1, ..., 0
        who, s, g = who[order], s[order], g[order]
        v0 = v.copy()
        old, new = updates(s, g, v, n, returns, alpha)
        ends = np.cumsum(np.bincount(who, minlength=block.n))  # updates up to each end
        rms: list = [None] * block.n
        if exact is not None:
            e = exact[s]
            change = np.where(is_live[s], (new - e) ** 2 - (old - e) ** 2, 0.0)
            running = np.cumsum(np.concatenate(([squared], change)))
            squared = float(running[-1])
            rms = (np.sqrt(np.maximum(running[ends], 0.0)) / math.sqrt(len(live))).tolist()

        def v_after(i: int, v0=v0, s=s, new=new, ends=ends) -> np.ndarray:
            """V at the end of the block's episode i: its last update of each state."""
            upto = int(ends[i])
            states, last = np.unique(s[:upto][::-1], return_index=True)
            out = v0.copy()
            out[states] = new[:upto][::-1][last]
            return readonly(out, copy=False)

        # The block as one snapshot: its curves' points as lists, each episode's own
        # snapshot made only if it is read (a frame shown, an episode replayed).
        take = min(block.n, p.episodes - episode)
        visits0 = visits
        visits = visits0 + np.bincount(pairs[steps_of < take], minlength=visits0.size)

        def visits_after(i: int, visits0=visits0, steps_of=steps_of, pairs=pairs
                         ) -> np.ndarray:
            """N(s, a) at the end of the block's episode i."""
            return visits_table(visits0 + np.bincount(pairs[steps_of <= i],
                                                      minlength=visits0.size), mdp.n_actions)

        lengths, done = block.lengths[:take].tolist(), block.done[:take].tolist()
        totals = (agent.total + np.cumsum(block.lengths[:take])).tolist()
        points = {"episode_return": rewards[:take], "episode_length": lengths}
        if exact is not None:
            points["rms_error"] = rms[:take]

        def unit(i: int, first=episode, points=points, lengths=lengths, done=done,
                 totals=totals, v_after=v_after, visits_after=visits_after) -> Snapshot:
            return agent.episode_snapshot(
                first + i + 1, points["episode_return"][i], lengths[i], done[i], totals[i],
                {k: x[i] for k, x in points.items()}, {"v": functools.partial(v_after, i),
                                                        "pi": pi, "visits": functools.partial(
                                                            visits_after, i)})

        episode, agent.total = episode + take, totals[-1]
        last = unit(take - 1)
        yield last if take == 1 else Snapshot.block(last, points, unit)
        if episode == p.episodes:
            return
