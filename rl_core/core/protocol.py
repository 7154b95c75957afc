"""The one protocol every environment and algorithm follows, and the registry that holds them.

An :class:`Environment` or an :class:`Algorithm` is an object declared beside its code, in one
file under ``rl_core/envs/`` or ``rl_core/algorithms/``. It owns, declared once:

- its parameters (:class:`Param`: type, default, range, one line of help) and its cross-field
  rules (``check``), from which the app builds its validation, forms, OpenAPI and CLI;
- how it builds (an environment: a problem from parameter values) or runs (an algorithm: a
  generator of :class:`~rl_core.core.snapshot.Snapshot` from a problem, values and a seed);
- what it produces: an algorithm's curves (:class:`Curve`), counters and result; an
  environment's view (what a page draws, as data: ``problem.describe()``);
- the terms of its update for a learner (``explain``), computed here, never in the app.

Environments and algorithms meet through ``Environment.problem`` and ``Algorithm.problem``
(the kind of problem, such as a finite MDP or a set of bandit arms): an algorithm applies to
every environment whose problem it can run. Nothing outside ``rl_core`` tests a name.

Adding one is one file: the registry imports every module of ``rl_core.envs`` and
``rl_core.algorithms`` (:func:`load`), and each module calls :func:`register`.
"""

from __future__ import annotations

import importlib
import math
import numbers
import pkgutil
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, Protocol

import numpy as np

from rl_core.core.snapshot import Snapshot

Values = Mapping[str, Any]


class ParamError(ValueError):
    """A parameter value that is not allowed: ``param`` names it, the message says why."""

    def __init__(self, param: str, message: str, value: Any = None,
                 cell: tuple[int, int] | None = None):
        super().__init__(message)
        self.param, self.message, self.value = param, message, value
        self.cell = None if cell is None else (int(cell[0]), int(cell[1]))  # (row, col)

    def detail(self) -> list[dict]:
        """The error in the shape of a FastAPI validation error (loc names the parameter;
        ``cell`` the grid cell, when the error is about one)."""
        entry = {"type": "value_error", "loc": ["query", self.param], "msg": self.message,
                 "input": self.value}
        return [entry if self.cell is None else {**entry, "cell": list(self.cell)}]

    def problems(self) -> list[dict]:
        """The error as a world's problems: parameter, cell ([row, col] or None), message."""
        return [{"parameter": self.param, "cell": None if self.cell is None else
                 list(self.cell), "message": self.message}]


class WorldProblems(ParamError):
    """Everything wrong with a world at once (a map, its rewards, its wind), each problem a
    ParamError naming its parameter and, where there is one, its cell."""

    def __init__(self, errors: list[ParamError]):
        if not errors:
            raise ValueError("WorldProblems needs at least one problem")
        first = errors[0]
        super().__init__(first.param, "; ".join(e.message for e in errors), first.value,
                         first.cell)
        self.errors = tuple(errors)

    def detail(self) -> list[dict]:
        return [{"type": "value_error", "loc": ["query", e.param], "msg": e.message,
                 "input": e.value, "cell": None if e.cell is None else list(e.cell)}
                for e in self.errors]

    def problems(self) -> list[dict]:
        return [p for e in self.errors for p in e.problems()]


@dataclass(frozen=True)
class Param:
    """One parameter: its kind (float, int, bool, choice, text), default, range and help."""

    name: str
    kind: str
    default: Any
    help: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple | None = None
    nullable: bool = False  # empty (None) is a value of its own: "the environment's own", ...
    lo_open: bool = False
    hi_open: bool = False
    limit: str | None = None  # a Limits attribute (a setting) that caps the value further
    names: bool = False  # its value is part of the world's name (a preset: "GridWorld cliff")
    overrides: tuple[str, ...] = ()  # given, it replaces these (a custom map, a preset)
    symbol: str = ""  # the book's symbol, for labels and legends ("ε = 0.1"); else the name
    example: str | None = None  # how a value is written, for an empty text field's placeholder

    def allowed(self) -> str:
        """What is allowed, in words, for error messages and help."""
        if self.kind == "choice":
            return "one of " + ", ".join(map(str, self.choices))
        if self.kind == "bool":
            return "true or false"
        if self.kind == "text":
            return "text"
        lo = "" if self.lo is None else f"{'>' if self.lo_open else '>='} {number(self.lo)}"
        hi = "" if self.hi is None else f"{'<' if self.hi_open else '<='} {number(self.hi)}"
        rng = " and ".join(x for x in (lo, hi) if x)
        what = "a whole number" if self.kind == "int" else "a number"
        return f"{what} {rng}".strip() + (" (or empty for the default)" if self.nullable else "")

    def check(self, value: Any) -> Any:
        """``value`` if it is allowed (already of the parameter's type), else ParamError."""
        if value is None and self.nullable:
            return value
        ok = True
        if self.kind == "choice":
            ok = value in self.choices
        elif self.kind in ("float", "int"):
            ok = (isinstance(value, numbers.Integral if self.kind == "int" else numbers.Real)
                  and not isinstance(value, bool)
                  and math.isfinite(value)
                  and (self.lo is None or value > self.lo or (value == self.lo
                                                              and not self.lo_open))
                  and (self.hi is None or value < self.hi or (value == self.hi
                                                              and not self.hi_open)))
        elif self.kind == "bool":
            ok = isinstance(value, bool)
        elif self.kind == "text":
            ok = isinstance(value, str)
        if not ok:
            raise ParamError(self.name, f"{self.name} must be {self.allowed()}; got {value!r}",
                             value)
        return value

    def describe(self) -> dict:
        return {"name": self.name, "kind": self.kind, "default": self.default, "help": self.help,
                "min": self.lo, "max": self.hi, "choices": list(self.choices or []) or None,
                "nullable": self.nullable, "allowed": self.allowed(), "limit": self.limit,
                "names": self.names, "overrides": list(self.overrides), "example": self.example}

    def schema(self) -> dict:
        """The parameter as JSON schema (OpenAPI, catalog endpoints)."""
        types = {"float": "number", "int": "integer", "bool": "boolean", "choice": "string",
                 "text": "string"}
        s: dict[str, Any] = {"type": types[self.kind], "description": self.help}
        if self.default is not None:
            s["default"] = self.default
        if self.choices:
            s["enum"] = list(self.choices)
        if self.lo is not None:
            s["exclusiveMinimum" if self.lo_open else "minimum"] = self.lo
        if self.hi is not None:
            s["exclusiveMaximum" if self.hi_open else "maximum"] = self.hi
        if self.nullable:
            s["nullable"] = True
        return s

    def but(self, **changes: Any) -> Param:
        """The same parameter with some attributes changed (another default or help)."""
        from dataclasses import replace

        return replace(self, **changes)


def options(params: tuple[Param, ...], values: Values | None = None, **given: Any
            ) -> SimpleNamespace:
    """An algorithm's options: ``values`` and ``given`` over the declared defaults, each
    checked against its declaration; names not declared are kept as given (for tests that
    call a generator with options of their own). A script uses ``rl_core.run``, which refuses
    a name nothing declares."""
    merged = {**(values or {}), **given}
    known = {p.name for p in params}
    out = {p.name: p.check(merged.get(p.name, p.default)) for p in params}
    out.update({k: v for k, v in merged.items() if k not in known})
    return SimpleNamespace(**out)


# A parameter study's window over a run's episodes or steps, "first:last" as the study's own
# window is written (1-based, inclusive; "first:" to the end). A run given one adds ``per_run``
# to its last results: each run's mean of every curve over it. A study passes it; no form
# shows it.
PER_RUN_WINDOW = Param("per_run_window", "text", None, "a study's window first:last of per-run "
                       "means", nullable=True)


def per_run_window(p: SimpleNamespace) -> tuple[int, int | None] | None:
    """The window a run was given (PER_RUN_WINDOW) as (first, last or None), or None."""
    text = PER_RUN_WINDOW.check(getattr(p, PER_RUN_WINDOW.name, PER_RUN_WINDOW.default))
    if text is None:
        return None
    first, _, last = text.partition(":")
    return int(first), int(last) if last else None


def first_alone(values: list, group: int) -> Iterator[list]:
    """A study's values in groups of at most ``group`` to run side by side, the first value
    in a group of its own (its point is shown while the others compute)."""
    yield values[:1]
    for at in range(1, len(values), group):
        yield values[at:at + group]


def number(x: float) -> str:
    """A number as a person writes it: 4294967295, 0.001, 1e-06; no 4.29497e+09."""
    if float(x).is_integer() and abs(x) < 1e16:
        return str(int(x))
    return f"{x:g}" if 1e-4 <= abs(x) < 1e16 else f"{x:.3g}"


LIVE = ("max_abs_change",)  # the partial points a page knows how to compute (Curve.live)


@dataclass(frozen=True)
class Curve:
    """A curve an algorithm produces: one number per sweep, episode or step (``x``).

    ``panel`` groups curves drawn on one axis; ``log`` asks for a log y axis, ``percent`` for
    a fraction shown as a percentage, ``smooth`` for a moving average beside the raw curve,
    ``log_x`` for a log x axis (Figure 5.3). ``live`` says how a page may show the point of a
    sweep still in progress from the frames of its states: ``"max_abs_change"``, the largest
    |change| of V over the states updated since the last point (a state-by-state sweep's Δ so
    far); ``None``, no point until the algorithm gives one.
    """

    name: str
    label: str
    x: str  # sweep, episode or step
    panel: str = "main"
    log: bool = False
    percent: bool = False
    smooth: bool = False
    log_x: bool = False
    reference: float | None = None  # a line to draw across (the optimal 5% of Figure 6.5)
    runs: bool = False  # the result also offers <name>_runs: one curve per run (Figure 5.4)
    live: str | None = None  # how a partial point is computed from frames (LIVE)

    def __post_init__(self):
        if self.live is not None and self.live not in LIVE:
            raise ValueError(f"Curve {self.name}: live={self.live!r} is none of {LIVE}")

    def describe(self) -> dict:
        return {"name": self.name, "label": self.label, "x": self.x, "panel": self.panel,
                "log": self.log, "percent": self.percent, "smooth": self.smooth,
                "log_x": self.log_x, "reference": self.reference, "runs": self.runs,
                "live": self.live}


@dataclass(frozen=True)
class Overlay:
    """What a run's frames may carry for a grid to draw over the values when asked (a
    toggle): the frame's field (``name``: visits, td_error, greedy, rollout), the toggle's
    label and one line of help."""

    name: str
    label: str
    help: str

    def describe(self) -> dict:
        return {"name": self.name, "label": self.label, "help": self.help}


@dataclass(frozen=True)
class Limits:
    """The limits a build and a run must keep; these defaults are the app's (its settings
    extend them, each read from RLC_<NAME>)."""

    max_cells: int = 10_000  # grid cells (100 x 100)
    max_episodes: int = 1_000_000  # runs x episodes (Figure 5.3: 100 x 10,000)
    max_runs_x_steps: int = 20_000_000  # runs x steps (arms)
    max_sweeps: int = 100_000  # the sweep budget


class Problem(Protocol):
    """What an environment builds and an algorithm runs on (a TabularMDP, a Testbed, ...)."""

    def describe(self) -> dict: ...


@dataclass(frozen=True)
class Environment:
    """An environment: its parameters and how it builds a problem from their values."""

    name: str
    title: str
    help: str
    problem: str  # the kind of problem it builds, matched against Algorithm.problem
    params: tuple[Param, ...]
    build: Callable[[Values, Limits], Problem] = field(repr=False)
    book: str = ""
    default_algorithm: str = ""
    order: int = 50  # place in lists (the book's order: gridworld first, bandits last)
    check: Callable[[Values, Limits], None] | None = field(default=None, repr=False)
    # Parameters of an algorithm whose default this environment changes (car rental: gamma 0.9).
    defaults: Mapping[str, Any] = field(default_factory=dict)

    def world(self, values: Values) -> str:
        """The world as a person names it: the title and the values of the parameters that
        name it (a preset), unless a parameter that replaces them is given (a custom map)."""
        replaced = {name for p in self.params if values.get(p.name) is not None
                    for name in p.overrides}
        named = [str(values[p.name]) for p in self.params
                 if p.names and p.name not in replaced and values.get(p.name) is not None]
        return " ".join([self.title, *named])


@dataclass(frozen=True)
class Algorithm:
    """An algorithm: its parameters, its snapshot generator, its curves and its explanation.

    ``run(problem, values, seed)`` yields snapshots; the last one has a status. ``explain(
    problem, values, seed, state, upto)`` replays the run to snapshot ``upto`` (1-based) and
    returns the terms of ``state``'s last update as named numbers (see rl_core.core.explain).
    ``counters`` names the result's counters and the snapshot attribute each reads.
    ``blocks`` is ``run`` for a consumer that reads a block of moments as one snapshot.
    """

    name: str
    title: str
    help: str
    book: str
    problem: str
    params: tuple[Param, ...]
    run: Callable[[Problem, Values, int], Iterator[Snapshot]] = field(repr=False)
    curves: tuple[Curve, ...] = ()
    counters: Mapping[str, str] = field(default_factory=lambda: {"iterations": "iteration"})
    explain: Callable[..., dict] | None = field(default=None, repr=False)
    check: Callable[[Values, Problem | None, Limits], None] | None = field(default=None,
                                                                          repr=False)
    prediction: bool = False  # it evaluates a given policy (its result's policy is that one)
    plans: bool = False  # it computes from the model alone (no sampling): a what-if re-solves it
    runs: Param | None = None  # independent repetitions, if it averages over runs
    # Parameters a program passes and no form shows (PER_RUN_WINDOW, if it reports per run).
    hidden: tuple[Param, ...] = ()
    granularities: tuple[str, ...] = ()  # what one snapshot can be (state, sweep, step, ...)
    overlays: tuple[Overlay, ...] = ()  # what its frames carry for a grid to draw on request
    # ``run`` for a consumer that takes blocks (Snapshot.block: one snapshot for many
    # episodes), whose moments are run's snapshots exactly; None: run's own snapshots.
    run_blocks: Callable[[Problem, Values, int], Iterator[Snapshot]] | None = field(
        default=None, repr=False)

    def blocks(self, problem: Problem, values: Values, seed: int) -> Iterator[Snapshot]:
        """The run's snapshots, some of them blocks if the algorithm makes them."""
        return (self.run_blocks or self.run)(problem, values, seed)

    def applies_to(self, env: Environment) -> bool:
        return self.problem == env.problem


ENVIRONMENTS: dict[str, Environment] = {}
ALGORITHMS: dict[str, Algorithm] = {}


def register(obj: Environment | Algorithm) -> Environment | Algorithm:
    """Add an environment or an algorithm to the registry (a name is registered once)."""
    table = ENVIRONMENTS if isinstance(obj, Environment) else ALGORITHMS
    if obj.name in table and table[obj.name] is not obj:
        raise ValueError(f"{obj.name!r} is registered twice")
    table[obj.name] = obj
    return obj


_loaded = False


def load() -> None:
    """Import every module of rl_core.envs and rl_core.algorithms (each registers itself)."""
    global _loaded
    if _loaded:
        return
    for package in ("rl_core.envs", "rl_core.algorithms"):
        pkg = importlib.import_module(package)
        for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
            if not info.name.startswith("_"):
                importlib.import_module(f"{package}.{info.name}")
    _loaded = True


def environments() -> dict[str, Environment]:
    """Every environment, in their declared order."""
    load()
    return dict(sorted(ENVIRONMENTS.items(), key=lambda kv: (kv[1].order, kv[0])))


def _book_order(alg: Algorithm) -> tuple:
    numbers = [int(x) for x in alg.book.replace("S&B", "").strip().split(".") if x.isdigit()]
    return (numbers or [99], alg.name)


_IN_ORDER: list = [None, {}]  # the registry it was sorted from (names and objects), its order


def algorithms() -> dict[str, Algorithm]:
    """Every algorithm, in the book's order (section numbers); sorted again only when the
    registry changed (every run's request asks which algorithms fit its environment)."""
    load()
    key = tuple((name, id(a)) for name, a in ALGORITHMS.items())
    if _IN_ORDER[0] != key:
        _IN_ORDER[1] = dict(sorted(ALGORITHMS.items(), key=lambda kv: _book_order(kv[1])))
        _IN_ORDER[0] = key
    return dict(_IN_ORDER[1])


def algorithms_for(env: Environment) -> list[Algorithm]:
    """The algorithms that apply to ``env``, its default first."""
    fits = [a for a in algorithms().values() if a.applies_to(env)]
    fits.sort(key=lambda a: a.name != env.default_algorithm)
    return fits


def rng(seed: int | list[int]) -> np.random.Generator:
    """The run's generator: every random choice of a run comes from it."""
    return np.random.default_rng(seed)
