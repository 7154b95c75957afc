"""What can run: every environment and algorithm with its parameters, declared once.

Algorithm parameters are read from rl_core's own parameter dataclasses (default, range and help
live next to each field there); environment and stream parameters are declared here. The same
declarations validate requests, feed the OpenAPI schema, ``/api/environments``,
``/api/algorithms`` and the HTML forms.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any

from rl_core import bandits, dp, mc, td
from rl_core.gridworld import PRESETS
from rl_core.modelfree import MCParams, ModelFreeParams


@dataclass(frozen=True)
class Param:
    """One parameter: its type, default, range and one line of help."""

    name: str
    kind: str  # float, int, bool, choice, text
    default: Any
    help: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple | None = None
    nullable: bool = False
    lo_open: bool = False
    hi_open: bool = False

    def allowed(self) -> str:
        """What is allowed, in words, for error messages and help."""
        if self.kind == "choice":
            return "one of " + ", ".join(map(str, self.choices))
        if self.kind == "bool":
            return "true or false"
        if self.kind == "text":
            return "text"
        lo = "" if self.lo is None else f"{'>' if self.lo_open else '>='} {self.lo:g}"
        hi = "" if self.hi is None else f"{'<' if self.hi_open else '<='} {self.hi:g}"
        rng = " and ".join(x for x in (lo, hi) if x)
        what = "a whole number" if self.kind == "int" else "a number"
        return f"{what} {rng}".strip() + (" (or empty for the default)" if self.nullable else "")

    def schema(self) -> dict:
        """JSON schema of the parameter, for OpenAPI and the catalog endpoints."""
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

    def describe(self) -> dict:
        return {"name": self.name, "kind": self.kind, "default": self.default, "help": self.help,
                "min": self.lo, "max": self.hi, "choices": list(self.choices or []) or None,
                "nullable": self.nullable, "allowed": self.allowed()}


def from_field(cls: type, name: str, **overrides: Any) -> Param:
    """A :class:`Param` from a field of one of rl_core's parameter dataclasses."""
    f = next(f for f in fields(cls) if f.name == name)
    m = f.metadata
    default = f.default if f.default is not MISSING else None
    if m.get("choices"):
        kind = "choice"
    elif f.type in ("bool", bool):
        kind = "bool"
    elif f.type in ("int", int, "int | None"):
        kind = "int"
    elif f.type in ("str", str):
        kind = "text"
    else:
        kind = "float"
    p = Param(name=name, kind=kind, default=default, help=m.get("help", ""), lo=m.get("lo"),
              hi=m.get("hi"), choices=m.get("choices"), nullable=bool(m.get("nullable")),
              lo_open=bool(m.get("lo_open")), hi_open=bool(m.get("hi_open")))
    return replace(p, **overrides)


# --- environments ------------------------------------------------------------------------


@dataclass(frozen=True)
class Environment:
    name: str
    title: str
    help: str
    family: str  # mdp or bandit
    params: tuple[Param, ...]


MAP_HELP = ("custom map, rows joined by '/' (overrides preset); legend S start, . empty, # wall, "
            "G goal, H hole, C cliff, X penalty, A/a and B/b teleports")

ENVIRONMENTS: dict[str, Environment] = {e.name: e for e in (
    Environment("gridworld", "GridWorld", "Our grid world with the book's presets", "mdp", (
        Param("preset", "choice", "sb-4x4", "a book example: sb-4x4 (Ex. 4.1), sb-5x5 "
              "(Ex. 3.5), cliff (Ex. 6.6), windy (Ex. 6.5), maze (walls, penalties)",
              choices=tuple(PRESETS)),
        Param("map", "text", None, MAP_HELP, nullable=True),
        Param("slip", "float", 0.0, "probability of moving perpendicular to the intended "
              "direction", lo=0.0, hi=1.0),
        Param("step_reward", "float", None, "reward per step (empty: the preset's own)",
              lo=-1000.0, hi=1000.0, nullable=True),
    )),
    Environment("frozenlake", "FrozenLake", "Gymnasium's FrozenLake-v1", "mdp", (
        Param("preset", "choice", "4x4", "Gymnasium's map", choices=("4x4", "8x8")),
        Param("map", "text", None, "custom map, rows joined by '/': S start, F frozen, H hole, "
              "G goal", nullable=True),
        Param("random_size", "int", None, "a random valid map of this size, made from seed "
              "(Gymnasium's generate_random_map; overrides preset)", lo=2, hi=100,
              nullable=True),
        Param("slippery", "bool", True, "slippery ice: the intended move succeeds with "
              "probability success_rate, else a perpendicular one"),
        Param("success_rate", "float", 1.0 / 3.0, "probability of the intended move when "
              "slippery", lo=0.0, hi=1.0),
    )),
    Environment("randomwalk", "Random walk", "Example 6.2: a chain between two terminals",
                "mdp", (
        Param("n_states", "int", 5, "non-terminal states (odd)", lo=1, hi=99),
    )),
    Environment("bandit", "k-armed bandit", "The k-armed testbed of chapter 2", "bandit", (
        from_field(bandits.BanditParams, "testbed"),
        from_field(bandits.BanditParams, "k"),
        from_field(bandits.BanditParams, "steps"),
        from_field(bandits.BanditParams, "mean"),
        from_field(bandits.BanditParams, "walk_sd"),
    )),
)}

# --- algorithms --------------------------------------------------------------------------


@dataclass(frozen=True)
class Algorithm:
    name: str
    title: str
    help: str
    family: str  # dp, mc, td, bandit
    envs: tuple[str, ...]
    params: tuple[Param, ...]
    run: Any = field(repr=False, compare=False)
    prediction: bool = False
    book: str = ""


MDP_ENVS = ("gridworld", "frozenlake", "randomwalk")
DP_COMMON = tuple(from_field(dp.DPParams, n) for n in
                  ("gamma", "theta", "max_sweeps", "in_place", "granularity"))
TIES = from_field(dp.DPParams, "ties")


def _mf(cls: type, names: tuple[str, ...]) -> tuple[Param, ...]:
    return tuple(from_field(cls, n) for n in names)


MF_CONTROL = ("gamma", "alpha", "alpha_schedule", "epsilon", "epsilon_schedule", "epsilon_min",
              "epsilon_decay", "q0", "episodes", "max_steps", "granularity")
MF_PREDICTION = ("gamma", "alpha", "alpha_schedule", "q0", "episodes", "max_steps",
                 "granularity")
Q0_V = {"q0": "initial value of every V(s)"}


def _prediction(cls: type) -> tuple[Param, ...]:
    return tuple(replace(p, help=Q0_V["q0"]) if p.name == "q0" else p
                 for p in _mf(cls, MF_PREDICTION))


ALGORITHMS: dict[str, Algorithm] = {a.name: a for a in (
    Algorithm("policy_evaluation", "Iterative policy evaluation",
              "v of the equiprobable random policy, sweep by sweep", "dp", MDP_ENVS,
              DP_COMMON, dp.policy_evaluation, prediction=True, book="S&B 4.1"),
    Algorithm("policy_iteration", "Policy iteration", "evaluate, improve, until stable", "dp",
              MDP_ENVS, DP_COMMON + (TIES,), dp.policy_iteration, book="S&B 4.3"),
    Algorithm("value_iteration", "Value iteration", "V(s) <- max_a of the backup", "dp",
              MDP_ENVS, DP_COMMON + (TIES,), dp.value_iteration, book="S&B 4.4"),
    Algorithm("modified_policy_iteration", "Modified policy iteration",
              "k evaluation sweeps between improvements", "dp", MDP_ENVS,
              DP_COMMON + (TIES, from_field(dp.DPParams, "k")), dp.modified_policy_iteration,
              book="S&B 4.6"),
    Algorithm("mc_prediction", "Monte Carlo prediction", "averages of returns of the random "
              "policy", "mc", MDP_ENVS, _prediction(MCParams) + _mf(MCParams, ("first_visit",)),
              mc.mc_prediction, prediction=True, book="S&B 5.1"),
    Algorithm("mc_control_es", "Monte Carlo ES", "exploring starts, greedy policy", "mc",
              MDP_ENVS, _mf(MCParams, ("gamma", "alpha", "alpha_schedule", "q0", "episodes",
                                       "max_steps", "first_visit", "granularity")),
              mc.mc_control_es, book="S&B 5.3"),
    Algorithm("mc_control", "On-policy MC control", "first-visit, epsilon-soft", "mc",
              MDP_ENVS, _mf(MCParams, MF_CONTROL + ("first_visit",)), mc.mc_control,
              book="S&B 5.4"),
    Algorithm("td0", "TD(0)", "TD prediction of the random policy", "td", MDP_ENVS,
              _prediction(ModelFreeParams), td.td0, prediction=True, book="S&B 6.1"),
    Algorithm("sarsa", "Sarsa", "on-policy TD control", "td", MDP_ENVS,
              _mf(ModelFreeParams, MF_CONTROL), td.sarsa, book="S&B 6.4"),
    Algorithm("q_learning", "Q-learning", "off-policy TD control", "td", MDP_ENVS,
              _mf(ModelFreeParams, MF_CONTROL), td.q_learning, book="S&B 6.5"),
    Algorithm("expected_sarsa", "Expected Sarsa", "the expectation under epsilon-greedy",
              "td", MDP_ENVS, _mf(ModelFreeParams, MF_CONTROL), td.expected_sarsa,
              book="S&B 6.6"),
    Algorithm("double_q_learning", "Double Q-learning", "two estimates, no maximisation bias",
              "td", MDP_ENVS, _mf(ModelFreeParams, MF_CONTROL), td.double_q_learning,
              book="S&B 6.7"),
    Algorithm("epsilon_greedy", "epsilon-greedy", "sample averages unless alpha is given",
              "bandit", ("bandit",), tuple(from_field(bandits.AgentParams, n) for n in
                                          ("epsilon", "alpha", "q0")), None, book="S&B 2.3"),
    Algorithm("ucb", "UCB", "upper-confidence-bound action selection", "bandit", ("bandit",),
              tuple(from_field(bandits.AgentParams, n) for n in ("c", "alpha", "q0")), None,
              book="S&B 2.7"),
    Algorithm("gradient_bandit", "Gradient bandit", "soft-max preferences", "bandit",
              ("bandit",), (from_field(bandits.AgentParams, "alpha", default=0.1,
                                       help="step size of the preferences", nullable=False),
                            from_field(bandits.AgentParams, "baseline")), None,
              book="S&B 2.8"),
    Algorithm("thompson", "Thompson sampling", "Beta posteriors, Bernoulli testbed only "
              "(beyond the book)", "bandit", ("bandit",), (), None, book="beyond the book"),
)}

# --- the common and stream parameters ----------------------------------------------------

SEED = Param("seed", "int", 0, "seed of the run's numpy Generator (runs use seed, seed+1, ...)",
             lo=0, hi=2**32 - 1)
RUNS_MF = Param("runs", "int", 1, "independent repetitions; curves are averaged", lo=1, hi=1000)
RUNS_BANDIT = from_field(bandits.BanditParams, "runs")
EVERY = Param("every", "int", 1, "keep one frame in N (the last frame always comes)", lo=1,
              hi=1_000_000)
DELAY = Param("delay_ms", "int", 0, "pause between frames, for watching", lo=0, hi=5000)
PRECISION = Param("precision", "int", 4, "decimals of floats in streams, significant "
                  "digits for delta (17: full precision)",
                  lo=0, hi=17)
TOP = (Param("env", "choice", "gridworld", "the environment", choices=tuple(ENVIRONMENTS)),
       Param("algorithm", "choice", "value_iteration", "the algorithm",
             choices=tuple(ALGORITHMS)))
STREAM = (EVERY, DELAY, PRECISION)


def run_params(env: str, algorithm: str) -> tuple[Param, ...]:
    """Every parameter a run of ``algorithm`` on ``env`` accepts, in form order."""
    alg = ALGORITHMS[algorithm]
    runs = () if alg.family == "dp" else (RUNS_BANDIT if alg.family == "bandit" else RUNS_MF,)
    return TOP + ENVIRONMENTS[env].params + alg.params + (SEED,) + runs + STREAM


def all_param_names() -> set[str]:
    names = {p.name for p in TOP + STREAM + (SEED, RUNS_MF)}
    for e in ENVIRONMENTS.values():
        names |= {p.name for p in e.params}
    for a in ALGORITHMS.values():
        names |= {p.name for p in a.params}
    return names


def describe_environments() -> list[dict]:
    return [{"name": e.name, "title": e.title, "help": e.help, "family": e.family,
             "params": [p.describe() for p in e.params],
             "algorithms": [a.name for a in ALGORITHMS.values() if e.name in a.envs]}
            for e in ENVIRONMENTS.values()]


def describe_algorithms() -> list[dict]:
    return [{"name": a.name, "title": a.title, "help": a.help, "family": a.family,
             "book": a.book, "environments": list(a.envs), "prediction": a.prediction,
             "params": [p.describe() for p in a.params]}
            for a in ALGORITHMS.values()]


def openapi_parameters() -> list[dict]:
    """Every run parameter as an OpenAPI query parameter (which ones apply depends on env and
    algorithm; /api/algorithms says)."""
    seen: dict[str, Param] = {}
    for env in ENVIRONMENTS:
        for alg, a in ALGORITHMS.items():
            if env in a.envs:
                for p in run_params(env, alg):
                    seen.setdefault(p.name, p)
    return [{"name": p.name, "in": "query", "required": False, "schema": p.schema(),
             "description": p.help} for p in seen.values()]

