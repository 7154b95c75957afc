"""Classroom mode under a class: students following the teacher's cursor and answering, against
the real server (``python -m app.cli``) on 127.0.0.1, started and stopped here.

Run:  python benchmarks/classroom.py [--students 300] [--moves 10] [--only NAME]

For each setting (one worker; ``--workers 2`` sharing SQLite; two server processes sharing a
redis-server started here; ten classes of 30 at once; ``--workers 2`` with a worker killed
mid-question): every student registers, opens the class's event stream over a raw socket
(asking for gzip, as a browser does: the app compresses streams) and reads it; the teacher
moves the cursor ``--moves`` times, and each student's delay is the arrival of that state
event minus the moment the teacher's request was sent. Then the teacher asks a question and
every student answers at a random moment within 5 s (a client retries an answer that got no
acknowledgement, as a page does); the answers are then counted in the store itself (the
SQLite file, or Redis), and the teacher, polling the question every 0.5 s as the teacher's
page does, must see the count within 1 s of the last answer. Printed: a table, the
load average beside each figure. Bounded: at most 1000 students, loopback only, every read
has a timeout, the servers (and Redis) are stopped at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from load import Body, children  # noqa: E402  (same folder)
from stream import Server, cpu_seconds, free_port  # noqa: E402

HOST = "127.0.0.1"  # loopback only, by design
MAX_STUDENTS = 1000
TIMEOUT = 20.0
QUERY = "env=gridworld&preset=sb-4x4&algorithm=policy_evaluation&granularity=state"
ANSWER_WINDOW = 5.0
TEACHER_POLL = 0.5
ENCODING = "Accept-Encoding: gzip, deflate, br\r\n"  # as a browser asks


async def request(port: int, method: str, path: str, body: dict | None = None,
                  headers: dict | None = None) -> tuple[int, dict]:
    """One HTTP/1.1 request on its own connection; (status, JSON body)."""
    reader, writer = await asyncio.wait_for(asyncio.open_connection(HOST, port), TIMEOUT)
    try:
        data = b"" if body is None else json.dumps(body).encode()
        head = [f"{method} {path} HTTP/1.1", f"Host: {HOST}", "Connection: close",
                f"Content-Length: {len(data)}", "Content-Type: application/json"]
        head += [f"{k}: {v}" for k, v in (headers or {}).items()]
        writer.write(("\r\n".join(head) + "\r\n\r\n").encode() + data)
        raw = await asyncio.wait_for(reader.read(-1), TIMEOUT)
    finally:
        writer.close()
    top, _, rest = raw.partition(b"\r\n\r\n")
    status = int(top.split(b" ", 2)[1])
    body_bytes = Body(top).feed(rest)
    return status, json.loads(body_bytes) if body_bytes.strip() else {}


async def retried(port_of, method: str, path: str, body: dict | None = None,
                  headers: dict | None = None) -> tuple[int, dict]:
    """A request a page would retry: a refused or broken connection, or a 503, again."""
    for _ in range(300):
        try:
            status, out = await request(port_of(), method, path, body, headers)
            if status != 503:
                return status, out
        except (OSError, asyncio.IncompleteReadError, TimeoutError, IndexError, ValueError):
            pass
        await asyncio.sleep(0.1)
    raise RuntimeError(f"{method} {path} failed 300 times")


class Student:
    """One student's event stream: the arrival time of each event id."""

    def __init__(self, port: int, code: str, token: str):
        self.port, self.code, self.token = port, code, token
        self.arrived: dict[int, float] = {}
        self.ready = asyncio.Event()
        self.task = asyncio.ensure_future(self.follow())

    async def follow(self) -> None:
        last = None
        while True:  # a broken stream reconnects with Last-Event-ID, as the page does
            try:
                reader, writer = await asyncio.open_connection(HOST, self.port)
            except OSError:
                await asyncio.sleep(0.2)
                continue
            try:
                resume = f"Last-Event-ID: {last}\r\n" if last is not None else ""
                writer.write((f"GET /api/classes/{self.code}/events?student={self.token} "
                              f"HTTP/1.1\r\nHost: {HOST}\r\n{resume}{ENCODING}\r\n").encode())
                head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), TIMEOUT)
                body, text = Body(head), b""
                while True:
                    data = await asyncio.wait_for(reader.read(1 << 16), 60)
                    if not data:
                        break
                    now = time.perf_counter()
                    text += body.feed(data)
                    *events, text = text.split(b"\n\n")
                    for e in events:
                        for line in e.split(b"\n"):
                            if line.startswith(b"id: "):
                                last = int(line[4:])
                                self.arrived.setdefault(last, now)
                                self.ready.set()
            except (OSError, asyncio.IncompleteReadError, TimeoutError):
                pass
            finally:
                writer.close()
            await asyncio.sleep(0.2)


async def one_class(ports: list[int], n: int, moves: int, together: asyncio.Barrier,
                    kill=None, cpu=lambda: 0.0) -> dict:
    """A class of ``n`` students spread over ``ports``: delays of the state events, answers
    recorded, the teacher's view of the count."""
    def port_of(i=[0]) -> int:  # noqa: B006 (round robin over the servers)
        i[0] += 1
        return ports[i[0] % len(ports)]
    status, made = await retried(port_of, "POST", "/api/classes", {"page": "lab",
                                                                   "query": QUERY})
    assert status == 201, made
    code, key = made["code"], {"X-Teacher-Key": made["teacher_key"]}
    tokens = [(await retried(port_of, "POST", f"/api/classes/{code}/students", {}))[1]
              ["student"] for _ in range(n)]
    students = [Student(ports[i % len(ports)], code, t) for i, t in enumerate(tokens)]
    await asyncio.wait_for(asyncio.gather(*(s.ready.wait() for s in students)), 60)
    await together.wait()  # every class set up: they are taught at the same time
    delays, cpu0 = [], cpu()
    for move in range(1, moves + 1):
        t0 = time.perf_counter()
        status, state = await retried(port_of, "POST", f"/api/classes/{code}/cursor",
                                      {"frame": move}, key)
        version = state["version"]
        deadline = time.perf_counter() + 10
        while time.perf_counter() < deadline and not all(version in s.arrived
                                                         for s in students):
            await asyncio.sleep(0.01)
        delays += [s.arrived.get(version, float("inf")) - t0 for s in students]
        await asyncio.sleep(0.3)
    moving_cpu = cpu() - cpu0  # the servers' CPU while the cursor moved (all classes')
    status, q = await retried(port_of, "POST", f"/api/classes/{code}/questions",
                              {"kind": "choice", "choices": ["a", "b", "c"]}, key)
    qid = q["id"]
    acked: list[float] = []

    async def answer(token: str) -> None:
        await asyncio.sleep(random.uniform(0, ANSWER_WINDOW))
        status, _ = await retried(port_of, "POST", f"/api/classes/{code}/questions/{qid}/"
                                  "answers", {"student": token, "answer": random.randrange(3)})
        if status == 200:
            acked.append(time.perf_counter())

    async def teacher() -> float:
        while True:  # the teacher's page polls the question
            try:
                status, seen = await request(port_of(), "GET", f"/api/classes/{code}/questions/"
                                             f"{qid}", None, key)
                if status == 200 and seen["answered"] >= n:
                    return time.perf_counter()
            except (OSError, asyncio.IncompleteReadError, TimeoutError, ValueError):
                pass
            await asyncio.sleep(TEACHER_POLL)

    watching = asyncio.ensure_future(teacher())
    if kill is not None:
        asyncio.get_running_loop().call_later(ANSWER_WINDOW / 2, kill)
    await asyncio.gather(*(answer(t) for t in tokens))
    seen_at = await asyncio.wait_for(watching, 30)
    for s in students:
        s.task.cancel()
    await asyncio.gather(*(s.task for s in students), return_exceptions=True)
    return {"code": code, "qid": qid, "delays": delays, "acked": len(acked), "cpu": moving_cpu,
            "teacher": seen_at - max(acked) if acked else float("nan")}


def stored_sqlite(path: Path, code: str, qid: int) -> int:
    with sqlite3.connect(path) as conn:
        return conn.execute("SELECT count(*) FROM answers WHERE code = ? AND question = ?",
                            (code, qid)).fetchone()[0]


def stored_redis(url: str, code: str, qid: int) -> int:
    import redis

    fields = redis.Redis.from_url(url).hkeys(f"rlc:{code}:answers")
    return sum(1 for f in fields if f.decode().startswith(f"{qid}:"))


def redis_server(stack: ExitStack, where: str) -> str:
    binary = shutil.which("redis-server")
    if binary is None:
        raise SystemExit("redis-server is not installed (apt-get install -y redis-server)")
    port = free_port()
    proc = subprocess.Popen([binary, "--port", str(port), "--bind", HOST, "--dir", where,
                             "--save", "", "--appendonly", "no"], stdout=subprocess.DEVNULL)
    stack.callback(lambda: (proc.terminate(), proc.wait(10)))
    time.sleep(0.5)
    return f"redis://{HOST}:{port}/0"


def row(name: str, results: list[dict], stored: list[int], n: int) -> dict:
    delays = np.array([d for r in results for d in r["delays"]]) * 1e3
    return {"setting": name, "students": n * len(results),
            "p50": np.percentile(delays, 50), "p99": np.percentile(delays, 99),
            "max": delays.max(), "acked": sum(r["acked"] for r in results),
            "stored": sum(stored), "teacher": max(r["teacher"] for r in results),
            # CPU of the servers per state event handed to a student, while the cursor moved
            "cpu_us": max(r["cpu"] for r in results) / len(delays) * 1e6,
            "load": os.getloadavg()[0]}


async def classes_at_once(ports, count, n, moves, kill=None, cpu=lambda: 0.0):
    together = asyncio.Barrier(count)
    return await asyncio.gather(*(one_class(ports, n, moves, together, kill if i == 0 else None,
                                            cpu) for i in range(count)))


def run(name: str, students: int, moves: int, data: str) -> dict:
    with ExitStack() as stack:
        db = Path(data) / name.replace(" ", "-")
        env = {"RLC_DATA_DIR": str(db), "RLC_MAX_STUDENTS": "1000"}
        count, n, kill = 1, students, None
        if name == "redis, 2 servers":
            env = {"RLC_CLASS_STORE": redis_server(stack, data), "RLC_MAX_STUDENTS": "1000"}
            servers = [stack.enter_context(Server(1, **env)) for _ in range(2)]
        elif name.startswith("--workers 2"):
            servers = [stack.enter_context(Server(2, **env))]
        else:
            servers = [stack.enter_context(Server(1, **env))]
        started = time.monotonic()
        if name == "10 classes of 30":
            count, n = 10, 30
        if name == "--workers 2, one killed":
            pid = servers[0].proc.pid
            # The command gives up on a worker that dies within 10 s of starting (a broken
            # install): this one is killed later, as a crash in the middle of a class would be.
            time.sleep(max(0.0, 11 - (time.monotonic() - started)))

            def kill() -> None:
                workers = [c for c in children(pid) if b"resource_tracker" not in
                           Path(f"/proc/{c}/cmdline").read_bytes()]
                os.kill(workers[0], signal.SIGKILL)
                print(f"  killed worker {workers[0]} mid-question", flush=True)
        ports = [s.port for s in servers]

        def cpu() -> float:  # every server process (and its workers)
            pids = [s.proc.pid for s in servers]
            pids += [c for p in pids for c in children(p)]
            total = 0.0
            for p in pids:
                try:
                    total += cpu_seconds(p)
                except OSError:  # a worker killed meanwhile
                    pass
            return total
        results = asyncio.run(classes_at_once(ports, count, n, moves, kill, cpu))
        if "RLC_CLASS_STORE" in env:
            stored = [stored_redis(env["RLC_CLASS_STORE"], r["code"], r["qid"]) for r in results]
        else:
            stored = [stored_sqlite(db / "classes.sqlite3", r["code"], r["qid"])
                      for r in results]
        return row(name, results, stored, n)


SETTINGS = ("1 worker", "--workers 2", "redis, 2 servers", "10 classes of 30",
            "--workers 2, one killed")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", type=int, default=300)
    parser.add_argument("--moves", type=int, default=10)
    parser.add_argument("--only", choices=SETTINGS, action="append")
    args = parser.parse_args()
    if not 1 <= args.students <= MAX_STUDENTS:
        raise SystemExit(f"--students must be 1 to {MAX_STUDENTS}")
    random.seed(0)
    rows = []
    with tempfile.TemporaryDirectory(prefix="rl-classroom-bench-") as data:
        for name in args.only or SETTINGS:
            print(f"{name} ...", flush=True)
            rows.append(run(name, args.students, args.moves, data))
    print(f"\nstate event after a cursor move (ms, {args.moves} moves x every student); "
          f"answers sent within {ANSWER_WINDOW:g} s; the teacher polls every "
          f"{TEACHER_POLL:g} s; load = 1-min load average when the figure was taken "
          f"({os.cpu_count()} cores)\n")
    print(f"{'setting':26} {'students':>8} {'p50':>7} {'p99':>7} {'max':>7} {'cpu us':>7} "
          f"{'acked':>6} {'stored':>6} {'teacher s':>9} {'load':>5}")
    for r in rows:
        print(f"{r['setting']:26} {r['students']:8d} {r['p50']:7.1f} {r['p99']:7.1f} "
              f"{r['max']:7.1f} {r['cpu_us']:7.0f} {r['acked']:6d} {r['stored']:6d} "
              f"{r['teacher']:9.2f} {r['load']:5.2f}")
    print("\ncpu us: the servers' CPU per state event handed to one student while the cursor "
          "moved (10 moves apart by 0.3 s: also what idle streams cost meanwhile)")


if __name__ == "__main__":
    main()
