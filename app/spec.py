"""A run's parameters, validated: the RunSpec.

Validation is pydantic's, with a model built from the declared parameters of the run's
environment and algorithm (types, ranges, choices; a limit setting caps a range further).
Every problem becomes a :class:`SpecError` naming the parameter and what is allowed, which the
API answers with a 422 in FastAPI's own error shape.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Annotated, Any, Literal
from urllib.parse import urlencode

from pydantic import BeforeValidator, ConfigDict, Field, ValidationError, create_model

from app.catalog import ALGORITHMS, ENV, ENVIRONMENTS, all_param_names, fits, run_params
from app.settings import Settings
from rl_core.api import capped
from rl_core.core.protocol import Param, ParamError

SpecError = ParamError  # one error for a bad parameter, from rl_core's checks or from here
MAX_TEXT = 50_000
# A number as a person types it: ASCII digits, an optional sign, point and exponent. Python's
# int() and pydantic would also take "1_000" and other scripts' digits; a URL should not.
NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")


@dataclass(frozen=True)
class RunSpec:
    """A validated run: environment, algorithm and every parameter with its value."""

    env: str
    algorithm: str
    values: Mapping[str, Any]  # every applicable parameter, defaults filled in
    defaults: Mapping[str, Any]  # what each would be if not given

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def get(self, name: str, default: Any = None) -> Any:
        return self.values.get(name, default)

    def normalised(self) -> dict[str, Any]:
        """The full parameter set, in declaration order: what the run is a function of."""
        return dict(self.values)

    def differing(self) -> dict[str, Any]:
        """The environment, the algorithm and the parameters that differ from their
        defaults: the short form of the run, for URLs."""
        return {k: v for k, v in self.values.items()
                if k in ("env", "algorithm") or v != self.defaults.get(k)}

    def query(self) -> str:
        """The canonical query string of this run (defaults left out)."""
        return encode(self.differing())


def encode(values: Mapping[str, Any]) -> str:
    return urlencode({k: ("" if v is None else str(v).lower() if isinstance(v, bool) else v)
                      for k, v in values.items()})


def _shown(raw: Any) -> str:
    text = repr(raw)
    return text if len(text) <= 60 else text[:57] + "..."


def _strict(p: Param):
    """Refuse number strings that are not plain ASCII decimal numbers, and over-long text."""

    def check(raw: Any) -> Any:
        if isinstance(raw, bool) and p.kind in ("int", "float"):
            raise ValueError("a boolean is not a number")
        if isinstance(raw, str):
            text = raw.strip()
            if p.kind in ("int", "float") and not NUMBER.fullmatch(text):
                raise ValueError("not a number")
            if p.kind == "int":
                number = float(text)
                if len(text) > 30 or not number.is_integer():
                    raise ValueError("not a whole number")
                return int(number)
            if p.kind == "text" and len(raw) > MAX_TEXT:
                raise ValueError("too long")
        return raw

    return BeforeValidator(check)


def _field(p: Param) -> tuple[Any, Any]:
    """The pydantic type and Field of a parameter (capped: its limit setting applied)."""
    hi = p.hi
    kinds = {"float": float, "int": int, "bool": bool, "text": str}
    kind = Literal[p.choices] if p.kind == "choice" else kinds[p.kind]
    if p.nullable or p.default is None:
        kind = kind | None
    bounds: dict[str, Any] = {}
    if p.lo is not None:
        bounds["gt" if p.lo_open else "ge"] = p.lo
    if hi is not None:
        bounds["lt" if p.hi_open else "le"] = hi
    if p.kind == "float":
        bounds["allow_inf_nan"] = False
    return Annotated[kind, _strict(p)], Field(default=None, description=p.help, **bounds)


@lru_cache(maxsize=256)
def _model(env: str, algorithm: str, settings: Settings):
    params = [capped(p, settings) for p in run_params(env, algorithm)]
    fields = {p.name: _field(p) for p in params}
    model = create_model(f"Run_{env}_{algorithm}", __config__=ConfigDict(extra="forbid"),
                         **fields)
    return model, {p.name: p for p in params}


def _error(params: dict[str, Param], err: dict, raw: Mapping[str, Any]) -> SpecError:
    name = str(err["loc"][0]) if err.get("loc") else "parameters"
    p = params.get(name)
    value = raw.get(name)
    if p is None:
        return SpecError(name, f"{name}: {err['msg']}", _shown(value))
    if p.kind == "text" and isinstance(value, str) and len(value) > MAX_TEXT:
        return SpecError(name, f"{name} is {len(value)} characters long, over the limit of "
                         f"{MAX_TEXT}", _shown(value))
    limit = f" (limit RLC_{p.limit.upper()})" if p.limit and err["type"].startswith(
        ("less_than", "greater")) else ""
    return SpecError(name, f"{name} must be {p.allowed()}{limit}; got {_shown(value)}",
                     _shown(value))


def parse(raw: Mapping[str, Any], settings: Settings, *, allow_unknown: tuple = ()) -> RunSpec:
    """Validate raw parameters (one value per name, strings or JSON values) into a RunSpec.

    An empty value means the parameter's default. ``env`` picks the environment; the
    algorithm defaults to the environment's own.
    """
    given = {k: v for k, v in raw.items() if k not in allow_unknown and not (
        v is None or (isinstance(v, str) and v.strip() == ""))}
    env = given.get("env", ENV.default)
    if env not in ENVIRONMENTS:
        raise SpecError("env", f"env must be {ENV.allowed()}; got {_shown(env)}", _shown(env))
    algorithm = given.get("algorithm") or fits(env)[0]
    if algorithm not in ALGORITHMS:
        raise SpecError("algorithm", f"algorithm must be one of {', '.join(ALGORITHMS)}; got "
                        f"{_shown(algorithm)}", _shown(algorithm))
    if algorithm not in fits(env):
        raise SpecError("algorithm", f"{algorithm} does not apply to {env}; choose from "
                        f"{', '.join(fits(env))}", algorithm)
    model, params = _model(env, algorithm, settings)
    for key in given:
        if key not in params:
            if key in all_param_names():  # (made only for a key that does not apply)
                raise SpecError(key, f"{key} does not apply to {algorithm} on {env}",
                                _shown(given[key]))
            raise SpecError(key, f"unknown parameter {key!r}", _shown(given[key]))
    try:
        checked = model.model_validate({**given, "env": env, "algorithm": algorithm})
    except ValidationError as e:
        raise _error(params, e.errors()[0], given) from None
    values = {name: getattr(checked, name) for name in params}
    values = {k: params[k].default if v is None and not params[k].nullable else v
              for k, v in values.items()}
    defaults = {name: p.default for name, p in params.items()}
    return RunSpec(env, algorithm, values, defaults)


def single_values(multi: Any, *, repeatable: tuple = ()) -> dict[str, Any]:
    """One value per name from a query multi-dict; a repeated name is an error."""
    out: dict[str, Any] = {}
    for key in multi.keys():
        values = multi.getlist(key)
        if len(values) > 1 and key not in repeatable:
            raise SpecError(key, f"{key} is given {len(values)} times; give it once "
                            "(only /compare and /study take several values)", values)
        out[key] = values if key in repeatable else values[0]
    return out


__all__ = ["ENVIRONMENTS", "RunSpec", "SpecError", "parse", "single_values"]
