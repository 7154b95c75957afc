"""A run's parameters, validated against the catalog: the RunSpec.

Every problem becomes a :class:`SpecError` naming the parameter and what is allowed, which the
API answers with a 422 in FastAPI's own error shape.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from app.catalog import ALGORITHMS, ENVIRONMENTS, TOP, Param, all_param_names, run_params
from app.settings import Settings

MAX_TEXT = 50_000
TRUE, FALSE = {"true", "1", "yes", "on"}, {"false", "0", "no", "off"}


class SpecError(ValueError):
    """A bad parameter: ``param`` is its name, the message says what is allowed."""

    def __init__(self, param: str, message: str, value: Any = None):
        super().__init__(message)
        self.param, self.message, self.value = param, message, value

    def detail(self) -> list[dict]:
        return [{"type": "value_error", "loc": ["query", self.param], "msg": self.message,
                 "input": self.value}]


@dataclass(frozen=True)
class RunSpec:
    """A validated run: environment, algorithm and every parameter with its value."""

    env: str
    algorithm: str
    values: Mapping[str, Any]  # every applicable parameter, defaults filled in

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def get(self, name: str, default: Any = None) -> Any:
        return self.values.get(name, default)

    def normalised(self) -> dict[str, Any]:
        """The full parameter set, in catalog order: what the run is a function of."""
        return dict(self.values)

    def query(self) -> str:
        """The canonical query string of this run (defaults left out)."""
        from urllib.parse import urlencode

        defaults = {p.name: p.default for p in run_params(self.env, self.algorithm)}
        keep = {k: v for k, v in self.values.items()
                if k in ("env", "algorithm") or (v != defaults.get(k) and v is not None)}
        return urlencode({k: str(v).lower() if isinstance(v, bool) else v
                          for k, v in keep.items()})


def coerce(p: Param, raw: Any) -> Any:
    """Turn a raw query or JSON value into the parameter's type, or raise SpecError."""
    if raw is None or (isinstance(raw, str) and raw.strip() == ""):
        if p.nullable or p.default is None:
            return None
        return p.default
    shown = repr(raw) if len(repr(raw)) <= 60 else repr(raw)[:57] + "..."
    bad = SpecError(p.name, f"{p.name} must be {p.allowed()}; got {shown}", shown)
    if p.kind == "bool":
        if isinstance(raw, bool):
            return raw
        text = str(raw).strip().lower()
        if text in TRUE:
            return True
        if text in FALSE:
            return False
        raise bad
    if p.kind == "choice":
        if str(raw) not in map(str, p.choices):
            raise bad
        return str(raw)
    if p.kind == "text":
        if not isinstance(raw, str):
            raise bad
        if len(raw) > MAX_TEXT:
            raise SpecError(p.name, f"{p.name} is {len(raw)} characters long, over the limit of "
                            f"{MAX_TEXT}", shown)
        return raw
    if isinstance(raw, bool):
        raise bad
    try:
        value = float(raw) if p.kind == "float" else _as_int(raw)
    except (TypeError, ValueError, OverflowError):
        raise bad from None
    if isinstance(value, float) and not math.isfinite(value):
        raise bad
    if p.lo is not None and (value < p.lo or (p.lo_open and value == p.lo)):
        raise bad
    if p.hi is not None and (value > p.hi or (p.hi_open and value == p.hi)):
        raise bad
    return value


def _as_int(raw: Any) -> int:
    if isinstance(raw, int):
        return raw
    if isinstance(raw, float):
        if not raw.is_integer():
            raise ValueError
        return int(raw)
    text = str(raw).strip()
    if len(text) > 30:
        raise ValueError
    f = float(text)
    if not f.is_integer():
        raise ValueError
    return int(f)


def parse(raw: Mapping[str, Any], settings: Settings, *, allow_unknown: tuple = ()) -> RunSpec:
    """Validate raw parameters (one value per name) into a :class:`RunSpec`."""
    env_p, alg_p = TOP
    env = coerce(env_p, raw.get("env", env_p.default))
    default_alg = "epsilon_greedy" if env == "bandit" else alg_p.default
    algorithm = coerce(alg_p, raw.get("algorithm", default_alg))
    alg = ALGORITHMS[algorithm]
    if env not in alg.envs:
        fits = ", ".join(a.name for a in ALGORITHMS.values() if env in a.envs)
        raise SpecError("algorithm", f"{algorithm} does not apply to {env}; choose from {fits}",
                        algorithm)
    params = run_params(env, algorithm)
    names = {p.name for p in params}
    known = all_param_names()
    for key in raw:
        if key in names or key in allow_unknown:
            continue
        if key in known:
            raise SpecError(key, f"{key} does not apply to {algorithm} on {env}", raw[key])
        raise SpecError(key, f"unknown parameter {key!r}", raw[key])
    values = {p.name: coerce(p, raw.get(p.name, p.default)) for p in params}
    _check_limits(env, algorithm, values, settings)
    return RunSpec(env, algorithm, values)


def _check_limits(env: str, algorithm: str, v: dict, settings: Settings) -> None:
    family = ALGORITHMS[algorithm].family
    if family == "dp" and v["max_sweeps"] > settings.max_sweeps:
        raise SpecError("max_sweeps", f"max_sweeps must be <= {settings.max_sweeps} "
                        "(limit RLC_MAX_SWEEPS)", v["max_sweeps"])
    if family in ("mc", "td") and v["episodes"] * v["runs"] > settings.max_episodes:
        raise SpecError("episodes", f"runs x episodes = {v['episodes'] * v['runs']} is over the "
                        f"limit of {settings.max_episodes} (RLC_MAX_EPISODES)", v["episodes"])
    if family == "bandit" and v["runs"] * v["steps"] > settings.max_runs_x_steps:
        raise SpecError("steps", f"runs x steps = {v['runs'] * v['steps']} is over the limit "
                        f"of {settings.max_runs_x_steps} (RLC_MAX_RUNS_X_STEPS)", v["steps"])
    if algorithm == "thompson" and v["testbed"] != "bernoulli":
        raise SpecError("testbed", "thompson needs testbed=bernoulli (Beta posteriors)",
                        v["testbed"])
    if env == "randomwalk" and v["n_states"] % 2 == 0:
        raise SpecError("n_states", "n_states must be odd (the walk starts in the middle)",
                        v["n_states"])


def single_values(multi: Any, *, repeatable: tuple = ()) -> dict[str, Any]:
    """One value per name from a query multi-dict; a repeated name is an error."""
    out: dict[str, Any] = {}
    for key in multi.keys():
        values = multi.getlist(key)
        if len(values) > 1 and key not in repeatable:
            raise SpecError(key, f"{key} is given {len(values)} times; give it once "
                            "(only /compare takes several values)", values)
        out[key] = values if key in repeatable else values[0]
    return out


__all__ = ["ENVIRONMENTS", "RunSpec", "SpecError", "coerce", "parse", "single_values"]
