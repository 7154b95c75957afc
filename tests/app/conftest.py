"""Each test starts with no recordings of finished runs (app.recordings), so that a test that
patches how runs compute, or what limits they meet, really computes. ``base_url`` is a real
uvicorn serving the app on 127.0.0.1, for tests of sockets, disconnects and compression."""

import socket
import threading
import time

import httpx
import pytest
import uvicorn

from app.recordings import recordings


@pytest.fixture(autouse=True)
def no_recordings():
    recordings.clear()
    yield
    recordings.clear()


@pytest.fixture(scope="module")
def base_url():
    from app.main import app

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    for _ in range(100):
        try:
            httpx.get(url + "/healthz", timeout=1)
            break
        except httpx.TransportError:
            time.sleep(0.05)
    yield url
    server.should_exit = True
    thread.join(timeout=5)
