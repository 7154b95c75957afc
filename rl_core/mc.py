"""Monte Carlo methods (S&B chapter 5): prediction, exploring starts, on-policy epsilon-soft.

Each episode is generated first; then its returns are computed backwards, G <- gamma G + R,
and each (first-)visited state or pair moves towards its return.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from rl_core.mdp import TabularMDP
from rl_core.modelfree import MCParams, Tabular, finished
from rl_core.snapshot import Snapshot, cell_name, frozen


def _generate(agent: Tabular, episode: int, total: int, s: int, choose, first_action=None,
              step_snapshots: bool = False):
    """Run one episode; return its (s, a, r) list, termination, and step snapshots."""
    steps, snaps, terminated = [], [], False
    a = first_action if first_action is not None else choose(s)
    while len(steps) < agent.limit:
        s_next, r, terminated = agent.sampler.step(s, a)
        steps.append((s, a, r))
        if step_snapshots:
            snaps.append(agent.step_snapshot(episode, len(steps), total + len(steps), s, a, r,
                                             s_next, terminated))
        if terminated:
            break
        s = s_next
        a = choose(s)
    return steps, terminated, snaps


def _backward(agent: Tabular, p: MCParams, steps, values: list[list[float]], episode: int,
              total: int, per_state: bool) -> Iterator[Snapshot]:
    """G <- gamma G + R_{t+1} backwards; update first (or every) visits towards G."""
    if p.first_visit:
        first = {}
        for t, (s, a, _) in enumerate(steps):
            first.setdefault(s if per_state else (s, a), t)
    g = 0.0
    for t in range(len(steps) - 1, -1, -1):
        s, a, r = steps[t]
        g = p.gamma * g + r
        key = s if per_state else (s, a)
        if p.first_visit and first[key] != t:
            continue  # not the first visit of this episode
        col = 0 if per_state else a
        alpha = agent.step_size(s, col)
        old = values[s][col]
        values[s][col] += alpha * (g - old)  # an incremental average of returns
        if p.granularity == "step":
            kind = "V" if per_state else "Q"
            what = cell_name(agent.mdp, s) if per_state else (
                f"{cell_name(agent.mdp, s)}, {agent.mdp.action_labels[a]}")
            yield Snapshot(kind="step", iteration=episode, step=total, updated=(s,),
                           transition={"s": s, "a": a, "r": r, "g": g, "target": g,
                                       "error": g - old, "old": old, "alpha": alpha,
                                       "n": agent.n[s][col], "row": values[s][:],
                                       "rule": "monte_carlo"},
                           note=f"Episode {episode}, t = {t}: return G = {g:.3g}; "
                                f"{kind}({what}) {old:.3g} \u2192 {values[s][col]:.3g}")


def _control_updates(agent: Tabular, p: MCParams, episode: int, total: int, steps, terminated,
                     snaps, **metrics: float):
    """After an episode of control: its step snapshots, the Q updates, its summary."""
    yield from snaps
    total += len(steps)
    yield from _backward(agent, p, steps, agent.q, episode, total, per_state=False)
    g = sum(r for _, _, r in steps)
    yield agent.episode_snapshot(episode, total, g, len(steps), terminated,
                                 finished(episode, p), **metrics)
    return total


def mc_prediction(mdp: TabularMDP, p: MCParams, rng: np.random.Generator,
                  v_true: np.ndarray | None = None) -> Iterator[Snapshot]:
    """First-visit (or every-visit) MC prediction of the equiprobable random policy (5.1)."""
    agent = Tabular(mdp, p, rng)
    live = np.flatnonzero(~mdp.absorbing & ~mdp.terminal)
    total = 0
    for episode in range(1, p.episodes + 1):
        s0 = agent.sampler.reset()
        steps, terminated, snaps = _generate(agent, episode, total, s0,
                                             lambda _s: agent.random_action(),
                                             step_snapshots=p.granularity == "step")
        yield from snaps
        total += len(steps)
        # The value of a state lives in column 0 of the table; every action shares it.
        yield from _backward(agent, p, steps, agent.q, episode, total, per_state=True)
        v = np.array([row[0] for row in agent.q])
        metrics = {}
        if v_true is not None:
            metrics["rms_error"] = float(np.sqrt(np.mean((v[live] - v_true[live]) ** 2)))
        g = sum(r for _, _, r in steps)
        yield agent.episode_snapshot(episode, total, g, len(steps), terminated,
                                     finished(episode, p), v=frozen(v), **metrics)


def mc_control_es(mdp: TabularMDP, p: MCParams, rng: np.random.Generator
                  ) -> Iterator[Snapshot]:
    """Monte Carlo ES (5.3): every episode starts from a random state-action pair, then greedy.

    A greedy policy may never reach a terminal state; the step limit cuts such episodes.
    """
    agent = Tabular(mdp, p, rng)
    starts = np.flatnonzero(~mdp.absorbing & ~mdp.terminal).tolist()
    total = 0
    for episode in range(1, p.episodes + 1):
        s0 = starts[agent.sampler.integers(len(starts))]  # exploring start: any s ...
        a0 = agent.sampler.integers(mdp.n_actions)  # ... and any a, with probability > 0
        steps, terminated, snaps = _generate(agent, episode, total, s0,
                                             lambda s: agent.argmax(agent.q[s]), a0,
                                             step_snapshots=p.granularity == "step")
        total = yield from _control_updates(agent, p, episode, total, steps, terminated, snaps)


def mc_control(mdp: TabularMDP, p: MCParams, rng: np.random.Generator) -> Iterator[Snapshot]:
    """On-policy first-visit MC control for epsilon-soft policies (5.4)."""
    agent = Tabular(mdp, p, rng)
    total = 0
    for episode in range(1, p.episodes + 1):
        epsilon = p.epsilon_at(episode)
        s0 = agent.sampler.reset()
        steps, terminated, snaps = _generate(
            agent, episode, total, s0, lambda s, e=epsilon: agent.epsilon_greedy(agent.q[s], e),
            step_snapshots=p.granularity == "step")
        total = yield from _control_updates(agent, p, episode, total, steps, terminated, snaps,
                                            epsilon=epsilon)
