"""Classes in one SQLite file: WAL (readers never wait for the writer), a busy timeout, and
every write of this process through ONE writer thread that commits what has queued up in one
transaction, so a burst of 300 answers is a handful of commits, not 300 fights for the lock.

Workers of one server share the file; each watches it by polling ``PRAGMA data_version`` (it
changes when any other connection commits; reading it touches no table) every POLL seconds on
a connection of its own, and reads the new events only when it has changed.
"""

from __future__ import annotations

import json
import logging
import queue
import sqlite3
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path
from typing import Any

from app.classes.store import Closed, Event, Full, Store, Watcher

log = logging.getLogger("rl_classroom.classes")
POLL = 0.02
BATCH = 1000  # writes in one transaction at most
BUSY_MS = 10_000

# Schema migrations: MIGRATIONS[i] takes the file from version i to i + 1 (PRAGMA user_version).
MIGRATIONS = [
    """
    CREATE TABLE classes (code TEXT PRIMARY KEY, page TEXT NOT NULL, query TEXT NOT NULL,
        key_hash TEXT NOT NULL, cursor TEXT NOT NULL, version INTEGER NOT NULL DEFAULT 0,
        created REAL NOT NULL, touched REAL NOT NULL);
    CREATE INDEX classes_touched ON classes (touched);
    CREATE TABLE students (code TEXT NOT NULL, token TEXT NOT NULL, name TEXT,
        joined REAL NOT NULL, following INTEGER NOT NULL DEFAULT 1,
        seen REAL NOT NULL DEFAULT 0, PRIMARY KEY (code, token));
    CREATE TABLE questions (code TEXT NOT NULL, id INTEGER NOT NULL, body TEXT NOT NULL,
        status TEXT NOT NULL, PRIMARY KEY (code, id));
    CREATE TABLE answers (code TEXT NOT NULL, question INTEGER NOT NULL, student TEXT NOT NULL,
        answer TEXT NOT NULL, correct INTEGER, at REAL NOT NULL,
        PRIMARY KEY (code, question, student));
    CREATE TABLE events (seq INTEGER PRIMARY KEY AUTOINCREMENT, code TEXT NOT NULL,
        id INTEGER NOT NULL, kind TEXT NOT NULL, data TEXT NOT NULL);
    CREATE UNIQUE INDEX events_code_id ON events (code, id);
    """,
]
TABLES = ("students", "questions", "answers", "events")


def connect(path: Path) -> sqlite3.Connection:
    conn = sqlite3.connect(path, timeout=BUSY_MS / 1000, isolation_level=None,
                           check_same_thread=False)
    conn.execute(f"PRAGMA busy_timeout = {BUSY_MS}")
    conn.execute("PRAGMA journal_mode = WAL")
    # NORMAL in WAL: a commit is durable once the call returns against a process crash (the
    # WAL is written); only a power cut may lose the last commits.
    conn.execute("PRAGMA synchronous = NORMAL")
    conn.row_factory = sqlite3.Row
    return conn


def migrate(conn: sqlite3.Connection) -> int:
    """Bring the schema to the newest version (workers starting together: one migrates, the
    others wait for its lock and find nothing left to do)."""
    conn.execute("BEGIN IMMEDIATE")
    try:
        version = conn.execute("PRAGMA user_version").fetchone()[0]
        if version > len(MIGRATIONS):
            raise RuntimeError(f"the class database is of schema {version}, newer than this "
                               f"program's {len(MIGRATIONS)}")
        for i in range(version, len(MIGRATIONS)):
            for statement in MIGRATIONS[i].split(";"):
                if statement.strip():
                    conn.execute(statement)
            conn.execute(f"PRAGMA user_version = {i + 1}")
        conn.execute("COMMIT")
    except BaseException:
        conn.execute("ROLLBACK")
        raise
    return len(MIGRATIONS)


class SQLiteStore(Store):
    def __init__(self, path: Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        migrate(connect(self.path))
        self._local = threading.local()
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._writer = threading.Thread(target=self._write_loop, name="rlc-class-writer",
                                        daemon=True)
        self._writer.start()
        self.commits = 0  # transactions, for the benchmark

    # -- the one writer ---------------------------------------------------------------------

    def _write(self, job: Callable[[sqlite3.Connection], Any]) -> Any:
        done: Future = Future()
        self._jobs.put((job, done))
        return done.result()

    def _write_loop(self) -> None:
        conn = connect(self.path)
        while True:
            batch = [self._jobs.get()]
            while len(batch) < BATCH:
                try:
                    batch.append(self._jobs.get_nowait())
                except queue.Empty:
                    break
            if any(job is None for job, _ in batch):
                for _, done in batch:
                    if done is not None and not done.done():
                        done.set_exception(RuntimeError("the class store is closed"))
                return
            self._commit(conn, batch)

    def _commit(self, conn: sqlite3.Connection, batch: list) -> None:
        results: list[tuple[Future, Any, BaseException | None]] = []
        try:
            conn.execute("BEGIN IMMEDIATE")
            for job, done in batch:
                conn.execute("SAVEPOINT job")
                try:
                    results.append((done, job(conn), None))
                    conn.execute("RELEASE job")
                except Exception as e:  # this job only: the others of the batch go on
                    conn.execute("ROLLBACK TO job")
                    conn.execute("RELEASE job")
                    results.append((done, None, e))
            conn.execute("COMMIT")
            self.commits += 1
        except sqlite3.Error as e:  # the whole batch failed (e.g. the disk is full)
            if conn.in_transaction:
                conn.execute("ROLLBACK")
            log.error("class store: a write failed: %s", e)
            for _, done in batch:
                done.set_exception(e)
            return
        for done, value, error in results:  # answered only once committed
            if error is None:
                done.set_result(value)
            else:
                done.set_exception(error)

    def _read(self) -> sqlite3.Connection:
        conn = getattr(self._local, "conn", None)
        if conn is None:
            conn = self._local.conn = connect(self.path)
        return conn

    def close(self) -> None:
        self._jobs.put((None, None))
        self._writer.join(timeout=5)

    # -- classes --------------------------------------------------------------------------------

    def create(self, record: dict, max_classes: int, idle: float) -> bool:
        def job(conn: sqlite3.Connection) -> bool:
            cutoff = record["created"] - idle
            for code, in conn.execute("SELECT code FROM classes WHERE touched < ?",
                                      (cutoff,)).fetchall():
                self._forget(conn, code)
            if conn.execute("SELECT count(*) FROM classes").fetchone()[0] >= max_classes:
                raise Full(f"{max_classes} classes are running (limit RLC_MAX_CLASSES)", 503)
            try:
                conn.execute("INSERT INTO classes (code, page, query, key_hash, cursor, "
                             "created, touched) VALUES (?, ?, ?, ?, ?, ?, ?)",
                             (record["code"], record["page"], record["query"],
                              record["key_hash"], json.dumps(record["cursor"]),
                              record["created"], record["created"]))
            except sqlite3.IntegrityError:
                return False
            return True
        return self._write(job)

    @staticmethod
    def _forget(conn: sqlite3.Connection, code: str) -> None:
        conn.execute("DELETE FROM classes WHERE code = ?", (code,))
        for table in TABLES:
            conn.execute(f"DELETE FROM {table} WHERE code = ?", (code,))

    def get(self, code: str, idle: float) -> dict | None:
        row = self._read().execute("SELECT * FROM classes WHERE code = ?", (code,)).fetchone()
        if row is None or row["touched"] < time.time() - idle:
            return None
        out = dict(row)
        out["cursor"] = json.loads(out["cursor"])
        return out

    def count_classes(self, idle: float) -> int:
        return self._read().execute("SELECT count(*) FROM classes WHERE touched >= ?",
                                    (time.time() - idle,)).fetchone()[0]

    @staticmethod
    def _event(conn: sqlite3.Connection, code: str, kind: str, data: Callable[[int], dict],
               cursor: dict | None = None) -> Event:
        eid = conn.execute("SELECT version FROM classes WHERE code = ?",
                           (code,)).fetchone()[0] + 1
        if cursor is not None:
            conn.execute("UPDATE classes SET cursor = ? WHERE code = ?",
                         (json.dumps(cursor), code))
        conn.execute("UPDATE classes SET version = ?, touched = ? WHERE code = ?",
                     (eid, time.time(), code))
        text = json.dumps(data(eid), separators=(",", ":"))
        conn.execute("INSERT INTO events (code, id, kind, data) VALUES (?, ?, ?, ?)",
                     (code, eid, kind, text))
        return Event(code, eid, kind, text)

    def append(self, code: str, kind: str, data: Callable[[int], dict],
               cursor: dict | None = None) -> Event:
        return self._write(lambda conn: self._event(conn, code, kind, data, cursor))

    def events_after(self, code: str, after: int) -> list[Event]:
        rows = self._read().execute("SELECT code, id, kind, data FROM events WHERE code = ? AND "
                                    "id > ? ORDER BY id", (code, after)).fetchall()
        return [Event(*row) for row in rows]

    # -- students -------------------------------------------------------------------------------

    def add_student(self, code: str, token: str, name: str | None, at: float,
                    max_students: int) -> None:
        def job(conn: sqlite3.Connection) -> None:
            n = conn.execute("SELECT count(*) FROM students WHERE code = ?", (code,)).fetchone()
            if n[0] >= max_students:
                raise Full(f"this class has {max_students} students (limit "
                           "RLC_MAX_STUDENTS)", 429)
            conn.execute("INSERT INTO students (code, token, name, joined) VALUES (?, ?, ?, ?)",
                         (code, token, name, at))
            conn.execute("UPDATE classes SET touched = ? WHERE code = ?", (at, code))
        self._write(job)

    def students(self, code: str) -> dict[str, dict]:
        rows = self._read().execute("SELECT token, name, joined, following, seen FROM students "
                                    "WHERE code = ?", (code,)).fetchall()
        return {r["token"]: {"name": r["name"], "joined": r["joined"],
                             "following": bool(r["following"]), "seen": r["seen"]}
                for r in rows}

    def set_following(self, code: str, token: str, following: bool) -> bool:
        return self._write(lambda conn: conn.execute(
            "UPDATE students SET following = ? WHERE code = ? AND token = ?",
            (int(following), code, token)).rowcount == 1)

    def rename(self, code: str, token: str, name: str | None) -> bool:
        return self._write(lambda conn: conn.execute(
            "UPDATE students SET name = ? WHERE code = ? AND token = ?",
            (name, code, token)).rowcount == 1)

    def seen(self, code: str, tokens: list[str], at: float) -> None:
        def job(conn: sqlite3.Connection) -> None:
            conn.executemany("UPDATE students SET seen = ? WHERE code = ? AND token = ?",
                             [(at, code, t) for t in tokens])
            if at:
                conn.execute("UPDATE classes SET touched = ? WHERE code = ?", (at, code))
        self._write(job)

    # -- questions and answers ------------------------------------------------------------------

    def add_question(self, code: str, question: dict, max_questions: int,
                     event: Callable[[int, int], dict]) -> tuple[int, Event]:
        def job(conn: sqlite3.Connection) -> tuple[int, Event]:
            n = conn.execute("SELECT count(*) FROM questions WHERE code = ?",
                             (code,)).fetchone()[0]
            if n >= max_questions:
                raise Full(f"this class has asked {max_questions} questions (limit "
                           "RLC_MAX_QUESTIONS)", 429)
            conn.execute("UPDATE questions SET status = 'closed' WHERE code = ? AND "
                         "status = 'open'", (code,))
            qid = n + 1
            conn.execute("INSERT INTO questions (code, id, body, status) VALUES (?, ?, ?, "
                         "'open')", (code, qid, json.dumps(question)))
            return qid, self._event(conn, code, "question", lambda eid: event(qid, eid))
        return self._write(job)

    def questions(self, code: str) -> list[dict]:
        rows = self._read().execute("SELECT id, body, status FROM questions WHERE code = ? "
                                    "ORDER BY id", (code,)).fetchall()
        return [{**json.loads(r["body"]), "id": r["id"], "status": r["status"]} for r in rows]

    def set_status(self, code: str, qid: int, status: str,
                   event: Callable[[int], tuple[str, dict]]) -> Event:
        def job(conn: sqlite3.Connection) -> Event:
            conn.execute("UPDATE questions SET status = ? WHERE code = ? AND id = ?",
                         (status, code, qid))
            kind, _ = event(0)
            return self._event(conn, code, kind, lambda eid: event(eid)[1])
        return self._write(job)

    def answer(self, code: str, qid: int, student: str, answer: Any, correct: bool | None,
               at: float) -> None:
        def job(conn: sqlite3.Connection) -> None:
            row = conn.execute("SELECT status FROM questions WHERE code = ? AND id = ?",
                               (code, qid)).fetchone()
            if row is None or row[0] != "open":
                raise Closed()
            conn.execute("INSERT OR REPLACE INTO answers (code, question, student, answer, "
                         "correct, at) VALUES (?, ?, ?, ?, ?, ?)",
                         (code, qid, student, json.dumps(answer),
                          None if correct is None else int(correct), at))
            conn.execute("UPDATE classes SET touched = ? WHERE code = ?", (at, code))
        self._write(job)

    def answers(self, code: str, qid: int | None = None) -> list[dict]:
        sql = "SELECT question, student, answer, correct, at FROM answers WHERE code = ?"
        args: tuple = (code,)
        if qid is not None:
            sql, args = sql + " AND question = ?", (code, qid)
        rows = self._read().execute(sql + " ORDER BY question, at", args).fetchall()
        return [{"question": r["question"], "student": r["student"],
                 "answer": json.loads(r["answer"]),
                 "correct": None if r["correct"] is None else bool(r["correct"]), "at": r["at"]}
                for r in rows]

    # -- watching -------------------------------------------------------------------------------

    def watch(self, on_events: Watcher) -> Callable[[], None]:
        stop = threading.Event()
        conn = connect(self.path)
        last = conn.execute("SELECT coalesce(max(seq), 0) FROM events").fetchone()[0]

        def loop() -> None:
            nonlocal last
            version = None
            while not stop.wait(POLL):
                try:
                    now = conn.execute("PRAGMA data_version").fetchone()[0]
                    if now == version:
                        continue
                    version = now
                    rows = conn.execute("SELECT seq, code, id, kind, data FROM events WHERE "
                                        "seq > ? ORDER BY seq", (last,)).fetchall()
                except sqlite3.Error as e:
                    log.warning("class store: watching failed (%s); retrying", e)
                    version = None
                    continue
                if rows:
                    last = rows[-1][0]
                    on_events([Event(*row[1:]) for row in rows])
            conn.close()

        threading.Thread(target=loop, name="rlc-class-watch", daemon=True).start()
        return stop.set
