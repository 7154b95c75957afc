"""Challenges: lessons that set a goal instead of showing an answer (choose the discount, the
noise and the living reward so that the optimal policy takes the near exit, the risky way),
checked by the server from the exact model: the greedy roll-out of the planning solution
for the parameters a student chose (rl_core's ``rollout`` of a planning result).

The challenges themselves are data (app/challenges_data.py, as the lessons are); this module
knows no environment, algorithm or parameter by name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlencode

from app.compute import finish
from app.runner import Run
from app.settings import Settings
from app.spec import SpecError, parse

FRAGMENT = "challenge"  # the lab's URL fragment flag that shows one: #challenge=<id>
NEIGHBOURS = ((-1, 0), (0, 1), (1, 0), (0, -1))
SETTLED = ("converged", "policy_stable")  # a planning run that found its solution


@dataclass(frozen=True)
class Solution:
    """The planning solution of a challenge's run: its status, its greedy roll-out
    (``path``, ``reach``, ``expected_steps``, ``note``) and its world's description."""

    status: str
    rollout: Mapping[str, Any]
    env: Mapping[str, Any]

    @property
    def path(self) -> list[int]:
        return list(self.rollout["path"])

    @property
    def reach(self) -> dict[int, float]:
        """Terminal state -> the probability that an episode ends there."""
        return {int(j): float(p) for j, p in self.rollout["reach"]}

    @property
    def ends(self) -> float:
        """The probability that an episode ends at all."""
        return sum(self.reach.values())

    def cell(self, s: int) -> tuple[int, int]:
        return divmod(s, self.env["shape"][1])

    def state(self, cell: tuple[int, int]) -> int:
        return cell[0] * self.env["shape"][1] + cell[1]

    def name(self, s: int) -> str:
        return "({}, {})".format(*self.cell(s))

    def kind(self, s: int) -> str:
        return self.env["cell_kinds"][s]

    def beside(self, s: int, kind: str) -> bool:
        """Whether a neighbouring cell (up, right, down, left) of ``s`` is of ``kind``."""
        rows, cols = self.env["shape"]
        r, c = self.cell(s)
        return any(0 <= r + dr < rows and 0 <= c + dc < cols
                   and self.kind((r + dr) * cols + c + dc) == kind for dr, dc in NEIGHBOURS)

    def walk(self) -> str:
        """The greedy path in words: its cells, and how it stops."""
        path = self.path
        cells = " \u2192 ".join(self.name(s) for s in path)
        if path[-1] in path[:-1]:
            return f"the greedy path {cells} comes back to {self.name(path[-1])} and loops"
        return f"the greedy path {cells} ends there"


@dataclass(frozen=True)
class Challenge:
    """A goal on a starting run: ``free`` names the parameters a student may change (the
    others keep the starting query's values), ``solve`` the values the check solves with
    (a tight tolerance, a budget of sweeps), ``check`` a predicate on the solution: None when the
    goal is met, else what the greedy roll-out did instead; ``met`` says what it did when met
    (a function of the solution too)."""

    id: str
    title: str
    goal: str
    query: tuple[tuple[str, object], ...]
    free: tuple[str, ...]
    check: Callable[[Solution], str | None] = field(repr=False)
    met: Callable[[Solution], str] = field(repr=False)
    solve: tuple[tuple[str, object], ...] = ()

    @property
    def start(self) -> str:
        return urlencode([(k, str(v).lower() if isinstance(v, bool) else v)
                          for k, v in self.query])

    @property
    def url(self) -> str:
        return f"/lab?{self.start}#{FRAGMENT}={self.id}"

    def describe(self) -> dict:
        return {"id": self.id, "title": self.title, "goal": self.goal, "query": self.start,
                "lab": self.url, "free": list(self.free)}


def solve(challenge: Challenge, raw: Mapping[str, Any], settings: Settings) -> Solution:
    """The planning solution of the challenge's run with ``raw`` (the run's parameters): the
    free ones as given, every other as the starting query has it (given with another value:
    a SpecError naming it)."""
    start = dict(challenge.query)
    first = parse(start, settings)
    asked = parse({**start, **raw}, settings)
    for key in raw:
        if key not in challenge.free and asked.get(key) != first.get(key):
            raise SpecError(key, f"{key} is fixed in this challenge (at {first.get(key)}); "
                            f"change {', '.join(challenge.free)}", raw[key])
    chosen = {k: v for k, v in raw.items() if k in challenge.free}
    spec = parse({**start, **chosen, **dict(challenge.solve)}, settings)
    run = finish(Run(spec, settings))
    result = run.result()
    return Solution(result["status"], result.get("rollout") or {}, result["env"])


def check(challenge: Challenge, raw: Mapping[str, Any], settings: Settings) -> dict:
    """``{"met": bool, "why": ...}``: whether the greedy roll-out of the solution meets the
    challenge's goal, and what it did (instead, when it does not)."""
    solution = solve(challenge, raw, settings)
    if solution.status not in SETTLED or not solution.rollout:
        status = solution.status.replace("_", " ")
        return {"met": False, "why": f"The values did not settle ({status}): with these "
                "rewards they grow without end, so there is no optimal policy to follow; "
                "try a smaller discount."}
    why = challenge.check(solution)
    return {"met": why is None, "why": challenge.met(solution) if why is None else why}
