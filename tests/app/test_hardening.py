"""A careless or hostile client gets a clear answer: bad bodies and headers are 422s, every
response carries the security headers, redirects stay on this site, 405s name every method."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.main import app
from app.routes import api

client = TestClient(app)
SECURITY = ("content-security-policy", "x-content-type-options", "referrer-policy")


def test_a_deeply_nested_body_is_a_422():
    body = '{"gamma": ' + "[" * 100_000 + "]" * 100_000 + "}"
    r = client.post("/api/runs/result", content=body)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body"]


def test_a_huge_body_is_refused_before_it_is_held():
    r = client.post("/api/runs/result", content=b'{"map": "' + b"." * 2_000_000 + b'"}')
    assert r.status_code == 413


def test_a_500_carries_the_security_headers(monkeypatch):
    def broken():
        raise RuntimeError("boom")

    monkeypatch.setattr(api, "describe_environments", broken)
    r = TestClient(app, raise_server_exceptions=False).get("/api/environments")
    assert r.status_code == 500 and "boom" not in r.text
    assert all(h in r.headers for h in SECURITY)


@pytest.mark.parametrize("method, path", [("GET", "/nowhere"), ("PUT", "/api/runs/result"),
                                          ("GET", "/api/runs/result?gamma=7"),
                                          ("GET", "/static/nope.js"),
                                          ("GET", "/static/nope.js/")])
def test_errors_carry_the_security_headers(method, path):
    r = client.request(method, path)
    assert r.status_code >= 400 and all(h in r.headers for h in SECURITY)


def test_405_names_every_method_of_the_path():
    for path in ("/api/runs/result", "/api/runs/stream", "/api/runs/frames"):
        r = client.put(path)
        assert r.status_code == 405 and r.headers["allow"] == "GET, POST"
    assert client.post("/lab").headers["allow"] == "GET"


def test_trailing_slash_redirect_is_relative_and_ignores_the_host():
    r = client.get("/lab/?env=bandit", headers={"Host": "evil.example"},
                   follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/lab?env=bandit"
    assert client.get("/lab/").status_code == 200  # and it lands
    assert client.get("/nowhere/", follow_redirects=False).status_code == 404


@pytest.mark.parametrize("value", ["-1", "-0", "+3", "1_000", "\u0663", "1e3", "9" * 40])
def test_last_event_id_must_be_a_plain_whole_number(value):
    r = client.get("/api/runs/stream", headers={"Last-Event-ID": value.encode()})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["header", "last-event-id"]


def test_frames_are_documented_as_ndjson():
    spec = client.get("/openapi.json").json()
    for method in ("get", "post"):
        content = spec["paths"]["/api/runs/frames"][method]["responses"]["200"]["content"]
        assert list(content) == ["application/x-ndjson"]
