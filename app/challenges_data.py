"""The challenges (data, as the lessons are): a goal, a starting run, the parameters a student
may change, and the check on the greedy roll-out of the exact planning solution.

The exits grid is the Berkeley "discount grid" exercise in our letters: a near exit (+1)
and a far exit (+10) above a cliff of holes (-10), a start on the left.
"""

from __future__ import annotations

from collections.abc import Callable

from app.challenges import Challenge, Solution

EXITS = (("env", "gridworld"), ("map", "...../.#.../.#G#G/S..../HHHHH"),
         ("rewards", "2,2:1;2,4:10"), ("hole_reward", -10), ("step_reward", 0),
         ("algorithm", "value_iteration"), ("gamma", 0.9))
NEAR, FAR = (2, 2), (2, 4)
EXIT_NAMES = {NEAR: "the near exit (+1)", FAR: "the far exit (+10)"}
LAKE = (("env", "frozenlake"), ("algorithm", "value_iteration"), ("gamma", 0.9))
GOAL = (3, 3)
EXACT = (("theta", 1e-10), ("max_sweeps", 20_000))  # the solution the checks read


def _with(base: tuple, **changes: object) -> tuple:
    return tuple((k, changes.pop(k, v)) for k, v in base) + tuple(changes.items())


def _risky(sol: Solution) -> list[int]:
    """The cells of the greedy path after the start that are beside the cliff (a hole)."""
    return [s for s in sol.path[1:] if sol.kind(s) != "hole" and sol.beside(s, "hole")]


def _where(sol: Solution) -> str:
    """Where the greedy path ends, in the exits grid's words."""
    last = sol.cell(sol.path[-1])
    if sol.path[-1] in sol.path[:-1]:
        return sol.walk()
    if last in EXIT_NAMES:
        return f"the greedy path ends at {EXIT_NAMES[last]}"
    return f"the greedy path falls off the cliff at {sol.name(sol.path[-1])}"


def _route(sol: Solution) -> str:
    risky = _risky(sol)
    beside = (f"along the cliff ({', '.join(sol.name(s) for s in risky)})" if risky else
              "away from the cliff")
    return f"{_where(sol)}, {beside}"


def takes(exit_cell: tuple[int, int], cliff: bool) -> Callable[[Solution], str | None]:
    """The greedy path ends at ``exit_cell``, along the cliff (``cliff``) or never beside it
    after the start."""

    def check(sol: Solution) -> str | None:
        ok = sol.cell(sol.path[-1]) == exit_cell and sol.path[-1] not in sol.path[:-1]
        ok = ok and bool(_risky(sol)) == cliff
        return None if ok else f"Not yet: {_route(sol)}."

    return check


def route(sol: Solution) -> str:
    return f"Met: {_route(sol)}."


def never_ends(sol: Solution) -> str | None:
    if sol.ends < 1e-9:
        return None
    ways = ", ".join(f"{sol.name(j)} with probability {p:.3g}" for j, p in sol.reach.items())
    return f"Not yet: episodes still end ({ways}); {_where(sol)}."


def forever(sol: Solution) -> str:
    return f"Met: no episode ever ends; {sol.walk()}."


def reaches_goal(at_least: float, steps: float | None = None
                 ) -> Callable[[Solution], str | None]:
    """Episodes end at the goal with probability ``at_least`` or more (and take fewer than
    ``steps`` steps on average)."""

    def check(sol: Solution) -> str | None:
        p = sol.reach.get(sol.state(GOAL), 0.0)
        expected = sol.rollout["expected_steps"]
        if p < at_least:
            return (f"Not yet: the greedy policy reaches the goal with probability {p:.3f} "
                    f"(at least {at_least:g} wanted).")
        if steps is not None and (expected is None or expected >= steps):
            took = "never end" if expected is None else f"take {expected:.3g} steps"
            return (f"Not yet: the goal is reached with probability {p:.3f}, but episodes "
                    f"{took} on average (fewer than {steps:g} wanted).")
        return None

    return check


def lake(sol: Solution) -> str:
    p = sol.reach.get(sol.state(GOAL), 0.0)
    return (f"Met: the goal with probability {p:.3f}, after "
            f"{sol.rollout['expected_steps']:.3g} steps on average.")


FREE = ("gamma", "slip", "step_reward")
CHALLENGES: tuple[Challenge, ...] = (
    Challenge("near-exit-cliff", "The near exit, along the cliff",
              "Choose gamma, slip and the step reward so that the greedy policy takes the near "
              "exit (+1), walking along the cliff.", EXITS, FREE, takes(NEAR, True), route,
              EXACT),
    Challenge("near-exit-safe", "The near exit, away from the cliff",
              "Choose gamma, slip and the step reward so that the greedy policy takes the near "
              "exit (+1) without passing beside the cliff.", EXITS, FREE,
              takes(NEAR, False), route, EXACT),
    Challenge("far-exit-cliff", "The far exit, along the cliff",
              "Choose gamma, slip and the step reward so that the greedy policy takes the far "
              "exit (+10), walking along the cliff.", _with(EXITS, slip=0.2), FREE,
              takes(FAR, True), route, EXACT),
    Challenge("far-exit-safe", "The far exit, away from the cliff",
              "Choose gamma, slip and the step reward so that the greedy policy takes the far "
              "exit (+10) without passing beside the cliff.", EXITS, FREE, takes(FAR, False),
              route, EXACT),
    Challenge("never-exit", "Never end an episode",
              "Choose gamma, slip and the step reward so that the greedy policy avoids both "
              "exits and the cliff: no episode ever ends.", EXITS, FREE, never_ends, forever,
              EXACT),
    Challenge("lake-careful", "FrozenLake: get there four times in five",
              "On slippery ice, choose gamma so that the greedy policy reaches the goal in at "
              "least 80% of episodes.", LAKE, ("gamma",), reaches_goal(0.8), lake, EXACT),
    Challenge("lake-quick", "FrozenLake: sure and quick",
              "Choose gamma and how often the ice obeys (success_rate) so that the greedy "
              "policy reaches the goal in at least 85% of episodes, in fewer than 10 steps on "
              "average.", LAKE, ("gamma", "success_rate"), reaches_goal(0.85, 10.0), lake,
              EXACT),
)
BY_ID = {c.id: c for c in CHALLENGES}
