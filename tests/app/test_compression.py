"""Gzip on pages, JSON, NDJSON and the event stream; live frames stay live; static files are
not compressed twice."""

from __future__ import annotations

import asyncio
import time
import zlib

import httpx
import pytest
from fastapi.testclient import TestClient

from app.compression import Gzip, accepts_gzip
from app.main import app

GZIP = {"Accept-Encoding": "gzip"}
PLAIN = {"Accept-Encoding": "identity"}
SMALL_RUN = "env=gridworld&preset=sb-4x4&algorithm=value_iteration"


@pytest.fixture(scope="module")
def client():
    with TestClient(app) as c:
        yield c


def raw_get(client, url: str, headers: dict) -> tuple[httpx.Headers, bytes]:
    with client.stream("GET", url, headers=headers) as r:
        assert r.status_code == 200, r.read()
        return r.headers, b"".join(r.iter_raw())


@pytest.mark.parametrize("url, kind", [
    ("/", "text/html"),
    ("/compare?env=gridworld&preset=cliff&algorithm=sarsa&algorithm=q_learning", "text/html"),
    (f"/api/runs/result?{SMALL_RUN}", "application/json"),
    (f"/api/runs/frames?{SMALL_RUN}", "application/x-ndjson"),
    (f"/api/runs/stream?{SMALL_RUN}", "text/event-stream"),
    ("/api/algorithms", "application/json"),
])
def test_compressible_answers_are_gzipped_when_asked(client, url, kind):
    plain_headers, plain = raw_get(client, url, PLAIN)
    headers, packed = raw_get(client, url, GZIP)
    assert headers["content-type"].startswith(kind)
    assert headers["content-encoding"] == "gzip"
    assert "content-encoding" not in plain_headers
    for h in (headers, plain_headers):  # both, so a cache keeps the two apart
        assert "accept-encoding" in h["vary"].lower()
    text = zlib.decompress(packed, 31)
    if "stream" in url or "frames" in url:  # the done event carries its computing time
        cut = text.index(b"done")
        assert text[:cut] == plain[:cut]
    else:
        assert text == plain
    assert len(packed) < len(plain)
    if "content-length" in headers:
        assert int(headers["content-length"]) == len(packed)


def test_page_keeps_its_own_vary(client):
    headers, _ = raw_get(client, "/", GZIP)
    assert [v.strip() for v in headers["vary"].split(",")] == ["HX-Request", "Accept-Encoding"]


def test_static_files_are_not_compressed_twice(client):
    page = client.get("/").text
    src = page.split('<script src="', 1)[1].split('"', 1)[0]
    headers, packed = raw_get(client, src, GZIP)
    assert headers["content-encoding"] == "gzip"
    assert headers.get_list("vary") == ["Accept-Encoding"]
    body = zlib.decompress(packed, 31)
    assert body[:2] != b"\x1f\x8b"  # one layer of gzip, then the script itself
    assert b"function" in body or b"=>" in body


def test_refused_or_absent_gzip_is_identity(client):
    for value in ("gzip;q=0", "identity", "br", ""):
        headers, body = raw_get(client, "/", {"Accept-Encoding": value})
        assert "content-encoding" not in headers and body.lstrip().startswith(b"<!")


def test_accept_encoding_parsing():
    assert accepts_gzip("gzip, deflate, br") and accepts_gzip("br;q=1.0, gzip;q=0.8")
    assert accepts_gzip("*") and accepts_gzip("GZIP")
    assert not accepts_gzip("gzip;q=0") and not accepts_gzip("deflate") and not accepts_gzip("")


def test_tiny_bodies_go_as_they_are(client):
    headers, body = raw_get(client, "/healthz", GZIP)
    assert len(body) < 256 and "content-encoding" not in headers


@pytest.mark.parametrize("library", ["isal", "zlib"])
def test_each_body_message_is_flushed_decodable_on_its_own(library, monkeypatch):
    """What the app sends as one message reaches the client whole before the app sends more:
    the middleware may not sit on a frame until the next one comes. With ISA-L's deflate (the
    streams' compressor) and with zlib (where isal cannot be imported), read by zlib's
    inflate as a browser's."""
    from app import compression

    if library == "zlib":
        monkeypatch.setattr(compression, "_isal", None)
    else:
        assert compression._isal is not None  # a dependency: installed with the app
        assert type(compression.stream_compressor()).__module__.startswith("isal")
    parts = [b"event: meta\ndata: {}\n\n"] + [
        f"id: {i}\nevent: frame\ndata: {{\"V\": [{i}]}}\n\n".encode() for i in range(1, 6)]
    wire: list[bytes] = []
    decoder = zlib.decompressobj(31)
    seen = bytearray()

    async def stream_app(scope, receive, send):
        await send({"type": "http.response.start", "status": 200,
                    "headers": [(b"content-type", b"text/event-stream; charset=utf-8")]})
        for i, part in enumerate(parts):
            await send({"type": "http.response.body", "body": part, "more_body": True})
            # Everything sent so far is on the wire and decodes to exactly what was sent.
            assert bytes(seen) == b"".join(parts[:i + 1])
        await send({"type": "http.response.body", "body": b"", "more_body": False})

    async def send(message):
        if message["type"] == "http.response.start":
            headers = dict(message["headers"])
            assert headers[b"content-encoding"] == b"gzip"
            assert b"content-length" not in headers
        else:
            wire.append(message["body"])
            seen.extend(decoder.decompress(message["body"]))

    async def receive():
        await asyncio.sleep(3600)

    scope = {"type": "http", "method": "GET", "headers": [(b"accept-encoding", b"gzip")]}
    asyncio.run(Gzip(stream_app)(scope, receive, send))
    assert zlib.decompress(b"".join(wire), 31) == b"".join(parts)  # and it ends properly


def test_live_gzip_stream_arrives_frame_by_frame_and_a_leaver_stops_the_run(base_url):
    # Paced frames 100 ms apart: each read off the socket must decode to whole events (a
    # frame held back in the compressor would end a read mid-event, or arrive a frame late).
    query = {"env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
             "granularity": "state", "delay_ms": 100, "max_sweeps": 400}
    decoder = zlib.decompressobj(31)
    frames, arrivals = 0, []
    with httpx.Client(timeout=10) as c, c.stream("GET", base_url + "/api/runs/stream",
                                                 params=query, headers=GZIP) as r:
        assert r.headers["content-encoding"] == "gzip"
        t0 = time.perf_counter()
        for raw in r.iter_raw():
            text = decoder.decompress(raw).decode().replace("\r\n", "\n")
            assert text.endswith("\n\n"), text
            frames += text.count("event: frame")
            arrivals += [time.perf_counter() - t0] * text.count("event: frame")
            if frames == 2:  # while the client reads (leaving the loop closes the response)
                assert httpx.get(base_url + "/healthz").json()["active_runs"] == 1
            if frames >= 4:
                break
    assert arrivals[3] - arrivals[0] < 3 * 0.1 + 0.2  # on schedule, not held back
    deadline = time.monotonic() + 3
    while httpx.get(base_url + "/healthz").json()["active_runs"] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert httpx.get(base_url + "/healthz").json()["active_runs"] == 0
