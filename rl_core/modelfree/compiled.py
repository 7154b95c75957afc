"""TD control over many runs, compiled (numba): the lockstep engine's numbers, run by run.

``lockstep.py`` advances every run together with one numpy operation per time step; that costs
tens of microseconds a step whatever the number of runs, so a study of 50 runs over 1000
episodes (Figure 6.3) is bound by its Python overhead. This kernel runs each run's episodes
one after another in compiled code, with the box's arithmetic in the box's order and the very
draws its Sampler would make: each run keeps its own buffer of uniforms (and of normals, for
reward noise) filled a block of ``Sampler.BLOCK`` at a time from its own generator, by Python,
when the run first needs a number past its block's end (the kernel returns, the block is
drawn, the kernel resumes the run at the start of the step it was making). So run i here is
run i of the box, number for number (tests/rl_core/test_lockstep.py compares both engines
with the box).

A step is made in locals and committed at its end (Q, the counts, the run's state and its
positions in its buffers), which is what lets it be made again after a refill.

Without numba (it failed to import), ``available`` is False and the numpy engine serves.
"""

from __future__ import annotations

import functools
import importlib.util

import numpy as np

from rl_core.core.mdp import Sampler

BLOCK = Sampler.BLOCK
SLACK = 16  # the most draws one step makes, and more: kept across a refill
TARGETS = {"next_action": 0, "max": 1, "expected": 2, "double": 3}  # Update.target
NEED_U, NEED_Z = 1, 2  # a run's uniforms, or normals, ran out (the kernel's status)

# numba is a dependency; an install without it keeps the numpy engine. It is imported on
# the kernel's first use (lockstep.warm, at a server's start), not with rl_core.
available = importlib.util.find_spec("numba") is not None


def _kernel(target, on_policy, lo, hi, until, gamma, limit,
            cum, order, next_state, reward, terminal, stochastic, sd, starts, start_cum,
            w_state, w_action, q, q1, q2, counts, alphas, actions, n_allowed, eps_of,
            ubuf, upos, uend, zbuf, zpos, zend,
            s_at, a_at, t_at, g_at, episode_at, fresh, seen, marks,
            out_return, out_length, out_epsilon, out_marks, out_terminated):
    """Runs lo..hi-1 until each has finished episode ``until`` (their ``episode_at`` is past
    it); returns (0, -1), or (NEED_U or NEED_Z, run) when that run's buffer ran out (nothing
    of its unfinished step kept)."""
    n_actions = q.shape[2]
    n_marks = w_state.shape[0]
    n_outcomes = cum.shape[1]
    for run in range(lo, hi):
        while episode_at[run] <= until:
            pu, pz = upos[run], zpos[run]
            eu, ez = uend[run], zend[run]
            ep = episode_at[run]
            eps = eps_of[run, ep]
            if fresh[run]:  # Initialize S (and A, on-policy)
                if starts.shape[0] == 1:
                    s = starts[0]
                else:
                    if pu == eu:
                        return NEED_U, run
                    u = ubuf[run, pu]
                    pu += 1
                    j = 0
                    while j < start_cum.shape[0] and start_cum[j] <= u:
                        j += 1
                    s = starts[j]
                a = 0
                if on_policy:
                    # epsilon-greedy in Q (the box's ``epsilon_greedy``)
                    if pu == eu:
                        return NEED_U, run
                    u = ubuf[run, pu]
                    pu += 1
                    if u < eps:
                        if pu == eu:
                            return NEED_U, run
                        u = ubuf[run, pu]
                        pu += 1
                        a = actions[s, int(u * n_allowed[s])]
                    else:
                        best = q[run, s, 0]
                        for b in range(1, n_actions):
                            if q[run, s, b] > best:
                                best = q[run, s, b]
                        ties = 0
                        for b in range(n_actions):
                            if q[run, s, b] == best:
                                ties += 1
                        if ties == 1:
                            for b in range(n_actions):
                                if q[run, s, b] == best:
                                    a = b
                                    break
                        else:
                            if pu == eu:
                                return NEED_U, run
                            u = ubuf[run, pu]
                            pu += 1
                            k = int(u * ties)
                            for b in range(n_actions):
                                if q[run, s, b] == best:
                                    if k == 0:
                                        a = b
                                        break
                                    k -= 1
                s_at[run], a_at[run] = s, a
                upos[run] = pu
                fresh[run] = False
                for m in range(n_marks):
                    seen[run, m] = False
                    marks[run, m] = 0.0
                continue
            s = s_at[run]
            if on_policy:
                a = a_at[run]
            else:  # Choose A from S, epsilon-greedy in Q
                if pu == eu:
                    return NEED_U, run
                u = ubuf[run, pu]
                pu += 1
                a = 0
                if u < eps:
                    if pu == eu:
                        return NEED_U, run
                    u = ubuf[run, pu]
                    pu += 1
                    a = actions[s, int(u * n_allowed[s])]
                else:
                    best = q[run, s, 0]
                    for b in range(1, n_actions):
                        if q[run, s, b] > best:
                            best = q[run, s, b]
                    ties = 0
                    for b in range(n_actions):
                        if q[run, s, b] == best:
                            ties += 1
                    if ties == 1:
                        for b in range(n_actions):
                            if q[run, s, b] == best:
                                a = b
                                break
                    else:
                        if pu == eu:
                            return NEED_U, run
                        u = ubuf[run, pu]
                        pu += 1
                        k = int(u * ties)
                        for b in range(n_actions):
                            if q[run, s, b] == best:
                                if k == 0:
                                    a = b
                                    break
                                k -= 1
            # Take action A, observe R, S'
            row = s * n_actions + a
            j = 0
            if stochastic[row]:
                if pu == eu:
                    return NEED_U, run
                u = ubuf[run, pu]
                pu += 1
                while j < n_outcomes and cum[row, j] <= u:
                    j += 1
            kk = order[row, j]
            s_next = next_state[row, kk]
            r = reward[row, kk]
            done = terminal[row, kk]
            if sd.shape[0] > 0 and sd[row] != 0.0:
                if pz == ez:
                    return NEED_Z, run
                r = r + sd[row] * zbuf[run, pz]
                pz += 1
            a_next = 0
            if on_policy:  # Choose A' from S', epsilon-greedy in Q
                if pu == eu:
                    return NEED_U, run
                u = ubuf[run, pu]
                pu += 1
                if u < eps:
                    if pu == eu:
                        return NEED_U, run
                    u = ubuf[run, pu]
                    pu += 1
                    a_next = actions[s_next, int(u * n_allowed[s_next])]
                else:
                    best = q[run, s_next, 0]
                    for b in range(1, n_actions):
                        if q[run, s_next, b] > best:
                            best = q[run, s_next, b]
                    ties = 0
                    for b in range(n_actions):
                        if q[run, s_next, b] == best:
                            ties += 1
                    if ties == 1:
                        for b in range(n_actions):
                            if q[run, s_next, b] == best:
                                a_next = b
                                break
                    else:
                        if pu == eu:
                            return NEED_U, run
                        u = ubuf[run, pu]
                        pu += 1
                        k = int(u * ties)
                        for b in range(n_actions):
                            if q[run, s_next, b] == best:
                                if k == 0:
                                    a_next = b
                                    break
                                k -= 1
            # the target, with no bootstrap at a terminal state
            first = True
            bootstrap = 0.0
            if target == 3:  # Double Q-learning: the coin, then one estimate's argmax
                if pu == eu:
                    return NEED_U, run
                first = ubuf[run, pu] < 0.5
                pu += 1
                if not done:
                    qa = q1 if first else q2
                    qb = q2 if first else q1
                    best = qa[run, s_next, 0]
                    for b in range(1, n_actions):
                        if qa[run, s_next, b] > best:
                            best = qa[run, s_next, b]
                    ties = 0
                    for b in range(n_actions):
                        if qa[run, s_next, b] == best:
                            ties += 1
                    star = 0
                    if ties == 1:
                        for b in range(n_actions):
                            if qa[run, s_next, b] == best:
                                star = b
                                break
                    else:
                        if pu == eu:
                            return NEED_U, run
                        u = ubuf[run, pu]
                        pu += 1
                        k = int(u * ties)
                        for b in range(n_actions):
                            if qa[run, s_next, b] == best:
                                if k == 0:
                                    star = b
                                    break
                                k -= 1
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
            for m in range(n_marks):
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
            upos[run], zpos[run] = pu, pz
            t = t_at[run] + 1
            g = g_at[run] + r
            s_at[run], a_at[run] = s_next, a_next
            if done or t >= limit:
                out_return[run, ep - 1] = g
                out_length[run, ep - 1] = t
                out_epsilon[run, ep - 1] = eps
                out_terminated[run, ep - 1] = done
                for m in range(n_marks):
                    out_marks[m, run, ep - 1] = marks[run, m]
                episode_at[run] = ep + 1
                t_at[run], g_at[run] = 0, 0.0
                fresh[run] = True
            else:
                t_at[run], g_at[run] = t, g
    return 0, -1


@functools.cache
def kernel():
    """The compiled kernel (numba's cache keeps it between processes)."""
    import numba

    return numba.njit(cache=True, nogil=True)(_kernel)


class Lanes:
    """Every run's state for the kernel: the world's arrays, the tables, the draws and the
    episodes' metrics; ``run(lo, hi, until)`` advances runs lo..hi-1 through episode
    ``until``, drawing each block a run asks for."""

    def __init__(self, world, learners, update, eps_of: np.ndarray, limit: int,
                 episodes: int, gamma: float, rngs: list[np.random.Generator]):
        n = len(rngs)
        self.rngs = rngs
        self.update, self.limit, self.gamma = update, limit, float(gamma)
        # one dtype and layout for every argument: the kernel is compiled (and cached) once
        f64, i64 = np.float64, np.int64

        def c(x, dtype):
            return np.ascontiguousarray(x, dtype=dtype)

        self.world = (c(world.cum, f64), c(world.order, i64), c(world.next_state, i64),
                      c(world.reward, f64), c(world.terminated, bool),
                      c(world.stochastic, bool),
                      np.zeros(0) if world.sd is None else c(world.sd, f64),
                      c(world.starts, i64), c(world.start_cum, f64))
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
        self.alphas = c(L.alphas, f64) if L.n is None else np.zeros(0)
        self.actions = c(L.actions, i64)
        self.n_allowed = c(L.n_allowed, i64)
        self.eps_of = c(eps_of, f64)
        self.ubuf = np.empty((n, BLOCK + SLACK))
        self.upos, self.uend = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        noisy = world.sd is not None
        self.zbuf = np.empty((n, BLOCK + SLACK) if noisy else (n, 1))
        self.zpos, self.zend = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        self.s = np.zeros(n, dtype=np.int64)
        self.a = np.zeros(n, dtype=np.int64)
        self.t = np.zeros(n, dtype=np.int64)
        self.g = np.zeros(n)
        self.episode = np.ones(n, dtype=np.int64)
        self.fresh = np.ones(n, dtype=bool)
        m = len(names)
        self.seen = np.zeros((n, m), dtype=bool)
        self.marks = np.zeros((n, m))
        self.out_return = np.zeros((n, episodes))
        self.out_length = np.zeros((n, episodes))
        self.out_epsilon = np.zeros((n, episodes))
        self.out_marks = np.zeros((m, n, episodes))
        self.out_terminated = np.zeros((n, episodes), dtype=bool)

    def run(self, lo: int, hi: int, until: int) -> None:
        target = TARGETS[self.update.target]
        while True:
            status, run = kernel()(
                target, self.update.on_policy, lo, hi, until, self.gamma, self.limit,
                *self.world, self.w_state, self.w_action, self.q, self.q1, self.q2,
                self.counts, self.alphas, self.actions, self.n_allowed, self.eps_of,
                self.ubuf, self.upos, self.uend, self.zbuf, self.zpos, self.zend,
                self.s, self.a, self.t, self.g, self.episode, self.fresh, self.seen,
                self.marks, self.out_return, self.out_length, self.out_epsilon,
                self.out_marks, self.out_terminated)
            if status == 0:
                return
            if status == NEED_U:
                self._refill(run, self.ubuf, self.upos, self.uend, np.random.Generator.random)
            else:
                self._refill(run, self.zbuf, self.zpos, self.zend,
                             np.random.Generator.standard_normal)
            lo = run  # the runs before it are through

    def _refill(self, run: int, buf: np.ndarray, pos: np.ndarray, end: np.ndarray,
                fill) -> None:
        """The run's next block, as its Sampler draws it once the block before is used up;
        the draws its unfinished step took from the old block are kept before it."""
        p, e = int(pos[run]), int(end[run])
        left = e - p
        buf[run, :left] = buf[run, p:e]
        buf[run, left:left + BLOCK] = fill(self.rngs[run], BLOCK)
        pos[run], end[run] = 0, left + BLOCK


__all__ = ["BLOCK", "Lanes", "available", "kernel"]


NEED_ROOM = 3  # the journal of a block is full (the kernel's status)


def _es_kernel(until, gamma, limit, first_visit, alpha,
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
    n_outcomes = cum.shape[1]
    while st[4] <= until:
        pu, eu, pz, ez = st[0], st[1], st[2], st[3]
        if st[5] == 0:  # Choose S0 and A0 randomly
            if pu == eu:
                return NEED_U
            s = es_starts[int(ubuf[pu] * es_starts.shape[0])]
            pu += 1
            if n_allowed[s] > 1:
                if pu == eu:
                    return NEED_U
                a = actions[s, int(ubuf[pu] * n_allowed[s])]
                pu += 1
            else:
                a = actions[s, 0]
            st[0], st[5], st[6], st[7], st[8] = pu, 1, 0, s, a
            continue
        if st[5] == 1:  # one step: A taken, then the greedy A' (unless it terminated)
            s, a = st[7], st[8]
            row = s * n_actions + a
            j = 0
            if stochastic[row]:
                if pu == eu:
                    return NEED_U
                u = ubuf[pu]
                pu += 1
                while j < n_outcomes and cum[row, j] <= u:
                    j += 1
            kk = order[row, j]
            s_next = next_state[row, kk]
            r = reward[row, kk]
            done = terminal[row, kk]
            if sd.shape[0] > 0 and sd[row] != 0.0:
                if pz == ez:
                    return NEED_Z
                r = r + sd[row] * zbuf[pz]
                pz += 1
            a_next = 0
            if not done:  # argmax_a Q(S', a), ties at random
                best = q[s_next, 0]
                for b in range(1, n_actions):
                    if q[s_next, b] > best:
                        best = q[s_next, b]
                ties = 0
                for b in range(n_actions):
                    if q[s_next, b] == best:
                        ties += 1
                if ties == 1:
                    for b in range(n_actions):
                        if q[s_next, b] == best:
                            a_next = b
                            break
                else:
                    if pu == eu:
                        return NEED_U
                    k = int(ubuf[pu] * ties)
                    pu += 1
                    for b in range(n_actions):
                        if q[s_next, b] == best:
                            if k == 0:
                                a_next = b
                                break
                            k -= 1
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


@functools.cache
def es_kernel():
    """The compiled Monte Carlo ES kernel."""
    import numba

    return numba.njit(cache=True, nogil=True)(_es_kernel)
