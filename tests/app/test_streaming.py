"""The stream's limits and memory: RLC_MAX_FRAMES counts sent frames, recordings count their
real bytes, recordings in progress share the budget, waiting for another request is an event."""

from __future__ import annotations

import asyncio
import gc
import time
import tracemalloc

import pytest
from fastapi.testclient import TestClient

from app.deps import get_settings
from app.main import app
from app.recordings import recordings
from app.settings import Settings

from .sse import parse_sse

client = TestClient(app)
CLIFF = {"env": "gridworld", "preset": "cliff", "algorithm": "sarsa", "episodes": 100}


@pytest.fixture
def limits():
    def use(**kw):
        app.dependency_overrides[get_settings] = lambda: Settings(**kw)
    yield use
    app.dependency_overrides.clear()


def frame_ids(evs):
    return [int(e["id"]) for e in evs if e["event"] == "frame"]


@pytest.mark.parametrize("path", ["/api/runs/stream", "/api/runs/frames"])
def test_max_frames_counts_sent_frames_then_the_error(limits, path):
    limits(max_frames=20)
    r = client.get(path, params=CLIFF)
    if path.endswith("stream"):
        evs = parse_sse(r.text)
        assert frame_ids(evs) == list(range(1, 21))
        assert evs[-1]["event"] == "error" and "20 frames" in evs[-1]["data"]["message"]
    else:
        lines = r.text.splitlines()
        assert len(lines) == 1 + 20 + 1 and '"error"' in lines[-1]


def test_max_frames_on_resume_counts_from_the_resume_point(limits):
    limits(max_frames=20)
    evs = parse_sse(client.get("/api/runs/stream", params=CLIFF,
                               headers={"Last-Event-ID": "15"}).text)
    assert frame_ids(evs) == list(range(16, 36)) and evs[-1]["event"] == "error"


def test_a_run_of_exactly_max_frames_is_done_not_an_error(limits):
    n = len(frame_ids(parse_sse(client.get("/api/runs/stream", params=CLIFF).text)))
    limits(max_frames=n)
    assert parse_sse(client.get("/api/runs/stream", params=CLIFF).text)[-1]["event"] == "done"


def test_the_recordings_budget_counts_real_bytes():
    # Small frames are where a per-frame string undercounted (1/1.7 of the real size).
    small = {"env": "bandit", "algorithm": "ucb", "steps": 400, "runs": 2}
    client.get("/api/runs/stream", params={**small, "seed": 1})  # first-use allocations
    recordings.clear()
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        assert client.get("/api/runs/stream", params=small).status_code == 200
        gc.collect()
        kept = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert len(recordings) == 2  # the frames and the result
    # What the store says it holds is what it holds (the rest of the request is freed).
    assert 0.8 * kept < recordings.nbytes < 1.25 * kept, (kept, recordings.nbytes)


def test_recordings_in_progress_share_the_budget(limits):
    limits(cache_mb=1)
    s = Settings(cache_mb=1)
    assert recordings.reserve(s, 600_000) and not recordings.reserve(s, 600_000)
    recordings.release(600_000)
    assert recordings.reserve(s, 600_000)
    recordings.release(600_000)
    r = client.get("/api/runs/stream", params={**CLIFF, "episodes": 5})
    assert r.status_code == 200 and recordings.reserved == 0  # released when it ended


def test_a_waiting_request_wakes_when_the_computation_ends(monkeypatch):
    # No polling interval between the end of the computation and the waiter going on.
    monkeypatch.setattr("app.recordings.WAIT_SECONDS", 5.0)
    s, q = Settings(), "env=gridworld"

    async def scenario():
        async def compute():
            with recordings.computing(s, q, "frames"):
                await asyncio.sleep(0.2)
            return time.perf_counter()
        task = asyncio.create_task(compute())
        await asyncio.sleep(0.01)
        await recordings.wait_for_others(s, q, ("frames",))
        return time.perf_counter() - await task
    assert asyncio.run(scenario()) < 0.01


def test_a_paced_stream_sends_its_first_frame_once_computed_then_keeps_time():
    # Frame 1 goes out as soon as it is computed (not after the rest of the run), then one
    # frame per delay: computing (10 ms a frame) keeps ahead of the schedule (30 ms).
    import asyncio
    import time

    from app.scheduling import _ahead

    computed: list[int] = []

    def frames():
        for i in range(1, 7):
            time.sleep(0.01)  # computing
            yield i, b"{}"

    async def scenario():
        out = []
        async for chunk in _ahead(frames(), 0.03, lambda c: computed.extend(f for f, _ in c)):
            out.append((time.perf_counter(), chunk[0][0], len(computed)))
        return out

    out = asyncio.run(scenario())
    assert [fid for _, fid, _ in out] == [1, 2, 3, 4, 5, 6]
    assert out[0][2] == 1  # only the first computed before the first went out
    gaps = [b[0] - a[0] for a, b in zip(out, out[1:], strict=False)]
    assert min(gaps) >= 0.025


def test_a_late_paced_stream_sends_the_frames_already_due_together_never_early(monkeypatch):
    # Started with frame 1, then frames 2-3 (frame 3 ends a chunk: CHUNK_SECONDS), frame 4
    # takes 0.3 s to compute: frames 5 to 8 are then past due and go out together (one
    # write), not one send each; none goes before its time.
    import asyncio
    import time

    from app.scheduling import _ahead

    delay = 0.03

    def frames():
        for i in range(1, 9):
            time.sleep({3: 0.03, 4: 0.3}.get(i, 0.002))
            yield i, b"{}"

    async def scenario():
        out = []
        async for chunk in _ahead(frames(), delay, lambda c: None):
            out.append((time.perf_counter(), [fid for fid, _ in chunk]))
        return out

    out = asyncio.run(scenario())
    assert [fid for _, ids in out for fid in ids] == list(range(1, 9))
    assert max(len(ids) for _, ids in out) >= 3
    start = out[0][0]
    for at, ids in out:
        assert at >= start + (ids[-1] - 1) * delay - 0.002  # the last of a chunk is due too


@pytest.mark.parametrize("where", ["thread", "loop"])
def test_paced_compute_runs_the_earliest_deadline_first(where):
    # A late stream's job (due at 0.5), new streams' first frames (due on their arrival, 1.0
    # and 2.0) and frames a playing stream computes ahead of its schedule (due at 5.0): in
    # deadline order, the first to come among equal ones.
    import asyncio
    import threading

    from app.scheduling import LoopCompute, PacedCompute

    compute, order, gate = (PacedCompute() if where == "thread" else LoopCompute()), [], \
        threading.Event()

    async def scenario():
        # on the thread: a job holding it while the rest queue; on the loop the rest queue
        # before the loop runs its first slice anyway
        first = compute.submit(0.0, gate.wait if where == "thread" else gate.is_set)
        ahead = compute.submit(5.0, lambda: order.append("ahead"))
        new = compute.submit(1.0, lambda: order.append("new"))
        late = compute.submit(0.5, lambda: order.append("late"))
        newer = compute.submit(2.0, lambda: order.append("newer"))
        again = compute.submit(1.0, lambda: order.append("new again"))
        gate.set()
        await asyncio.gather(first, ahead, new, late, newer, again)

    asyncio.run(scenario())
    assert order == ["late", "new", "new again", "newer", "ahead"]


def test_a_late_stream_computes_only_its_due_frames_while_another_job_is_due():
    # A stream (frames at no cost, 10 ms apart: a job computes up to LEAD_SECONDS = 50 frames
    # of its schedule) held up 50 ms on arrival; as its first frame is made another job comes,
    # due already: the stream's next job (due earlier still) computes only the frame due,
    # not 50 ahead; once the other has run, its jobs compute ahead again.
    import asyncio
    import time

    from app.scheduling import LEAD_SECONDS, _ahead, loop_compute

    delay, lead = 0.01, int(LEAD_SECONDS / 0.01)
    events: list = []
    waiting: list = []

    def computed(chunk):
        events.append(len(chunk))
        if len(events) == 1:
            waiting.append(loop_compute().submit(time.perf_counter() - 0.001,
                                                 lambda: events.append("other")))

    def frames():
        for i in range(1, 400):
            yield i, b"{}"

    async def scenario():
        stream = _ahead(frames(), delay, computed)
        first = asyncio.ensure_future(stream.__anext__())  # queues the stream's first job
        await asyncio.sleep(0)
        hold = loop_compute().submit(0.0, lambda: time.sleep(0.05))
        await first
        async for _ in stream:
            if lead in events:
                break
        await asyncio.gather(hold, *waiting)
        await stream.aclose()

    asyncio.run(scenario())
    # its first frame; the other job ran (in the same slice, after the stream's next job: a
    # job's chunk is noted when the loop hands it on); that job's chunk, the frame due
    assert events[:3] == [1, "other", 1]
    assert lead in events  # nothing else due: a whole job ahead


def test_the_loop_computes_in_slices_and_hands_on_errors():
    # Jobs of 1 ms: a slice (SLICE_SECONDS) runs a few, then the loop runs what else is
    # ready (a callback queued meanwhile) before the next; a job's error reaches its stream.
    import asyncio
    import time

    from app.scheduling import SLICE_SECONDS, LoopCompute

    compute, order = LoopCompute(), []

    def job(i):
        def run():
            time.sleep(0.001)
            order.append(i)
        return run

    def fail():
        raise ValueError("a limit")

    async def scenario():
        loop = asyncio.get_running_loop()
        jobs = [compute.submit(float(i), job(i)) for i in range(20)]
        loop.call_soon(lambda: order.append("other"))
        bad = compute.submit(99.0, fail)
        await asyncio.gather(*jobs)
        with pytest.raises(ValueError, match="a limit"):
            await bad

    asyncio.run(scenario())
    at = order.index("other")
    assert 1 <= at <= 2 + int(SLICE_SECONDS / 0.001)  # after the first slice, not the end
    assert [x for x in order if x != "other"] == list(range(20))


@pytest.mark.parametrize("resumed", [False, True])
def test_a_paced_stream_computes_on_the_loop_until_its_frames_are_heavy(resumed):
    # Light frames (1 ms) on the event loop's thread, no hand-over of the interpreter's lock
    # at every send; from the first job whose frames took over HEAVY_SECONDS each (frames 3
    # on), on the paced-compute thread. A resume's first job (it replays what the client
    # has) is off the loop, its light frames after it on the loop again.
    import asyncio
    import threading
    import time

    from app.scheduling import HEAVY_SECONDS, _ahead

    where: dict[int, str] = {}

    def frames():
        for i in range(1, 7):
            time.sleep(0.001 if i < 3 else HEAVY_SECONDS * 1.5)
            where[i] = threading.current_thread().name
            yield i, b"{}"

    async def scenario():
        async for _ in _ahead(frames(), 0.02, lambda c: None, on_loop=not resumed):
            pass

    asyncio.run(scenario())
    loop = threading.main_thread().name
    assert where[1] == ("paced-compute" if resumed else loop)
    assert where[2] == loop and where[6] == "paced-compute"


def test_a_class_starting_at_once_sees_every_first_frame_before_any_stream_runs_ahead():
    # 40 paced streams (40 frames each, 2 ms to compute a frame, 50 ms apart) start
    # together. Each one's first frame goes out before any stream computes a frame ahead of
    # its schedule (first frames are due: others compute only what is due); once each
    # computed its whole run first, so the last student waited for everyone's.
    import asyncio
    import time

    from app.scheduling import LEAD_SECONDS, _ahead

    n, length, delay = 40, 40, 0.05
    lead = int(LEAD_SECONDS / delay)
    computed = [0] * n
    starts: list[float | None] = [None] * n
    most_ahead = [0] * n  # frames computed beyond those due, the most before every start

    def frames():
        for i in range(1, length + 1):
            time.sleep(0.002)
            yield i, b"{}"

    def noted(i):
        def note(chunk):
            computed[i] += len(chunk)
            if None in starts:  # not every stream has its first frame yet
                now = time.perf_counter()
                due = 1 if starts[i] is None else int((now - starts[i]) / delay) + 1
                most_ahead[i] = max(most_ahead[i], computed[i] - due)
        return note

    async def one(i):
        got = 0
        async for chunk in _ahead(frames(), delay, noted(i)):
            if chunk is not None:
                if starts[i] is None:
                    starts[i] = time.perf_counter()
                got += len(chunk)
        return got

    async def scenario():
        t0 = time.perf_counter()
        got = await asyncio.wait_for(asyncio.gather(*(one(i) for i in range(n))), 60)
        return t0, got

    t0, got = asyncio.run(scenario())
    assert got == [length] * n
    assert max(starts) - t0 < 1.0  # 40 first jobs of a few ms (4.8 s when each ran whole)
    # while first frames waited, no stream computed a frame before it was due (one: the race
    # of the last first frame's sending with another stream's job)
    assert max(most_ahead) <= 1 < lead


def test_a_kind_of_run_computes_its_first_job_on_the_loop_once_it_showed_light_frames():
    """The first stream of a kind (a run's parameters but its seed) computes its first frame
    in the paced-compute thread; it notes the frame light, so the next student's stream of
    that kind, another seed, starts on the loop. A heavy kind stays in the thread."""
    import asyncio

    from app.runner import Run
    from app.scheduling import HEAVY_SECONDS, FirstCosts, Frames, first_costs
    from app.settings import Settings
    from app.spec import parse

    s = Settings(cache_mb=0)

    def run(seed):
        return Run(parse({"env": "gridworld", "preset": "cliff", "algorithm": "sarsa",
                          "episodes": "3", "delay_ms": "1", "seed": str(seed)}, s), s)

    first, second = run(101), run(102)
    kind = FirstCosts.kind(first)
    assert kind == FirstCosts.kind(second) and ("seed", "101") not in kind
    first_costs._each.pop(kind, None)
    assert not first_costs.light(kind)

    async def stream(r):
        return [f for chunk in [c async for c in Frames(r, 0).chunks()] if chunk for f in chunk]

    assert len(asyncio.run(stream(first))) == 3
    assert first_costs.light(kind)  # noted by its first job
    assert len(asyncio.run(stream(second))) == 3
    first_costs.note(kind, HEAVY_SECONDS * 2)
    assert not first_costs.light(kind)
    costs = FirstCosts()
    for i in range(FirstCosts.MOST + 5):
        costs.note((i,), 0.0)
    assert len(costs._each) == FirstCosts.MOST and costs.light((FirstCosts.MOST + 4,))
    assert not costs.light((0,))  # the oldest kinds forgotten first


def test_a_streams_meta_is_the_json_of_its_runs_meta_with_the_description_written_once():
    # the environment's description (most of the meta event) is written once per kept
    # problem, and the event's data stays exactly dumps(run.meta()), run after run
    from starlette.datastructures import QueryParams

    from app import runner
    from app.encoder import dumps
    from app.lessons import LESSONS
    from app.runner import Run
    from app.settings import Settings
    from app.spec import parse, single_values

    settings = Settings()
    urls = [link.url for lesson in LESSONS for link in lesson.links if link.page == "lab"]
    written = 0
    for url in urls + urls[:3]:
        run = Run(parse(single_values(QueryParams(url.split("?", 1)[1])), settings), settings)
        assert run.meta_json() == dumps(run.meta()), url
        kept = runner.problems._described.get(id(run.problem))
        assert kept is None or (kept[0] is run.problem and kept[2] == dumps(run.env))
        written += kept is not None
    assert written  # kept problems' descriptions were written once and kept
    assert len(runner.problems._described) <= runner.problems.MOST


def test_requests_begin_one_a_pass_of_the_loop_in_the_order_they_came():
    # Five requests arriving in one pass begin in five passes, in order, and a callback
    # queued meanwhile (a frame due) runs before the second begins; alone, a request begins
    # at once.
    import asyncio

    from app.scheduling import turns

    events: list = []

    async def request(i):
        await turns().take()
        events.append(("begin", i, passes[0]))

    passes, counting = [0], [True]

    def count():  # once a pass of the loop, while the scenario runs
        passes[0] += 1
        if counting[0]:
            asyncio.get_running_loop().call_soon(count)

    async def scenario():
        loop = asyncio.get_running_loop()
        loop.call_soon(count)
        await turns().take()  # alone: at once
        events.append(("alone", passes[0]))
        await asyncio.sleep(0.01)  # (its pass over)
        tasks = [asyncio.ensure_future(request(i)) for i in range(5)]
        loop.call_soon(lambda: events.append(("due", passes[0])))
        await asyncio.gather(*tasks)
        counting[0] = False

    asyncio.run(scenario())
    assert events[0] == ("alone", 0)
    begun = [e for e in events if e[0] == "begin"]
    assert [i for _, i, _ in begun] == [0, 1, 2, 3, 4]
    at = [p for *_, p in begun]
    assert all(b > a for a, b in zip(at, at[1:], strict=False))  # one a pass
    assert events.index(("due", events[2][1])) < events.index(begun[1])


def test_a_request_waiting_for_its_turn_begins_before_a_later_job_is_computed():
    # On the loop: a job whose deadline is after a waiting request's arrival is computed
    # once that request has begun; one of an earlier deadline goes first.
    import asyncio
    import time

    from app.scheduling import loop_compute, turns

    order: list[str] = []

    async def request(name):
        await turns().take()
        order.append(name)

    async def scenario():
        await turns().take()  # this pass's turn is taken: the next requests wait
        early = loop_compute().submit(time.perf_counter() - 1.0, lambda: order.append("early"))
        first = asyncio.ensure_future(request("request 1"))
        second = asyncio.ensure_future(request("request 2"))
        await asyncio.sleep(0)  # (both wait now)
        late = loop_compute().submit(time.perf_counter() + 1.0, lambda: order.append("late"))
        await asyncio.gather(early, first, second, late)

    asyncio.run(scenario())
    assert order.index("early") < order.index("request 2")
    assert order.index("late") > order.index("request 2")
    assert order.index("request 1") < order.index("request 2")


def test_a_paced_stream_waiting_for_a_slow_frame_keeps_the_connection_alive(monkeypatch):
    # Frames of 50 ms (computed off the loop) and a keep-alive every 10 ms: the stream gives
    # ``None`` (a keep-alive comment) while it waits, then every frame, in order.
    import asyncio
    import time

    from app import scheduling

    monkeypatch.setattr(scheduling, "KEEPALIVE_SECONDS", 0.01)

    def frames():
        for i in range(1, 4):
            time.sleep(0.05)
            yield i, b"{}"

    async def scenario():
        return [c async for c in scheduling._ahead(frames(), 0.001, lambda c: None,
                                                     on_loop=False)]

    got = asyncio.run(scenario())
    assert got.count(None) >= 3
    assert [fid for chunk in got if chunk for fid, _ in chunk] == [1, 2, 3]


@pytest.mark.parametrize("when", ["waiting", "given its turn"])
def test_a_request_gone_before_its_turn_holds_no_one_up(when):
    # Three requests wait; one is cancelled (its client gone) while it waits (the second),
    # or once given its turn but before it began (the first): the other two still begin,
    # in order.
    import asyncio

    from app.scheduling import turns

    begun: list[str] = []

    async def request(name):
        await turns().take()
        begun.append(name)

    async def scenario():
        tasks = {n: asyncio.ensure_future(request(n)) for n in ("a", "b", "c")}
        await turns().take()  # (at once) this pass's turn: the three wait, in order
        await asyncio.sleep(0)
        assert [len(turns()._waiting), begun] == [3, []]
        gone = "b" if when == "waiting" else "a"
        if when == "given its turn":
            assert turns()._waiting[0][1].done()  # given its turn, not yet begun
        tasks[gone].cancel()
        rest = [t for n, t in tasks.items() if n != gone]
        await asyncio.wait_for(asyncio.gather(*rest), 5)
        assert tasks[gone].cancelled() and not turns()._waiting
        return gone

    gone = asyncio.run(scenario())
    assert begun == [n for n in ("a", "b", "c") if n != gone]


class TakingOutlet:
    """An outlet (app.scheduling.Outlet's part) that takes every chunk but those ``refuse``
    names (by their first frame's id), noting each with when it came."""

    def __init__(self, refuse=()):
        self.refuse, self.took = set(refuse), []

    def present(self) -> bool:
        return True

    def write(self, chunk) -> bool:
        if chunk[0][0] in self.refuse:
            return False
        self.took.append((time.perf_counter(), [fid for fid, _ in chunk]))
        return True


def _through(outlet, frames, delay, **kwargs):
    """``_ahead``'s yields and the outlet's chunks for ``frames``, and when it began."""
    from app import scheduling

    async def scenario():
        return [c async for c in scheduling._ahead(frames, delay, lambda c: None,
                                                     outlet=outlet, **kwargs)]

    t0 = time.perf_counter()
    return asyncio.run(scenario()), t0


def test_a_paced_stream_s_frames_go_to_its_outlet_on_their_schedule_not_up_the_generator():
    # With an outlet that takes them, the frames go there from the loop's callbacks while
    # the generator waits: all of them, in order, none yielded, each no earlier than its
    # time on the schedule (one per delay from the first, which goes as soon as it is made).
    outlet = TakingOutlet()
    got, t0 = _through(outlet, ((i, b"{}") for i in range(1, 9)), 0.02)
    assert got == []
    assert [fid for _, ids in outlet.took for fid in ids] == list(range(1, 9))
    first = outlet.took[0][0]
    assert first - t0 < 0.5
    sent = 0
    for when, ids in outlet.took:
        assert when >= first + sent * 0.02 - 0.002  # never ahead of its time
        sent += len(ids)


def test_chunks_the_outlet_will_not_take_go_up_the_generator_in_their_turn():
    # (its client's socket full, say): those frames are yielded, the others still go to
    # the outlet, and every frame goes once, in order.
    outlet = TakingOutlet(refuse={3, 4, 7})
    got, _ = _through(outlet, ((i, b"{}") for i in range(1, 10)), 0.01)
    yielded = [[fid for fid, _ in chunk] for chunk in got]
    assert {fid for ids in yielded for fid in ids} >= {3, 4, 7}
    taken = [fid for _, ids in outlet.took for fid in ids]
    assert sorted(taken + [f for ids in yielded for f in ids]) == list(range(1, 10))
    assert taken == sorted(taken)


def test_a_parked_stream_keeps_its_connection_alive_only_while_nothing_goes(monkeypatch):
    # Keep-alives while the generator is parked: none while frames go to the outlet more
    # often than KEEPALIVE_SECONDS, and some while a slow frame is computed (off the loop).
    from app import scheduling

    monkeypatch.setattr(scheduling, "KEEPALIVE_SECONDS", 0.03)
    outlet = TakingOutlet()
    got, _ = _through(outlet, ((i, b"{}") for i in range(1, 21)), 0.005)
    assert got == [] and len([1 for _, ids in outlet.took for _ in ids]) == 20

    def slow():
        for i in range(1, 4):
            time.sleep(0.1)
            yield i, b"{}"

    outlet = TakingOutlet()
    got, _ = _through(outlet, slow(), 0.001, on_loop=False)
    assert got.count(None) >= 3 and all(c is None for c in got)
    assert [fid for _, ids in outlet.took for fid in ids] == [1, 2, 3]


def test_a_limit_reached_after_frames_comes_after_them_through_the_outlet():
    from app.runner import RunTimeout

    def frames():
        yield from ((i, b"{}") for i in range(1, 4))
        raise RunTimeout("the most the server gives one run", "RLC_MAX_SECONDS")

    outlet = TakingOutlet()
    with pytest.raises(RunTimeout):
        _through(outlet, frames(), 0.005)
    assert [fid for _, ids in outlet.took for fid in ids] == [1, 2, 3]


def test_a_stream_closed_while_parked_sends_nothing_more():
    # Its client gone: the generator is closed while its frames wait for their times; no
    # callback writes one afterwards.
    from app import scheduling

    outlet = TakingOutlet()

    async def scenario():
        ahead = scheduling._ahead(((i, b"{}") for i in range(1, 50)), 0.02, lambda c: None,
                                  outlet=outlet)
        task = asyncio.ensure_future(ahead.__anext__())
        await asyncio.sleep(0.07)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        await ahead.aclose()
        count = len(outlet.took)
        await asyncio.sleep(0.1)
        return count

    count = asyncio.run(scenario())
    assert 2 <= count <= 6 and len(outlet.took) == count
