"""GridWorld: a Gymnasium environment described by a text map, with the book's presets, and its
entry in the registry (the book's grids and custom maps)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from rl_core.core.mdp import TabularMDP, from_model
from rl_core.core.protocol import (
    Environment,
    Limits,
    Param,
    ParamError,
    Values,
    WorldProblems,
    register,
)
from rl_core.core.rollout import can_end
from rl_core.core.view import (
    CLIFF,
    EMPTY,
    GOAL,
    HOLE,
    PENALTY,
    START,
    TERMINAL,
    WALL,
    CellKind,
    Editing,
)
from rl_core.envs._gym import TabularEnv

MAX_CELLS = Limits.max_cells  # the default limit (RLC_MAX_CELLS in the app)

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
ACTION_LABELS = ("up", "right", "down", "left")  # the order of Gymnasium's CliffWalking
MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))

LEGEND = {
    "S": "start",
    ".": "empty",
    "#": "wall",
    "G": "goal",
    "H": "hole",
    "C": "cliff",
    "X": "penalty",
}
TELEPORT_SOURCES = "ABDEF"  # a source letter's destination is the same letter in lower case
# What a page draws of each kind of cell, in the legend's order (rl_core.core.view).
KINDS = (START, GOAL, HOLE, CLIFF, PENALTY, WALL,
         CellKind("teleport", "A", "{map}", "mark", "circle-dot",
                  "every action from here jumps to {teleport_target}"),
         CellKind("teleport_target", "a", "{MAP}\u2032", "mark", "circle-open-dot"), EMPTY)
# What the lab's world editor paints and the parameters it writes (rl_core.core.view.Editing);
# WORLD are the parameters that, beside the map, make a world (a preset's own rewards).
WORLD = ("step_reward", "bump_reward", "goal_reward", "hole_reward", "cliff_reward",
         "penalty_reward", "wind")
EDITING = Editing("map", (EMPTY, WALL, START, GOAL, HOLE, CLIFF, PENALTY, KINDS[6], KINDS[7]),
                  replaces=("preset",), pairs=(("teleport", "teleport_target", TELEPORT_SOURCES),),
                  columns="wind", column_title="wind: cells up", cells="rewards",
                  cells_title="the cell's own reward (replaces its kind's when entered)",
                  numbers=(("slip", 0.0, 1.0, 0.01), ("step_reward", -2.0, 2.0, 0.01)))

CELL_PIXELS = 16  # side of a cell in an rgb_array render
COLOURS = {  # RGB per cell kind in an rgb_array render, then the agent's mark and grid lines
    "empty": (240, 240, 240),
    "start": (160, 200, 240),
    "wall": (60, 60, 60),
    "goal": (60, 170, 80),
    "hole": (30, 50, 130),
    "cliff": (130, 80, 40),
    "penalty": (230, 120, 110),
    "teleport": (240, 180, 40),
    "teleport_target": (250, 230, 160),
    "agent": (200, 0, 200),
    "grid": (190, 190, 190),
}


@dataclass(frozen=True)
class Preset:
    rows: tuple[str, ...]
    options: Mapping[str, object]
    description: str
    shown: Mapping[str, str] = field(default_factory=dict)  # a kind drawn as another kind
    numbers: tuple[str, ...] = ()  # the book's number of each cell ("" for none), drawn in it


PRESETS: dict[str, Preset] = {
    "sb-4x4": Preset(
        ("G...", "....", "....", "...G"),
        {"step_reward": -1.0, "uniform_start": True},
        "Example 4.1: terminal corners, reward -1 on every step (gamma = 1).",
        {"goal": "terminal"},  # the book's shaded corners end an episode; they are no goal
        ("",) + tuple(str(k) for k in range(1, 15)) + ("",),  # Figure 4.1's states 1 .. 14
    ),
    "sb-5x5": Preset(
        (".A.B.", ".....", "...b.", ".....", ".a..."),
        {"step_reward": 0.0, "bump_reward": -1.0, "uniform_start": True,
         "teleport_rewards": {"A": 10.0, "B": 5.0}},
        "Example 3.5: from A every action gives +10 and lands on A', from B +5 and B'; "
        "-1 for trying to leave the grid; a continuing task (gamma = 0.9).",
    ),
    "cliff": Preset(
        ("............", "............", "............", "SCCCCCCCCCCG"),
        {"step_reward": -1.0, "cliff_reward": -100.0},
        "Example 6.6: -1 per step; stepping into the cliff gives -100 and sends the agent back "
        "to the start.",
    ),
    "windy": Preset(
        ("..........", "..........", "..........", "S......G..", "..........",
         "..........", ".........."),
        {"step_reward": -1.0, "wind": (0, 0, 0, 1, 1, 1, 2, 2, 1, 0)},
        "Example 6.5: -1 per step; the wind pushes the agent up by 0 0 0 1 1 1 2 2 1 0 cells.",
    ),
    "maze": Preset(
        ("S...#.....", ".##.#.###.", ".#..#...#.", ".#.###X.#.", ".#.....#..",
         ".####.##.#", "....#.X..#", "##.##.##..", "X..#...#.#", "..#..#...G"),
        {"step_reward": -0.04, "goal_reward": 1.0, "penalty_reward": -1.0},
        "A 10x10 maze: walls, one goal (+1), a few penalty cells (-1), -0.04 per step.",
    ),
}


MAX_LISTED = 50  # a world's problems listed at most; one more says how many were left out
REWARD_LIMIT = 1000.0  # |reward| allowed for a kind's or a cell's reward


def at(i: int, j: int) -> str:
    """A cell as a message names it."""
    return f"(row {i}, column {j})"


class Findings:
    """The problems found in a world so far, each naming its parameter and, where there is
    one, its cell; :meth:`raise_any` raises them all at once (``WorldProblems``)."""

    def __init__(self) -> None:
        self.errors: list[ParamError] = []
        self.left_out = 0

    def add(self, param: str, message: str, cell: tuple[int, int] | None = None,
            value: object = None) -> None:
        if len(self.errors) < MAX_LISTED:
            self.errors.append(ParamError(param, message, value, cell))
        else:
            self.left_out += 1

    def __len__(self) -> int:
        return len(self.errors) + self.left_out

    def raise_any(self) -> None:
        if not self.errors:
            return
        errors = list(self.errors)
        if self.left_out:
            errors.append(ParamError(errors[-1].param, f"and {self.left_out} more problems "
                                     "like these"))
        raise WorldProblems(errors)


def read_map(rows: Sequence[str] | str, letters: Iterable[str], *,
             max_cells: int = MAX_CELLS, found: Findings | None = None
             ) -> tuple[str, ...] | None:
    """A text map's rows (a list of rows, or rows joined by '/'), checked: rectangular, within
    ``max_cells`` (the setting RLC_MAX_CELLS in the app), every letter in ``letters``. Its
    problems go to ``found`` (None: raised at once, WorldProblems); with problems the rows
    are None."""
    own = found is None
    found = Findings() if found is None else found
    before = len(found)
    if isinstance(rows, str):
        rows = rows.split("/")
    rows = tuple(r.strip() for r in rows)
    if not rows or not rows[0]:
        found.add("map", "the map is empty")
    elif len(rows) * len(rows[0]) > max_cells:
        found.add("map", f"the map has {len(rows)}x{len(rows[0])} = "
                  f"{len(rows) * len(rows[0])} cells, over the limit of {max_cells} "
                  "(RLC_MAX_CELLS)")
    else:
        width, allowed = len(rows[0]), set(letters)
        legend = ", ".join(sorted(allowed))
        for i, row in enumerate(rows):
            if len(row) != width:
                found.add("map", f"row {i} has {len(row)} cells, row 0 has {width} (ragged map)")
                continue
            for j, ch in enumerate(row):
                if ch not in allowed:
                    found.add("map", f"unknown letter {ch!r} at {at(i, j)}; the legend is "
                              f"{legend}", (i, j), ch)
    if own:
        found.raise_any()
    return rows if len(found) == before else None


def parse_map(rows: Sequence[str] | str, *, max_cells: int = MAX_CELLS,
              found: Findings | None = None) -> tuple[str, ...] | None:
    """Validate a GridWorld text map and return its rows (problems as in :func:`read_map`;
    a teleport needs exactly one destination, a destination its teleport)."""
    own = found is None
    found = Findings() if found is None else found
    before = len(found)
    rows = read_map(rows, set(LEGEND) | set(TELEPORT_SOURCES) | set(TELEPORT_SOURCES.lower()),
                    max_cells=max_cells, found=found)
    if rows is not None:
        cells = [(ch, i, j) for i, row in enumerate(rows) for j, ch in enumerate(row)]
        for src in TELEPORT_SOURCES:
            sources = [(i, j) for ch, i, j in cells if ch == src]
            targets = [(i, j) for ch, i, j in cells if ch == src.lower()]
            if sources and len(targets) != 1:
                for cell in (sources if not targets else targets[1:]):
                    found.add("map", f"teleport {src!r} needs exactly one destination "
                              f"{src.lower()!r}, found {len(targets)}: see {at(*cell)}", cell)
            if targets and not sources:
                for cell in targets:
                    found.add("map", f"the teleport destination {src.lower()!r} at "
                              f"{at(*cell)} has no teleport {src!r} to jump from", cell)
    if own:
        found.raise_any()
    return rows if len(found) == before else None


def read_wind(wind: Sequence[int] | str | None, nrow: int, ncol: int, found: Findings
              ) -> tuple[int, ...] | None:
    """Wind per column (a sequence, or text of whole numbers joined by ','), checked: one
    per column, each at most the number of rows either way; None with problems."""
    if wind is None:
        return (0,) * ncol
    before = len(found)
    parts = wind.split(",") if isinstance(wind, str) else list(wind)
    pushes = []
    for j, part in enumerate(parts):
        text = part.strip() if isinstance(part, str) else part
        try:
            w = int(text)
            if w != float(text):
                raise ValueError
        except (TypeError, ValueError):
            found.add("wind", f"wind in column {j} is {text!r}, not a whole number", None, part)
            continue
        if abs(w) > nrow:
            found.add("wind", f"wind in column {j} is {w}; it can push at most {nrow} "
                      "(the number of rows) either way", None, part)
        pushes.append(w)
    if len(parts) != ncol:
        found.add("wind", f"wind has {len(parts)} columns, the map has {ncol}", None,
                  wind if isinstance(wind, str) else ",".join(map(str, wind)))
    return tuple(pushes) if len(found) == before else None


def read_rewards(rewards: Mapping[tuple[int, int], float] | str | None,
                 rows: tuple[str, ...], found: Findings) -> dict[tuple[int, int], float]:
    """Cells' own rewards: a mapping (row, col) -> reward, or text ``row,col:value`` joined
    by ';'; each cell on the map, not a wall, given once, the reward within REWARD_LIMIT."""
    if rewards is None:
        return {}
    if isinstance(rewards, str):
        items = []
        for part in (p.strip() for p in rewards.split(";")):
            if not part:
                continue
            where, colon, value = part.partition(":")
            coords = where.split(",")
            try:
                if not colon or len(coords) != 2:
                    raise ValueError
                items.append(((int(coords[0]), int(coords[1])), float(value), part))
            except ValueError:
                found.add("rewards", f"rewards: {part!r} is not row,col:value (e.g. 1,4:10)",
                          None, part)
    else:
        items = [((int(i), int(j)), float(v), f"{i},{j}:{v}") for (i, j), v in rewards.items()]
    out: dict[tuple[int, int], float] = {}
    nrow, ncol = len(rows), len(rows[0])
    for (i, j), value, text in items:
        if not (0 <= i < nrow and 0 <= j < ncol):
            found.add("rewards", f"rewards: {at(i, j)} is outside the {nrow}x{ncol} map", None,
                      text)
        elif not (np.isfinite(value) and abs(value) <= REWARD_LIMIT):
            found.add("rewards", f"rewards: the reward at {at(i, j)} must be a number between "
                      f"-{REWARD_LIMIT:g} and {REWARD_LIMIT:g}; got {value}", (i, j), text)
        elif (i, j) in out:
            found.add("rewards", f"rewards: {at(i, j)} is given twice", (i, j), text)
        elif rows[i][j] == "#":
            found.add("rewards", f"rewards: {at(i, j)} is a wall, never entered, so its "
                      f"reward {value:g} could never be given", (i, j), text)
        else:
            out[(i, j)] = value
    return out


DEFAULT_PRESET = "sb-4x4"


class GridWorldEnv(TabularEnv):
    """A grid world described by a text map.

    ## Description
    The agent moves on a grid of cells. The map is a list of equally long strings (or one
    string with rows joined by ``/``). Legend:

    - ``S`` start (episodes start here; several ``S`` split the start evenly)
    - ``.`` empty cell
    - ``#`` wall: cannot be entered
    - ``G`` terminal goal: entering it gives ``goal_reward`` and ends the episode
    - ``H`` terminal hole: entering it gives ``hole_reward`` and ends the episode
    - ``C`` cliff: entering it gives ``cliff_reward`` (instead of the step reward) and sends the
      agent back to the start; the episode goes on (S&B Example 6.6)
    - ``X`` penalty cell: entering it gives ``penalty_reward``; the episode goes on
    - ``A``, ``B``, ``D``, ``E``, ``F`` teleports: every action taken *in* the cell gives
      ``teleport_rewards[letter]`` and moves the agent to the cell marked with the same letter
      in lower case (S&B Example 3.5)

    The model is built once in ``__init__`` as ``P[s][a] = [(p, s', r, terminated), ...]``
    (Gymnasium's toy_text convention); ``to_mdp()`` gives it as a :class:`TabularMDP`.

    ## Action Space
    ``Discrete(4)``: 0 up, 1 right, 2 down, 3 left (the order of Gymnasium's CliffWalking;
    ``action_labels`` names them).

    With ``slip`` the move goes in the intended direction with probability ``1 - slip`` and in
    each perpendicular direction with probability ``slip / 2``.

    ## Observation Space
    ``Discrete(rows * cols)``: the cell index ``row * cols + col``, row-major. Walls are states
    too (never entered), so values and policies map onto the grid one to one.

    ## Starting State
    The ``S`` cells, evenly; with ``uniform_start`` every cell that is not a wall, goal, hole or
    cliff.

    ## Rewards
    ``step_reward`` on every move, plus ``bump_reward`` when a move would leave the grid or enter
    a wall (the agent stays), plus the reward of the cell entered (``goal_reward``,
    ``hole_reward``, ``penalty_reward``). A cliff's reward replaces the step reward, as in the
    book. A teleport's reward replaces both. A cell's own reward (``rewards``) replaces its
    kind's when the cell is entered (a cliff cell's replaces ``cliff_reward``). A bump that
    keeps the agent in a cell pays that cell's reward again, as a move into it would.

    ## Episode End
    Terminated on entering a goal or a hole. There is no time limit in the environment itself;
    wrap it or use the algorithms' step limit (a time-limit cut is truncation, not termination).
    Stepping on after the end keeps the agent where it is: reward 0, terminated again.

    ## Information
    ``step()`` and ``reset()`` return ``{"prob": p}``: the model probability of the transition
    taken (1.0 on reset), as Gymnasium's toy_text environments do.

    ## Arguments
    - ``preset``: one of ``PRESETS`` (``sb-4x4`` when neither it nor a map is given); or
    - ``map``: rows of the legend's letters, a list or one string joined by ``/``.
    - ``slip``: probability of moving perpendicular to the intended direction (split evenly).
    - ``wind``: the upward push of each column, applied from the column the agent leaves
      (negative pushes down): a sequence of whole numbers or text joined by ``,``
      (``"0,0,0,1,1,1,2,2,1,0"``), one per column, each at most the number of rows either way.
    - ``step_reward``, ``bump_reward``, ``goal_reward``, ``hole_reward``, ``cliff_reward``,
      ``penalty_reward``, ``teleport_rewards`` (letter -> reward), ``uniform_start``: a
      preset's options, each overridable (None: the preset's own, else -1, 0, 0, -1, -100,
      -1, none, False).
    - ``rewards``: cells' own rewards, ``{(row, col): reward}`` or text ``row,col:value``
      joined by ``;`` (``"1,4:10;3,4:1"``); not on a wall (never entered).
    - ``require_end``: refuse a world in which a start cannot reach a goal or a hole (the
      registry's build asks for it; an env made directly may be a continuing task).
    - ``max_cells``: the largest map accepted.
    - ``render_mode``: ``None``, ``"ansi"`` (the map with the agent as ``@``) or
      ``"rgb_array"`` (``CELL_PIXELS`` pixels a cell, coloured by kind from ``COLOURS``, the
      agent a square).

    Every problem with the map, ``wind`` and ``rewards`` is raised at once, as one
    :class:`~rl_core.core.protocol.WorldProblems` (a ``ValueError``) that lists each with its
    parameter and, where there is one, its cell.

    ```python
    import gymnasium as gym
    import rl_core  # registers the id
    env = gym.make("rl_core/GridWorld-v0", preset="maze", slip=0.2, render_mode="rgb_array")
    ```

    ## References
    Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018): Examples 3.5
    (``sb-5x5``), 4.1 (``sb-4x4``), 6.5 (``windy``), 6.6 (``cliff``). Gymnasium's toy_text
    FrozenLake and CliffWalking for the model convention.

    ## Version History
    - v0 (playground): ``wind`` as text, the kinds' rewards and cells' own ``rewards`` through
      the registry; every problem of a world at once.
    - v0: text maps and the book's presets, slip and wind; ``ansi`` and ``rgb_array``
      rendering, ``info["prob"]``; steps sampled from the env's ``np_random``, so the env
      pickles and copies with its generator's state; ``gymnasium.make(id)`` alone makes the
      ``sb-4x4`` preset.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}
    gym_id = "rl_core/GridWorld-v0"
    environment = "gridworld"
    action_labels = ACTION_LABELS

    def __init__(
        self,
        preset: str | None = None,
        map: Sequence[str] | str | None = None,  # noqa: A002 - the env's documented argument
        *,
        slip: float = 0.0,
        wind: Sequence[int] | str | None = None,
        step_reward: float | None = None,
        bump_reward: float | None = None,
        goal_reward: float | None = None,
        hole_reward: float | None = None,
        cliff_reward: float | None = None,
        penalty_reward: float | None = None,
        rewards: Mapping[tuple[int, int], float] | str | None = None,
        teleport_rewards: Mapping[str, float] | None = None,
        uniform_start: bool | None = None,
        require_end: bool = False,
        max_cells: int = MAX_CELLS,
        render_mode: str | None = None,
    ):
        if preset is not None and map is not None:
            raise ValueError("give one of preset or map, not both")
        if map is None:
            preset = preset or DEFAULT_PRESET
        if not 0.0 <= slip <= 1.0:
            raise ParamError("slip", f"slip must be in [0, 1], got {slip}", slip)
        found = Findings()
        opts: dict = {}
        if preset is not None:
            if preset not in PRESETS:
                raise ParamError("preset", f"unknown preset {preset!r}; choose from "
                                 f"{', '.join(PRESETS)}", preset)
            rows = PRESETS[preset].rows
            opts.update(PRESETS[preset].options)
        else:
            rows = parse_map(map, max_cells=max_cells, found=found)
            if rows is None:
                found.raise_any()  # the rest cannot be checked against a broken map
        given = dict(wind=wind, step_reward=step_reward, bump_reward=bump_reward,
                     goal_reward=goal_reward, hole_reward=hole_reward, cliff_reward=cliff_reward,
                     penalty_reward=penalty_reward, teleport_rewards=teleport_rewards,
                     uniform_start=uniform_start)
        opts.update({k: v for k, v in given.items() if v is not None})
        self.rows = rows
        self.preset = preset
        self.nrow, self.ncol = len(rows), len(rows[0])
        self.slip = float(slip)
        self.wind = read_wind(opts.get("wind"), self.nrow, self.ncol, found)
        self.cell_rewards = read_rewards(rewards, rows, found)
        self.step_reward = float(opts.get("step_reward", -1.0))
        self.bump_reward = float(opts.get("bump_reward", 0.0))
        self.goal_reward = float(opts.get("goal_reward", 0.0))
        self.hole_reward = float(opts.get("hole_reward", -1.0))
        self.cliff_reward = float(opts.get("cliff_reward", -100.0))
        self.penalty_reward = float(opts.get("penalty_reward", -1.0))
        self.teleport_rewards = {k: float(v) for k, v in
                                 dict(opts.get("teleport_rewards", {})).items()}
        self.uniform_start = bool(opts.get("uniform_start", False))

        self.cell_kinds = tuple(self._kind(ch) for row in rows for ch in row)
        n = self.nrow * self.ncol
        marked = [s for s, k in enumerate(self.cell_kinds) if k == "start"]
        starts = marked
        if self.uniform_start:
            starts = [s for s, k in enumerate(self.cell_kinds)
                      if k not in ("wall", "goal", "hole", "cliff")]
        if not starts:
            found.add("map", "the map has no start cell 'S'")
        self._cliff_return = marked[0] if marked else None
        if "cliff" in self.cell_kinds and self._cliff_return is None:
            found.add("map", "a map with cliff cells 'C' needs a start cell 'S' to return to")
        found.raise_any()
        self.initial_state_distrib = np.zeros(n)
        self.initial_state_distrib[starts] = 1.0 / len(starts)
        self.P = {s: {a: self._transitions(s, a) for a in range(4)} for s in range(n)}
        if require_end and not self.uniform_start:
            ending = can_end(self.to_mdp())
            for s in starts:
                if not ending[s]:
                    found.add("map", f"no episode can end from the start at "
                              f"{at(*divmod(s, self.ncol))}: no goal 'G' or hole 'H' can be "
                              "reached from it", divmod(s, self.ncol))
            found.raise_any()
        self._setup(render_mode)

    @staticmethod
    def _kind(ch: str) -> str:
        if ch in LEGEND:
            return LEGEND[ch]
        return "teleport" if ch in TELEPORT_SOURCES else "teleport_target"

    def _cell(self, s: int) -> str:
        return self.rows[s // self.ncol][s % self.ncol]

    def _move(self, s: int, direction: int) -> tuple[int, bool]:
        """Where a move in ``direction`` from ``s`` lands, and whether it bumped."""
        r, c = divmod(s, self.ncol)
        dr, dc = MOVES[direction]
        nr, nc = r + dr - self.wind[c], c + dc
        bumped = not (0 <= r + dr < self.nrow and 0 <= nc < self.ncol)
        nr, nc = min(max(nr, 0), self.nrow - 1), min(max(nc, 0), self.ncol - 1)
        if self.rows[nr][nc] == "#":
            return s, True
        return nr * self.ncol + nc, bumped

    def _transitions(self, s: int, a: int) -> list[tuple[float, int, float, bool]]:
        kind = self.cell_kinds[s]
        if kind in ("wall", "goal", "hole"):
            return [(1.0, s, 0.0, True)]  # absorbing: the episode has ended (or never starts)
        ch = self._cell(s)
        if kind == "teleport":
            dest = "".join(self.rows).index(ch.lower())
            return [(1.0, dest, self.teleport_rewards.get(ch, 0.0), False)]
        if self.slip > 0:
            branches = [(1.0 - self.slip, a), (self.slip / 2, (a + 1) % 4),
                        (self.slip / 2, (a - 1) % 4)]
            branches = [(p, d) for p, d in branches if p > 0]
        else:
            branches = [(1.0, a)]
        out = []
        for p, d in branches:
            s_next, bumped = self._move(s, d)
            nk = self.cell_kinds[s_next]
            own = self.cell_rewards.get(divmod(s_next, self.ncol))
            if nk == "cliff":
                out.append((p, self._cliff_return,
                            self.cliff_reward if own is None else own, False))
                continue
            r = self.step_reward + (self.bump_reward if bumped else 0.0)
            if own is not None:
                r += own  # the cell's own reward, instead of its kind's
            elif nk == "goal":
                r += self.goal_reward
            elif nk == "hole":
                r += self.hole_reward
            elif nk == "penalty":
                r += self.penalty_reward
            out.append((p, s_next, r, nk in ("goal", "hole")))
        return out

    # --- Gymnasium API (reset and step: TabularEnv's, over to_mdp()) ----------------------
    def _make_mdp(self) -> TabularMDP:
        preset = PRESETS.get(self.preset)
        shown = preset.shown if preset is not None and preset.rows == tuple(self.rows) else {}
        # a kind only drawn (Example 4.1's terminal corners), declared where it is drawn: no
        # map letter makes it, so a world editor does not offer it to paint
        declared = KINDS + tuple(k for k in (TERMINAL,) if k.name in shown.values())
        letter = {k.name: k.letter for k in declared}
        kinds = tuple(shown.get(k, k) for k in self.cell_kinds)
        return from_model(
            self.P, start=self.initial_state_distrib, action_labels=ACTION_LABELS,
            name=f"gridworld:{self.preset or 'custom'}", shape=(self.nrow, self.ncol),
            cell_kinds=kinds, declared_kinds=declared,
            cell_letters=tuple(letter[shown[k]] if k in shown else ch
                               for k, ch in zip(self.cell_kinds, "".join(self.rows), strict=True)),
            column_labels=tuple(str(w) for w in self.wind) if any(self.wind) else None,
            # the labels' meaning under them (as "wind 0" on the first, it ran into the next)
            view_options={**({"column_title": "wind: cells up"} if any(self.wind) else {}),
                          "editor": EDITING.describe(self.rows, self._world(), {
                              name: getattr(self, name) for name, *_ in EDITING.numbers}),
                          **({"cell_numbers": list(preset.numbers)}
                             if preset is not None and preset.numbers
                             and preset.rows == tuple(self.rows) else {})},
        )

    def _world(self) -> dict:
        """The values of WORLD that make this world beside its map and differ from a map's
        own (the wind as text)."""
        return {name: ",".join(map(str, self.wind)) if name == "wind" else getattr(self, name)
                for name in WORLD if _PLAIN is None or getattr(self, name) != getattr(_PLAIN, name)}

    def render(self) -> str | np.ndarray | None:
        """The grid as text (``ansi``, the agent as ``@``) or as an RGB image (``rgb_array``)."""
        if self.render_mode != "rgb_array":
            return super().render()
        return self._rgb_array(*divmod(self.s, self.ncol))

    def _rgb_array(self, r: int, c: int) -> np.ndarray:
        k = CELL_PIXELS
        palette = np.array(list(COLOURS.values()), dtype=np.uint8)
        index = {kind: i for i, kind in enumerate(COLOURS)}
        cells = np.array([index[kind] for kind in self.cell_kinds]).reshape(self.nrow, self.ncol)
        img = palette[cells].repeat(k, axis=0).repeat(k, axis=1)
        img[k - 1::k, :] = COLOURS["grid"]  # each cell's bottom and right edge
        img[:, k - 1::k] = COLOURS["grid"]
        m = k // 4
        img[r * k + m:(r + 1) * k - m, c * k + m:(c + 1) * k - m] = COLOURS["agent"]
        return img


_PLAIN = None  # a map's own values (the defaults a preset's options replace)
_PLAIN = GridWorldEnv(map="SG")


def make_gridworld(preset: str | None = None, map: Sequence[str] | str | None = None,  # noqa: A002
                   **options) -> TabularMDP:
    """The :class:`TabularMDP` of a GridWorld preset or map."""
    return GridWorldEnv(preset=preset, map=map, **options).to_mdp()

MAP_HELP = ("custom map, rows joined by '/' (overrides preset); legend S start, . empty, # wall, "
            "G goal, H hole, C cliff, X penalty, A/a and B/b teleports")
SLIP = Param("slip", "float", 0.0, "probability of moving perpendicular to the intended "
             "direction", lo=0.0, hi=1.0)


def _reward(name: str, what: str) -> Param:
    return Param(name, "float", None, f"{what} (empty: the preset's own)", lo=-REWARD_LIMIT,
                 hi=REWARD_LIMIT, nullable=True)


# The world's values besides preset and map, as GridWorldEnv takes them.
OPTIONS = (
    SLIP,
    _reward("step_reward", "reward per step"),
    Param("wind", "text", None, "upward push per column, whole numbers joined by ',' (one per "
          "column, e.g. 0,0,0,1,1,1,2,2,1,0; empty: the preset's own)", nullable=True,
          example="0,0,1,1,0 (one a column)"),
    _reward("goal_reward", "reward for entering a goal G, besides the step's"),
    _reward("hole_reward", "reward for entering a hole H, besides the step's"),
    _reward("cliff_reward", "reward for stepping into the cliff C, instead of the step's"),
    _reward("penalty_reward", "reward for entering a penalty cell X, besides the step's"),
    _reward("bump_reward", "reward for bumping into the edge or a wall, besides the step's"),
    Param("rewards", "text", None, "cells' own rewards, row,col:value joined by ';' (e.g. "
          "1,4:10;3,4:1), given on entering the cell instead of its kind's", nullable=True,
          example="row,col:value; ..."),
)


def build(v: Values, limits: Limits) -> TabularMDP:
    given = {p.name: v[p.name] for p in OPTIONS if v[p.name] is not None}
    world = {"map": v["map"]} if v["map"] else {"preset": v["preset"]}
    env = GridWorldEnv(**world, **given, require_end=True, max_cells=limits.max_cells)
    return env.to_mdp()


register(Environment(
    "gridworld", "GridWorld", "Our grid world with the book's presets", "mdp", (
        Param("preset", "choice", DEFAULT_PRESET, "a book example: sb-4x4 (Ex. 4.1), sb-5x5 "
              "(Ex. 3.5), cliff (Ex. 6.6), windy (Ex. 6.5), maze (walls, penalties)",
              choices=tuple(PRESETS), names=True),
        Param("map", "text", None, MAP_HELP, nullable=True, overrides=("preset",),
              example="rows joined by /"),
        *OPTIONS,
    ), build, book="S&B Examples 3.5, 4.1, 6.5, 6.6", order=10,
    default_algorithm="value_iteration"))
