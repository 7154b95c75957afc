"""rl_core as a library: make a world, run an algorithm on it, or stream its snapshots.

    import rl_core
    world = rl_core.make("gridworld", preset="sb-5x5")
    result = rl_core.run("value_iteration", world, gamma=0.9)   # result.V, .policy, .curves

Parameters are the registry's declarations (``rl_core.core.protocol``): the environment's
defaults for an algorithm's parameters apply (car rental's gamma 0.9), every value is checked
against its declaration and the limits, the environment's and the algorithm's rules are
checked, and a name nobody declares is an error naming it and listing the valid ones.

The app validates a query with pydantic models made of the same declarations
(:func:`algorithm_params`, :func:`capped`, :data:`SEED`) and runs through the same functions
(:func:`build`, :func:`snapshots`, :class:`Curves`, :func:`counters`, :func:`result`), so a
script and the API give the same numbers for the same parameters.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np

from rl_core.core import protocol
from rl_core.core.protocol import (
    Algorithm,
    Curve,
    Environment,
    Limits,
    Param,
    ParamError,
    Problem,
    Values,
)
from rl_core.core.snapshot import Snapshot

SEED = Param("seed", "int", 0, "seed of the run's numpy Generator (runs use seed, seed+1, ...)",
             lo=0, hi=2**32 - 1)


class UnknownParam(ParamError, TypeError):
    """A parameter nothing declares: a TypeError, as an unexpected keyword is, and a
    ParamError (a ValueError naming it)."""


def capped(p: Param, limits: Limits) -> Param:
    """``p`` with its maximum (and a default above it) lowered to its limit (``p.limit``)."""
    if p.limit is None:
        return p
    cap = getattr(limits, p.limit)
    hi = cap if p.hi is None else min(p.hi, cap)
    default = p.default if p.default is None or p.default <= hi else hi
    return p.but(hi=hi, default=default)


def algorithm_params(environment: Environment, alg: Algorithm) -> tuple[Param, ...]:
    """The algorithm's parameters on ``environment``, with the defaults the environment gives
    some of them (car rental's gamma); its runs apart (``alg.runs``)."""
    return tuple(p.but(default=environment.defaults[p.name]) if p.name in environment.defaults
                 else p for p in alg.params)


def settle(params: tuple[Param, ...], given: Mapping[str, Any], limits: Limits, *,
           whose: str, elsewhere: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Every parameter's value: ``given`` over the defaults, each checked against its
    declaration capped by ``limits``. A name not declared is an UnknownParam that lists the
    valid ones (``elsewhere`` says where a name declared for something else goes)."""
    params = tuple(capped(p, limits) for p in params)
    names = [p.name for p in params]
    for name, value in given.items():
        if name not in names:
            where = (elsewhere or {}).get(name)
            close = difflib.get_close_matches(name, names, n=1)
            hint = f"; {where}" if where else f"; did you mean {close[0]}?" if close else ""
            raise UnknownParam(name, f"{name!r} is not a parameter of {whose}{hint} (its "
                               f"parameters: {', '.join(names) or 'none'})", value)
    return {p.name: _typed(p, p.check(given.get(p.name, p.default))) for p in params}


def _typed(p: Param, value: Any) -> Any:
    """A checked number as the type its parameter declares (what the app's parsing gives)."""
    if value is None:
        return value
    return float(value) if p.kind == "float" else int(value) if p.kind == "int" else value


def environment_of(name: str) -> Environment:
    environments = protocol.environments()
    if name not in environments:
        raise ParamError("env", f"env must be one of {', '.join(environments)}; got {name!r}",
                         name)
    return environments[name]


def algorithm_of(name: str, environment: Environment) -> Algorithm:
    algorithms = protocol.algorithms()
    fits = [a.name for a in protocol.algorithms_for(environment)]
    if name not in algorithms:
        raise ParamError("algorithm", f"algorithm must be one of {', '.join(algorithms)}; got "
                         f"{name!r}", name)
    if name not in fits:
        raise ParamError("algorithm", f"{name} does not apply to {environment.name}; choose "
                         f"from {', '.join(fits)}", name)
    return algorithms[name]


def build(environment: Environment, values: Values, limits: Limits, *,
          builder: Callable[[Environment, Values, Limits], Problem] | None = None) -> Problem:
    """The problem ``environment`` builds from its checked ``values`` (through ``builder``,
    a cache, if given), its rules checked."""
    if builder is None:
        problem = environment.build(values, limits)
    else:
        problem = builder(environment, values, limits)
    if environment.check is not None:
        environment.check(values, limits)
    return problem


def snapshots(alg: Algorithm, problem: Problem, options: SimpleNamespace, seed: int,
              limits: Limits, *, blocks: bool = False) -> Iterator[Snapshot]:
    """The run's snapshots (one per moment; ``blocks``: some of them blocks, see
    ``Snapshot.block``), its rules checked first. ``options`` holds every value of the run
    (the world's too), as the algorithm reads them."""
    if alg.check is not None:
        alg.check(vars(options), problem, limits)
    return (alg.blocks if blocks else alg.run)(problem, options, seed)


def curves(alg: Algorithm, problem: Problem) -> tuple[Curve, ...]:
    """The curves a run draws: its algorithm's, then its problem's own (``problem.curves``,
    e.g. the maximization bias's % left from A)."""
    return (*alg.curves, *getattr(problem, "curves", ()))


class Curves:
    """A run's curves (and their ``_se``) collected from its snapshots as they pass, blocks
    included, without keeping the snapshots."""

    def __init__(self, curves: tuple[Curve, ...]):
        self._keys = tuple(k for c in curves for k in (c.name, c.name + "_se"))
        self._wanted = frozenset(self._keys)
        self._points: dict[str, list] = {}

    def add(self, snap: Snapshot) -> None:
        points, block = self._points, snap.span > 1
        for key, value in snap.metrics.items():
            kept = points.get(key)
            if kept is None:
                if key not in self._wanted:
                    continue
                kept = points[key] = []
            if block:
                kept.extend(value)
            else:
                kept.append(value)

    def points(self) -> dict[str, list]:
        """Each curve's points so far, in the order the curves are declared."""
        return {k: self._points[k] for k in self._keys if k in self._points}


def counters(alg: Algorithm, last: Snapshot, values: Values) -> dict[str, Any]:
    """The run's counters (sweeps, episodes, steps, as the algorithm names them) and its
    runs, if it averages over runs."""
    out = {name: getattr(last, attr) for name, attr in alg.counters.items()}
    if alg.runs is not None:
        out["runs"] = values[alg.runs.name]
    return out


@dataclass(frozen=True, eq=False)  # a world is itself (its arrays have no one truth value)
class World:
    """What :func:`make` returns: an environment, the values it was built with, the problem
    it built (``problem``: a TabularMDP, a Testbed, ...) and the limits it keeps."""

    environment: Environment
    values: Mapping[str, Any]
    problem: Problem = field(repr=False)
    limits: Limits = field(repr=False)

    @property
    def name(self) -> str:
        """The world as a person names it ("GridWorld cliff")."""
        return self.environment.world(self.values)

    def describe(self) -> dict:
        """What a page draws: shape, states, actions, cell kinds, ..."""
        return self.problem.describe()

    def __repr__(self) -> str:
        return f"World({self.name!r})"


def make(env: str, *, limits: Limits | None = None, **params: Any) -> World:
    """The world ``env`` builds from ``params`` (its own parameters; ``seed`` for a world
    drawn at random, FrozenLake's ``random_size``), with its defaults and rules, within
    ``limits`` (the app's defaults unless given)."""
    environment, limits = environment_of(env), limits or Limits()
    elsewhere = dict.fromkeys((p.name for a in protocol.algorithms_for(environment)
                               for p in (*a.params, *filter(None, (a.runs,)))),
                              "it is an algorithm's: give it to rl_core.run")
    values = settle((*environment.params, SEED), params, limits, whose=env,
                    elsewhere=elsewhere)
    return World(environment, values, build(environment, values, limits), limits)


def _start(algorithm: str, world: World, seed: int, params: Mapping[str, Any],
           blocks: bool) -> tuple[Algorithm, SimpleNamespace, Iterator[Snapshot]]:
    alg = algorithm_of(algorithm, world.environment)
    elsewhere = dict.fromkeys((p.name for p in world.environment.params),
                              f"it is {world.environment.name}'s: give it to rl_core.make")
    declared = (*algorithm_params(world.environment, alg), *filter(None, (alg.runs,)),
                *alg.hidden)
    values = settle(declared, params, world.limits,
                    whose=f"{algorithm} on {world.environment.name}", elsewhere=elsewhere)
    options = SimpleNamespace(**{**world.values, **values, "seed": SEED.check(seed)})
    return alg, options, snapshots(alg, world.problem, options, seed, world.limits,
                                   blocks=blocks)


def stream(algorithm: str, world: World, *, seed: int = 0, blocks: bool = False,
           **params: Any) -> Iterator[Snapshot]:
    """The snapshots of ``algorithm`` run on ``world`` from ``seed``, one per moment
    (``blocks``: a block of moments as one snapshot where the algorithm makes them). The
    parameters are checked now, before the first snapshot is asked for."""
    return _start(algorithm, world, seed, params, blocks)[2]


@dataclass(frozen=True)
class Result:
    """A finished run: its status, last tables (``V``, ``Q``, ``policy``: None where the
    algorithm has none), curves, counters (also as attributes: ``result.episodes``), the
    result's other fields (``results``: the outcome in words, ...), its last snapshot, and
    the overlays' last tables where the run has them: ``visits`` (a model-free run's N(s, a),
    summing to its steps), ``td_error`` (a TD method's |last TD error| per state), ``greedy``
    (an evaluation's greedy policy with respect to its V)."""

    status: str
    V: np.ndarray | None
    Q: np.ndarray | None
    policy: np.ndarray | None
    curves: dict[str, list]
    counters: dict[str, Any]
    results: Mapping[str, Any]
    snapshot: Snapshot = field(repr=False)
    visits: np.ndarray | None = field(default=None, repr=False)
    td_error: np.ndarray | None = field(default=None, repr=False)
    greedy: np.ndarray | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        counted = ", ".join(f"{k}={v}" for k, v in self.counters.items())
        return f"Result({self.status!r}, {counted}, curves: {', '.join(self.curves) or 'none'})"

    def __getattr__(self, name: str) -> Any:
        counted = self.__dict__.get("counters", {})
        if name in counted:
            return counted[name]
        raise AttributeError(f"a Result has no {name!r} (its counters: {', '.join(counted)})")


def run(algorithm: str, world: World, *, seed: int = 0, **params: Any) -> Result:
    """``algorithm`` run on ``world`` from ``seed`` to its end: its last snapshot and its
    curves, the other snapshots not kept."""
    alg, options, snaps = _start(algorithm, world, seed, params, blocks=True)
    collected, last = Curves(curves(alg, world.problem)), None
    for last in snaps:
        collected.add(last)
    return result(alg, last, collected.points(), vars(options))


def result(alg: Algorithm, last: Snapshot, points: dict[str, list], values: Values) -> Result:
    """The Result of a run of ``alg`` whose last snapshot (or block) is ``last`` and whose
    curves are ``points`` (:class:`Curves`)."""
    final = last.at(last.span - 1)
    return Result(final.status, final.v, final.q, final.pi, points,
                  counters(alg, final, values), {**(final.arms or {}), **final.results}, final,
                  final.visits, final.td_error, final.greedy)
