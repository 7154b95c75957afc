"""A run as a person names it, in one place: the lab's and the CLI's title, a comparison's
run and the whole comparison. The environment says how its world is named (its parameters
that name it, unless a parameter that replaces them is given; rl_core's ``Environment.world``)."""

from __future__ import annotations

from app.catalog import ALGORITHMS, ENVIRONMENTS, run_params
from app.spec import RunSpec


def world_title(spec: RunSpec) -> str:
    """The world the run is on: its environment's title and the values that name it."""
    return ENVIRONMENTS[spec.env].world(spec.values)


def run_title(spec: RunSpec, *, detail: bool = False) -> str:
    """"<algorithm> on <world>"; with ``detail`` the environment's other parameters that
    differ from their defaults too ("... (name value, ...)"), for the headless summary."""
    title = f"{ALGORITHMS[spec.algorithm].title} on {world_title(spec)}"
    if not detail:
        return title
    environment = ENVIRONMENTS[spec.env]
    differing = spec.differing()
    shown = [f"{p.name} {spec[p.name]}" for p in environment.params
             if p.name in differing and not p.names and not p.overrides
             and spec[p.name] is not None]
    return title + (f" ({', '.join(shown)})" if shown else "")


def compared_title(spec: RunSpec, specs: list[RunSpec], given: set[str]) -> str:
    """A run's name in a comparison: its algorithm and the parameters that tell it apart:
    those that take more than one value among the runs that have them, and those given in
    the URL that only some of the runs have (one method's parameter beside another's)."""
    differ = [k for k in spec.values if k not in ("env", "algorithm") and (
              len({str(sp.values[k]) for sp in specs if k in sp.values}) > 1 or
              (k in given and not all(k in sp.values for sp in specs)))]
    parts = [ALGORITHMS[spec.algorithm].title]
    given_value = lambda k: spec.values.get(k) if spec.values.get(k) is not None else "average"  # noqa: E731
    parts += [f"{symbol(spec, k)} = {given_value(k)}" for k in differ if k in spec.values]
    return ", ".join(parts)


def symbol(spec: RunSpec, name: str) -> str:
    """A parameter as the book writes it (ε, α), else its name."""
    p = next((p for p in run_params(spec.env, spec.algorithm) if p.name == name), None)
    return p.symbol if p is not None and p.symbol else name


def comparison_title(specs: list[RunSpec], titles: list[str]) -> str:
    """"<run> vs <run> on <world>"."""
    return f"{' vs '.join(titles)} on {world_title(specs[0])}"
