"""Streaming speed against the real server on 127.0.0.1 (started and stopped by this script).

Run: python benchmarks/stream.py
Prints: frames/s for one client (10x10 value iteration, granularity state, no pacing), time to
first frame, /healthz latency while a large run computes, and 100 concurrent paced clients
(delay 50 ms) with the p50/p99 lag of frames behind their schedule and the server's CPU, all
with recordings off (every run computed); then a class of 30 opening the Figure 2.2 lesson
after the teacher, with recordings off and on. Every loop is bounded; servers are killed.
"""

from __future__ import annotations

import asyncio
import os
import socket
import subprocess
import sys
import time

import httpx
import numpy as np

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


async def one_client(base: str) -> None:
    async with httpx.AsyncClient(timeout=60) as client:
        t0 = time.perf_counter()
        first, frames = None, 0
        async with client.stream("GET", base + "/api/runs/stream", params=TEN_BY_TEN) as r:
            async for line in r.aiter_lines():
                if line.startswith("event: frame"):
                    frames += 1
                    if first is None:
                        first = time.perf_counter() - t0
        total = time.perf_counter() - t0
    print(f"one client, 10x10 value iteration per state backup: {frames} frames in "
          f"{total:.2f} s = {frames / total:,.0f} frames/s; first frame after "
          f"{first * 1e3:.1f} ms")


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
    with Server(RLC_CACHE_MB="0") as server:
        asyncio.run(one_client(server.base))
        asyncio.run(one_client(server.base))
        asyncio.run(healthz_during_big_run(server.base))
        asyncio.run(paced_clients(server.base, server.proc.pid))
    for label, mb in (("recordings off", "0"), ("recordings on (default)", "64")):
        with Server(RLC_CACHE_MB=mb) as server:
            asyncio.run(classroom(server.base, server.proc.pid, label))
    with Server() as server:
        asyncio.run(classroom_at_once(server.base, server.proc.pid, "recordings on"))


if __name__ == "__main__":
    main()
