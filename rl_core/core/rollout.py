"""Where a policy goes, computed exactly from the model: which states it can reach, from which
an episode can end, its greedy path from the start, the probability of ending in each terminal
state and the expected number of steps (an absorbing Markov chain).
"""

from __future__ import annotations

import hashlib
import threading
import weakref
from collections import OrderedDict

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
    """The states reachable from ``seeds`` (indices or a mask) along the edges src -> dst
    (seeds included): a depth-first search over Python lists. (A numpy frontier at a time
    costs ten calls a step of the search's depth: a maze's long corridors took 0.6 ms, most
    of a sweep's roll-out.)"""
    order = np.argsort(src, kind="stable")
    targets = dst[order].tolist()
    first = np.searchsorted(src[order], np.arange(n + 1)).tolist()
    seen = np.zeros(n, dtype=bool)
    seen[seeds] = True
    mark = seen.tolist()
    todo = np.flatnonzero(seen).tolist()
    while todo:
        s = todo.pop()
        for t in targets[first[s]:first[s + 1]]:
            if not mark[t]:
                mark[t] = True
                todo.append(t)
    return np.array(mark, dtype=bool)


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


DENSE_STATES = 400  # a dense linear solve up to this many transient states (exact; 1.3 MB)
# A DP run rolls out at every sweep up to this many outcomes (S x A x K: a 32 x 32 grid with
# slip), else only at its end.
EVERY_SWEEP = 20_000
WORK = 30_000_000  # beyond: at most this many outcome updates of the chain stepped forward
SETTLED = 1e-13  # the probability still moving below which the stepped chain has ended
NAMED = 3  # terminal states a note names, the most likely first


def _outcomes(mdp: TabularMDP, pi: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, ...]:
    """The chain of ``pi`` from ``states``: (from, to, probability, ends) of every outcome
    that can happen, pi(a|s) p(s'|s, a) summed per (from, to, ends)."""
    s, a, k = np.nonzero((pi[states][:, :, None] > 0) & (mdp.prob[states] > 0))
    s = states[s]
    w = pi[s, a] * mdp.prob[s, a, k]
    return s, mdp.next_state[s, a, k], w, mdp.terminated[s, a, k]


def greedy_path(mdp: TabularMDP, pi: np.ndarray) -> list[int]:
    """The path from the start the policy takes if every step goes the most likely way: from
    the most likely start (the first of equally likely ones), the policy's most likely action
    (the first of tied ones) and its most likely outcome (the first of equally likely ones),
    until the episode ends (the terminal state entered is the last) or a state repeats (the
    repeated state is the last)."""
    s = int(np.argmax(mdp.start))
    path, seen = [s], {s}
    while True:
        a = int(np.argmax(pi[s]))
        k = int(np.argmax(mdp.prob[s, a]))
        nxt = int(mdp.next_state[s, a, k])
        path.append(nxt)
        if mdp.terminated[s, a, k] or nxt in seen:
            return path
        seen.add(nxt)
        s = nxt


def _visits_dense(n: int, src: np.ndarray, dst: np.ndarray, w: np.ndarray,
                  start: np.ndarray) -> np.ndarray:
    """Expected visits x of each transient state: x (I - Q) = start, solved exactly."""
    m = np.eye(n)
    np.add.at(m, (src, dst), -w)
    return np.linalg.solve(m.T, start)


def _visits_stepped(n: int, src: np.ndarray, dst: np.ndarray, w: np.ndarray,
                    start: np.ndarray) -> tuple[np.ndarray, float, int]:
    """The same visits summed step by step (x = start + start Q + start Q^2 + ...), for at
    most WORK outcome updates: (visits so far, probability still moving, steps taken)."""
    x, d = np.zeros(n), start.copy()
    steps = max(1, WORK // max(1, src.size))
    for t in range(steps):
        x += d
        d = np.bincount(dst, weights=d[src] * w, minlength=n)
        moving = float(d.sum())
        if moving < SETTLED:
            return x, moving, t + 1
    return x, moving, steps


def rollout(mdp: TabularMDP, pi: np.ndarray) -> dict:
    """Where policy ``pi`` (S, A probabilities) goes from the start, exactly from the model:

    - ``path``: its most likely path (:func:`greedy_path`), states;
    - ``reach``: ``[terminal state, probability]`` of each terminal state an episode can end
      in, from the start distribution (an absorbing Markov chain: the expected visits x of
      the transient states solve x (I - Q) = start, and the probability of ending in j is
      x times the probabilities of ending there in one step);
    - ``expected_steps``: the expected number of steps of an episode (the sum of x), or None
      when an episode can run forever (some state it can reach cannot reach an end);
    - ``note``: what happened, in a sentence.

    Exact (a dense solve) up to DENSE_STATES transient states; beyond, the chain is stepped
    forward for at most WORK outcome updates, and the note says how much probability was
    still moving where it had to stop (then ``expected_steps`` is None). A model's time limit
    (FrozenLake's 100 steps) is not applied: the chain runs until the episode ends.
    """
    pi = np.asarray(pi, dtype=np.float64)
    path = greedy_path(mdp, pi)
    seen = reachable(mdp, mdp.start > 0, pi)
    ending = can_end(mdp, pi)
    stuck = np.flatnonzero(seen & ~ending)
    transient = np.flatnonzero(seen & ending)
    index = np.full(mdp.n_states, -1)
    index[transient] = np.arange(transient.size)
    src, dst, w, done = _outcomes(mdp, pi, transient)
    inside = ~done & (index[dst] >= 0)  # moves between transient states (the rest leave)
    start = mdp.start[transient]
    moving = 0.0
    if transient.size <= DENSE_STATES:
        x = _visits_dense(transient.size, index[src[inside]], index[dst[inside]], w[inside],
                          start)
    else:
        x, moving, steps = _visits_stepped(transient.size, index[src[inside]],
                                           index[dst[inside]], w[inside], start)
    weight = x[index[src[done]]] * w[done]
    ends_in = np.bincount(dst[done], weights=weight, minlength=mdp.n_states)
    terminals = np.flatnonzero(ends_in > 0)
    reach = [[int(j), float(ends_in[j])] for j in terminals]
    name = mdp.state_name
    if stuck.size:
        forever = max(0.0, 1.0 - float(ends_in.sum()))
        note = (f"The greedy policy can run forever: from {name(int(stuck[0]))} it never "
                f"reaches the end of an episode (probability {forever:.3g} of never ending).")
        steps_expected = None
    elif moving >= SETTLED:
        note = (f"Computed step by step and cut after {steps:,} steps with probability "
                f"{moving:.3g} still moving: the reach probabilities are lower bounds.")
        steps_expected = None
    else:
        steps_expected = float(x.sum())
        likely = terminals[np.argsort(-ends_in[terminals], kind="stable")]
        where = ", ".join(f"{name(int(j))} ({ends_in[j]:.3g})" for j in likely[:NAMED])
        more = f" and {likely.size - NAMED} more" if likely.size > NAMED else ""
        note = (f"Episodes end in {where}{more}, after {steps_expected:,.4g} steps on "
                "average.")
    return {"path": path, "reach": reach, "expected_steps": steps_expected, "note": note}


KEPT = 8  # roll-outs kept per model (a run's policy changes a few times, then settles)
_kept: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_lock = threading.Lock()


def kept(mdp: TabularMDP, pi: np.ndarray) -> dict:
    """:func:`rollout` of ``pi``, made once per model and policy while it is recent (a DP run
    asks at every sweep, and its greedy policy changes only now and then)."""
    pi = np.ascontiguousarray(pi, dtype=np.float64)
    key = hashlib.blake2b(pi.tobytes(), digest_size=16).digest()
    with _lock:
        mine = _kept.setdefault(mdp, OrderedDict())
        found = mine.get(key)
        if found is not None:
            mine.move_to_end(key)
            return found
    found = rollout(mdp, pi)
    with _lock:
        mine[key] = found
        while len(mine) > KEPT:
            mine.popitem(last=False)
    return found
