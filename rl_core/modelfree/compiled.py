"""Compiled kernels (numba) of the model-free fast paths: TD control over many runs (the
lockstep engine's numbers, run by run) and Monte Carlo ES's episodes (control_blocks.py).

``lockstep.py`` advances every run together with one numpy operation per time step; that costs
tens of microseconds a step whatever the number of runs, so a study of 50 runs over 1000
episodes (Figure 6.3) is bound by its Python overhead, and so is a box's loop of 500,000
episodes (Figure 5.2). These kernels run each run's episodes one after another in compiled
code, with the box's arithmetic in the box's order and the very draws its Sampler would make:
each run keeps its own buffer of uniforms (and of normals, for reward noise) filled a block of
``Sampler.BLOCK`` at a time from its own generator, by Python (:func:`next_block`), when the
run first needs a number past its block's end: the kernel returns, the block is drawn, and the
kernel makes again the step it was making. So run i here is run i of the box, number for
number (tests/rl_core/test_lockstep.py compares them with the boxes).

A step is made in locals and committed at its end (Q, the counts, the run's state and its
positions in its buffers), which is what lets it be made again after a refill.

Imported only where numba is installed (``lockstep.COMPILED``); elsewhere the numpy engine
and the Python blocks serve.
"""

from __future__ import annotations

import numba
import numpy as np

from rl_core.core.mdp import Sampler

BLOCK = Sampler.BLOCK
SLACK = 16  # the most draws one step makes, and more: kept across a refill
TARGETS = {"next_action": 0, "max": 1, "expected": 2, "double": 3}  # Update.target
NEED_U, NEED_Z, NEED_ROOM = 1, 2, 3  # uniforms or normals ran out; a journal is full

jit = numba.njit(cache=True, nogil=True)
inline = numba.njit(cache=True, nogil=True, inline="always")


@inline
def _greedy(row, ubuf, pu, eu):
    """A greedy action in ``row`` (the first best; tied best: the k-th, k = int(u ties)) and
    the position after its draw; action -1 if the uniforms ran out."""
    best = row[0]
    for b in range(1, row.shape[0]):
        if row[b] > best:
            best = row[b]
    ties, first = 0, -1
    for b in range(row.shape[0]):
        if row[b] == best:
            ties += 1
            if first < 0:
                first = b
    if ties == 1:
        return first, pu
    if pu == eu:
        return -1, pu
    k = int(ubuf[pu] * ties)
    for b in range(row.shape[0]):
        if row[b] == best:
            if k == 0:
                return b, pu + 1
            k -= 1
    return -1, pu


@inline
def _random(allowed, n_allowed, ubuf, pu, eu, always):
    """An allowed action at random (the k-th, k = int(u n)); no draw where one is allowed
    unless ``always``; -1 if the uniforms ran out."""
    if n_allowed == 1 and not always:
        return allowed[0], pu
    if pu == eu:
        return -1, pu
    return allowed[int(ubuf[pu] * n_allowed)], pu + 1


@inline
def _epsilon_greedy(row, eps, allowed, n_allowed, ubuf, pu, eu):
    """The box's ``epsilon_greedy``: a random allowed action if u < epsilon, else greedy."""
    if pu == eu:
        return -1, pu
    if ubuf[pu] < eps:
        return _random(allowed, n_allowed, ubuf, pu + 1, eu, True)
    return _greedy(row, ubuf, pu + 1, eu)


@inline
def _env_step(row, cum, order, next_state, reward, terminal, stochastic, sd, ubuf, pu, eu,
              zbuf, pz, ez):
    """The Sampler's step from pair ``row``: (0 or NEED_U / NEED_Z, S', R, terminated, the
    positions after its draws)."""
    j = 0
    if stochastic[row]:
        if pu == eu:
            return NEED_U, 0, 0.0, False, pu, pz
        u = ubuf[pu]
        pu += 1
        while j < cum.shape[1] and cum[row, j] <= u:
            j += 1
    k = order[row, j]
    r = reward[row, k]
    if sd.shape[0] > 0 and sd[row] != 0.0:
        if pz == ez:
            return NEED_Z, 0, 0.0, False, pu, pz
        r = r + sd[row] * zbuf[pz]
        pz += 1
    return 0, next_state[row, k], r, terminal[row, k], pu, pz


@jit
def td_kernel(target, on_policy, lo, hi, until, gamma, limit,
              cum, order, next_state, reward, terminal, stochastic, sd, starts, start_cum,
              w_state, w_action, q, q1, q2, counts, alphas, actions, n_allowed, eps_of,
              ubuf, upos, uend, zbuf, zpos, zend,
              s_at, a_at, t_at, g_at, episode_at, fresh, seen, marks,
              out_return, out_length, out_epsilon, out_marks, out_terminated,
              visits, td_error):
    """TD control (``target``: Sarsa's Q(S', A'), Q-learning's max, Expected Sarsa's mean,
    Double Q's) of runs lo..hi-1 until each has finished episode ``until``; returns
    (0, -1), or (NEED_U or NEED_Z, run) when that run's buffer ran out. Run 0's overlays
    as its box keeps them: ``visits`` N(s, a) (flat, s * A + a) and ``td_error`` each
    state's last TD error (the shown run's only: every run's would cost runs x S x A)."""
    n_actions = q.shape[2]
    for run in range(lo, hi):
        ub, zb = ubuf[run], zbuf[run]
        while episode_at[run] <= until:
            pu, pz, eu, ez = upos[run], zpos[run], uend[run], zend[run]
            ep = episode_at[run]
            eps = eps_of[run, ep]
            if fresh[run]:  # Initialize S (and choose A, on-policy)
                s = starts[0]
                if starts.shape[0] > 1:
                    if pu == eu:
                        return NEED_U, run
                    j = 0
                    while j < start_cum.shape[0] and start_cum[j] <= ub[pu]:
                        j += 1
                    s, pu = starts[j], pu + 1
                a = 0
                if on_policy:
                    a, pu = _epsilon_greedy(q[run, s], eps, actions[s], n_allowed[s], ub, pu,
                                            eu)
                    if a < 0:
                        return NEED_U, run
                s_at[run], a_at[run], upos[run], fresh[run] = s, a, pu, False
                seen[run, :] = False
                marks[run, :] = 0.0
                continue
            s = s_at[run]
            if on_policy:
                a = a_at[run]
            else:  # Choose A from S, epsilon-greedy in Q
                a, pu = _epsilon_greedy(q[run, s], eps, actions[s], n_allowed[s], ub, pu, eu)
                if a < 0:
                    return NEED_U, run
            # Take action A, observe R, S'
            status, s_next, r, done, pu, pz = _env_step(
                s * n_actions + a, cum, order, next_state, reward, terminal, stochastic, sd,
                ub, pu, eu, zb, pz, ez)
            if status != 0:
                return status, run
            a_next = 0
            if on_policy:  # Choose A' from S', epsilon-greedy in Q
                a_next, pu = _epsilon_greedy(q[run, s_next], eps, actions[s_next],
                                             n_allowed[s_next], ub, pu, eu)
                if a_next < 0:
                    return NEED_U, run
            first = True  # the target, with no bootstrap at a terminal state
            bootstrap = 0.0
            if target == 3:  # Double Q-learning: the coin, then one estimate's argmax
                if pu == eu:
                    return NEED_U, run
                first = ub[pu] < 0.5
                pu += 1
                if not done:
                    qa, qb = (q1, q2) if first else (q2, q1)
                    star, pu = _greedy(qa[run, s_next], ub, pu, eu)
                    if star < 0:
                        return NEED_U, run
                    bootstrap = qb[run, s_next, star]
            elif not done:
                if target == 0:  # Sarsa: Q(S', A')
                    bootstrap = q[run, s_next, a_next]
                elif target == 1:  # Q-learning: max_a Q(S', a)
                    bootstrap = q[run, s_next, 0]
                    for b in range(1, n_actions):
                        if q[run, s_next, b] > bootstrap:
                            bootstrap = q[run, s_next, b]
                else:  # Expected Sarsa: (1 - eps) max + eps mean over the allowed actions
                    best = q[run, s_next, actions[s_next, 0]]
                    total = 0.0
                    for i in range(n_allowed[s_next]):
                        x = q[run, s_next, actions[s_next, i]]
                        if x > best:
                            best = x
                        total = total + x
                    bootstrap = (1 - eps) * best + eps * total / n_allowed[s_next]
            # commit the step: the indicators, the update, the run's state
            for m in range(w_state.shape[0]):
                if s == w_state[m] and not seen[run, m]:
                    seen[run, m] = True
                    marks[run, m] = 1.0 if a == w_action[m] else 0.0
            td_target = r + gamma * bootstrap
            if alphas.shape[0] > 0:
                alpha = alphas[run]
            else:
                counts[run, s, a] += 1
                alpha = 1.0 / counts[run, s, a]
            if target == 3:
                qa = q1 if first else q2
                old = qa[run, s, a]
                qa[run, s, a] = old + alpha * (td_target - old)
                q[run, s, a] = (q1[run, s, a] + q2[run, s, a]) / 2
            else:
                old = q[run, s, a]
                q[run, s, a] = old + alpha * (td_target - old)
            if run == 0:
                visits[s * n_actions + a] += 1
                td_error[s] = td_target - old
            upos[run], zpos[run] = pu, pz
            t, g = t_at[run] + 1, g_at[run] + r
            s_at[run], a_at[run] = s_next, a_next
            if done or t >= limit:
                out_return[run, ep - 1], out_length[run, ep - 1] = g, t
                out_epsilon[run, ep - 1], out_terminated[run, ep - 1] = eps, done
                for m in range(w_state.shape[0]):
                    out_marks[m, run, ep - 1] = marks[run, m]
                episode_at[run], t_at[run], g_at[run], fresh[run] = ep + 1, 0, 0.0, True
            else:
                t_at[run], g_at[run] = t, g
    return 0, -1


@jit
def es_kernel(until, gamma, limit, first_visit, alpha,
              cum, order, next_state, reward, terminal, stochastic, sd, es_starts,
              q, counts, actions, n_allowed, ubuf, zbuf, st, ep_s, ep_a, ep_r, first_t,
              where, values, ends, out_return, out_length, out_done):
    """Monte Carlo ES (S&B 5.3) of one run, episode after episode until episode ``until``,
    as ``algorithms/mc_control_es.py``'s box plays them unwatched: S0 and A0 at random,
    then greedy in Q, and the backward pass; each episode's pairs and their values after
    it journaled (``where``, ``values``, up to ``ends[i]`` for the block's episode i).
    ``st``: positions (uniforms, their end, normals, their end), the next episode, the
    phase (0 start, 1 stepping, 2 its backward pass due), its steps so far, S, A, the
    journal's length, whether it terminated, the block's first episode. Returns 0, or
    NEED_U / NEED_Z (a buffer ran out: the step is made again), or NEED_ROOM."""
    n_actions = q.shape[1]
    while st[4] <= until:
        pu, eu, pz, ez = st[0], st[1], st[2], st[3]
        if st[5] == 0:  # Choose S0 and A0 randomly
            s, pu = _random(es_starts, es_starts.shape[0], ubuf, pu, eu, True)
            if s < 0:
                return NEED_U
            a, pu = _random(actions[s], n_allowed[s], ubuf, pu, eu, False)
            if a < 0:
                return NEED_U
            st[0], st[5], st[6], st[7], st[8] = pu, 1, 0, s, a
            continue
        if st[5] == 1:  # one step: A taken, then the greedy A' (unless it terminated)
            s, a = st[7], st[8]
            status, s_next, r, done, pu, pz = _env_step(
                s * n_actions + a, cum, order, next_state, reward, terminal, stochastic, sd,
                ubuf, pu, eu, zbuf, pz, ez)
            if status != 0:
                return status
            a_next = 0
            if not done:  # argmax_a Q(S', a), ties at random
                a_next, pu = _greedy(q[s_next], ubuf, pu, eu)
                if a_next < 0:
                    return NEED_U
            t = st[6]
            ep_s[t], ep_a[t], ep_r[t] = s, a, r
            t += 1
            st[0], st[2], st[6], st[7], st[8] = pu, pz, t, s_next, a_next
            if done or t >= limit:
                st[5], st[10] = 2, 1 if done else 0
            continue
        # the backward pass, t = T-1, ..., 0, and the episode's journal
        t, jpos = st[6], st[9]
        if jpos + t > where.shape[0]:
            return NEED_ROOM
        if first_visit:
            for i in range(t):
                pair = ep_s[i] * n_actions + ep_a[i]
                if first_t[pair] < 0:
                    first_t[pair] = i
        g = 0.0
        for i in range(t - 1, -1, -1):
            s, a = ep_s[i], ep_a[i]
            g = gamma * g + ep_r[i]
            if first_visit and first_t[s * n_actions + a] != i:
                continue  # not the first visit of this episode
            counts[s, a] += 1
            step = alpha if alpha > 0.0 else 1.0 / counts[s, a]
            old = q[s, a]
            q[s, a] = old + step * (g - old)
        total = 0.0
        for i in range(t):
            s, a = ep_s[i], ep_a[i]
            first_t[s * n_actions + a] = -1
            where[jpos], values[jpos] = s * n_actions + a, q[s, a]
            jpos += 1
            total = total + ep_r[i]
        e = st[4] - st[11]
        ends[e], out_return[e], out_length[e], out_done[e] = jpos, total, t, st[10] == 1
        st[9], st[4], st[5] = jpos, st[4] + 1, 0
    return 0


@jit
def greedy_kernel(q, n_actions):  # pragma: no cover (compiled)
    """``snapshots.greedy_tables`` of the flat Q ``q``, the same numbers: Q as (S, A), the
    greedy policy (every action within 1e-12 of the best shares it) and V = max_a Q."""
    n = q.shape[0] // n_actions
    table, pi, v = q.copy().reshape(n, n_actions), np.zeros((n, n_actions)), np.empty(n)
    for s in range(n):
        best = table[s, 0]
        for a in range(1, n_actions):
            if table[s, a] > best:
                best = table[s, a]
        ties = 0
        for a in range(n_actions):
            if table[s, a] >= best - 1e-12:
                ties += 1
        for a in range(n_actions):
            if table[s, a] >= best - 1e-12:
                pi[s, a] = 1 / ties
        v[s] = best
    return table, pi, v


def greedy_tables(q: np.ndarray, n_actions: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``snapshots.greedy_tables`` (the reference) from the kernel: read-only Q, pi and V."""
    out = greedy_kernel(q, n_actions)
    for a in out:
        a.setflags(write=False)
    return out


def next_block(buf: np.ndarray, pos: int, end: int, draw) -> int:
    """A run's next block of draws (``draw(BLOCK)``), as its Sampler draws it once the block
    before is used up, after the draws its unfinished step took from the old one (from
    ``pos`` to ``end``: kept); returns the buffer's new end (its position is then 0)."""
    left = end - pos
    buf[:left] = buf[pos:end]
    buf[left:left + BLOCK] = draw(BLOCK)
    return left + BLOCK


def world_arrays(world) -> tuple[np.ndarray, ...]:
    """A lockstep.World's arrays in one dtype and layout each (the kernels are compiled, and
    cached, once): cumulative probabilities, outcomes' order, S', R, terminated, whether a
    draw is made, the reward noise's sd (empty: none)."""
    return (_c(world.cum, np.float64), _c(world.order, np.int64),
            _c(world.next_state, np.int64), _c(world.reward, np.float64),
            _c(world.terminated, bool), _c(world.stochastic, bool),
            np.zeros(0) if world.sd is None else _c(world.sd, np.float64))


def _c(x, dtype) -> np.ndarray:
    """A writable C-ordered copy: a read-only array (a cached model's) is another type to
    numba, compiled apart."""
    return np.array(x, dtype=dtype, order="C")


class Lanes:
    """Every run's state for the TD kernel: the world's arrays, the tables, the draws and
    the episodes' metrics; ``run(lo, hi, until)`` advances runs lo..hi-1 through episode
    ``until``, drawing each block a run asks for."""

    def __init__(self, world, learners, update, eps_of: np.ndarray, limit: int,
                 episodes: int, gamma: float, rngs: list[np.random.Generator]):
        n = len(rngs)
        self.rngs = rngs
        self.update, self.limit, self.gamma = update, limit, float(gamma)
        i64 = np.int64
        self.world = (*world_arrays(world), _c(world.starts, i64),
                      _c(world.start_cum, np.float64))
        names = list(world.marks)
        self.mark_names = names
        where = {name: (s, a) for s, named in world.watched.items() for name, a in named}
        self.w_state = np.array([where[x][0] for x in names], dtype=i64)
        self.w_action = np.array([where[x][1] for x in names], dtype=i64)
        L = learners
        self.q = L.q  # (runs, S, A), float64, C order: the engine's own tables
        self.q1, self.q2 = (L.estimates if update.estimates == 2
                            else (np.zeros((0, 0, 0)), np.zeros((0, 0, 0))))
        self.counts = L.n if L.n is not None else np.zeros((0, 0, 0), dtype=i64)
        self.alphas = _c(L.alphas, np.float64) if L.n is None else np.zeros(0)
        self.actions, self.n_allowed = _c(L.actions, i64), _c(L.n_allowed, i64)
        self.eps_of = _c(eps_of, np.float64)
        self.ubuf = np.empty((n, BLOCK + SLACK))
        self.upos, self.uend = np.zeros(n, dtype=i64), np.zeros(n, dtype=i64)
        self.zbuf = np.empty((n, BLOCK + SLACK) if world.sd is not None else (n, 1))
        self.zpos, self.zend = np.zeros(n, dtype=i64), np.zeros(n, dtype=i64)
        self.s, self.a, self.t = (np.zeros(n, dtype=i64) for _ in range(3))
        self.g = np.zeros(n)
        self.episode = np.ones(n, dtype=i64)
        self.fresh = np.ones(n, dtype=bool)
        m = len(names)
        self.seen, self.marks = np.zeros((n, m), dtype=bool), np.zeros((n, m))
        self.out_return, self.out_length, self.out_epsilon = (np.zeros((n, episodes))
                                                              for _ in range(3))
        self.out_marks = np.zeros((m, n, episodes))
        self.out_terminated = np.zeros((n, episodes), dtype=bool)
        states = self.q.shape[1]
        self.visits = np.zeros(states * self.q.shape[2], dtype=i64)  # run 0's overlays
        self.td_error = np.zeros(states)
        # The kernel's arguments after ``lo, hi, until``, gathered once (none is rebound: the
        # kernel writes into them; an episode's call is one run's whole episode, and the
        # gathering was a fifth of its call's cost)
        self.args = (self.gamma, self.limit, *self.world, self.w_state, self.w_action, self.q,
                     self.q1, self.q2, self.counts, self.alphas, self.actions, self.n_allowed,
                     self.eps_of, self.ubuf, self.upos, self.uend, self.zbuf, self.zpos,
                     self.zend, self.s, self.a, self.t, self.g, self.episode, self.fresh,
                     self.seen, self.marks, self.out_return, self.out_length,
                     self.out_epsilon, self.out_marks, self.out_terminated, self.visits,
                     self.td_error)

    def run(self, lo: int, hi: int, until: int) -> None:
        target, on_policy, args = TARGETS[self.update.target], self.update.on_policy, self.args
        while True:
            status, run = td_kernel(target, on_policy, lo, hi, until, *args)
            if status == 0:
                return
            rng = self.rngs[run]
            buf, pos, end, draw = ((self.ubuf, self.upos, self.uend, rng.random)
                                   if status == NEED_U else
                                   (self.zbuf, self.zpos, self.zend, rng.standard_normal))
            end[run] = next_block(buf[run], int(pos[run]), int(end[run]), draw)
            pos[run] = 0
            lo = run  # the runs before it are through


__all__ = ["BLOCK", "Lanes", "es_kernel", "greedy_tables", "next_block", "td_kernel",
           "world_arrays"]
