"""What a model-free learner shows: the snapshot of a step (with an update's terms, for the
explain panel) and of an episode's end, the whole tables only where they are read."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from rl_core.core.explain import count, fmt
from rl_core.core.mdp import TabularMDP
from rl_core.core.snapshot import Snapshot, readonly
from rl_core.modelfree.episodes import Indicators
from rl_core.modelfree.table import Table


class Snapshots:
    """The snapshots of one run of ``episodes`` episodes on ``table``: of a control method
    (Q, its greedy policy and V) or, with ``evaluating`` (the policy pi), of a prediction
    method (V and pi). ``of_next`` names what a TD update bootstraps from ("Q(S′, A′)").
    Every snapshot also has the overlays: the visits and, for a ``td`` method, |TD error|."""

    def __init__(self, mdp: TabularMDP, table: Table, episodes: int,
                 evaluating: np.ndarray | None, indicators: Indicators | None,
                 of_next: str = "", td: bool = False):
        self.mdp, self.table, self.episodes = mdp, table, episodes
        self.evaluating, self.indicators, self.of_next = evaluating, indicators, of_next
        self.td = td  # a TD method: its snapshots carry each state's last TD error
        self.total = 0  # steps of the episodes finished so far
        self.whole_next = True  # whether the next snapshot must carry the whole tables

    def td_update(self, episode: int, t: int, s: int, a: int, r: float, s_next: int,
                  terminated: bool, target: float, old: float, alpha: float,
                  bootstrap: float, **more: Any) -> Snapshot:
        """The snapshot of step ``t``'s TD update old -> old + alpha (target - old), with its
        terms: what it bootstrapped from, and ``more`` (A', epsilon, ...)."""
        terms = {"target": target, "error": target - old, "old": old, "alpha": alpha,
                 "bootstrap": bootstrap, "of_next": self.of_next, **more}
        if self.evaluating is not None:
            terms["table"] = "V"
        return self.emit(episode, t, s, a, r, s_next, terminated, **terms)

    def emit(self, episode: int, t: int, s: int, a: int, r: float, s_next: int,
             terminated: bool, **terms) -> Snapshot:
        """The snapshot of one step: the transition, the row it changed (with ``terms``, the
        update's terms: V(s), or Q(s, .) and its greedy V and pi)."""
        mdp, table = self.mdp, self.table
        rows: dict = {}
        if self.whole_next:  # the run's first snapshot has the whole tables
            self.whole_next = False
            rows = self.tables()
        else:
            if self.evaluating is not None:
                if terms:
                    rows["v_rows"] = {s: table.v[s]}
            elif terms:
                row = tuple(table.q[s])
                best = max(row)
                ties = [x == best for x in row]
                rows = {"q_rows": {s: row}, "v_rows": {s: best},
                        "pi_rows": {s: tuple(x / sum(ties) for x in ties)}}
            n_a = mdp.n_actions  # the row of the action just taken
            rows["visits_rows"] = {s: tuple(table.visits[s * n_a:(s + 1) * n_a])}
            if self.td and terms:
                rows["td_error_rows"] = {s: abs(table.td_error[s])}
        return Snapshot(kind="step", iteration=episode, step=self.total + t, updated=(s,),
                        terms={"s": s, "a": a, "r": r, "s_next": s_next,
                               "terminated": terminated, **terms}, **rows,
                        note=f"Episode {episode:,}, step {t:,}: {mdp.state_name(s)} "
                             f"{mdp.action_labels[a]} \u2192 {mdp.state_name(s_next)}, "
                             f"reward {fmt(r)}")

    def tables(self) -> dict:
        """Snapshot fields with the whole tables: V and the evaluated policy for prediction;
        else Q, the greedy policy and V (built on first read)."""
        if self.evaluating is not None:
            return {"v": functools.partial(readonly, self.table.v.copy()),
                    "pi": self.evaluating, **self.overlays()}
        flat: list[float] = []
        for row in self.table.q:
            flat.extend(row)  # one flat copy: the cheapest, and one object for the GC
        mdp, made = self.mdp, []

        def tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            if not made:  # built once, on first read (a closure: functools.cache costs more
                made.append(greedy_tables(flat, mdp))  # to make than this episode's steps)
            return made[0]

        return {"q": lambda: tables()[0], "pi": lambda: tables()[1], "v": lambda: tables()[2],
                **self.overlays()}

    def overlays(self) -> dict:
        """Snapshot fields with the overlays' whole tables as they are now, built on first
        read: the visits and, for a TD method, each state's |TD error|."""
        table = self.table
        out = {"visits": functools.partial(visits_table, table.visits.copy(),
                                           self.mdp.n_actions)}
        if self.td:
            out["td_error"] = functools.partial(td_errors, table.td_error.copy())
        return out

    def episode_end(self, episode: int, g: float, length: int, terminated: bool,
                    v: Callable[[], np.ndarray] | None = None, **metrics: float) -> Snapshot:
        """The snapshot of an episode's end: its return and length, and the whole tables
        (a prediction run that keeps V elsewhere gives it as ``v``, built when read)."""
        fields = self.tables() if v is None else {"v": v, "pi": self.evaluating,
                                                  **self.overlays()}
        self.whole_next = False
        self.total += length
        metrics = {"episode_return": g, "episode_length": length, **metrics}
        if self.indicators is not None:
            metrics.update(self.indicators.take())
        return self.episode_snapshot(episode, g, length, terminated, self.total, metrics, fields)

    def episode_snapshot(self, episode: int, g: float, length: int, terminated: bool,
                         total: int, metrics: dict[str, float], fields: Mapping[str, Any]
                         ) -> Snapshot:
        """The snapshot of an episode's end after ``total`` steps of the run, changing
        nothing (a block of episodes makes its episodes' snapshots when they are read)."""
        def note() -> str:  # read for the frames shown only: most episodes are not
            end = ("reached a terminal state" if terminated
                   else f"was cut at {count(length, 'step')}")
            return f"Episode {episode:,}: return {fmt(g)} in {count(length, 'step')}; it {end}"

        snap = Snapshot.episode(episode, note, total, metrics, fields)
        if episode == self.episodes:  # the run's length, as asked
            return snap.replace(status="budget_exhausted",
                                results={"outcome": f"finished: {count(episode, 'episode')}"})
        return snap


def greedy_tables(flat: list[float] | np.ndarray, mdp: TabularMDP
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Q as an array, the greedy policy (ties share it evenly) and V = max_a Q."""
    q = readonly(np.array(flat).reshape(-1, mdp.n_actions), copy=False)
    best_q = q.max(axis=1, keepdims=True)
    best = q >= best_q - 1e-12
    return q, readonly(best / best.sum(axis=1, keepdims=True), copy=False), \
        readonly(best_q[:, 0], copy=False)


def visits_table(counts: list[int] | np.ndarray, n_actions: int) -> np.ndarray:
    """The visits N(s, a), flat in ``counts`` (a list, or an array that is the caller's own
    copy: an int64 one becomes the table, read-only), as a read-only (S, A) array of
    counts."""
    n = np.asarray(counts, dtype=np.int64).reshape(-1, n_actions)
    n.setflags(write=False)
    return n


def td_errors(errors: list[float]) -> np.ndarray:
    """Each state's last TD error ``errors`` (delta, signed) as its magnitude |delta|."""
    return readonly(np.abs(errors), copy=False)
