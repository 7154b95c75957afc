"""The server's own protocol (app.serving): a request's headers have a deadline (slowloris)."""

from __future__ import annotations

import socket
import time

import httpx
import pytest

from app import serving
from app.main import app
from tests.app import live


@pytest.fixture(scope="module")
def server():
    serving.HEADER_SECONDS = 0.5
    with live.serving(app, http=serving.HeaderTimeoutH11Protocol) as port:
        yield port
    serving.HEADER_SECONDS = 10.0


def closed_within(sock: socket.socket, seconds: float) -> bool:
    sock.settimeout(seconds)
    try:
        while sock.recv(4096):
            pass
        return True
    except TimeoutError:
        return False


@pytest.mark.parametrize("sent", [b"", b"GET /healthz HTTP/1.1\r\nHo"])
def test_headers_that_never_complete_are_cut_off(server, sent):
    socks = [socket.create_connection(("127.0.0.1", server)) for _ in range(20)]
    for sock in socks:
        sock.sendall(sent)
    try:
        t0 = time.monotonic()
        assert all(closed_within(sock, 3) for sock in socks)
        assert time.monotonic() - t0 < 3
    finally:
        for sock in socks:
            sock.close()


def test_a_slow_drip_after_a_response_is_cut_off_too(server):
    with socket.create_connection(("127.0.0.1", server)) as sock:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        time.sleep(0.2)
        assert b"200 OK" in sock.recv(4096)
        for _ in range(3):  # keeps uvicorn's keep-alive timer from firing, not ours
            sock.sendall(b"G")
            time.sleep(0.2)
        assert closed_within(sock, 3)


def test_a_stream_longer_than_the_header_deadline_is_not_cut(server):
    query = {"env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
             "max_sweeps": 15, "delay_ms": 100}
    r = httpx.get(f"http://127.0.0.1:{server}/api/runs/stream", params=query, timeout=10)
    assert r.elapsed.total_seconds() > 1 and "event: done" in r.text


def test_settle_freezes_what_is_alive_once_the_warm_up_threads_are_done():
    # the warm-up's objects (modules, kernels, catalogue) leave the collector's generations
    # for good, so that a full collection under a class walks only the runs' own objects;
    # and only after the threads that load the kernels have finished (theirs too)
    import gc
    import threading
    import time

    from app.main import settle

    loaded: list = []

    def loading():
        time.sleep(0.05)
        loaded.append(object())  # made by a warm-up thread, late

    thread = threading.Thread(target=loading)
    thread.start()
    gc.unfreeze()
    try:
        settle([thread])
        assert not thread.is_alive()
        assert gc.get_freeze_count() > 1000
        assert not any(o is loaded for o in gc.get_objects())  # frozen with the rest
    finally:
        gc.unfreeze()
