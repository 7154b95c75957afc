"""One representation for every finite environment: padded successor arrays.

A :class:`TabularMDP` holds, for every state ``s`` and action ``a``, up to ``K`` outcomes
``(next_state, prob, reward, terminated)`` as arrays of shape ``(S, A, K)``. Unused slots have
probability 0. It is built from Gymnasium's model convention
``env.unwrapped.P[s][a] = [(p, s', r, terminated), ...]`` so FrozenLake, CliffWalking, Taxi and
our own GridWorld share one path.

Bootstrapping stops where ``terminated`` is true on the *transition*; terminal states are never
inferred from self-loops (bumping into a wall is a self-loop too).
"""

from __future__ import annotations

import bisect
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from rl_core.core.view import describe_cells, layout

PROB_TOLERANCE = 1e-9


def _readonly(a: np.ndarray) -> np.ndarray:
    """The model's own arrays are read-only: every run of every request shares one model."""
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class TabularMDP:
    """A finite MDP as padded successor arrays of shape (S, A, K)."""

    next_state: np.ndarray  # (S, A, K) int64
    prob: np.ndarray  # (S, A, K) float64, each (s, a) row sums to 1
    reward: np.ndarray  # (S, A, K) float64
    terminated: np.ndarray  # (S, A, K) bool: the episode ends on this transition
    start: np.ndarray  # (S,) float64 start distribution
    action_labels: tuple[str, ...]
    name: str = "mdp"
    shape: tuple[int, int] | None = None  # (rows, cols) for grids
    cell_kinds: tuple[str, ...] | None = None  # per state: the name of its kind of cell
    # the declarations of those kinds (rl_core.core.view.CellKind), in the legend's order
    declared_kinds: tuple = ()
    state_labels: tuple[str, ...] | None = None
    cell_letters: tuple[str, ...] | None = None  # the map's letter per cell, for drawing
    column_labels: tuple[str, ...] | None = None  # e.g. the wind of each column
    # (S, A) bool: the actions a state allows (a stake up to the capital); None: all of them.
    # A disallowed action still has a row of outcomes (the arrays stay rectangular), but
    # policies never choose it and the views do not draw it.
    allowed: np.ndarray | None = None
    time_limit: int | None = None  # the environment's own episode step limit (FrozenLake's)
    # (S, A) the policy policy iteration starts from (the book's pi_0 of car rental: move
    # nothing); None: the equiprobable random policy.
    initial_policy: np.ndarray | None = None
    view: str = "grid"  # what a page draws: grid, line, panels (see describe)
    view_options: Mapping[str, object] = field(default_factory=dict)
    # (S, A) sd of Gaussian noise a sampled reward gets around its outcome's reward (Example
    # 6.7's N(-0.1, 1)); DP sees only expected rewards. None: rewards as listed.
    reward_sd: np.ndarray | None = None
    # Curves the environment adds to every model-free run, per episode: name -> (state,
    # action), 1 if the episode's first action in that state was that action, else 0.
    indicators: Mapping[str, tuple[int, int]] = field(default_factory=dict)
    curves: tuple = ()  # their declarations (rl_core.core.protocol.Curve)
    # Named policies to evaluate, name -> (S, A) probabilities (the book's "stick on 20 or
    # 21"); "random", the equiprobable policy over the allowed actions, is always one of them.
    policies: Mapping[str, np.ndarray] = field(default_factory=dict)
    expected_reward: np.ndarray = field(init=False)  # (S, A)
    terminal: np.ndarray = field(init=False)  # (S,) bool
    absorbing: np.ndarray = field(init=False)  # (S,) bool

    def __post_init__(self) -> None:
        ns = np.asarray(self.next_state, dtype=np.int64)
        p = np.asarray(self.prob, dtype=np.float64)
        r = np.asarray(self.reward, dtype=np.float64)
        t = np.asarray(self.terminated, dtype=bool)
        start = np.asarray(self.start, dtype=np.float64)
        if ns.ndim != 3 or not (ns.shape == p.shape == r.shape == t.shape):
            raise ValueError(
                "next_state, prob, reward and terminated must share one shape (S, A, K); got "
                f"{ns.shape}, {p.shape}, {r.shape}, {t.shape}"
            )
        n_states, n_actions, _ = ns.shape
        if start.shape != (n_states,):
            raise ValueError(f"start must have shape ({n_states},), got {start.shape}")
        if len(self.action_labels) != n_actions:
            raise ValueError(
                f"{len(self.action_labels)} action labels for {n_actions} actions"
            )
        bad = np.argwhere((ns < 0) | (ns >= n_states))
        if bad.size:
            s, a, k = bad[0]
            raise ValueError(
                f"next state {ns[s, a, k]} out of range 0..{n_states - 1} at (s={s}, a={a}, k={k})"
            )
        bad = np.argwhere(p < 0)
        if bad.size:
            s, a, k = bad[0]
            raise ValueError(f"negative probability {p[s, a, k]} at (s={s}, a={a}, k={k})")
        if not np.all(np.isfinite(r)):
            s, a, k = np.argwhere(~np.isfinite(r))[0]
            raise ValueError(f"non-finite reward at (s={s}, a={a}, k={k})")
        sums = p.sum(axis=2)
        bad = np.argwhere(np.abs(sums - 1.0) > PROB_TOLERANCE)
        if bad.size:
            s, a = bad[0]
            raise ValueError(f"probabilities of (s={s}, a={a}) sum to {sums[s, a]!r}, not 1")
        if np.any(start < 0) or abs(start.sum() - 1.0) > PROB_TOLERANCE:
            raise ValueError(f"start distribution must be non-negative and sum to 1, got {start}")
        if self.shape is not None and self.shape[0] * self.shape[1] != n_states:
            raise ValueError(f"grid shape {self.shape} does not hold {n_states} states")
        if self.cell_kinds is not None and len(self.cell_kinds) != n_states:
            raise ValueError(f"{len(self.cell_kinds)} cell kinds for {n_states} states")
        if self.cell_kinds is not None:
            undeclared = sorted(set(self.cell_kinds) - {k.name for k in self.declared_kinds})
            if undeclared:
                raise ValueError(f"cell kinds {undeclared} are not declared (declared_kinds)")
        set_ = object.__setattr__
        set_(self, "next_state", _readonly(ns))
        set_(self, "prob", _readonly(p))
        set_(self, "reward", _readonly(r))
        set_(self, "terminated", _readonly(t))
        set_(self, "start", _readonly(start))
        set_(self, "action_labels", tuple(self.action_labels))
        allowed = (np.ones((n_states, n_actions), dtype=bool) if self.allowed is None
                   else np.asarray(self.allowed, dtype=bool))
        if allowed.shape != (n_states, n_actions):
            raise ValueError(f"allowed must have shape ({n_states}, {n_actions}), got "
                             f"{allowed.shape}")
        set_(self, "allowed", _readonly(allowed))
        if self.reward_sd is not None:
            sd = np.asarray(self.reward_sd, dtype=np.float64)
            if sd.shape != (n_states, n_actions) or np.any(sd < 0) or not np.all(
                    np.isfinite(sd)):
                raise ValueError(f"reward_sd must be non-negative, shape ({n_states}, "
                                 f"{n_actions})")
            set_(self, "reward_sd", _readonly(sd))
        if self.initial_policy is not None:
            pi0 = np.asarray(self.initial_policy, dtype=np.float64)
            if pi0.shape != (n_states, n_actions) or np.any(pi0[~allowed] != 0) or np.any(
                    np.abs(pi0.sum(axis=1) - 1.0) > PROB_TOLERANCE):
                raise ValueError("initial_policy must be (S, A) probabilities on allowed "
                                 "actions")
            set_(self, "initial_policy", _readonly(pi0))
        set_(self, "expected_reward", _readonly((p * r).sum(axis=2)))
        # A state is terminal when an episode can end by entering it from another state (walls
        # and terminal states carry terminated self-loops, which do not count).
        terminal = np.zeros(n_states, dtype=bool)
        entered = (p > 0) & t & (ns != np.arange(n_states)[:, None, None])
        terminal[ns[entered]] = True
        set_(self, "terminal", _readonly(terminal))
        # Absorbing: every possible outcome ends the episode with reward 0 (terminal states and
        # walls in Gymnasium's convention), so the backup there is identically 0.
        inert = (t & (r == 0)) | (p == 0)
        set_(self, "absorbing", _readonly(np.all(inert, axis=(1, 2))))

    def policy(self, name: str) -> np.ndarray:
        """The named policy as (S, A) probabilities (KeyError for a name it does not have)."""
        if name == "random":
            allowed = self.allowed.astype(np.float64)
            return allowed / allowed.sum(axis=1, keepdims=True)
        return np.asarray(self.policies[name], dtype=np.float64)

    @property
    def policy_names(self) -> tuple[str, ...]:
        return ("random", *(k for k in self.policies if k != "random"))

    @property
    def n_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def n_actions(self) -> int:
        return self.next_state.shape[1]

    @property
    def n_outcomes(self) -> int:
        return self.next_state.shape[2]

    def state_name(self, s: int) -> str:
        """How a learner names state ``s``: its label, (row, col) on a grid, or its index."""
        if self.state_labels is not None:
            return str(self.state_labels[s])
        if self.shape is not None:
            return f"({s // self.shape[1]}, {s % self.shape[1]})"
        return str(s)

    def state_label(self, s: int) -> object:
        """State ``s`` as JSON: its label, [row, col] on a grid, or its index."""
        if self.state_labels is not None:
            return self.state_labels[s]
        if self.shape is not None:
            return [s // self.shape[1], s % self.shape[1]]
        return s

    def transition_matrix(self, pi: np.ndarray, gamma: float) -> tuple[np.ndarray, np.ndarray]:
        """Dense ``(gamma P_pi, r_pi)`` of policy ``pi`` with terminated transitions zeroed.

        ``v_pi`` solves ``(I - gamma P_pi) v = r_pi``; intended for tests and small MDPs.
        """
        n = self.n_states
        weight = pi[:, :, None] * self.prob * gamma * (~self.terminated)
        gp = np.zeros((n, n))
        rows = np.broadcast_to(np.arange(n)[:, None, None], self.next_state.shape)
        np.add.at(gp, (rows.ravel(), self.next_state.ravel()), weight.ravel())
        r_pi = (pi * self.expected_reward).sum(axis=1)
        return gp, r_pi

    def describe(self) -> dict:
        """What a client needs to draw this MDP: its view and its states and actions.

        ``view`` names the view kind that draws it (rl_core.core.view): ``grid`` (a heatmap
        over ``shape`` with policy arrows and the declared cell ``kinds``, ``cell_marks`` the
        letter on each cell), ``line`` (values over a one-dimensional state such as a
        capital), ``panels``, ...; ``view_options`` is what that kind reads besides, and
        ``layout`` how a page lays it out. ``states`` and ``actions`` label V's and pi's rows
        and columns.
        """
        masked = not bool(self.allowed.all())
        out = {
            "view": self.view,
            "view_options": dict(self.view_options),
            "layout": layout(self.view, self.shape, bool(self.view_options.get("wide"))),
            "states": [self.state_label(s) for s in range(self.n_states)],
            "actions": list(self.action_labels),
            "allowed": self.allowed.astype(int).tolist() if masked else None,
            "absorbing": [int(s) for s in np.flatnonzero(self.absorbing)],
            "name": self.name,
            "n_states": self.n_states,
            "n_actions": self.n_actions,
            "shape": list(self.shape) if self.shape else None,
            "action_labels": list(self.action_labels),
            "cell_kinds": list(self.cell_kinds) if self.cell_kinds else None,
            "state_labels": list(self.state_labels) if self.state_labels else None,
            "cell_letters": list(self.cell_letters) if self.cell_letters else None,
            "column_labels": list(self.column_labels) if self.column_labels else None,
            "terminal": [int(s) for s in np.flatnonzero(self.terminal)],
            "start": [int(s) for s in np.flatnonzero(self.start)],
        }
        if self.cell_kinds:
            out.update(describe_cells(self.declared_kinds, self.cell_kinds, self.cell_letters))
        return out


Transition = tuple[float, int, float, bool]


def from_model(
    model: Mapping[int, Mapping[int, Sequence[Transition]]],
    *,
    start: np.ndarray | Sequence[float],
    action_labels: Sequence[str],
    **kwargs,
) -> TabularMDP:
    """Build a :class:`TabularMDP` from ``P[s][a] = [(p, s', r, terminated), ...]``.

    Outcomes are kept in their order, duplicates included, so ``to_model`` gives ``P`` back.
    """
    n_states = len(model)
    n_actions = len(action_labels)
    if n_states == 0:
        raise ValueError("the model has no states")
    for s in range(n_states):
        if s not in model:
            raise ValueError(f"the model has no entry for state {s}")
        if len(model[s]) != n_actions:
            raise ValueError(f"state {s} has {len(model[s])} actions, expected {n_actions}")
        for a in range(n_actions):
            if len(model[s][a]) == 0:
                raise ValueError(f"(s={s}, a={a}) has no outcomes")
    k = max(len(model[s][a]) for s in range(n_states) for a in range(n_actions))
    ns = np.empty((n_states, n_actions, k), dtype=np.int64)
    ns[:] = np.arange(n_states)[:, None, None]  # padding: a zero-probability self-loop
    p = np.zeros((n_states, n_actions, k))
    r = np.zeros((n_states, n_actions, k))
    t = np.zeros((n_states, n_actions, k), dtype=bool)
    for s in range(n_states):
        for a in range(n_actions):
            for j, (prob, s_next, reward, term) in enumerate(model[s][a]):
                p[s, a, j], ns[s, a, j], r[s, a, j], t[s, a, j] = prob, s_next, reward, term
    return TabularMDP(ns, p, r, t, np.asarray(start, dtype=np.float64), tuple(action_labels),
                      **kwargs)


def to_model(mdp: TabularMDP) -> dict[int, dict[int, list[Transition]]]:
    """The Gymnasium-style ``P`` of ``mdp``, without the zero-probability padding."""
    model: dict[int, dict[int, list[Transition]]] = {}
    for s in range(mdp.n_states):
        model[s] = {}
        for a in range(mdp.n_actions):
            model[s][a] = [
                (float(mdp.prob[s, a, j]), int(mdp.next_state[s, a, j]),
                 float(mdp.reward[s, a, j]), bool(mdp.terminated[s, a, j]))
                for j in range(mdp.n_outcomes)
                if mdp.prob[s, a, j] > 0
            ]
    return model


def from_gymnasium(env, *, name: str | None = None, **kwargs) -> TabularMDP:
    """Convert a Gymnasium environment that exposes its model as ``env.unwrapped.P``."""
    raw = env.unwrapped
    if not hasattr(raw, "P"):
        raise ValueError(f"{type(raw).__name__} has no model P[s][a]")
    n_actions = int(raw.action_space.n)
    labels = kwargs.pop("action_labels", None) or getattr(raw, "action_labels", None)
    if labels is None:
        labels = tuple(str(a) for a in range(n_actions))
    start = getattr(raw, "initial_state_distrib", None)
    if start is None:
        raise ValueError(f"{type(raw).__name__} has no initial_state_distrib")
    return from_model(raw.P, start=np.asarray(start, dtype=np.float64), action_labels=labels,
                      name=name or (raw.spec.id if raw.spec else type(raw).__name__), **kwargs)


class Sampler:
    """Draws ``(s', r, terminated)`` from a :class:`TabularMDP` with a ``numpy`` Generator.

    The model is unpacked into flat Python tuples (a row when it is first stepped from) and
    uniforms are drawn in blocks, so a step costs one bisection and no dict look-up or
    small-array numpy call. ``uniform`` and ``step`` are plain callables (bound once), because
    in a tabular learner the call overhead is most of the cost of a step.
    """

    BLOCK = 4096

    def __init__(self, mdp: TabularMDP, rng: np.random.Generator):
        self.mdp = mdp
        self.rng = rng
        n_actions = mdp.n_actions
        n_rows = mdp.n_states * n_actions
        # Rows are unpacked when first stepped from: a model with hundreds of outcomes per
        # row (car rental's 441) would take seconds to unpack whole, and a run visits few.
        cums: list[tuple[float, ...] | None] = [None] * n_rows
        outcomes: list[tuple[tuple[int, float, bool], ...] | None] = [None] * n_rows
        # A row with one outcome needs no draw: those are unpacked at once.
        k = mdp.prob.argmax(axis=2)[:, :, None]
        one = (np.count_nonzero(mdp.prob > 0, axis=2) == 1).ravel().tolist()
        single: list[tuple[int, float, bool] | None] = [
            (s_next, r, t) if ok else None for ok, s_next, r, t in zip(
                one, np.take_along_axis(mdp.next_state, k, 2).ravel().tolist(),
                np.take_along_axis(mdp.reward, k, 2).ravel().tolist(),
                np.take_along_axis(mdp.terminated, k, 2).ravel().tolist(), strict=True)]

        def unpack(row: int) -> tuple[tuple[int, float, bool], ...]:
            s, a = divmod(row, n_actions)
            keep = np.flatnonzero(mdp.prob[s, a] > 0)
            out = tuple((int(mdp.next_state[s, a, j]), float(mdp.reward[s, a, j]),
                         bool(mdp.terminated[s, a, j])) for j in keep)
            # Round-off can leave the last cumulative probability just under 1.
            cums[row] = tuple(np.cumsum(mdp.prob[s, a, keep])[:-1].tolist())
            outcomes[row] = out
            return out
        start = np.flatnonzero(mdp.start > 0)
        start_cum = tuple(float(c) for c in np.cumsum(mdp.start[start])[:-1])
        start_states = tuple(int(s) for s in start)

        def blocks():
            while True:
                yield from rng.random(self.BLOCK).tolist()

        uniform = blocks().__next__
        self.uniform = uniform  # one U[0, 1) draw from the run's generator
        noise_sd = None if mdp.reward_sd is None else mdp.reward_sd.reshape(-1).tolist()

        def step(s: int, a: int) -> tuple[int, float, bool]:
            """One transition from (s, a): (next state, reward, terminated)."""
            row = s * n_actions + a
            one = single[row]
            if one is not None:
                return one
            out = outcomes[row]
            if out is None:
                out = unpack(row)
            return out[bisect.bisect_right(cums[row], uniform())]

        def reset() -> int:
            """A start state drawn from the start distribution."""
            if len(start_states) == 1:
                return start_states[0]
            return start_states[bisect.bisect_right(start_cum, uniform())]

        if noise_sd is not None and any(noise_sd):
            def normals():
                while True:
                    yield from rng.standard_normal(self.BLOCK).tolist()

            normal, exact = normals().__next__, step

            def step(s: int, a: int) -> tuple[int, float, bool]:  # noqa: F811
                """One transition, its reward with Gaussian noise of the pair's sd."""
                s_next, r, terminated = exact(s, a)
                sd = noise_sd[s * n_actions + a]
                return (s_next, r + sd * normal(), terminated) if sd else (s_next, r,
                                                                           terminated)

        self.step, self.reset = step, reset

    def integers(self, n: int) -> int:
        """A uniform integer in [0, n)."""
        return min(int(self.uniform() * n), n - 1)

    def blocks(self, pi: np.ndarray, limit: int) -> Iterator[Block]:
        """Episodes following the fixed policy ``pi``, without end, in blocks simulated side
        by side.

        A prediction method's episodes do not depend on what it learns, so many can be
        simulated at once: one numpy operation per time step moves every unfinished episode
        of a block, where stepping them one by one costs a Python call per step. Blocks grow
        from 1 episode to 4096 (while a block stays under about 200,000 steps), so a run
        watched from its first episode starts at once. Episodes are cut at ``limit`` steps.
        The draws come from the run's generator: a seed gives the same episodes whatever is
        watched of them.
        """
        mdp, rng = self.mdp, self.rng
        cum_pi = _cumulative(np.asarray(pi, dtype=np.float64))
        cum_p = _cumulative(mdp.prob)
        cum_start = _cumulative(mdp.start)
        sd = mdp.reward_sd if mdp.reward_sd is not None and np.any(mdp.reward_sd) else None
        size = 1
        while True:
            block = self._block(size, limit, cum_pi, cum_p, cum_start, sd, rng)
            yield block
            if size < 4096 and block.steps * 2 <= 200_000:
                size *= 2

    def episodes(self, pi: np.ndarray, limit: int) -> Iterator[Episode]:
        """The episodes of ``blocks`` one by one: (its steps [(S_t, A_t, R_{t+1}), ...], the
        state it ended in, whether it terminated; else it was cut at ``limit`` steps)."""
        for block in self.blocks(pi, limit):
            yield from block.episodes()

    def _block(self, n: int, limit: int, cum_pi: np.ndarray, cum_p: np.ndarray,
               cum_start: np.ndarray, sd: np.ndarray | None, rng: np.random.Generator
               ) -> Block:
        """``n`` episodes simulated side by side (see blocks)."""
        mdp = self.mdp
        alive = np.arange(n)
        s = np.searchsorted(cum_start, rng.random(n), side="right")
        end = np.zeros(n, dtype=np.int64)
        done = np.zeros(n, dtype=bool)
        columns: list[tuple[np.ndarray, ...]] = []
        for _ in range(limit):
            if not alive.size:
                break
            u = rng.random((2, alive.size))
            a = (cum_pi[s] <= u[0, :, None]).sum(axis=1)  # A_t ~ pi(.|S_t)
            j = (cum_p[s, a] <= u[1, :, None]).sum(axis=1)  # the outcome ~ p(.|S_t, A_t)
            r = mdp.reward[s, a, j]
            if sd is not None:
                r = r + sd[s, a] * rng.standard_normal(alive.size)
            columns.append((alive, s, a, r))
            s_next, over = mdp.next_state[s, a, j], mdp.terminated[s, a, j]
            end[alive[over]], done[alive[over]] = s_next[over], True
            alive, s = alive[~over], s_next[~over]
        end[alive] = s  # cut at the limit
        return Block(n, columns, end, done)


class Block:
    """Episodes simulated side by side: ``columns[t]`` = (the episodes still running at
    time t, their S_t, A_t, R_{t+1}) as arrays; ``end`` the state each ended in, ``done``
    whether it terminated (else it was cut)."""

    def __init__(self, n: int, columns: list[tuple[np.ndarray, ...]], end: np.ndarray,
                 done: np.ndarray):
        self.n, self.columns, self.end, self.done = n, columns, end, done
        self.lengths = np.zeros(n, dtype=np.int64)
        for alive, *_ in columns:
            self.lengths[alive] += 1
        self.steps = int(self.lengths.sum())

    @classmethod
    def of(cls, episodes: Sequence[Episode]) -> Block:
        """The block of episodes given one by one (as ``episodes()`` gives them back)."""
        longest = max((len(steps) for steps, _, _ in episodes), default=0)
        columns = []
        for t in range(longest):
            alive = [i for i, (steps, _, _) in enumerate(episodes) if len(steps) > t]
            s, a, r = zip(*(episodes[i][0][t] for i in alive), strict=True)
            columns.append((np.array(alive), np.array(s), np.array(a),
                            np.array(r, dtype=np.float64)))
        end = np.array([e for _, e, _ in episodes], dtype=np.int64)
        return cls(len(episodes), columns, end, np.array([d for *_, d in episodes], dtype=bool))

    def flat(self) -> tuple[np.ndarray, ...]:
        """(episode, t, S_t, A_t, R_{t+1}) of every step, in time order (all episodes' first
        steps, then their second steps, ...)."""
        if not self.columns:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty, empty, empty, np.zeros(0)
        times = [np.full(len(c[0]), t) for t, c in enumerate(self.columns)]
        who, s, a, r = (np.concatenate(c) for c in zip(*self.columns, strict=True))
        return who, np.concatenate(times), s, a, r

    def episodes(self) -> list[Episode]:
        """Each episode as (its steps [(S_t, A_t, R_{t+1}), ...], end, done)."""
        who, _, ss, aa, rr = self.flat()
        order = np.argsort(who, kind="stable")  # each episode's steps together, in time order
        flat = list(zip(ss[order].tolist(), aa[order].tolist(), rr[order].tolist(),
                        strict=True))
        bounds = np.concatenate(([0], np.cumsum(self.lengths))).tolist()
        return [(flat[bounds[i]:bounds[i + 1]], e, d) for i, (e, d) in
                enumerate(zip(self.end.tolist(), self.done.tolist(), strict=True))]


Episode = tuple[list[tuple[int, int, float]], int, bool]


def _cumulative(p: np.ndarray) -> np.ndarray:
    """Cumulative probabilities along the last axis, +inf from each row's last positive entry
    on: counting the entries <= u ~ U[0, 1) then draws an index with its probability, never
    one of probability 0 (not even when round-off leaves the sum just under 1)."""
    cum = np.cumsum(p, axis=-1)
    k = p.shape[-1]
    last = k - 1 - np.argmax(p[..., ::-1] > 0, axis=-1)
    cum[np.arange(k) >= last[..., None]] = np.inf
    return cum
