"""Against a real uvicorn on 127.0.0.1: clients that leave, or stop reading, free their slot."""

from __future__ import annotations

import socket
import time

import httpx
import pytest

from .test_live_server import active_runs

LONG_CLIFF = {"env": "gridworld", "preset": "cliff", "algorithm": "q_learning",
              "episodes": 100_000}  # about 10 s of computing


def wait_idle(url: str, seconds: float = 3.0) -> int:
    deadline = time.monotonic() + seconds
    while active_runs(url) and time.monotonic() < deadline:
        time.sleep(0.05)
    return active_runs(url)


@pytest.mark.parametrize("path, extra", [("/lab/explain", {"frame": 100_000_000}),
                                         ("/lab/export.csv", {"table": "curves"}),
                                         ("/api/runs/result", {})])
def test_a_client_that_leaves_a_computing_page_stops_it(base_url, path, extra):
    t0 = time.monotonic()
    with pytest.raises(httpx.ReadTimeout):
        httpx.get(base_url + path, params={**LONG_CLIFF, **extra}, timeout=0.5)
    assert wait_idle(base_url) == 0
    assert time.monotonic() - t0 < 4  # not the run's 10 s


@pytest.fixture
def stall_after_one_second():
    from app.deps import get_settings
    from app.main import app
    from app.settings import Settings

    app.dependency_overrides[get_settings] = lambda: Settings(stall_seconds=1.0)
    yield
    app.dependency_overrides.clear()


def open_and_never_read(url: str, path: str) -> socket.socket:
    host, port = url.removeprefix("http://").split(":")
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # a small window fills sooner
    sock.connect((host, int(port)))
    sock.sendall(f"GET {path} HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
    return sock


@pytest.mark.parametrize("path", ["/api/runs/stream", "/api/runs/frames"])
def test_a_client_that_never_reads_is_cut_off_and_frees_its_slot(
        base_url, stall_after_one_second, path):
    query = "?env=gridworld&preset=cliff&algorithm=sarsa&episodes=20000"
    socks = [open_and_never_read(base_url, path + query + f"&seed={i}") for i in range(2)]
    try:
        deadline = time.monotonic() + 2
        while active_runs(base_url) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert active_runs(base_url) == 2
        # Once the socket buffers are full (a few MB: seconds), 1 s without a read ends each
        # stream; the whole run would take a minute.
        assert wait_idle(base_url, seconds=20) == 0
        for sock in socks:  # the server closed the connection
            sock.settimeout(5)
            while sock.recv(1 << 16):
                pass
    finally:
        for sock in socks:
            sock.close()


def test_a_slow_reader_is_not_cut_off(base_url, stall_after_one_second):
    # Paced at 10 frames/s and read: sends complete, however long the stream lasts.
    query = {"env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
             "max_sweeps": 30, "delay_ms": 100}
    with httpx.stream("GET", base_url + "/api/runs/stream", params=query, timeout=10) as r:
        text = "".join(r.iter_text())
    assert "event: done" in text and "event: error" not in text


def test_clients_that_never_read_free_their_slots_within_the_stall_time(tmp_path):
    # The real command, sixteen clients that never read: what the kernel takes of each stream
    # is bounded, and what the client acknowledged is watched, so each ends RLC_STALL_SECONDS
    # after its client's own buffer filled (a moment), while every other request gets a 503.
    from .live import process

    streams, stall = 16, 2.0
    env = {"RLC_MAX_STREAMS": str(streams), "RLC_STALL_SECONDS": str(stall)}
    with process("app.cli", "--port", "{port}", env=env) as (_, port):
        url = f"http://127.0.0.1:{port}"
        query = "?env=gridworld&preset=cliff&algorithm=sarsa&episodes=20000"
        socks = [open_and_never_read(url, ["/api/runs/stream", "/api/runs/frames"][i % 2] +
                                     query + f"&seed={i}") for i in range(streams)]
        try:
            deadline = time.monotonic() + 10
            while active_runs(url) < streams and time.monotonic() < deadline:
                time.sleep(0.05)
            assert active_runs(url) == streams
            full = httpx.get(url + "/api/runs/result", params={"env": "gridworld"}, timeout=5)
            assert full.status_code == 503  # every slot is held
            began = time.monotonic()
            assert wait_idle(url, seconds=15) == 0
            assert time.monotonic() - began < stall + 2  # (before: 3 to 13 s, by the load)
            ok = httpx.get(url + "/api/runs/result", params={"env": "gridworld"}, timeout=5)
            assert ok.status_code == 200
        finally:
            for sock in socks:
                sock.close()


def test_a_paced_stream_whose_client_never_reads_ends_in_the_stall_time_too():
    # 50 frames a second would take most of a minute to fill even a bounded send buffer
    # (the server's sends go on completing meanwhile); the kernel's count of what the client
    # acknowledged says it has taken nothing for RLC_STALL_SECONDS.
    from .live import process

    stall = 2.0
    with process("app.cli", "--port", "{port}",
                 env={"RLC_STALL_SECONDS": str(stall)}) as (_, port):
        url = f"http://127.0.0.1:{port}"
        sock = open_and_never_read(url, "/api/runs/stream?env=gridworld&preset=sb-4x4&algorithm="
                                   "policy_evaluation&granularity=state&delay_ms=20&max_sweeps=400")
        try:
            began = time.monotonic()
            deadline = began + 3
            while active_runs(url) < 1 and time.monotonic() < deadline:
                time.sleep(0.02)
            assert active_runs(url) == 1
            # the client's own 4 KB take a second of frames; then 2 s of nothing (before: 18 s)
            assert wait_idle(url, seconds=15) == 0
            assert time.monotonic() - began < stall + 3
        finally:
            sock.close()
