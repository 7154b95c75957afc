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


def read_chunked(sock: socket.socket) -> tuple[bytes, bytes]:
    """One response off ``sock``: its head and its body, the chunked coding checked strictly
    (each size line, each chunk's CRLF, the last chunk and the empty trailer)."""
    data = b""
    while b"\r\n\r\n" not in data:
        data += sock.recv(65536)
    head, rest = data.split(b"\r\n\r\n", 1)
    assert b"transfer-encoding: chunked" in head.lower()
    body = b""
    while True:
        while b"\r\n" not in rest:
            rest += sock.recv(65536)
        line, rest = rest.split(b"\r\n", 1)
        size = int(line, 16)
        while len(rest) < size + 2:
            rest += sock.recv(65536)
        assert rest[size:size + 2] == b"\r\n"
        body, rest = body + rest[:size], rest[size + 2:]
        if size == 0:
            assert rest == b""  # nothing after the trailer's end
            return head, body


def test_a_stream_s_chunks_written_directly_are_what_h11_writes_and_the_connection_goes_on(
        server):
    # The body's parts skip h11 (serving.ChunkedCycle): the same chunked coding, the same
    # frames as the in-process app streams, and h11's state still right for the next request
    # on the same connection.
    from fastapi.testclient import TestClient

    path = "/api/runs/stream?env=gridworld&preset=sb-4x4&algorithm=sarsa&episodes=30&seed=4"
    with TestClient(app) as client:
        expected = client.get(path, headers={"Accept-Encoding": "identity"}).content
    with socket.create_connection(("127.0.0.1", server)) as sock:
        sock.settimeout(10)
        for _ in range(2):
            sock.sendall(f"GET {path} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
            head, body = read_chunked(sock)
            assert head.startswith(b"HTTP/1.1 200")
            assert body.count(b"event: frame") == 30
            # the run's own timing aside ("seconds" in the done event), byte for byte
            assert body.rsplit(b"event: done", 1)[0] == expected.rsplit(b"event: done", 1)[0]


@pytest.mark.parametrize("encoding", ["identity", "gzip"])
def test_a_paced_stream_s_frames_written_at_once_are_the_stream_s_own(server, monkeypatch,
                                                                      encoding):
    # A paced stream's frames go to the server's body writer at once (app.scheduling.Outlet,
    # serving.BodyWriter, compression.CompressedWriter where it is gzipped), not up the
    # generators and the ASGI senders: the same bytes as the stream the app sends its own
    # way (a test client has no such writer), computed and then replayed from its
    # recording, in strict chunked coding, and the connection goes on to its next request.
    import zlib

    from fastapi.testclient import TestClient

    from app import scheduling

    taken = []
    real = scheduling.Outlet.write

    def write(self, chunk):
        done = real(self, chunk)
        taken.append(done)
        return done

    monkeypatch.setattr(scheduling.Outlet, "write", write)
    path = ("/api/runs/stream?env=gridworld&preset=cliff&algorithm=sarsa&episodes=12"
            f"&delay_ms=5&seed={11 if encoding == 'gzip' else 12}")
    with TestClient(app) as client:
        expected = client.get(path, headers={"Accept-Encoding": "identity"}).content
    assert not any(taken)  # (no writer there: every chunk went the stream's own way)
    taken.clear()
    with socket.create_connection(("127.0.0.1", server)) as sock:
        sock.settimeout(10)
        for _ in range(2):  # computed, then replayed
            sock.sendall(f"GET {path} HTTP/1.1\r\nHost: x\r\n"
                         f"Accept-Encoding: {encoding}\r\n\r\n".encode())
            head, body = read_chunked(sock)
            assert head.startswith(b"HTTP/1.1 200")
            if encoding == "gzip":
                assert b"content-encoding: gzip" in head.lower()
                body = zlib.decompressobj(16 + zlib.MAX_WBITS).decompress(body)
            assert body.count(b"event: frame") == 12
            assert body.rsplit(b"event: done", 1)[0] == expected.rsplit(b"event: done", 1)[0]
    assert taken.count(True) >= 20  # most of both streams' frames went at once


def test_the_warm_up_request_is_answered_and_leaves_no_trace():
    # At start-up the app asks itself for a stream with a parameter out of range
    # (app.main.first_request), which sets FastAPI's route up: a 422 naming it, answered to
    # its end, and nothing run, recorded or held.
    import asyncio
    import json

    from app import deps
    from app.main import first_request
    from app.recordings import recordings

    messages = []

    class Recorder:
        async def __call__(self, scope, receive, send):
            async def keep(message):
                messages.append(message)
                await send(message)
            await app(scope, receive, keep)

    before, active = (recordings.hits, recordings.nbytes), deps.slots.active
    asyncio.run(first_request(Recorder()))
    assert messages[0]["status"] == 422
    body = json.loads(b"".join(m.get("body", b"") for m in messages[1:]))
    assert body["detail"][0]["loc"][-1] == "delay_ms"
    assert not messages[-1].get("more_body")
    assert (recordings.hits, recordings.nbytes) == before
    # none held (another test's stream may still hold one, or have let it go meanwhile)
    assert deps.slots.active <= active


def test_settle_freezes_what_is_alive_once_the_warm_up_threads_are_done():
    # the warm-up's objects (modules, kernels, catalogue) leave the collector's generations
    # for good, so that a full collection under a class walks only the runs' own objects;
    # and only after the threads that load the kernels have finished (theirs too)
    import gc
    import threading
    import time

    from app.main import YOUNG_OBJECTS, settle

    loaded: list = []

    def loading():
        time.sleep(0.05)
        loaded.append(object())  # made by a warm-up thread, late

    thread = threading.Thread(target=loading)
    thread.start()
    gc.unfreeze()
    thresholds = gc.get_threshold()
    try:
        settle([thread])
        assert not thread.is_alive()
        assert gc.get_freeze_count() > 1000
        assert not any(o is loaded for o in gc.get_objects())  # frozen with the rest
        # and the young generation collected less often (a paced class's frames live a while)
        assert gc.get_threshold() == (YOUNG_OBJECTS, *thresholds[1:])
    finally:
        gc.unfreeze()
        gc.set_threshold(*thresholds)
