"""First-visit (or every-visit) Monte Carlo prediction (S&B section 5.1) of a named policy
(the equiprobable random one, or an environment's own: Blackjack's stick_20)."""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np

from rl_core import dp
from rl_core import modelfree as mf
from rl_core.algorithms._explain_update import explain_update
from rl_core.algorithms._mc import backward, replay, returns
from rl_core.mdp import TabularMDP
from rl_core.protocol import Algorithm, register
from rl_core.snapshot import Snapshot, readonly


def mc_prediction(mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator
                  ) -> Iterator[Snapshot]:
    """The book's box "First-visit MC prediction, for estimating V ≈ v_pi" (every-visit with
    ``first_visit`` off; a constant alpha instead of averages with ``alpha_schedule``)."""
    pi = readonly(mdp.policy(p.policy))
    agent = mf.Learner(mdp, p, gen, evaluating=pi)
    exact = dp.exact_values(mdp, pi, p.gamma)
    live = np.flatnonzero(~mdp.absorbing & ~mdp.terminal)
    watch = p.granularity == "step"
    if not (watch or p.batch or mdp.indicators):
        yield from in_blocks(agent, pi, exact, live)
        return
    batch = mf.Batch(mdp.n_states, p.gamma) if p.batch else None  # S&B 6.3
    episodes = agent.sampler.episodes(pi, agent.limit)  # pi is fixed: simulated in blocks
    for episode in range(1, p.episodes + 1):
        # Generate an episode following pi: S0, A0, R1, S1, A1, R2, ..., S_{T-1}, A_{T-1}, R_T
        steps, terminated = yield from replay(agent, episode, next(episodes), watch=watch)
        if batch is None:
            yield from backward(agent, steps, episode, per_state=True,
                                first_visit=p.first_visit, watch=watch)
        else:  # keep the episode's returns; V becomes their means (the batch's fixed point)
            for s, g in returns(steps, p.gamma, p.first_visit):
                batch.visit(s, g)
            batch.mc_values(agent.v)
        yield agent.episode_end(episode, sum(r for _, _, r in steps), len(steps), terminated,
                                **mf.rms_error(agent.v, exact, live))


def in_blocks(agent: mf.Learner, pi: np.ndarray, exact: np.ndarray | None, live: np.ndarray
              ) -> Iterator[Snapshot]:
    """The same box for a run shown episode by episode (Figure 5.1 asks for 500,000), a block
    of episodes at a time: the episodes come simulated side by side (``Sampler.blocks``: the
    very episodes ``replay`` gives one by one), their returns are computed for the whole
    block at once, each state's updates V(S_t) <- V(S_t) + alpha (G_t - V(S_t)) run in the
    box's order (episode by episode, t = T-1, ..., 0) with backward()'s arithmetic, so V is
    the same bit for bit, and the RMS error after each episode follows from the updates'
    changes to the squared error. An episode's V is built only if its snapshot is read.
    """
    p, mdp = agent.p, agent.mdp
    v, n = np.array(agent.v), np.zeros(mdp.n_states, dtype=np.int64)
    returns = np.zeros(mdp.n_states)  # sums of the returns seen (the 1/n schedule's averages)
    alpha = agent.constant_alpha
    is_live = np.zeros(mdp.n_states, dtype=bool)
    is_live[live] = True
    if exact is not None:
        squared = math.fsum(((v[live] - exact[live]) ** 2).tolist())
    episode = 0
    for block in agent.sampler.blocks(pi, agent.limit):
        who, t, s, _, r = block.flat()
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
        old, new, v0 = np.empty(len(s)), np.empty(len(s)), v.copy()
        by_state = np.argsort(s, kind="stable")
        for group in np.split(by_state, np.flatnonzero(np.diff(s[by_state])) + 1):
            if not group.size:
                continue
            state = int(s[group[0]])
            if alpha is None:  # V(S_t) <- average(Returns(S_t)): running sums, in order
                sums = np.cumsum(np.concatenate(([returns[state]], g[group])))[1:]
                news = sums / (n[state] + np.arange(1, len(group) + 1))
                returns[state] = sums[-1]
                x, visits = float(news[-1]), int(n[state]) + len(group)
            else:
                x, visits, news = float(v[state]), int(n[state]), []
                for g_t in g[group].tolist():  # V(S_t) <- V(S_t) + alpha (G_t - V(S_t))
                    visits += 1
                    x = x + alpha * (g_t - x)
                    news.append(x)
            new[group] = news
            old[group[0]] = v[state]
            old[group[1:]] = new[group[:-1]]
            v[state], n[state] = x, visits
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

        end = agent.episode_end
        for i, (length, done, error) in enumerate(zip(
                block.lengths.tolist(), block.done.tolist(), rms, strict=True)):
            episode += 1
            yield end(episode, rewards[i], length, done, functools.partial(v_after, i),
                      **({} if error is None else {"rms_error": error}))
            if episode == p.episodes:
                return


register(Algorithm(
    "mc_prediction", "Monte Carlo prediction", "averages of returns of a named policy",
    "S&B 5.1", "mdp",
    (mf.GAMMA, mf.ALPHA, mf.MC_ALPHA_SCHEDULE, mf.V0, mf.EPISODES, mf.MAX_STEPS, mf.BATCH,
     mf.GRANULARITY, mf.FIRST_VISIT, mf.POLICY),
    mf.repeat(mc_prediction), curves=mf.ERROR_CURVES + mf.RETURN_CURVES, counters=mf.COUNTERS,
    explain=explain_update, prediction=True,
    runs=mf.RUNS, check=mf.check_prediction, granularities=("step", "episode")))
