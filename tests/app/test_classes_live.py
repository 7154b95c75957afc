"""Classroom mode across processes: a class survives a restart of a real server on the same
data directory; every worker of ``--workers 2`` hands its students the teacher's cursor
(SQLite shared by the workers); two servers sharing a real Redis do the same; a worker killed
mid-question loses no answer it acknowledged."""

from __future__ import annotations

import os
import signal
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx

from app.classes.sqlitestore import MIGRATIONS, SQLiteStore, connect
from app.classes.store import data_dir
from app.settings import Settings
from tests.app.live import process
from tests.app.test_classes import VALUE_RUN, Events, join, make, post, redis_url  # noqa: F401


def server(env: dict, *extra: str):
    return process("app.cli", "--port", "{port}", *extra, env=env)


def test_the_data_directory_defaults_under_the_users_data_directory(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    assert data_dir(Settings()) == tmp_path / "rl-classroom"
    monkeypatch.delenv("XDG_DATA_HOME")
    assert data_dir(Settings()) == Path.home() / ".local" / "share" / "rl-classroom"
    assert data_dir(Settings(data_dir=str(tmp_path / "x"))) == tmp_path / "x"


def test_the_schema_is_migrated_once_and_in_wal(tmp_path):
    path = tmp_path / "classes.sqlite3"
    SQLiteStore(path).close()
    SQLiteStore(path).close()  # a second start finds nothing to do
    conn = connect(path)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == len(MIGRATIONS)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_a_class_survives_a_restart_of_the_server(tmp_path):
    env = {"RLC_DATA_DIR": str(tmp_path)}
    with server(env) as (_, port):
        base = f"http://127.0.0.1:{port}"
        made = make(base)
        post(base, made, "/cursor", {"frame": 2})
        student = join(base, made, "Ann")
        qid = post(base, made, "/questions", {"kind": "value", "state": 5}).json()["id"]
        post(base, made, f"/questions/{qid}/answers", {"student": student, "answer": -1.5},
             key=False)
        before = httpx.get(f"{base}/api/classes/{made['code']}/export",
                           headers={"X-Teacher-Key": made["teacher_key"]}).json()
    with server(env) as (_, port):
        base = f"http://127.0.0.1:{port}"
        state = httpx.get(f"{base}/api/classes/{made['code']}").json()
        assert state["cursor"]["frame"] == 2 and state["question"]["id"] == qid
        after = httpx.get(f"{base}/api/classes/{made['code']}/export",
                          headers={"X-Teacher-Key": made["teacher_key"]}).json()
        assert after == before and after["questions"][0]["answers"][0]["answer"] == -1.5
        # and it goes on: the student answers again, the teacher reveals
        assert post(base, made, f"/questions/{qid}/answers", {"student": student,
                                                              "answer": -2.0},
                    key=False).status_code == 200


def follow_everywhere(bases: list[str], made: dict, n: int) -> None:
    """``n`` students spread over ``bases`` all get the teacher's move, whichever process
    serves them and whichever took the teacher's request."""
    streams = [Events(bases[i % len(bases)], made["code"]) for i in range(n)]
    try:
        for s in streams:
            assert s.next()["data"]["cursor"]["frame"] == 1
        post(bases[0], made, "/cursor", {"frame": 7})
        for s in streams:
            e = s.next()
            assert e["event"] == "state" and e["data"]["cursor"]["frame"] == 7
    finally:
        for s in streams:
            s.close()


def workers_of(pid: int) -> list[int]:
    return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]


def test_every_worker_hands_on_the_cursor(tmp_path):
    with server({"RLC_DATA_DIR": str(tmp_path)}, "--workers", "2") as (proc, port):
        base = f"http://127.0.0.1:{port}"
        for _ in range(100):  # both workers up
            if len(workers_of(proc.pid)) == 2:
                break
            time.sleep(0.1)
        made = make(base)
        follow_everywhere([base], made, 16)  # the kernel spreads 16 connections over both


def test_two_servers_sharing_redis_hand_on_the_cursor(redis_url):  # noqa: F811
    env = {"RLC_CLASS_STORE": redis_url}
    with server(env) as (_, a), server(env) as (_, b):
        bases = [f"http://127.0.0.1:{a}", f"http://127.0.0.1:{b}"]
        made = make(bases[1])
        follow_everywhere(bases, made, 6)


def test_a_worker_killed_mid_question_loses_no_answer(tmp_path):
    with server({"RLC_DATA_DIR": str(tmp_path)}, "--workers", "2") as (proc, port):
        started = time.monotonic()
        base = f"http://127.0.0.1:{port}"
        made = make(base)
        qid = post(base, made, "/questions", {"kind": "choice",
                                              "choices": ["a", "b"]}).json()["id"]
        tokens = [join(base, made) for _ in range(120)]
        acknowledged: list[str] = []

        def answer(token: str) -> None:
            for _ in range(50):  # a client retries what was not acknowledged
                try:
                    with httpx.Client() as client:  # a new connection: any worker
                        r = client.post(f"{base}/api/classes/{made['code']}/questions/{qid}"
                                        "/answers", json={"student": token, "answer": "a"},
                                        timeout=10)
                    if r.status_code == 200:
                        acknowledged.append(token)
                        return
                except httpx.TransportError:
                    pass
                time.sleep(0.1)

        # The command gives up on a worker that dies within 10 s of starting (a broken
        # install): this one dies later, as a crash in the middle of a class would.
        time.sleep(max(0.0, 11 - (time.monotonic() - started)))
        with ThreadPoolExecutor(8) as pool:
            futures = [pool.submit(answer, t) for t in tokens]
            time.sleep(0.3)
            os.kill(workers_of(proc.pid)[0], signal.SIGKILL)  # mid-burst
            for f in futures:
                f.result()
        assert len(acknowledged) == len(tokens)
        for _ in range(100):
            try:
                q = httpx.get(f"{base}/api/classes/{made['code']}/questions/{qid}",
                              headers={"X-Teacher-Key": made["teacher_key"]}).json()
                break
            except httpx.TransportError:
                time.sleep(0.1)
        assert q["answered"] == len(tokens)
