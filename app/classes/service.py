"""What the class API does, whatever the store: make a class, move its cursor, let students
join, ask, close and reveal questions, take and grade answers, export. The routes are thin
over this; the store keeps the data; app.classes.truth computes the answers."""

from __future__ import annotations

import csv
import io
import json
import threading
import time
from collections.abc import Callable
from dataclasses import asdict
from typing import Any

from app.classes import truth
from app.classes.model import (
    KINDS,
    PAGES,
    ClassError,
    Cursor,
    checked_choices,
    checked_name,
    checked_prompt,
    key_hash,
    key_matches,
    new_code,
    new_key,
    new_token,
    normal_code,
)
from app.classes.store import Closed, Event, Store, open_store
from app.settings import Settings

PRESENT_SECONDS = 30.0  # a student whose stream was seen this recently is connected


class NotFound(LookupError):
    """No such class (or it expired), or no such question: 404."""


class Forbidden(PermissionError):
    """A teacher's action without the class's key: 403."""


class Classes:
    def __init__(self, settings: Settings):
        self.settings = settings
        self._store: Store | None = None
        self._lock = threading.Lock()
        # Called (from a worker thread) with each event this process writes: its own students
        # get it at once, not at the store's next look (the other workers' watches see it).
        self.published: Callable[[Event], None] = lambda event: None

    @property
    def store(self) -> Store:
        if self._store is None:
            with self._lock:
                if self._store is None:
                    self._store = open_store(self.settings)
        return self._store

    def close(self) -> None:
        if self._store is not None:
            self._store.close()
            self._store = None

    @property
    def idle(self) -> float:
        return self.settings.class_idle_seconds

    # -- classes --------------------------------------------------------------------------------

    def create(self, body: Any) -> dict:
        if not isinstance(body, dict):
            raise ClassError("body", "the body is a JSON object {page, query}")
        page = body.get("page", "lab")
        if page not in PAGES:
            raise ClassError("page", f"page must be one of {', '.join(PAGES)}")
        query = truth.checked_query(page, body.get("query", ""), self.settings)
        key = new_key()
        for attempt in range(20):
            code = new_code(5 if attempt < 10 else 6)
            record = {"code": code, "page": page, "query": query, "key_hash": key_hash(key),
                      "cursor": asdict(Cursor()), "created": time.time()}
            if self.store.create(record, self.settings.max_classes, self.idle):
                break
        else:
            raise ClassError("code", "no free class code was found; try again")
        urls = {"student_url": f"/class/{code}", "teacher_url": f"/class/{code}/teach",
                "projector_url": f"/class/{code}/projector"}
        return {"code": code, "teacher_key": key, **urls}

    def find(self, code: str) -> dict:
        found = self.store.get(normal_code(code), self.idle) if code else None
        if found is None:
            raise NotFound(f"there is no class {code!r} (the code is wrong, or the class ended)")
        return found

    def teacher(self, code: str, key: str | None) -> dict:
        found = self.find(code)
        if not key_matches(key, found["key_hash"]):
            raise Forbidden("this needs the class's teacher key (header X-Teacher-Key)")
        return found

    def is_teacher(self, found: dict, key: str | None) -> bool:
        return key_matches(key, found["key_hash"])

    def presence(self, code: str) -> tuple[int, int]:
        """(connected, following): students whose streams are open, and of those the ones
        who follow the teacher."""
        cutoff = time.time() - PRESENT_SECONDS
        present = [s for s in self.store.students(code).values() if s["seen"] >= cutoff]
        return len(present), sum(s["following"] for s in present)

    def public_state(self, found: dict, version: int | None = None) -> dict:
        """The class as anyone may see it (no key)."""
        code = found["code"]
        connected, following = self.presence(code)
        questions = self.store.questions(code)
        return {"code": code, "page": found["page"], "query": found["query"],
                "cursor": found["cursor"], "version": found["version"] if version is None
                else version, "students": connected, "following": following,
                "question": self._public(questions[-1], code, None) if questions else None}

    def state(self, code: str) -> dict:
        return self.public_state(self.find(code))

    def set_cursor(self, code: str, key: str | None, body: Any) -> dict:
        found = self.teacher(code, key)
        cursor = asdict(Cursor.checked(body, Cursor(**found["cursor"])))
        event = self.store.append(found["code"], "state", lambda eid: self.public_state(
            {**found, "cursor": cursor}, eid), cursor=cursor)
        self.published(event)
        return json.loads(event.data)

    def state_event(self, code: str) -> Event:
        """The class's state now, as the event a stream starts with."""
        found = self.find(code)
        data = self.public_state(found)
        return Event(found["code"], found["version"], "state", json.dumps(data))

    # -- students -------------------------------------------------------------------------------

    def join(self, code: str, body: Any) -> dict:
        found = self.find(code)
        if body is None:
            body = {}
        if not isinstance(body, dict):
            raise ClassError("body", "the body is a JSON object {name?}")
        name = checked_name(body.get("name"))
        token = new_token()
        self.store.add_student(found["code"], token, name, time.time(),
                               self.settings.max_students)
        return {"student": token}

    def follow(self, code: str, body: Any) -> dict:
        """A student follows the teacher or wanders (``following``), or gives a name."""
        found = self.find(code)
        if not isinstance(body, dict) or not isinstance(body.get("student"), str):
            raise ClassError("student", "student must be a token from POST .../students")
        token, out = body["student"], {}
        if "following" in body:
            if not isinstance(body["following"], bool):
                raise ClassError("following", "following must be true or false")
            if not self.store.set_following(found["code"], token, body["following"]):
                raise ClassError("student", "student must be a token from POST .../students")
            out["following"] = body["following"]
        if "name" in body:
            name = checked_name(body["name"])
            if not self.store.rename(found["code"], token, name):
                raise ClassError("student", "student must be a token from POST .../students")
            out["name"] = name
        if not out:
            raise ClassError("following", "give following (true or false) or name")
        return out

    # -- questions ------------------------------------------------------------------------------

    def ask(self, code: str, key: str | None, body: Any) -> dict:
        found = self.teacher(code, key)
        if not isinstance(body, dict):
            raise ClassError("body", "the body is a JSON object {kind, state?, choices?, "
                             "prompt?, correct?}")
        unknown = set(body) - {"kind", "state", "choices", "prompt", "correct"}
        if unknown:
            name = sorted(unknown)[0]
            raise ClassError(name, f"unknown question field {name!r}")
        kind = body.get("kind")
        if kind not in KINDS:
            raise ClassError("kind", f"kind must be one of {', '.join(KINDS)}")
        frame = found["cursor"]["frame"]
        question: dict[str, Any] = {"kind": kind, "frame": frame, "asked": time.time(),
                                    "state": None, "choices": None, "correct": None}
        if kind == "choice":
            question["choices"], question["correct"] = checked_choices(
                body.get("choices"), body.get("correct"))
            question["truth"] = None
        else:
            if found["page"] != "lab":
                raise ClassError("kind", "a computed question needs a class on one run (a "
                                 "lab page); ask a choice question here")
            t = truth.truth(kind, found["query"], frame, body.get("state"), self.settings)
            question["truth"] = t
            question["state"] = body.get("state") if kind != "yes_no" else None
            question["state_name"] = t.get("state_name")
            question["choices"] = t.get("choices") or (["yes", "no"] if kind == "yes_no"
                                                       else None)
        default = truth.PROMPTS[kind].format(state=question.get("state_name") or "s")
        question["prompt"] = checked_prompt(body.get("prompt"), default)
        qid, event = self.store.add_question(
            found["code"], question, self.settings.max_questions,
            lambda qid, eid: self._public({**question, "id": qid, "status": "open"},
                                          found["code"], None, answered=0))
        self.published(event)
        return {"id": qid}

    def _question(self, code: str, qid: int) -> dict:
        for q in self.store.questions(code):
            if q["id"] == qid:
                return q
        raise NotFound(f"this class has no question {qid}")

    def set_status(self, code: str, key: str | None, qid: int, status: str) -> dict:
        found = self.teacher(code, key)
        q = self._question(found["code"], qid)
        if status == "closed" and q["status"] != "open":
            return self._public(q, found["code"], None)
        kind = "reveal" if status == "revealed" else "question"
        revealed = {**q, "status": status}
        self.published(self.store.set_status(found["code"], qid, status, lambda eid: (
            kind, self._public(revealed, found["code"], None))))
        return self._public(revealed, found["code"], None)

    def answer(self, code: str, qid: int, body: Any) -> dict:
        found = self.find(code)
        q = self._question(found["code"], qid)
        if not isinstance(body, dict):
            raise ClassError("body", "the body is a JSON object {student, answer}")
        student = body.get("student")
        if not isinstance(student, str) or student not in self.store.students(found["code"]):
            raise ClassError("student", "student must be a token from POST .../students")
        if q["status"] != "open":
            raise ClassError("answer", "the question is closed: it takes no more answers")
        value, correct = truth.graded(q["kind"], q, body.get("answer"), q.get("choices") or [])
        try:
            self.store.answer(found["code"], qid, student, value, correct, time.time())
        except Closed:
            raise ClassError("answer", "the question is closed: it takes no more answers") \
                from None
        return {"question": qid, "answer": value}

    def question(self, code: str, qid: int, key: str | None = None,
                 student: str | None = None) -> dict:
        found = self.find(code)
        q = self._question(found["code"], qid)
        return self._public(q, found["code"], student, teacher=self.is_teacher(found, key))

    def _public(self, q: dict, code: str, student: str | None, *, teacher: bool = False,
                answered: int | None = None) -> dict:
        """A question as a student sees it (counts and the answer only once revealed), or as
        the teacher does (``teacher``: always)."""
        out = {k: q.get(k) for k in ("id", "kind", "prompt", "state", "state_name", "frame",
                                     "choices", "status")}
        answers = self.store.answers(code, q["id"]) if answered is None else []
        out["answered"] = len(answers) if answered is None else answered
        if student is not None:
            mine = next((a for a in answers if a["student"] == student), None)
            out["mine"] = None if mine is None else {"answer": mine["answer"]}
            if mine is not None and q["status"] == "revealed":
                out["mine"]["correct"] = mine["correct"]
        if q["status"] == "revealed" or teacher:
            out["answer"] = self._truth_public(q)
            out["counts"] = self._counts(q, answers)
            out["correct"] = sum(1 for a in answers if a["correct"])
        return out

    @staticmethod
    def _truth_public(q: dict) -> dict:
        t = q.get("truth")
        if t is None:  # a choice question: the teacher's mark, or no right answer
            right = None if q.get("correct") is None else q["choices"][q["correct"]]
            return {"value": right, "accepted": None if right is None else [right],
                    "wrong": []}
        return {"value": t["answer"], "accepted": t.get("accepted"),
                "tolerance": t.get("tolerance"), "wrong": t.get("wrong", []),
                "frame": t.get("frame"), "episode": t.get("episode"),
                "ends_in": t.get("ends_in")}

    @staticmethod
    def _counts(q: dict, answers: list[dict]) -> list[dict]:
        """The class's distribution: one bucket per distinct answer (numbers to the
        tolerance's decimals), each saying if it is right and which mistake it looks like."""
        t = q.get("truth") or {}
        tolerance = t.get("tolerance")
        buckets: dict[str, dict] = {}
        for a in answers:
            label = truth.answer_key(q["kind"], a["answer"], tolerance)
            b = buckets.setdefault(label, {"answer": label, "count": 0,
                                           "correct": a["correct"], "mistake": None})
            b["count"] += 1
            if q["kind"] == "value" and not a["correct"]:
                b["mistake"] = next((w["name"] for w in t.get("wrong", [])
                                     if abs(w["value"] - a["answer"]) <= tolerance), None)
        order = q.get("choices") or []
        return sorted(buckets.values(), key=lambda b: (
            order.index(b["answer"]) if b["answer"] in order else len(order),
            float(b["answer"]) if q["kind"] == "value" else 0))

    # -- export ---------------------------------------------------------------------------------

    def export(self, code: str, key: str | None) -> dict:
        found = self.teacher(code, key)
        students = self.store.students(found["code"])
        number = {t: i for i, t in enumerate(sorted(students, key=lambda t: students[t]
                                                    ["joined"]), 1)}
        answers = self.store.answers(found["code"])
        questions = []
        for q in self.store.questions(found["code"]):
            mine = [a for a in answers if a["question"] == q["id"]]
            questions.append({
                **{k: q.get(k) for k in ("id", "kind", "prompt", "state", "state_name",
                                         "frame", "choices", "status", "asked")},
                "true_answer": self._truth_public(q),
                "answers": [{"student": number.get(a["student"]),
                             "name": students.get(a["student"], {}).get("name"),
                             "answer": a["answer"], "correct": a["correct"], "at": a["at"]}
                            for a in mine]})
        return {"code": found["code"], "page": found["page"], "query": found["query"],
                "created": found["created"], "students": len(students),
                "questions": questions}

    @staticmethod
    def export_csv(data: dict) -> str:
        out = io.StringIO()
        w = csv.writer(out)
        w.writerow(["question", "kind", "prompt", "state", "frame", "true_answer", "student",
                    "name", "answer", "correct", "answered_at"])
        for q in data["questions"]:
            t = q["true_answer"]
            right = " or ".join(t["accepted"]) if t.get("accepted") else t.get("value")
            for a in q["answers"] or [{}]:
                w.writerow([q["id"], q["kind"], q["prompt"], q.get("state_name") or "",
                            q["frame"], "" if right is None else right, a.get("student", ""),
                            _cell(a.get("name") or ""), a.get("answer", ""),
                            "" if a.get("correct") is None else a["correct"],
                            a.get("at", "")])
        return out.getvalue()


def _cell(text: str) -> str:
    """A student's name in a spreadsheet: one starting like a formula is quoted as text."""
    return "'" + text if text[:1] in ("=", "+", "-", "@", "\t", "\r") else text
