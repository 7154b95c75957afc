"""The true answer of a class question, computed from the run (never typed when it can be),
and the grading of a student's answer against it.

A run is a pure function of its query, so the server replays it (app.runner.Run, the same
frames as /api/runs/stream) to the frame after the one shown and reads the answer there:
V(s) for a value question, the greedy actions for an action question, the end of the episode
in progress for a yes/no question. The common wrong answers of a value question come from the
update's own terms (rl_core's explain, through Run.explain), recomputed with the mistake made.
"""

from __future__ import annotations

import json
import math
from typing import Any
from urllib.parse import parse_qsl

from starlette.datastructures import QueryParams

from app.classes.model import ClassError
from app.runner import Run, RunTimeout
from app.settings import Settings
from app.spec import RunSpec, SpecError, parse, single_values
from rl_core.core import mistakes
from rl_core.core.view import GOAL

PROMPTS = {"value": "What will V(s) be after the next backup, for s = {state}?",
           "action": "Which action will the greedy policy take in s = {state}?",
           "yes_no": "Will this episode reach the goal?",
           "choice": "Which one?"}


def run_spec(query: str, settings: Settings, **override: Any) -> RunSpec:
    """The run of a class's query (a lab's), with stream options overridden."""
    raw = single_values(QueryParams(query))
    raw.update({k: str(v) for k, v in override.items()})
    return parse(raw, settings)


def checked_query(page: str, query: str, settings: Settings) -> str:
    """The class's run query as the teacher's page gave it, checked: a lab's must be a valid
    run (the error names the run parameter); a comparison's or a study's is kept as given."""
    if not isinstance(query, str) or len(query) > 20_000:
        raise ClassError("query", "query must be the page's query string (at most 20000 "
                         "characters)")
    query = query.lstrip("?")
    if any(ord(c) < 32 for c in query):
        raise ClassError("query", "query must not hold control characters")
    if page == "lab":  # its canonical form: the same run, and no form's marks
        try:
            raw = {k: v for k, v in single_values(QueryParams(query)).items()
                   if k != "submitted"}
            return parse(raw, settings).query()
        except SpecError as e:
            raise ClassError("query", f"query: {e.detail()[0]['msg']}") from None
    else:
        parse_qsl(query, strict_parsing=False)
    return query


class Tables:
    """A client's view of a run's tables, rebuilt frame by frame (whole arrays or changed
    rows, as app.encoder writes them)."""

    def __init__(self) -> None:
        self.V: list | None = None
        self.pi: list | None = None
        self.Q: list | None = None

    def apply(self, frame: dict) -> None:
        for name in ("V", "pi", "Q"):
            if name in frame:
                setattr(self, name, list(frame[name]))
            elif "d" + name in frame and getattr(self, name) is not None:
                table = getattr(self, name)
                for s, value in frame["d" + name]:
                    table[s] = value

    def copy(self) -> Tables:
        out = Tables()
        out.V, out.pi, out.Q = (None if t is None else list(t) for t in (self.V, self.pi, self.Q))
        return out


def frames_around(run: Run, frame: int) -> tuple[Tables, Tables, dict, dict | None]:
    """The tables at ``frame`` and at ``frame + 1``, and those two frames (a frame 0 is the
    moment before the first: empty tables, no frame)."""
    tables, shown, shown_frame = Tables(), Tables(), None
    for fid, js in run.frames():
        f = json.loads(js)
        tables.apply(f)
        if fid == frame:
            shown, shown_frame = tables.copy(), f
        if fid == frame + 1:
            return shown, tables, f, shown_frame
    raise ClassError("frame", f"the run ends at frame {frame if frame else 0}: there is no next "
                     "frame to ask about")


def _number(v: Any) -> float:
    return -math.inf if v is None else float(v)


def shown_decimals(magnitude: float) -> int:
    """Decimals the grid shows for a value of this size (as the lab draws it)."""
    return 0 if magnitude >= 100 else 1 if magnitude >= 10 else 2


def value_tolerance(values: list[float], precision: int) -> float:
    """How far an answer may be from the true V(s): a student works from values the grid shows
    rounded to d decimals (each input off by up to half a unit; a backup's weights sum to at
    most 1, and the discount is at most 1) and rounds the result to d decimals: one unit of
    the d-th decimal. Never finer than the frame's own rounding."""
    magnitude = max((abs(v) for v in values if math.isfinite(v)), default=0.0)
    return max(10.0 ** -shown_decimals(magnitude), 0.5 * 10.0 ** -precision)


def state_name(run: Run, state: int) -> str:
    named = getattr(run.problem, "state_name", None)  # the MDP's own name of a state
    if named is not None:
        return named(state)
    labels = run.env.get("state_labels") or run.env.get("states") or []
    label = labels[state] if state < len(labels) else state
    return "(" + ", ".join(map(str, label)) + ")" if isinstance(label, list) else str(label)


def checked_state(run: Run, raw: Any) -> int:
    n = len(run.env.get("states") or ())  # the states' labels, in V's order
    if not n:
        raise ClassError("kind", "this run has no states to ask about (ask a choice question)")
    if isinstance(raw, bool) or not isinstance(raw, int) or not 0 <= raw < n:
        raise ClassError("state", f"state must be a state index, 0 to {n - 1}")
    return raw


def truth(kind: str, query: str, frame: int, state: Any, settings: Settings) -> dict:
    """The computed answer of a question of ``kind`` about ``state`` at ``frame`` of the run
    of ``query``: {"answer", "accepted"?, "tolerance"?, "wrong", "frame", "state_name"?}."""
    try:
        run = Run(run_spec(query, settings), settings)
        if kind == "value":
            return _value(run, frame, checked_state(run, state))
        if kind == "action":
            return _action(run, frame, checked_state(run, state))
        return _reaches_goal(query, run, frame, settings)
    except RunTimeout as e:
        raise ClassError("frame", f"the replay to this frame took too long: {e}") from None


def _value(run: Run, frame: int, s: int) -> dict:
    before, after, _, _ = frames_around(run, frame)
    if after.V is None:
        raise ClassError("kind", "this run shows no V(s): ask another kind of question")
    true = float(after.V[s])
    old = None if before.V is None else float(before.V[s])
    precision = run.spec["precision"]
    wrong, inputs = [], [true] + ([old] if old is not None else [])
    update = mistakes.of_update(Run(run.spec, run.settings).explain(s, frame + 1))
    loose = 0.5 * 10.0 ** -precision + 1e-9  # the frame rounds V to ``precision`` decimals
    if update and (shown := _as_v(update, after, s, loose)) is not None and \
            abs(shown(update["new"]) - true) <= loose:  # this update made the next V(s)
        wrong = [{**m, "value": shown(m["value"])} for m in update["mistakes"]]
        inputs += update["read"]
    tolerance = value_tolerance(inputs, precision)
    if old is not None:
        wrong.append({"name": "used the old value", "value": old})
    named, seen = [], [true]
    for w in wrong:  # a mistake that gives the right number (or another's) is not named
        if all(abs(w["value"] - v) > tolerance for v in seen):
            named.append({"name": w["name"], "value": round(w["value"], precision)})
            seen.append(w["value"])
    return {"answer": true, "tolerance": tolerance, "wrong": named, "frame": frame + 1,
            "state_name": state_name(run, s)}


def _as_v(update: dict, after: Tables, s: int, loose: float):
    """How a value the update writes shows as V(s): itself (it writes V), or the greedy max
    of Q's row with it in the update's action (it writes Q). None if the next frame's Q does
    not hold the update's value (it is another update)."""
    if update["table"] == "V":
        return lambda value: value
    if after.Q is None:
        return None
    row = [_number(q) for q in after.Q[s]]
    if abs(row[update["action"]] - update["new"]) > loose:
        return None

    def shown(value: float) -> float:
        return max(value if a == update["action"] else q for a, q in enumerate(row))
    return shown


def _action(run: Run, frame: int, s: int) -> dict:
    _, after, _, _ = frames_around(run, frame)
    labels = run.env.get("action_labels") or []
    row = after.Q[s] if after.Q is not None else after.pi[s] if after.pi is not None else None
    if row is None or not labels:
        raise ClassError("kind", "this run has no policy to ask about")
    values = [_number(v) for v in row]
    best = max(values)
    if not math.isfinite(best):
        raise ClassError("state", "no action is allowed in this state")
    accepted = [labels[a] for a, v in enumerate(values) if v >= best - 1e-12]  # ties: all
    return {"answer": " or ".join(accepted), "accepted": accepted, "wrong": [],
            "frame": frame + 1, "state_name": state_name(run, s), "choices": list(labels)}


def _reaches_goal(query: str, run: Run, frame: int, settings: Settings) -> dict:
    kinds = run.env.get("cell_kinds") or []
    if GOAL.name not in kinds:  # the goal cells rl_core's view contract declares
        raise ClassError("kind", "this environment has no goal to reach")
    episode = None
    for fid, js in run.frames():
        if fid == max(frame, 1):
            f = json.loads(js)
            # At an episode's end frame (or before the first frame) the next episode counts.
            episode = f["iteration"] + (1 if f["kind"] == "episode" and frame else 0)
            break
    if episode is None:
        raise ClassError("frame", "the run ends before this frame")
    # The same run, step by step (its draws do not depend on the snapshots kept): through
    # the algorithm's own parameter that can make a snapshot of every step.
    per_step = next((p.name for p in run.alg.params if p.choices and "step" in p.choices), None)
    if per_step is None:
        raise ClassError("kind", "this run has no episodes to ask about")
    steps = Run(run_spec(query, settings, **{per_step: "step", "every": 1}), settings)
    for _, js in steps.frames():
        f = json.loads(js)
        if f["iteration"] < episode:
            continue
        tr = f.get("tr")
        if f["kind"] == "step" and tr and tr.get("terminated"):
            reached = kinds[tr["s_next"]] == GOAL.name
            return {"answer": "yes" if reached else "no", "wrong": [], "frame": None,
                    "episode": episode, "ends_in": state_name(steps, tr["s_next"])}
        if f["kind"] == "episode" and f["iteration"] >= episode:
            return {"answer": "no", "wrong": [], "frame": None, "episode": episode,
                    "ends_in": None}  # cut at its step budget
    raise ClassError("frame", "the run ends before another episode")


def graded(kind: str, question: dict, raw: Any, action_labels: list[str]
           ) -> tuple[Any, bool | None]:
    """A student's answer checked against the question's kind (ClassError naming "answer"),
    and whether it is right (None: the question has no right answer)."""
    t = question.get("truth") or {}
    if kind == "value":
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
            raise ClassError("answer", "answer must be a number (this question asks for V(s))")
        value = float(raw)
        return value, abs(value - t["answer"]) <= t["tolerance"]
    if kind == "action":
        if raw not in action_labels:
            raise ClassError("answer", "answer must be one of the environment's actions: "
                             + ", ".join(action_labels))
        return raw, raw in t["accepted"]
    if kind == "yes_no":
        if raw is True or raw is False:
            raw = "yes" if raw else "no"
        if raw not in ("yes", "no"):
            raise ClassError("answer", "answer must be 'yes' or 'no'")
        return raw, raw == t["answer"]
    choices = question["choices"]
    if isinstance(raw, int) and not isinstance(raw, bool) and 0 <= raw < len(choices):
        raw = choices[raw]
    if raw not in choices:
        raise ClassError("answer", "answer must be one of the choices: " + ", ".join(choices))
    correct = question.get("correct")
    return raw, None if correct is None else raw == choices[correct]


def answer_key(kind: str, answer: Any, tolerance: float | None) -> str:
    """The bucket of the class's distribution an answer falls in (numbers to the
    tolerance's decimals)."""
    if kind == "value":
        decimals = max(0, -math.floor(math.log10(tolerance))) if tolerance else 2
        return f"{answer:.{decimals}f}"
    return str(answer)
