"""Where classes live: the interface every store offers, and the choice of store from the
settings (SQLite in the data directory unless RLC_CLASS_STORE is a redis:// URL).

A class changes through events (``state``, ``question``, ``reveal``) with ids 1, 2, ... per
class; the class's ``version`` is its last event's id. Every worker of a server, and every
server sharing a store, hands its students the events of the store's ``watch``: the store
says how they travel (a version poll for SQLite, pub/sub for Redis).
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.settings import Settings


class Full(Exception):
    """A limit (classes, students, questions) is reached: the API answers 429 or 503."""

    def __init__(self, message: str, status: int = 429):
        super().__init__(message)
        self.status = status


class Closed(Exception):
    """The question takes no more answers."""


@dataclass(frozen=True)
class Event:
    code: str
    id: int
    kind: str  # state | question | reveal
    data: str  # JSON


Watcher = Callable[[list[Event] | None], None]  # None: events may have been missed, re-read


class Store(ABC):
    """The classes, their students, questions, answers and events."""

    @abstractmethod
    def create(self, record: dict, max_classes: int, idle: float) -> bool:
        """Add a class (``record``: code, page, query, key_hash, cursor, created); False if
        its code is taken. Full when ``max_classes`` live ones exist already."""

    @abstractmethod
    def get(self, code: str, idle: float) -> dict | None:
        """The class (code, page, query, key_hash, cursor, version, touched), or None if
        unknown or idle for longer than ``idle`` seconds."""

    @abstractmethod
    def append(self, code: str, kind: str, data: Callable[[int], dict],
               cursor: dict | None = None) -> Event:
        """A new event of the class (``data`` made from its id, which is also the class's new
        version), with the new cursor if it changes."""

    @abstractmethod
    def events_after(self, code: str, after: int) -> list[Event]:
        """The class's events with ids above ``after``, in order."""

    @abstractmethod
    def add_student(self, code: str, token: str, name: str | None, at: float,
                    max_students: int) -> None:
        """A student joins (Full past ``max_students``)."""

    @abstractmethod
    def students(self, code: str) -> dict[str, dict]:
        """token -> {name, joined, following, seen}."""

    @abstractmethod
    def set_following(self, code: str, token: str, following: bool) -> bool:
        """False if there is no such student."""

    @abstractmethod
    def rename(self, code: str, token: str, name: str | None) -> bool:
        """A student's display name; False if there is no such student."""

    @abstractmethod
    def seen(self, code: str, tokens: list[str], at: float) -> None:
        """These students' streams are open at ``at`` (0: they closed)."""

    @abstractmethod
    def add_question(self, code: str, question: dict, max_questions: int,
                     event: Callable[[int, int], dict]) -> tuple[int, Event]:
        """A new question (its id 1, 2, ...), and its ``question`` event made by
        ``event(question_id, event_id)``. Full past ``max_questions``; the open question
        before it is closed."""

    @abstractmethod
    def questions(self, code: str) -> list[dict]:
        """Every question of the class, in order, with its status."""

    @abstractmethod
    def set_status(self, code: str, qid: int, status: str,
                   event: Callable[[int], tuple[str, dict]]) -> Event:
        """Close (``closed``) or reveal (``revealed``) a question, with its event."""

    @abstractmethod
    def answer(self, code: str, qid: int, student: str, answer: Any, correct: bool | None,
               at: float) -> None:
        """Record (or replace) a student's answer; Closed if the question is not open."""

    @abstractmethod
    def answers(self, code: str, qid: int | None = None) -> list[dict]:
        """{question, student, answer, correct, at} of one question or of all."""

    @abstractmethod
    def count_classes(self, idle: float) -> int:
        """Live classes."""

    @abstractmethod
    def watch(self, on_events: Watcher) -> Callable[[], None]:
        """Call ``on_events`` (from another thread) with every new event of any class, from
        now on; returns a function that stops watching."""

    def close(self) -> None:  # noqa: B027 (a store with nothing to release need not say so)
        """Release connections and threads."""


def data_dir(settings: Settings) -> Path:
    """RLC_DATA_DIR, or rl-classroom under the user's data directory (XDG_DATA_HOME, by
    default ~/.local/share)."""
    if settings.data_dir:
        return Path(settings.data_dir).expanduser()
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local",
                                                           "share")
    return Path(base) / "rl-classroom"


def open_store(settings: Settings) -> Store:
    """The store the settings name. The Redis client is imported only for a redis:// URL, so
    one machine with SQLite needs nothing else installed."""
    url = settings.class_store
    if url.startswith(("redis://", "rediss://", "unix://")):
        from app.classes.redisstore import RedisStore

        return RedisStore(url)
    if url and url != "sqlite":
        raise ValueError(f"RLC_CLASS_STORE must be empty, 'sqlite' or a redis:// URL; got "
                         f"{url!r}")
    from app.classes.sqlitestore import SQLiteStore

    return SQLiteStore(data_dir(settings) / "classes.sqlite3")
