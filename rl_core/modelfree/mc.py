"""What the Monte Carlo methods (S&B chapter 5) share: generating an episode, and the
backward pass G <- gamma G + R that moves each (first-)visited state or pair towards G."""

from __future__ import annotations

from collections.abc import Callable, Generator

from rl_core.core.explain import fmt
from rl_core.core.mdp import Episode
from rl_core.core.snapshot import Snapshot
from rl_core.modelfree.learner import Learner

Step = tuple[int, int, float]  # S_t, A_t, R_{t+1}


def generate(agent: Learner, episode: int, s: int, choose: Callable[[int], int],
             first_action: int | None = None, watch: bool = False
             ) -> Generator[Snapshot, None, tuple[list[Step], bool]]:
    """Generate an episode S0, A0, R1, ..., following ``choose`` (after ``first_action``);
    yields its steps as snapshots when watched, returns them and whether it terminated."""
    steps: list[Step] = []
    terminated = False
    visits, n_a = agent.visits, agent.mdp.n_actions  # the actions taken, for the overlay
    a = first_action if first_action is not None else choose(s)
    while len(steps) < agent.limit:
        s_next, r, terminated = agent.env_step(s, a)
        steps.append((s, a, r))
        visits[s * n_a + a] += 1
        if watch:
            yield agent.emit(episode, len(steps), s, a, r, s_next, terminated)
        if terminated:
            break
        s = s_next
        a = choose(s)
    return steps, terminated


def replay(agent: Learner, episode: int, recorded: Episode, watch: bool = False
           ) -> Generator[Snapshot, None, tuple[list[Step], bool]]:
    """An episode the sampler has already generated (a fixed policy's, see
    ``Sampler.episodes``), as ``generate`` gives one: its steps as snapshots when watched;
    returns the steps and whether it terminated."""
    steps, end, terminated = recorded
    visits, n_a = agent.visits, agent.mdp.n_actions
    if agent.mark is not None:
        for s, a, _ in steps:
            agent.mark(s, a)
    if not watch:
        for s, a, _ in steps:
            visits[s * n_a + a] += 1
    else:
        for t, (s, a, r) in enumerate(steps):
            visits[s * n_a + a] += 1
            s_next = steps[t + 1][0] if t + 1 < len(steps) else end
            yield agent.emit(episode, t + 1, s, a, r, s_next,
                             terminated and t + 1 == len(steps))
    return steps, terminated


def backward(agent: Learner, steps: list[Step], episode: int, *, per_state: bool,
             first_visit: bool, watch: bool) -> Generator[Snapshot, None, None]:
    """Loop for each step of the episode, t = T-1, ..., 0: G <- gamma G + R_{t+1}; unless the
    pair (or state) appears earlier in the episode (first-visit), move its estimate towards G:
    V(S_t) (column 0) or Q(S_t, A_t) <- old + alpha (G - old), an incremental average; with
    alpha = 1/n, V(S_t) <- average(Returns(S_t)) as the box says (the sum of the returns over
    their number: what ``in_blocks`` computes a block at a time, to the last bit)."""
    first: dict = {}
    if first_visit:
        for t, (s, a, _) in enumerate(steps):
            first.setdefault(s if per_state else (s, a), t)
    mdp, g = agent.mdp, 0.0
    for t in range(len(steps) - 1, -1, -1):
        s, a, r = steps[t]
        g = agent.p.gamma * g + r
        if first_visit and first[s if per_state else (s, a)] != t:
            continue  # not the first visit of this episode
        # V(S_t) lives in agent.v, Q(S_t, A_t) in agent.q
        row, col = (agent.v, s) if per_state else (agent.q[s], a)
        alpha, old = agent.alpha(s, 0 if per_state else a), row[col]
        if per_state and agent.constant_alpha is None:
            agent.returns[s] += g
            row[col] = agent.returns[s] / agent.n[s][0]
        else:
            row[col] = old + alpha * (g - old)
        if watch:
            what = (f"V({mdp.state_name(s)})" if per_state else
                    f"Q({mdp.state_name(s)}, {mdp.action_labels[a]})")
            if per_state:
                rows = {"v_rows": {s: row[col]}}
            else:
                best = max(row)
                ties = [x == best for x in row]
                rows = {"q_rows": {s: tuple(row)}, "v_rows": {s: best},
                        "pi_rows": {s: tuple(t / sum(ties) for t in ties)}}
            yield Snapshot(kind="step", iteration=episode, step=agent.total + len(steps),
                           updated=(s,), **rows,
                           terms={"s": s, "a": a, "r": r, "g": g, "target": g, "error": g - old,
                                  "old": old, "alpha": alpha,
                                  "n": agent.n[s][0 if per_state else a],
                                  "table": "V" if per_state else "Q"},
                           note=f"Episode {episode:,}, t = {t:,}: return G = {fmt(g)}; "
                                f"{what} {fmt(old)} \u2192 {fmt(row[col])}")


def returns(steps: list[Step], gamma: float, first_visit: bool) -> list[tuple[int, float]]:
    """(S_t, G_t) of the episode's (first) visits of each state, G_t = R_{t+1} + gamma G_{t+1}."""
    seen: set[int] = set()
    first = [not (first_visit and s in seen) and not seen.add(s) for s, _, _ in steps]
    out, g = [], 0.0
    for t in range(len(steps) - 1, -1, -1):
        s, _, r = steps[t]
        g = gamma * g + r
        if first[t] or not first_visit:
            out.append((s, g))
    return out
