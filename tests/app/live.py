"""A real server on loopback for the tests that need sockets: a free port, uvicorn in a
thread, and waiting until it answers."""

from __future__ import annotations

import contextlib
import socket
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
