"""The parameters the Monte Carlo and TD methods (S&B chapters 5 and 6) share, their curves,
the rules their values must keep, and epsilon's schedule over episodes."""

from __future__ import annotations

from types import SimpleNamespace

from rl_core.core.protocol import PER_RUN_WINDOW, Curve, Overlay, Param, ParamError

GAMMA = Param("gamma", "float", 1.0, "discount factor", lo=0.0, hi=1.0, symbol="γ")
ALPHA = Param("alpha", "float", 0.1, "step size with the constant schedule (1/n ignores it)",
              lo=0.0, hi=1.0, lo_open=True, symbol="α")
ALPHA_SCHEDULE = Param("alpha_schedule", "choice", "constant", "step size: constant alpha, or "
                       "1/n per (s, a) (sample averages)", choices=("constant", "1/n"))
EPSILON = Param("epsilon", "float", 0.1, "exploration: probability of a random action",
                lo=0.0, hi=1.0, symbol="ε")
EPSILON_SCHEDULE = Param("epsilon_schedule", "choice", "constant", "epsilon over episodes: "
                         "constant, linear or exponential decay down to epsilon_min",
                         choices=("constant", "linear", "exponential"))
EPSILON_MIN = Param("epsilon_min", "float", 0.01, "floor of a decaying epsilon", lo=0.0, hi=1.0)
EPSILON_DECAY = Param("epsilon_decay", "float", 0.5, "linear: fraction of the episodes to reach "
                      "the floor; exponential: factor per episode is (1 - epsilon_decay / 100)",
                      lo=0.0, hi=1.0, lo_open=True)
Q0 = Param("q0", "float", 0.0, "initial value of every Q(s, a): optimistic if high",
           lo=-1e6, hi=1e6, symbol="Q₁")
V0 = Q0.but(help="initial value of every V(s)")
EPISODES = Param("episodes", "int", 200, "episodes to run", lo=1, hi=1_000_000)
MAX_STEPS = Param("max_steps", "int", None, "step limit per episode (a cut is truncation); "
                  "empty: the environment's own", lo=1, hi=1_000_000, nullable=True)
FIRST_VISIT = Param("first_visit", "bool", True, "first-visit (else every-visit) Monte Carlo")
GRANULARITY = Param("granularity", "choice", "episode", "a snapshot per step or per episode",
                    choices=("step", "episode"))
BATCH = Param("batch", "bool", False, "batch updating (S&B 6.3): after each episode, V is what "
              "sweeping every episode so far with a small alpha converges to")
POLICY = Param("policy", "text", "random", "the policy to evaluate: one of the environment's "
               "(random: equiprobable; Blackjack: stick_20)")
RUNS = Param("runs", "int", 1, "independent repetitions; curves are averaged", lo=1, hi=1000)
HIDDEN = (PER_RUN_WINDOW,)  # a study's window: each run's means over it (see ``repeat``)

CONTROL = (GAMMA, ALPHA, ALPHA_SCHEDULE, EPSILON, EPSILON_SCHEDULE, EPSILON_MIN, EPSILON_DECAY,
           Q0, EPISODES, MAX_STEPS, GRANULARITY)
PREDICTION = (GAMMA, ALPHA, ALPHA_SCHEDULE, V0, EPISODES, MAX_STEPS, GRANULARITY, BATCH,
              POLICY)
MC_ALPHA_SCHEDULE = ALPHA_SCHEDULE.but(default="1/n", help="step size: constant alpha, or 1/n "
                                       "per (s, a) (sample averages, as in the book's boxes)")

RETURN_CURVES = (Curve("episode_return", "return", "episode", smooth=True),
                 Curve("episode_length", "steps", "episode", panel="lower"))
# its own panel: an error and a return are not read on one axis
ERROR_CURVES = (Curve("rms_error", "RMS error (vs exact v_π)", "episode", panel="error"),)
COUNTERS = {"episodes": "iteration", "steps": "step"}
VISITS = Overlay("visits", "visits", "how often each action was taken in each state so far, "
                 "and the moves of the episode shown (a single run's; not kept for 100 runs "
                 "or more, which run in lockstep)")
TD_ERROR = Overlay("td_error", "TD error", "each state's last TD error |δ|: where learning "
                   "still happens (a single run's)")
MC_OVERLAYS = (VISITS,)
TD_OVERLAYS = (VISITS, TD_ERROR)
DEFAULT_MAX_STEPS = 10_000


def check_budget(v, problem, limits) -> None:
    """runs x episodes within the setting RLC_MAX_EPISODES."""
    if v["episodes"] * v["runs"] > limits.max_episodes:
        raise ParamError("episodes", f"runs x episodes = {v['episodes'] * v['runs']} is over "
                         f"the limit of {limits.max_episodes} (RLC_MAX_EPISODES)", v["episodes"])


def check_policy(v, problem, limits, name: str = "policy") -> None:
    """The named policy is one the problem has."""
    if v[name] not in problem.policy_names:
        raise ParamError(name, f"{name} must be one of {', '.join(problem.policy_names)}; got "
                         f"{v[name]!r}", v[name])


def check_prediction(v, problem, limits) -> None:
    """The budget and the policy to evaluate."""
    check_budget(v, problem, limits)
    check_policy(v, problem, limits)


def epsilon_at(p: SimpleNamespace, episode: int) -> float:
    """epsilon for episode 1, 2, ... under the schedule."""
    if p.epsilon_schedule == "constant":
        return p.epsilon
    if p.epsilon_schedule == "linear":
        span = max(1.0, p.epsilon_decay * p.episodes)
        frac = min(1.0, (episode - 1) / span)
        return max(p.epsilon_min, p.epsilon + frac * (p.epsilon_min - p.epsilon))
    return max(p.epsilon_min, p.epsilon * (1 - p.epsilon_decay / 100) ** (episode - 1))
