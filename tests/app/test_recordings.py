"""Recordings of finished runs: a class opening one lesson computes it once (across workers too)."""

from __future__ import annotations

from array import array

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


def test_a_run_longer_than_the_wait_is_computed_by_each_request(monkeypatch, computations):
    # Waiting is bounded: past WAIT_SECONDS the request computes the run itself. CLIFF takes
    # at least 0.3 s here (10 ms a snapshot), three times the wait.
    monkeypatch.setattr("app.recordings.WAIT_SECONDS", 0.1)
    responses = concurrently(*[("/api/runs/stream", CLIFF)] * 2)
    assert len(computations) == 2
    first, second = (parse_sse(r.text) for r in responses)
    assert [e["data"] for e in first[1:-1]] == [e["data"] for e in second[1:-1]]


def waiting(settings, query, kinds, during):
    """Whether ``wait_for_others`` is still waiting after ``during()`` ran (in the loop), and
    whether it then finishes within a second once the block that marked the run ends.
    ``during`` runs inside ``computing(settings, query, "frames")``."""
    import asyncio

    async def scenario():
        with recordings.computing(settings, query, "frames"):
            waiter = asyncio.create_task(recordings.wait_for_others(settings, query, kinds))
            await asyncio.sleep(0)  # the waiter starts and, if it must, waits
            during()
            await asyncio.sleep(0.05)
            still = not waiter.done()
        await asyncio.wait_for(waiter, 1.0)  # released when the computation ends
        return still
    return asyncio.run(scenario())


def test_a_request_waits_for_the_computation_it_needs_until_it_ends(monkeypatch):
    monkeypatch.setattr("app.recordings.WAIT_SECONDS", 30.0)  # a wait would not time out
    s, q = Settings(), "env=gridworld"

    def second_computer():  # the same run computed by another request meanwhile
        with recordings.computing(s, q, "frames"):
            pass
    # The leader keeps the mark: a second computation ending does not release the waiter.
    assert waiting(s, q, ("frames",), second_computer)
    assert not waiting(s, q, ("result",), lambda: None)  # not what it needs: no wait
    assert not waiting(Settings(cache_mb=0), q, ("frames",), lambda: None)  # nothing recorded


def test_a_paced_computation_is_not_waited_for(monkeypatch):
    import asyncio

    monkeypatch.setattr("app.recordings.WAIT_SECONDS", 30.0)
    s, q = Settings(), "env=gridworld&delay_ms=50"

    async def scenario():
        with recordings.computing(s, q, "frames", mark=False):  # a paced stream's computation
            await asyncio.wait_for(recordings.wait_for_others(s, q, ("frames",)), 1.0)
    asyncio.run(scenario())


def test_a_paced_stream_keeps_its_schedule_after_a_slow_start():
    # The schedule starts with the first frame: frames computed late must not then come in
    # a catch-up burst (that showed as 1 s of lag for clients of a busy worker).
    import asyncio
    import time

    from app.scheduling import paced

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


# Workers share recordings through a directory: two server processes sharing one stand for
# two workers of `rl-classroom --workers 2` (test_cli tests the command itself).
FIGURE_2_2 = {"env": "bandit", "runs": 2000, "steps": 1000, "every": 5,
              "algorithm": "epsilon_greedy", "epsilon": 0.1}  # about a second to compute


def test_a_run_computed_by_one_worker_is_replayed_by_another(tmp_path):
    import asyncio

    import httpx

    from .live import process

    env = {"RLC_RECORDINGS_DIR": str(tmp_path)}
    uvicorn = ("uvicorn", "app.main:app", "--port", "{port}", "--log-level", "warning")
    with process(*uvicorn, env=env) as (_, a), process(*uvicorn, env=env) as (_, b):
        A, B = f"http://127.0.0.1:{a}", f"http://127.0.0.1:{b}"

        async def both():  # the teacher on A; a moment later a student's request lands on B
            async with httpx.AsyncClient(timeout=30) as c:
                first = asyncio.create_task(c.get(A + "/api/runs/stream", params=FIGURE_2_2))
                await asyncio.sleep(0.3)
                second = await c.get(B + "/api/runs/stream", params=FIGURE_2_2)
                return await first, second
        first, second = (parse_sse(r.text) for r in asyncio.run(both()))
        assert "recorded" not in first[-1]["data"]
        assert second[-1]["data"]["recorded"] is True  # B waited for A, then replayed it
        assert [e["data"] for e in second[:-1]] == [e["data"] for e in first[:-1]]
        result = httpx.get(B + "/api/runs/result", params=FIGURE_2_2, timeout=30)
        assert result.content == httpx.get(A + "/api/runs/result", params=FIGURE_2_2).content
        health = httpx.get(B + "/healthz").json()
        assert health["replays"] == 2  # the stream and the result: nothing computed on B
        cliff = httpx.get(B + "/api/runs/stream", params={**CLIFF, "seed": 9}).text
        assert "recorded" not in parse_sse(cliff)[-1]["data"]  # another run is computed


def test_the_shared_directory_keeps_to_the_budget_least_recently_used_first(tmp_path):
    import os

    from app.recording import Recording
    from app.shelf import Shelf

    s = Settings(cache_mb=1, recordings_dir=str(tmp_path))
    shelf = Shelf(str(tmp_path))
    for i, name in enumerate("abcd"):
        shelf.write(s, (name,), bytes(240_000))
        os.utime(tmp_path / shelf.name(s, (name,)), (i, i))  # a, b, c, d in that order
    assert shelf.read(s, ("a",)) == bytes(240_000)  # a is now the most recently used
    shelf.write(s, ("e",), bytes(240_000))
    assert shelf.read(s, ("b",)) is None and shelf.nbytes() <= 1_000_000
    assert all(shelf.read(s, (n,)) is not None for n in "acde")
    shelf.write(s, ("big",), bytes(300_000))  # over a quarter of the budget: not kept
    assert shelf.read(s, ("big",)) is None
    rec = Recording([b'{"a":1}\n', b'{"b":2}\n'], array("Q", [8, 16]), {"status": "ok"})
    shelf.write(s, ("r",), rec)
    back = shelf.read(s, ("r",))
    assert back.chunk(0, 2) == rec.chunk(0, 2) and back.summary == rec.summary
    path = tmp_path / shelf.name(s, ("r",))
    path.write_bytes(path.read_bytes()[:-3])  # damaged (say, a full disk): not served
    assert shelf.read(s, ("r",)) is None
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".part-")]


def test_the_shared_directory_is_looked_over_once_an_eighth_of_its_budget_is_written(
        tmp_path):
    # Listing the directory after every write cost a class's stream ends a fifth of a
    # worker: it is looked over once this worker wrote an eighth of the budget since, and
    # another worker's files count when it looks.
    import os

    from app.shelf import Shelf

    s = Settings(cache_mb=8, recordings_dir=str(tmp_path))
    shelf, other = Shelf(str(tmp_path)), Shelf(str(tmp_path))
    looks = []
    trim = shelf._trim
    shelf._trim = lambda budget: (looks.append(1), trim(budget))
    for i in range(10):  # 10 x 99 kB (and each file's header): under an eighth of 8 MB
        shelf.write(s, ("a", i), bytes(99_000))
    assert looks == []
    shelf.write(s, ("a", 10), bytes(100_000))  # an eighth of the budget written: a look
    assert len(looks) == 1
    for i in range(80):  # another worker fills the directory to 8 MB and over
        other.write(s, ("b", i), bytes(100_000))
    for i in range(11, 30):
        shelf.write(s, ("a", i), bytes(100_000))
        total = sum(e.stat().st_size for e in os.scandir(tmp_path) if e.is_file())
        assert total <= 8_000_000 * 9 // 8 + 100_000 * 4  # a share over, per worker, at most
    assert len(looks) == 2  # after its 11th and its 21st file of about 100 kB
    assert shelf.nbytes() <= 8_000_000 * 9 // 8 + 100_000


def _damages(data: bytes, other: bytes) -> dict[str, bytes]:
    """Ways a shared file goes wrong: cut short, overwritten, or another run's file."""
    import gzip as gz
    import random

    noise = random.Random(0).randbytes(len(data))
    return {"half": data[:len(data) // 2], "last byte": data[:-1],
            "B and noise": b"B" + noise, "R and noise": b"R" + noise,
            "noise": noise, "gzip": gz.compress(data), "other JSON": b'B{"status": "ok"}',
            "one bit": data[:-5] + bytes([data[-5] ^ 1]) + data[-4:],
            "another run's": other, "empty": b""}


@pytest.mark.parametrize("value", ["result", "recording"])
def test_a_damaged_shared_file_is_never_read_and_is_written_again(tmp_path, value):
    from app.recording import Recording
    from app.shelf import Shelf

    s = Settings(recordings_dir=str(tmp_path))
    shelf = Shelf(str(tmp_path))
    good = (b'{"status": "converged", "V": [0.5, 1.0]}' if value == "result" else
            Recording([b'{"a":1}\n', b'{"b":2}\n'], array("Q", [8, 16]), {"status": "ok"}))
    shelf.write(s, ("other",), good)
    shelf.write(s, ("run",), good)
    path = tmp_path / shelf.name(s, ("run",))
    data, other = path.read_bytes(), (tmp_path / shelf.name(s, ("other",))).read_bytes()
    for how, damaged in _damages(data, other).items():
        path.write_bytes(damaged)
        assert shelf.read(s, ("run",)) is None, how
        shelf.write(s, ("run",), good)  # computed again, written again
        back = shelf.read(s, ("run",))
        assert back == good if value == "result" else back.chunk(0, 2) == good.chunk(0, 2)


def test_a_damaged_shared_file_is_computed_again_by_every_worker(tmp_path):
    # `rl-classroom --workers 2` on its own directory: a recording cut to half its length, or
    # replaced by other bytes, is answered with the run (computed again), never with the file;
    # a worker keeps no damaged value in memory, so the rewritten file is served after.
    import os
    import random

    import httpx

    from .live import process

    def the_file() -> str:
        (name,) = [n for n in os.listdir(tmp_path) if len(n) == 40]
        return str(tmp_path / name)

    env = {"RLC_RECORDINGS_DIR": str(tmp_path)}
    with process("app.cli", "--port", "{port}", "--workers", "2", env=env) as (_, port):
        url = f"http://127.0.0.1:{port}/api/runs/result"
        for seed, damage in enumerate([lambda d: d[:len(d) // 2],
                                       lambda d: b"B" + random.Random(1).randbytes(len(d))]):
            query = {**CLIFF, "seed": seed}
            truth = httpx.get(url, params=query, timeout=30)
            assert truth.status_code == 200
            path = the_file()
            with open(path, "rb") as f:
                data = f.read()
            with open(path, "wb") as f:
                f.write(damage(data))
            for i in range(40):  # on both workers (handed to each in turn)
                r = httpx.get(url, params=query, timeout=30)
                assert r.status_code == 200 and r.content == truth.content
                with open(path, "rb") as f:
                    again = f.read()
                if i >= 7 and again == data:
                    break
            assert again == data  # written again, whole, by the worker that had no copy
            os.rename(path, str(tmp_path / f"seed{seed}"))  # out of the next round's way


def test_a_replay_to_a_client_taking_gzip_is_compressed_once_and_the_same(monkeypatch):
    import gzip as gz

    plain = {"Accept-Encoding": "identity"}
    first = client.get("/api/runs/stream", params=CLIFF, headers=plain)
    again = client.get("/api/runs/stream", params=CLIFF, headers=plain)  # replayed, as is
    made = []
    compress = gz.compress
    monkeypatch.setattr(gz, "compress", lambda *a: made.append(1) or compress(*a))
    zipped = [client.get("/api/runs/stream", params=CLIFF, headers={"Accept-Encoding": "gzip"})
              for _ in range(3)]
    assert all(r.headers["content-encoding"] == "gzip" for r in zipped)
    assert {r.text for r in zipped} == {again.text} and len(made) == 1
    assert parse_sse(first.text)[:-1] == parse_sse(again.text)[:-1]
    result = [client.get("/api/runs/result", params=CLIFF, headers=h)
              for h in (plain, {"Accept-Encoding": "gzip"}, {"Accept-Encoding": "gzip"})]
    assert result[1].headers["content-encoding"] == "gzip" and len(made) == 2
    assert result[0].content == result[1].content == result[2].content

