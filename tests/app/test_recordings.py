"""Recordings of finished runs: a class opening one lesson computes it once per worker."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.deps import get_settings
from app.main import app
from app.recordings import recordings
from app.runner import Run
from app.settings import Settings

from .sse import parse_sse

client = TestClient(app)
CLIFF = {"env": "gridworld", "preset": "cliff", "algorithm": "sarsa", "alpha": 0.5,
         "episodes": 30, "runs": 3}


def stream(query, headers=None):
    r = client.get("/api/runs/stream", params=query, headers=headers or {})
    assert r.status_code == 200, r.text
    return parse_sse(r.text)


@pytest.fixture
def no_computing(monkeypatch):
    """After this, a run that is computed fails the test."""
    def refuse(self, *args, **kwargs):
        raise AssertionError("the run was computed again")
    return lambda: (monkeypatch.setattr(Run, "frames", refuse),
                    monkeypatch.setattr(Run, "__iter__", refuse))


def test_the_same_run_again_is_replayed_identically(no_computing):
    first = stream(CLIFF)
    assert "recorded" not in first[-1]["data"]
    no_computing()
    again = stream(CLIFF)
    assert [e["data"] for e in again[:-1]] == [e["data"] for e in first[:-1]]
    assert [e["id"] for e in again[1:-1]] == [e["id"] for e in first[1:-1]]
    assert again[-1]["data"]["recorded"] is True
    assert client.get("/healthz").json()["replays"] >= 1
    assert again[-1]["data"]["status"] == first[-1]["data"]["status"]
    ndjson = client.get("/api/runs/frames", params=CLIFF).text.splitlines()
    assert len(ndjson) == len(first)
    with pytest.raises(AssertionError, match="computed again"):  # another run is computed
        stream({**CLIFF, "seed": 1})


def test_resume_from_a_recording_gives_exactly_the_rest(no_computing):
    full = stream(CLIFF)
    no_computing()
    rest = stream(CLIFF, headers={"Last-Event-ID": "12"})
    assert [e["data"] for e in rest[1:-1]] == [e["data"] for e in full[13:-1]]


def test_result_is_recorded_too(no_computing):
    first = client.get("/api/runs/result", params=CLIFF)
    no_computing()
    assert client.get("/api/runs/result", params=CLIFF).json() == first.json()


def test_unfinished_or_refused_runs_are_not_recorded():
    app.dependency_overrides[get_settings] = lambda: Settings(max_frames=3)
    try:
        assert stream(CLIFF)[-1]["event"] == "error"  # cut by RLC_MAX_FRAMES
        assert recordings.nbytes == 0
        stream(CLIFF, headers={"Last-Event-ID": "1"})  # a resumed stream saw only a part
        assert recordings.nbytes == 0
    finally:
        app.dependency_overrides.clear()


def test_limits_are_part_of_the_key_and_the_budget_holds():
    stream(CLIFF)
    used = recordings.nbytes
    assert used > 0
    app.dependency_overrides[get_settings] = lambda: Settings(max_seconds=0.0)
    try:  # the same run under a limit it cannot meet is not served from the recording
        assert stream(CLIFF)[-1]["event"] == "error"
    finally:
        app.dependency_overrides.clear()
    app.dependency_overrides[get_settings] = lambda: Settings(cache_mb=0)
    try:
        stream({**CLIFF, "seed": 5})
        assert recordings.nbytes == used  # RLC_CACHE_MB=0 keeps nothing
    finally:
        app.dependency_overrides.clear()


def test_least_recently_used_goes_first():
    s = Settings(cache_mb=1)  # a budget of 1,000,000 bytes; one entry may take a quarter
    for name in "abcd":
        recordings.put(s, (name,), name, 240_000)
    assert recordings.get(s, ("a",)) == "a"  # a is now the most recently used
    recordings.put(s, ("e",), "e", 240_000)  # over budget: b, the least recent, goes
    assert recordings.get(s, ("b",)) is None
    assert [recordings.get(s, (n,)) for n in "acde"] == list("acde")
    recordings.put(s, ("big",), "big", 300_000)  # over a quarter of the budget: not kept
    assert recordings.get(s, ("big",)) is None and recordings.nbytes <= 1_000_000


def test_a_stream_too_large_to_keep_is_not_held_meanwhile(monkeypatch):
    # With 1 MB of budget an entry may take 250 kB; a 10x10 per-backup stream is larger.
    app.dependency_overrides[get_settings] = lambda: Settings(cache_mb=1)
    try:
        big = {"env": "gridworld", "preset": "maze", "slip": 0.2, "gamma": 0.95,
               "algorithm": "value_iteration", "granularity": "state", "max_sweeps": 60}
        offered = []
        put = recordings.put
        monkeypatch.setattr(recordings, "put", lambda *a: offered.append(a[1]) or put(*a))
        r = client.get("/api/runs/frames", params=big)
        assert len(r.text) > 250_000 and r.text.rstrip().endswith("}")
        assert [k for k in offered if k[0] == "frames"] == []  # dropped while streaming
        recordings.clear()
        stream(CLIFF)  # a small one still is kept
        assert 0 < recordings.nbytes <= 250_000
    finally:
        app.dependency_overrides.clear()


def concurrently(*requests):
    """Send requests to the app at the same moment, in one event loop (as uvicorn would)."""
    import asyncio

    import httpx

    async def go():
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://test") as c:
            return await asyncio.gather(*(c.get(path, params=q) for path, q in requests))
    return asyncio.run(go())


@pytest.fixture
def computations(monkeypatch):
    """How many times a run was computed (iterated) from here on. Each computation is slowed
    to 10 ms a snapshot (CLIFF has 30), so requests sent together surely overlap it."""
    import time

    count = []
    original = Run.__iter__

    def counting(self):
        count.append(1)
        for snap in original(self):
            time.sleep(0.01)
            yield snap
    monkeypatch.setattr(Run, "__iter__", counting)
    return count


def test_a_class_arriving_at_once_computes_the_run_once(computations):
    # The teacher and four students open the same lesson at the same moment: one computes,
    # the others wait for its recording (the run takes well under WAIT_SECONDS).
    responses = concurrently(*[("/api/runs/stream", CLIFF)] * 5)
    assert len(computations) == 1
    bodies = [parse_sse(r.text) for r in responses]
    assert all([e["data"] for e in b[1:-1]] == [e["data"] for e in bodies[0][1:-1]]
               for b in bodies)
    assert sum("recorded" in b[-1]["data"] for b in bodies) == 4
    assert client.get("/api/runs/result", params=CLIFF).status_code == 200
    assert len(computations) == 1  # the stream recorded its result as well


def test_results_asked_at_once_compute_once_and_streams_wait_for_streams(computations):
    results = concurrently(*[("/api/runs/result", CLIFF)] * 4)
    assert len(computations) == 1 and len({r.content for r in results}) == 1
    # A result request records no frames: streams of the same run still compute once.
    concurrently(*[("/api/runs/stream", CLIFF)] * 3)
    assert len(computations) == 2


def test_waiting_for_another_computation_is_bounded(monkeypatch):
    import asyncio
    import time

    s, q = Settings(), "env=gridworld"
    monkeypatch.setattr("app.recordings.WAIT_SECONDS", 0.2)
    with recordings.computing(s, q, "frames"):
        t0 = time.perf_counter()
        asyncio.run(recordings.wait_for_others(s, q, ("frames",)))
        waited = time.perf_counter() - t0
        assert waited >= 0.2  # a run longer than the wait: the request then computes it
        with recordings.computing(s, q, "frames"):  # a second computer does not take over
            pass
        assert (s, q, "frames") in recordings._computing
        t0 = time.perf_counter()
        asyncio.run(recordings.wait_for_others(s, q, ("result",)))  # not what it needs
        assert time.perf_counter() - t0 < 0.2
    assert (s, q, "frames") not in recordings._computing


def test_no_waiting_when_nothing_would_be_recorded_or_the_run_is_paced(monkeypatch):
    import asyncio
    import time

    monkeypatch.setattr("app.recordings.WAIT_SECONDS", 5.0)
    off, q = Settings(cache_mb=0), "env=gridworld"
    with recordings.computing(off, q, "frames"):
        t0 = time.perf_counter()
        asyncio.run(recordings.wait_for_others(off, q, ("frames",)))  # RLC_CACHE_MB=0
        assert time.perf_counter() - t0 < 1.0
    with recordings.computing(Settings(), q, "frames", mark=False):  # a paced computation
        assert not recordings._computing


def test_a_paced_stream_keeps_its_schedule_after_a_slow_start():
    # The schedule starts with the first frame: frames computed late must not then come in
    # a catch-up burst (that showed as 1 s of lag for clients of a busy worker).
    import asyncio
    import time

    from app.streaming import paced

    async def slow_start():
        await asyncio.sleep(0.3)
        yield [(1, "a"), (2, "b"), (3, "c")]

    async def arrivals():
        return [time.perf_counter() async for _ in paced(slow_start(), 0.05)]
    times = asyncio.run(arrivals())
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    assert len(times) == 3 and min(gaps) >= 0.045


def test_csv_export_of_a_run_just_streamed_is_not_computed_again(no_computing):
    fresh = client.get("/lab/export.csv", params={**CLIFF, "table": "curves"}).text
    recordings.clear()
    stream(CLIFF)  # the lab page's stream records the run's result
    no_computing()
    for table in ("curves", "values"):
        r = client.get("/lab/export.csv", params={**CLIFF, "table": table})
        assert r.status_code == 200 and r.text.count("\n") > 10
    assert client.get("/lab/export.csv", params={**CLIFF, "table": "curves"}).text == fresh
