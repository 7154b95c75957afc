"""A world's problems, all at once, for an editor: what a run with these world parameters
would refuse (each naming its parameter and, where there is one, its cell)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from app.catalog import ENV, ENVIRONMENTS
from app.runner import build_problem
from app.settings import Settings
from app.spec import SpecError, parse
from rl_core.api import SEED


def problems(raw: Mapping[str, Any], settings: Settings) -> list[dict]:
    """The problems of the world ``raw`` describes (``env`` and that environment's own
    parameters; ``seed`` too, which a random map is made from): an empty list when it can
    run. A name that is not one of those, or a value its declaration refuses, is a
    SpecError (a 422)."""
    env = raw.get(ENV.name) or ENV.default
    if env not in ENVIRONMENTS:
        raise SpecError("env", f"env must be {ENV.allowed()}; got {env!r}", env)
    names = [p.name for p in ENVIRONMENTS[env].params]
    for key in raw:
        if key not in (ENV.name, SEED.name, *names):
            raise SpecError(key, f"{key!r} is not a parameter of the world {env} (its "
                            f"parameters: {', '.join(names)})", raw[key])
    spec = parse(raw, settings)
    try:
        build_problem(spec, settings)
    except SpecError as e:
        return e.problems()
    return []
