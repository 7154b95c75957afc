"""A server's resident memory during a 100x100 `granularity=state` stream (a real uvicorn on
127.0.0.1, started and stopped by this script; recordings off, so nothing is kept on purpose).

Run: python benchmarks/memory.py
Prints the resident memory when idle, its peak while the stream runs (sampled every 50 ms),
and the growth, against the target of under 50 MB: per-state DP snapshots must carry only the
value they changed, never a whole sweep's copies. The stream is read to its end (about 20,000
backup frames: two sweeps of 10,000 states), then the server is killed.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's code

import httpx  # noqa: E402

MAP = "/".join(["S" + "." * 99] + ["." * 100] * 98 + ["." * 99 + "G"])
QUERY = {"env": "gridworld", "map": MAP, "algorithm": "value_iteration", "gamma": 0.9,
         "granularity": "state", "max_sweeps": 2, "every": 1}


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    env = {**os.environ, "RLC_CACHE_MB": "0"}
    server = subprocess.Popen([sys.executable, "-m", "uvicorn", "app.main:app", "--port",
                               str(port), "--log-level", "warning"], env=env)
    try:
        base = f"http://127.0.0.1:{port}"
        for _ in range(100):
            try:
                httpx.get(base + "/healthz", timeout=1)
                break
            except httpx.HTTPError:
                time.sleep(0.1)
        time.sleep(0.5)
        idle = rss_mb(server.pid)
        peak, done = [idle], threading.Event()

        def sample() -> None:
            while not done.is_set():
                peak[0] = max(peak[0], rss_mb(server.pid))
                time.sleep(0.05)

        sampler = threading.Thread(target=sample)
        sampler.start()
        t0, nbytes, frames = time.perf_counter(), 0, 0
        with httpx.stream("GET", base + "/api/runs/stream", params=QUERY, timeout=300) as r:
            for chunk in r.iter_bytes():
                nbytes += len(chunk)
                frames += chunk.count(b"event: frame")
        done.set()
        sampler.join()
        seconds = time.perf_counter() - t0
        growth = peak[0] - idle
        print(f"100x100 value iteration, granularity=state, 2 sweeps: {frames} frames, "
              f"{nbytes / 1e6:.1f} MB in {seconds:.1f} s")
        print(f"resident memory: idle {idle:.0f} MB, peak {peak[0]:.0f} MB, growth "
              f"{growth:.0f} MB (target < 50 MB: {'met' if growth < 50 else 'NOT met'})")
    finally:
        server.kill()
        server.wait()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
