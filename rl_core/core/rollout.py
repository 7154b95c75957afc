"""Where a policy goes, computed exactly from the model: which states it can reach, from which
an episode can end, its greedy path from the start, the probability of ending in each terminal
state and the expected number of steps (an absorbing Markov chain).
"""

from __future__ import annotations

import numpy as np

from rl_core.core.mdp import TabularMDP


def _moves(mdp: TabularMDP, pi: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(from, to) of every transition that can happen (under ``pi``: by an action it takes)
    and does not end the episode."""
    live = (mdp.prob > 0) & ~mdp.terminated
    if pi is not None:
        live &= (np.asarray(pi) > 0)[:, :, None]
    s, a, k = np.nonzero(live)
    return s, mdp.next_state[s, a, k]


def _closure(n: int, src: np.ndarray, dst: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The states reachable from ``seeds`` along the edges src -> dst (seeds included)."""
    order = np.argsort(src, kind="stable")
    targets = dst[order]
    first = np.searchsorted(src[order], np.arange(n + 1))
    seen = np.zeros(n, dtype=bool)
    seen[seeds] = True
    stack = [int(s) for s in np.flatnonzero(seen)]
    while stack:
        s = stack.pop()
        nxt = targets[first[s]:first[s + 1]]
        new = nxt[~seen[nxt]]
        if new.size:
            new = np.unique(new)
            seen[new] = True
            stack.extend(int(t) for t in new)
    return seen


def ends(mdp: TabularMDP, pi: np.ndarray | None = None) -> np.ndarray:
    """(S,) bool: the states from which an episode can end in one step (under ``pi``)."""
    done = (mdp.prob > 0) & mdp.terminated
    if pi is not None:
        done &= (np.asarray(pi) > 0)[:, :, None]
    return done.any(axis=(1, 2))


def reachable(mdp: TabularMDP, sources: np.ndarray, pi: np.ndarray | None = None
              ) -> np.ndarray:
    """(S,) bool: the states an episode from ``sources`` (indices or a mask) can visit,
    moving by any action (or by ``pi``'s), before it ends."""
    src, dst = _moves(mdp, pi)
    return _closure(mdp.n_states, src, dst, np.asarray(sources))


def can_end(mdp: TabularMDP, pi: np.ndarray | None = None) -> np.ndarray:
    """(S,) bool: the states from which some sequence of moves (by ``pi``'s actions, if
    given) ends the episode."""
    src, dst = _moves(mdp, pi)
    return _closure(mdp.n_states, dst, src, ends(mdp, pi))
