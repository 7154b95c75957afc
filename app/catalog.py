"""What can run: rl_core's registry, with the parameters every run shares, as the app uses it.

Nothing here names an environment or an algorithm: they come from ``rl_core.core.protocol`` with
their parameters (default, range, help declared once, beside their code). The same
declarations validate requests (app.spec, through pydantic), feed the OpenAPI schema,
``/api/environments``, ``/api/algorithms``, ``/reference``, the HTML forms and the CLI.
"""

from __future__ import annotations

from rl_core.api import SEED, algorithm_params
from rl_core.core import protocol
from rl_core.core.protocol import Algorithm, Environment, Param

ENVIRONMENTS: dict[str, Environment] = protocol.environments()
ALGORITHMS: dict[str, Algorithm] = protocol.algorithms()

EVERY = Param("every", "int", 1, "keep one frame in N (the last frame always comes)", lo=1,
              hi=1_000_000)
DELAY = Param("delay_ms", "int", 0, "pause between frames, for watching", lo=0, hi=5000)
PRECISION = Param("precision", "int", 4, "decimals of floats in streams, significant digits "
                  "for delta (17: full precision)", lo=0, hi=17)
ENV = Param("env", "choice", next(iter(ENVIRONMENTS)), "the environment",
            choices=tuple(ENVIRONMENTS))
ALGORITHM = Param("algorithm", "choice", None, "the algorithm (empty: the environment's own "
                  "default)", choices=tuple(ALGORITHMS), nullable=True)
TOP = (ENV, ALGORITHM)
STREAM = (EVERY, DELAY, PRECISION)


def fits(env: str) -> list[str]:
    """The algorithms that apply to ``env``, its default first."""
    return [a.name for a in protocol.algorithms_for(ENVIRONMENTS[env])]


def default_algorithm(env: str) -> str:
    return fits(env)[0]


def run_params(env: str, algorithm: str) -> tuple[Param, ...]:
    """Every parameter a run of ``algorithm`` on ``env`` accepts, in form order; an
    environment may give an algorithm's parameter its own default (a discount of its own, say)."""
    e, a = ENVIRONMENTS[env], ALGORITHMS[algorithm]
    own = algorithm_params(e, a)
    runs = (a.runs,) if a.runs is not None else ()
    return (ENV, ALGORITHM.but(default=default_algorithm(env))) + e.params + own + (SEED,) \
        + runs + STREAM


def all_param_names() -> set[str]:
    names = {p.name for p in TOP + STREAM + (SEED,)}
    for e in ENVIRONMENTS.values():
        names |= {p.name for p in e.params}
    for a in ALGORITHMS.values():
        names |= {p.name for p in a.params} | ({a.runs.name} if a.runs else set())
    return names


def describe_environments() -> list[dict]:
    return [{"name": e.name, "title": e.title, "help": e.help, "book": e.book,
             "problem": e.problem, "default_algorithm": default_algorithm(e.name),
             "params": [p.describe() for p in e.params], "algorithms": fits(e.name)}
            for e in ENVIRONMENTS.values()]


def describe_algorithms() -> list[dict]:
    return [{"name": a.name, "title": a.title, "help": a.help, "book": a.book,
             "problem": a.problem, "prediction": a.prediction,
             "environments": [e.name for e in ENVIRONMENTS.values() if a.applies_to(e)],
             "params": [p.describe() for p in a.params + ((a.runs,) if a.runs else ())],
             "curves": [c.describe() for c in a.curves], "counters": list(a.counters),
             "overlays": [o.describe() for o in a.overlays]}
            for a in ALGORITHMS.values()]


def every_param() -> dict[str, Param]:
    """Every run parameter by name (the first declaration of a shared name)."""
    seen: dict[str, Param] = {}
    for env in ENVIRONMENTS:
        for alg in fits(env):
            for p in run_params(env, alg):
                seen.setdefault(p.name, p)
    return seen


def openapi_parameters() -> list[dict]:
    """Every run parameter as an OpenAPI query parameter (which ones apply depends on env and
    algorithm; /api/algorithms says)."""
    return [{"name": p.name, "in": "query", "required": False, "schema": p.schema(),
             "description": p.help} for p in every_param().values()]
