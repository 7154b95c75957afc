"""A real server on loopback for the tests that need sockets: a free port, uvicorn in a
thread (or a server process), and waiting until it answers."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator

import httpx
import uvicorn


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_until_up(base: str, tries: int = 100) -> None:
    """Until ``base``/healthz answers (or ``tries`` times 50 ms have passed)."""
    for _ in range(tries):
        try:
            httpx.get(base + "/healthz", timeout=1)
            return
        except httpx.TransportError:
            time.sleep(0.05)


@contextlib.contextmanager
def serving(app, **config) -> Iterator[int]:
    """``app`` under uvicorn (``config``: more of uvicorn.Config) on a free port; yields it."""
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port,
                                           log_level="warning", **config))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    wait_until_up(f"http://127.0.0.1:{port}")
    try:
        yield port
    finally:
        server.should_exit = True
        thread.join(timeout=5)


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@contextlib.contextmanager
def process(*command: str, env: dict[str, str] | None = None,
            port: int | None = None) -> Iterator[tuple[subprocess.Popen, int]]:
    """``python -m <command...>`` from this checkout on ``port`` (a free one by default),
    started in its own session, waited for until it answers, and stopped (SIGTERM, then
    SIGKILL) at the end. ``{port}`` in the command is replaced by the port."""
    port = port or free_port()
    proc = subprocess.Popen([sys.executable, "-m", *(c.format(port=port) for c in command)],
                            cwd=ROOT, env={**os.environ, **(env or {})},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        wait_until_up(f"http://127.0.0.1:{port}", tries=200)
        yield proc, port
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
