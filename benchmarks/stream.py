"""Streaming speed against the real server on 127.0.0.1 (started and stopped by this script).

Run: python benchmarks/stream.py
Run: python benchmarks/stream.py [--one]   (--one: only the one-client figures)
Prints first the same run's frames computed in this process (no server).
Prints: frames/s for one client (10x10 value iteration, granularity state, no pacing, every=1;
target 40k) and the server's CPU a frame, time to first frame (target 10 ms), /healthz latency
while a large run computes, and 100 concurrent paced clients
(delay 50 ms) with the p50/p99 lag of frames behind their schedule and the server's CPU, all
with recordings off (every run computed); then a class of 30 opening the Figure 2.2 lesson
after the teacher, with recordings off and on. Every loop is bounded; servers are killed.

The machine is shared: beside each figure, the load average then and the figure's ratio to a
plain reference measured just before it in this process (``reference()``: json of a small
frame, a fixed number of times), so a slow phase of the machine shows as a slow reference.
"""

from __future__ import annotations

import asyncio
import json
import os
import socket
import subprocess
import sys
import time

import httpx
import numpy as np

REFERENCE_FRAME = {"id": 1, "kind": "backup", "iteration": 1, "updated": [5],
                   "note": "Sweep 1, state (0, 5): V 0 \u2192 \u22120.04", "dV": [[5, -0.04]]}


def reference(times: int = 20_000) -> float:
    """CPU seconds this process takes now for a plain unit of work (json of a small frame,
    ``times`` times, the best of three): longer when the machine's cores are slowed by other
    work (the load average beside a figure says how much waiting for a core there is)."""
    dumps = json.JSONEncoder(separators=(",", ":")).encode
    best = float("inf")
    for _ in range(3):
        t0 = time.process_time()  # its CPU: being descheduled does not count, a slow core does
        for _ in range(times):
            dumps(REFERENCE_FRAME)
        best = min(best, time.process_time() - t0)
    return best


def load() -> str:
    """The load average (1, 5, 15 minutes), as printed beside a figure."""
    return "load " + " ".join(f"{x:.1f}" for x in os.getloadavg())

# The 10x10 maze with slip, so values converge geometrically: ~10,000 state-backup frames.
TEN_BY_TEN = {"env": "gridworld", "preset": "maze", "slip": 0.2, "algorithm": "value_iteration",
              "gamma": 0.95, "granularity": "state", "max_sweeps": 200}


def free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def in_process() -> None:
    """The same run's frames (compute and encode) in this process, the server's own cost
    of a frame without the server: its ratio to the reference is what a regression moves."""
    sys.path.insert(0, ROOT)
    from app.runner import Run
    from app.settings import Settings
    from app.spec import parse

    settings = Settings()
    ref, best, frames = reference(), float("inf"), 0
    for _ in range(3):
        run = Run(parse({k: str(v) for k, v in TEN_BY_TEN.items()}, settings), settings)
        t0 = time.process_time()
        frames = sum(1 for _ in run.frames())
        best = min(best, time.process_time() - t0)
    print(f"in process, the same run's frames (compute and encode): {frames} frames, "
          f"{1e6 * best / frames:.1f} us a frame = {frames / best:,.0f} frames/s of CPU "
          f"(per reference {frames / best * ref:,.0f}); reference {ref * 1e3:.1f} ms; {load()}")


async def warm_client(base: str) -> None:
    """This process's own first request (httpx's first use: 20-25 ms before its first byte),
    made before anything is measured, of /healthz (which the server answered already while
    it was waited for): the first measured client is then the server's first stream, not
    this client's first request."""
    async with httpx.AsyncClient(timeout=60) as client:
        async with client.stream("GET", base + "/healthz") as r:
            async for _ in r.aiter_bytes():
                pass


async def one_client(base: str, pid: int) -> None:
    """One unpaced client reading the stream as fast as it comes (counting frames in the
    bytes, not parsing lines: the client must not be what is measured), asking for gzip as a
    browser does."""
    ref = reference()
    async with httpx.AsyncClient(timeout=60) as client:
        cpu0, t0 = cpu_seconds(pid), time.perf_counter()
        first, frames, tail = None, 0, b""
        async with client.stream("GET", base + "/api/runs/stream", params=TEN_BY_TEN) as r:
            async for data in r.aiter_bytes():
                text = tail + data
                found = text.count(b"event: frame\n")
                if found and first is None:
                    first = time.perf_counter() - t0
                frames += found
                tail = text[-12:]  # a marker cut in two; shorter than one, so none twice
        total, cpu = time.perf_counter() - t0, cpu_seconds(pid) - cpu0
    rate = frames / total
    print(f"one client, 10x10 value iteration per state backup: {frames} frames in "
          f"{total:.2f} s = {rate:,.0f} frames/s (target 40,000; per reference "
          f"{rate * ref:,.0f}), server CPU {1e6 * cpu / frames:.1f} us a frame; first frame "
          f"after {first * 1e3:.1f} ms (target 10; / reference {first / ref:.2f}); reference "
          f"{ref * 1e3:.1f} ms; {load()}")


async def healthz_during_big_run(base: str) -> None:
    big = {"env": "bandit", "algorithm": "epsilon_greedy", "runs": 2000, "steps": 3000}
    async with httpx.AsyncClient(timeout=60) as client:
        task = asyncio.create_task(client.get(base + "/api/runs/result", params=big))
        await asyncio.sleep(0.2)
        lat = []
        while not task.done() and len(lat) < 200:
            t = time.perf_counter()
            await client.get(base + "/healthz")
            lat.append(time.perf_counter() - t)
            await asyncio.sleep(0.01)
        await task
    lat_ms = np.array(lat) * 1e3
    print(f"/healthz during a 2000x3000 bandit result run: {len(lat)} probes, p50 "
          f"{np.percentile(lat_ms, 50):.1f} ms, p99 {np.percentile(lat_ms, 99):.1f} ms, "
          f"max {lat_ms.max():.1f} ms")


async def paced_clients(base: str, pid: int, n: int = 100, delay_ms: int = 50,
                        frames: int = 60) -> None:
    query = {"env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
             "gamma": 1.0, "granularity": "state", "max_sweeps": 50, "delay_ms": delay_ms}
    lags: list[float] = []
    steady: list[float] = []  # frames after the first second, once every client is connected

    async def client(i: int) -> None:
        async with httpx.AsyncClient(timeout=60) as c:
            async with c.stream("GET", base + "/api/runs/stream", params=query) as r:
                offsets = []  # arrival of frame i minus i * delay: constant when on time
                async for line in r.aiter_lines():
                    if not line.startswith("event: frame"):
                        continue
                    offsets.append(time.perf_counter() - len(offsets) * delay_ms / 1000)
                    if len(offsets) >= frames:
                        break
                # Lag behind the schedule set by this client's earliest possible start.
                lags.extend(o - min(offsets) for o in offsets)
                skip = int(1000 / delay_ms)
                steady.extend(o - min(offsets) for o in offsets[skip:])

    cpu0, t0, own0 = cpu_seconds(pid), time.perf_counter(), time.process_time()
    await asyncio.gather(*(client(i) for i in range(n)))
    wall, cpu = time.perf_counter() - t0, cpu_seconds(pid) - cpu0
    own = time.process_time() - own0
    lag_ms, steady_ms = np.array(lags) * 1e3, np.array(steady) * 1e3
    print(f"{n} paced clients (delay {delay_ms} ms, {frames} frames each): lag behind schedule "
          f"p50 {np.percentile(lag_ms, 50):.1f} ms, p99 {np.percentile(lag_ms, 99):.1f} ms "
          f"(after the first second: p50 {np.percentile(steady_ms, 50):.1f} ms, p99 "
          f"{np.percentile(steady_ms, 99):.1f} ms); "
          f"server CPU {cpu:.2f} s over {wall:.1f} s = {100 * cpu / wall:.0f}% of one core "
          f"(this Python client: {100 * own / wall:.0f}%)")


# The Figure 2.2 lesson's compare page: three runs, each a stream and (every > 1) a result.
FIGURE_2_2 = [{"env": "bandit", "runs": 2000, "steps": 1000, "every": 5,
               "algorithm": "epsilon_greedy", "epsilon": eps} for eps in (0, 0.01, 0.1)]


async def open_lesson(client: httpx.AsyncClient, base: str) -> None:
    """What one browser on the lesson's compare page asks for."""
    async def one_run(query: dict) -> None:
        async with client.stream("GET", base + "/api/runs/stream", params=query) as r:
            async for _ in r.aiter_bytes():
                pass
        (await client.get(base + "/api/runs/result", params=query)).raise_for_status()
    await asyncio.gather(*(one_run(q) for q in FIGURE_2_2))


async def classroom(base: str, pid: int, label: str, students: int = 30) -> None:
    async with httpx.AsyncClient(timeout=300, limits=httpx.Limits(max_connections=500)) as c:
        t0 = time.perf_counter()
        await open_lesson(c, base)  # the teacher, on the projector
        teacher = time.perf_counter() - t0
        cpu0, t0 = cpu_seconds(pid), time.perf_counter()
        await asyncio.gather(*(open_lesson(c, base) for _ in range(students)))
        wall, cpu = time.perf_counter() - t0, cpu_seconds(pid) - cpu0
    print(f"a class, {label}: the teacher opens Figure 2.2's compare page ({teacher:.2f} s), "
          f"then {students} students at once: all served in {wall:.2f} s, server CPU "
          f"{cpu:.2f} s")


async def classroom_at_once(base: str, pid: int, label: str, people: int = 31) -> None:
    async with httpx.AsyncClient(timeout=300, limits=httpx.Limits(max_connections=500)) as c:
        cpu0, t0 = cpu_seconds(pid), time.perf_counter()
        await asyncio.gather(*(open_lesson(c, base) for _ in range(people)))
        wall, cpu = time.perf_counter() - t0, cpu_seconds(pid) - cpu0
    print(f"a class, {label}: teacher and {people - 1} students open Figure 2.2's compare "
          f"page at the same moment: all served in {wall:.2f} s, server CPU {cpu:.2f} s")


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class Server:
    """The real command (``python -m app.cli``, as ``rl-classroom`` runs it) of this checkout
    on a free port, stopped on exit; extra environment variables for its settings. Its log
    (one line a request) goes to /tmp/rl-classroom-bench.log."""

    def __init__(self, workers: int = 1, **env: str):
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.log = open("/tmp/rl-classroom-bench.log", "ab")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "--host", "127.0.0.1", "--port", str(self.port),
             "--workers", str(workers)], cwd=ROOT, env={**os.environ, **env},
            stdout=self.log, stderr=self.log)

    def __enter__(self) -> Server:
        for _ in range(100):
            try:
                httpx.get(self.base + "/healthz", timeout=1)
                break
            except httpx.TransportError:
                time.sleep(0.1)
        return self

    def __exit__(self, *exc) -> None:
        self.proc.terminate()  # the command stops its workers
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.log.close()


def main() -> None:
    # Recordings off: every stream below is computed, as a new run's would be.
    one = "--one" in sys.argv[1:]
    in_process()
    with Server(RLC_CACHE_MB="0") as server:
        print(f"plain reference (json of a small frame x 20,000): {reference() * 1e3:.1f} ms; "
              f"{load()}")
        asyncio.run(warm_client(server.base))
        for _ in range(3):  # the first: the server's first stream since it started
            asyncio.run(one_client(server.base, server.proc.pid))
        if one:
            return
        asyncio.run(healthz_during_big_run(server.base))
        asyncio.run(paced_clients(server.base, server.proc.pid))
    for label, mb in (("recordings off", "0"), ("recordings on (default)", "64")):
        with Server(RLC_CACHE_MB=mb) as server:
            asyncio.run(classroom(server.base, server.proc.pid, label))
    with Server() as server:
        asyncio.run(classroom_at_once(server.base, server.proc.pid, "recordings on"))


if __name__ == "__main__":
    main()
