"""A careless or hostile client gets a clear answer: bad bodies and headers are 422s, every
response carries the security headers, redirects stay on this site, 405s name every method."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.deps import get_settings
from app.main import app
from app.routes import api
from app.settings import Settings

from .sse import parse_sse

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


EXPORT = {"env": "gridworld", "preset": "sb-4x4", "algorithm": "value_iteration"}


@pytest.mark.parametrize("table", ["bogus", "\u20ac", "\r\nSet-Cookie: a=b",
                                   'x"; filename="evil.html'])
def test_export_table_is_a_declared_choice(table):
    r = client.get("/lab/export.csv", params={**EXPORT, "table": table})
    assert r.status_code == 422 and "table must be one of values, curves" in r.text
    assert "set-cookie" not in r.headers and "content-disposition" not in r.headers


@pytest.mark.parametrize("table", ["values", "curves"])
def test_export_filename_is_built_from_the_validated_names(table):
    r = client.get("/lab/export.csv", params={**EXPORT, "table": table})
    assert r.status_code == 200
    assert r.headers["content-disposition"] == (
        f'attachment; filename="value_iteration-gridworld-{table}.csv"')


def test_export_values_of_a_run_without_values_is_a_422_not_the_curves():
    r = client.get("/lab/export.csv", params={"env": "bandit", "algorithm": "ucb",
                                              "steps": 10, "runs": 2, "table": "values"})
    assert r.status_code == 422 and "table" in r.text


def test_a_lower_sweep_limit_brings_the_default_within_it():
    app.dependency_overrides[get_settings] = lambda: Settings(max_sweeps=500)
    try:
        r = client.get("/api/runs/result", params={"algorithm": "policy_evaluation"})
        assert r.status_code == 200 and r.json()["spec"]["max_sweeps"] == 500
        evs = parse_sse(client.get("/api/runs/stream", params={"max_sweeps": 3}).text)
        assert evs[-1]["event"] == "done"
        r = client.get("/api/runs/result", params={"max_sweeps": 501})  # given: its own
        assert r.status_code == 422 and "RLC_MAX_SWEEPS" in r.json()["detail"][0]["msg"]
        r = client.get("/lab/explain", params={"max_sweeps": "", "frame": 1})
        assert r.status_code == 200
    finally:
        app.dependency_overrides.clear()
