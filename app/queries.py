"""Queries of the pages: a form's lenient values, a page's own parameters, the runs of a
comparison and the studies of a study page (one per value of a repeated parameter)."""

from __future__ import annotations

from typing import Any

from app.catalog import (
    ALGORITHMS,
    ENVIRONMENTS,
    all_param_names,
    default_algorithm,
    fits,
    run_params,
)
from app.spec import RunSpec, SpecError, parse, single_values
from app.studies import parse_study
from app.titles import symbol
from rl_core.core.protocol import Param

MAX_COMPARE = 4


def lenient_values(raw: dict, env: str, algorithm: str, s) -> dict:
    """Values for the form from a raw query: good ones kept, others back to their default."""
    out = {p.name: p.default for p in run_params(env, algorithm)}
    for p in run_params(env, algorithm):
        if p.name in raw and p.name not in ("env", "algorithm"):
            try:
                out[p.name] = parse({"env": env, "algorithm": algorithm, p.name: raw[p.name]},
                                    s)[p.name]
            except SpecError:
                pass
    return out


def env_and_algorithm(raw: dict) -> tuple[str, str]:
    env = raw.get("env") if raw.get("env") in ENVIRONMENTS else next(iter(ENVIRONMENTS))
    algorithm = raw.get("algorithm") if raw.get("algorithm") in fits(env) else \
        default_algorithm(env)
    return env, algorithm


def page_value(p: Param, raw: Any) -> Any:
    """A page's own parameter (not a run's: a frame, a state, a table), checked against its
    declaration."""
    if raw is None or str(raw).strip() == "":
        return p.default
    text = str(raw).strip()
    try:
        return p.check(int(text) if p.kind == "int" else text)
    except ValueError:
        raise SpecError(p.name, f"{p.name} must be {p.allowed()}; got {text[:60]!r}",
                        text[:60]) from None


def compare_specs(multi, s) -> list[RunSpec]:
    """One run per value of the repeated parameters (zipped), the others shared."""
    raw = single_values(multi, repeatable=tuple(multi.keys()))
    repeated = {k: v for k, v in raw.items() if len(v) > 1}
    shared = {k: v[0] for k, v in raw.items() if len(v) == 1}
    counts = {len(v) for v in repeated.values()}
    if len(counts) > 1:
        k = max(repeated, key=lambda k: len(repeated[k]))
        raise SpecError(k, "every repeated parameter must be given the same number of times "
                        f"({', '.join(f'{k} {len(v)}' for k, v in repeated.items())})")
    n = counts.pop() if counts else 1
    if "env" in repeated and len(set(repeated["env"])) > 1:
        raise SpecError("env", "the runs of a comparison share one environment; got "
                        f"{', '.join(repeated['env'])}", repeated["env"])
    if n > MAX_COMPARE:
        raise SpecError(next(iter(repeated)), f"compare takes 2 to {MAX_COMPARE} runs, got {n}")
    specs = []
    names = all_param_names()
    for i in range(n):
        mine = {k: v[i] for k, v in repeated.items()}
        env, algorithm = env_and_algorithm({**shared, **mine})
        applicable = {p.name for p in run_params(env, algorithm)}
        for k in [k for k in mine if k in names and k not in applicable]:
            # An empty value means "not for this run": p=0&p=0.1&p= beside
            # algorithm=a&algorithm=b&algorithm=c where c has no parameter p.
            if mine[k] != "":
                raise SpecError(k, f"{k} does not apply to {algorithm} on {env} (run {i + 1} "
                                f"of the comparison); leave it empty for that run ({k}=)",
                                mine[k])
            del mine[k]
        run_raw = {**{k: v for k, v in shared.items() if k in applicable or k not in names},
                   **mine}
        specs.append(parse(run_raw, s))
    for key in shared:
        if key in names and not any(key in spec.values for spec in specs):
            parse({**shared}, s)  # raises the ordinary error naming the parameter
    return specs


def study_queries(multi, s) -> list[dict]:
    """One study per value of the parameters given more than once (zipped, as /compare does);
    each validated as the study API validates it."""
    raw = single_values(multi, repeatable=tuple(multi.keys()))
    n = max((len(v) for v in raw.values()), default=1)
    bad = [k for k, v in raw.items() if len(v) not in (1, n)]
    if bad:
        raise SpecError(bad[0], "every repeated parameter must be given the same number of "
                        f"times ({', '.join(f'{k} {len(v)}' for k, v in raw.items())})")
    if n > 8:
        raise SpecError(next(iter(raw)), f"a study page takes up to 8 studies, got {n}")
    out = []
    for i in range(n):
        mine = {k: (v[i] if len(v) == n else v[0]) for k, v in raw.items()}
        mine = {k: v for k, v in mine.items() if v != ""}  # empty: not for this study
        study = parse_study(mine, s)
        first = study.specs[0]
        differ = [k for k, v in raw.items() if len(v) == n and len(set(v)) > 1 and
                  k not in ("sweep", "values", "metric", "window", "algorithm") and mine.get(k)]
        title = ", ".join([ALGORITHMS[first.algorithm].title,
                           f"over {symbol(first, study.sweep)}"] +
                          [f"{symbol(first, k)} = {mine[k]}" for k in differ])
        out.append({"query": study.query(), "title": title})
    return out
