"""When a run's frames are computed and handed on: chunks computed off the loop, a paced
stream's frames computed ahead of its schedule and sent on it, keep-alive gaps, resume, and the
recording of a run once it is complete. The wire formats are app.formats; a client that stops
reading is app.stalls'.

A paced stream (``delay_ms`` > 0) computes its frames ahead of its schedule and only sends them
on it: a class of hundreds of distinct runs then spends its CPU where it has room, and a
stream that has started is not held up by the runs of students who have just arrived. Its
frames are computed on the event loop itself (:class:`LoopCompute`), in slices of at most
SLICE_SECONDS between which the loop sends what is due and reads what came: a thread computing
beside the loop takes the interpreter's lock whenever the loop lets it go, at every socket write
and every compression, and the loop then waits for it back (with 50 paced students on one
worker, a 3.7 kB frame's compression took 1.0 ms and its send 0.6 ms of the loop's time, nearly
all of it waiting, so a class's sends fell seconds behind). A stream whose frames are heavy
(over HEAVY_SECONDS each), one that first replays the frames a reconnecting client has, and the
first job of a stream whose kind of run (its parameters but the seed) has not shown light
frames before (:class:`FirstCosts`: a heavy first frame would hold every send of the worker)
are computed by one thread per worker instead (:class:`PacedCompute`, the loop taking the
lock back quickly, SWITCH_SECONDS). Both go in deadline order across their streams: a job's
deadline is when its stream's schedule needs the job's first frame, a first frame's is its
stream's arrival. And while any job waits whose deadline has come (a first frame, a frame due
now), a job computes only its own stream's frames due by then (one at least), nothing ahead of
its schedule; otherwise up to LEAD_SECONDS of it, then it goes back in line under its next
deadline. So when a class arrives together, every first frame is computed before any stream
computes ahead, and the students whose first frame came early get their next frames on time
too: a stream that has started is never put behind all the late arrivals' first frames (as
"first frames first" did: 150 students on one worker, a started stream's second frame waited
0.2-0.36 s for the rest of the class's first frames), nor the other way round (a job of
LEAD_SECONDS of a schedule computed while others wait would put the last arrivals' first
frames seconds behind).

Requests begin in turns too (:class:`Turns`), one a pass of the loop: a class's arriving
requests go between the frames due, not all before them, and a job whose deadline is later
than a waiting request's arrival waits for that request to begin.

Memory a stream holds is bounded: a chunk is at most CHUNK_BYTES of JSON (and one computed
ahead); a paced stream holds at most AHEAD_BYTES computed ahead; the server's transport
buffers at most its high-water mark (64 KiB) before a send waits; a recording in progress is
counted against the recordings budget; and a send that waits longer than RLC_STALL_SECONDS
ends the stream (app.stalls), so a client that never reads frees its slot.
"""

from __future__ import annotations

import asyncio
import heapq
import itertools
import os
import sys
import threading
import time
import weakref
from array import array
from collections import deque
from collections.abc import AsyncIterator, Callable, Iterator
from functools import partial
from typing import Any

import anyio

from app.recording import Recording
from app.recordings import record_result, recordings
from app.runner import Run, RunTimeout
from app.serving import WRITE

CHUNK_SECONDS = 0.02  # compute at most this long off the loop before handing frames over
CHUNK_FRAMES = 512
CHUNK_BYTES = 256_000  # and at most this much JSON: what a stream holds beyond the socket's
AHEAD_BYTES = 512_000  # a paced stream's frames computed ahead of the schedule, at most
AHEAD_SECONDS = 10.0  # and at most this much of its schedule
LEAD_SECONDS = 0.5  # of its schedule a paced stream's job computes at most, then others go
SLICE_SECONDS = 0.002  # the event loop computes about this long at most, then sends again
HEAVY_SECONDS = 0.01  # a paced stream whose frames take longer each is computed in a thread
# The paced-compute thread's scheduling priority below the event loop's: none, since first
# frames are computed there too, and on a machine shared with other work a niced thread
# loses its core to that work (the deadline order and SWITCH_SECONDS keep sends on time).
COMPUTE_NICE = 0
SWITCH_SECONDS = 0.0005  # how long a thread holding the GIL keeps it from one waiting for it
KEEPALIVE_SECONDS = 15.0  # a comment line when nothing else was sent for this long

Frame = tuple[int, bytes]  # a frame's id and its JSON


def _taker(frames: Iterator[Frame]) -> Callable[[int], tuple[list[Frame], BaseException | None]]:
    """A function that computes the next chunk of ``frames`` (in a worker thread): at most
    ``limit`` frames, ``seconds`` (CHUNK_SECONDS) of work and CHUNK_BYTES of JSON. A limit reached
    (RunTimeout) after some frames comes back beside them, to be raised after they are sent."""

    def take(limit: int, seconds: float = CHUNK_SECONDS
             ) -> tuple[list[Frame], BaseException | None]:
        out: list[Frame] = []
        t0, size = time.perf_counter(), 0
        try:
            for frame in frames:  # (id, JSON): encoded here, off the loop too
                out.append(frame)
                size += len(frame[1])
                if (len(out) >= limit or size > CHUNK_BYTES
                        or time.perf_counter() - t0 > seconds):
                    break
        except RunTimeout as e:
            if not out:
                raise
            return out, e  # send what was made first
        return out, None

    return take


async def computed_chunks(frames: Iterator[Frame]) -> AsyncIterator[list[Frame] | None]:
    """Frames in chunks computed in a worker thread, so the event loop stays free.

    The first chunk is one frame (a quick first paint); later ones grow to CHUNK_FRAMES, each
    at most CHUNK_SECONDS of work and CHUNK_BYTES of JSON. While a chunk takes longer than
    KEEPALIVE_SECONDS, ``None`` comes instead, so the caller can keep the connection alive. An
    error (a limit reached) comes after the frames made before it. (No task group spans a
    ``yield``: a client that leaves closes this generator from another task, and cancel
    scopes must not cross that.)
    """
    take = _taker(frames)
    failed: BaseException | None = None

    def start(limit: int) -> asyncio.Future:
        return asyncio.ensure_future(anyio.to_thread.run_sync(take, limit))

    limit = 1
    task = start(limit)
    try:
        while True:
            while not (await asyncio.wait({task}, timeout=KEEPALIVE_SECONDS))[0]:
                yield None
            chunk, failed = task.result()
            if not chunk:
                return
            limit = min(CHUNK_FRAMES, limit * 8)
            if failed is None:
                task = start(limit)  # compute the next chunk while this one goes out
            yield chunk
            if failed is not None:
                raise failed
    finally:
        if not task.done():
            task.cancel()  # the thread finishes its chunk (<= CHUNK_SECONDS) and stops


class _Queue:
    """A heap of jobs, (deadline, order, ...) each: what both compute queues share."""

    _heap: list

    def due(self, now: float) -> bool:
        """Whether a job waits whose deadline is ``now`` or earlier."""
        try:
            return self._heap[0][0] <= now
        except IndexError:  # none waits (or the other thread took the last)
            return False


class LoopCompute(_Queue):
    """Paced streams' jobs (chunks) on the event loop's own thread, the earliest deadline first (the
    first to come among equal ones), as :class:`PacedCompute` orders them; at most SLICE_SECONDS of
    jobs at a time (one job at least), then the loop does what else it has to (sends, reads, new
    requests) before the next slice. One per event loop: :func:`loop_compute`."""

    def __init__(self) -> None:  # (no reference to its loop: the loop's entry keeps it)
        self._heap: list = []
        self._seq = itertools.count()
        self._scheduled = False

    def submit(self, deadline: float, fn: Callable[[], Any]) -> asyncio.Future:
        """Queue ``fn`` under ``deadline``."""
        loop = asyncio.get_running_loop()
        future = loop.create_future()
        heapq.heappush(self._heap, (deadline, next(self._seq), fn, future))
        if not self._scheduled:
            self._scheduled = True
            loop.call_soon(self._slice)
        return future

    def _slice(self) -> None:
        heap, t0 = self._heap, time.perf_counter()
        waiting = turns()
        try:
            while heap:
                if waiting.waits(heap[0][0]):
                    break  # a request that came before this job's deadline begins first
                *_, fn, future = heapq.heappop(heap)
                if future.cancelled():  # its stream ended while it waited
                    continue
                try:
                    future.set_result(fn())
                except Exception as e:  # handed to the stream, raised there
                    future.set_exception(e)
                if time.perf_counter() - t0 >= SLICE_SECONDS:
                    break
        finally:  # (even if something no stream can take went up: the others go on)
            if heap:
                asyncio.get_running_loop().call_soon(self._slice)  # after what else is ready
            else:
                self._scheduled = False


_loop_computes: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class FirstCosts:
    """How long a frame of each kind of run took in its stream's first job (a run's
    parameters but its seed): a stream computes its first job on the loop only where a run
    of its kind showed light frames before, in the paced-compute thread otherwise, so that a
    heavy first frame (a large model's first sweep: 0.1-0.2 s) never
    holds up the loop's sends to the students already watching. A class on one lesson pays
    it once: its first student's first frame in the thread, the others' on the loop.
    Bounded: the MOST kinds seen last."""

    MOST = 256

    def __init__(self) -> None:
        self._each: dict[tuple, float] = {}
        self._lock = threading.Lock()  # (the thread notes costs too)

    @staticmethod
    def kind(run: Run) -> tuple:
        return tuple(sorted((k, str(v)) for k, v in run.spec.values.items() if k != "seed"))

    def light(self, kind: tuple) -> bool:
        each = self._each.get(kind)
        return each is not None and each <= HEAVY_SECONDS

    def note(self, kind: tuple, each: float) -> None:
        with self._lock:
            self._each.pop(kind, None)
            self._each[kind] = each
            while len(self._each) > self.MOST:
                self._each.pop(next(iter(self._each)))


first_costs = FirstCosts()


def _of_loop(table: weakref.WeakKeyDictionary, make: Callable[[], Any]) -> Any:
    """The running event loop's own object in ``table`` (made by ``make`` the first time)."""
    loop = asyncio.get_running_loop()
    found = table.get(loop)
    if found is None:
        found = table[loop] = make()
    return found


def loop_compute() -> LoopCompute:
    """The running event loop's LoopCompute."""
    return _of_loop(_loop_computes, LoopCompute)


class Turns:
    """Requests begin in turns, one a pass of the event loop, in the order they came.

    A request's start (routing, validation, the run built, the response begun: about a
    millisecond) runs on the loop until its first wait. A class arriving together brings
    its requests in a few passes of the loop, and each pass then began a hundred of them in
    a row while the frames due meanwhile waited: 300 students replaying one recorded run on
    two workers, the streams that had begun sent their second to fourth frames together,
    0.12-0.17 s late (p99 lag 45-61 ms; taking turns, 10-11 ms). Taking turns, a request
    that finds others waiting (or one begun in this pass already) waits for the next pass,
    so what came due meanwhile (a frame's send, a first frame's computing: LoopCompute's
    jobs of an earlier deadline) goes between two; requests begin in the order they came.
    A middleware takes the turn (app.middleware.TakeTurns). One per event loop:
    :func:`turns`."""

    def __init__(self) -> None:
        # (arrival, its turn) of each request waiting, the first perhaps given its turn and
        # about to begin (it leaves when it begins)
        self._waiting: deque[tuple[float, asyncio.Future]] = deque()
        self._passing = False  # a request began in this pass (the next pass is scheduled)

    async def take(self) -> None:
        """Wait for this request's turn."""
        loop = asyncio.get_running_loop()
        if not self._passing and not self._waiting:
            self._begin(loop)
            return
        entry = (time.perf_counter(), loop.create_future())
        self._waiting.append(entry)
        try:
            await entry[1]
        except BaseException:  # its request is gone (cancelled), perhaps with its turn
            self._waiting.remove(entry)
            if not self._passing:
                self._begin(loop)  # the next one's turn, in the next pass
            raise
        self._waiting.popleft()  # (this one: the first, given its turn)
        self._begin(loop)

    def waits(self, deadline: float) -> bool:
        """Whether a request that came before ``deadline`` waits to begin."""
        return bool(self._waiting) and self._waiting[0][0] < deadline

    def _begin(self, loop: asyncio.AbstractEventLoop) -> None:
        self._passing = True
        loop.call_soon(self._next)  # (in the loop's next pass: what is due goes first)

    def _next(self) -> None:
        self._passing = False
        if self._waiting and not self._waiting[0][1].done():
            self._waiting[0][1].set_result(None)  # it begins in the next pass


_turns: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def turns() -> Turns:
    """The running event loop's Turns."""
    return _of_loop(_turns, Turns)


class PacedCompute(_Queue):
    """The worker's thread for the frames of paced streams too heavy for the loop (or resumed). Jobs
    (chunks) run one at a time, the earliest deadline first (the time its stream's schedule needs
    the job's first frame, a first frame's its stream's arrival; the first to arrive among equal
    ones): a stream that is late before one that is not. The thread runs COMPUTE_NICE below the
    event loop's priority, where the system allows it (see there), and the process's GIL switch
    interval is SWITCH_SECONDS, so that sending on time comes before computing ahead."""

    def __init__(self) -> None:
        self._heap: list = []
        self._seq = itertools.count()
        self._cv = threading.Condition()
        self._thread: threading.Thread | None = None

    def submit(self, deadline: float, fn: Callable[[], Any]) -> asyncio.Future:
        """Queue ``fn`` under ``deadline``."""
        loop = asyncio.get_running_loop()
        future = loop.create_future()
        with self._cv:
            heapq.heappush(self._heap, (deadline, next(self._seq), fn, future, loop))
            if self._thread is None:
                self._thread = threading.Thread(target=self._work, name="paced-compute",
                                                daemon=True)
                self._thread.start()
            self._cv.notify()
        return future

    def _work(self) -> None:
        # The event loop gives up the GIL in every socket write and compression, and then
        # waits for this thread to hand it back: by default after up to 5 ms, so sends queue
        # behind the computing. A shorter interval for the whole process: p99 lag of 300
        # paced students on two workers 197 -> 34 ms (benchmarks/load.py, same load).
        sys.setswitchinterval(SWITCH_SECONDS)
        try:  # Linux: a thread's own nice value
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(),
                           min(19, os.getpriority(os.PRIO_PROCESS, 0) + COMPUTE_NICE))
        except (AttributeError, OSError):
            pass
        while True:
            with self._cv:
                while not self._heap:
                    self._cv.wait()
                *_, fn, future, loop = heapq.heappop(self._heap)
            if future.cancelled():  # its stream ended while it waited
                continue
            try:
                result, ok = fn(), True
            except BaseException as e:  # handed to the stream, raised there
                result, ok = e, False
            try:
                loop.call_soon_threadsafe(_settle, future, ok, result)
            except RuntimeError:  # that event loop is closed
                pass


def _settle(future: asyncio.Future, ok: bool, result: Any) -> None:
    if not future.done():
        future.set_result(result) if ok else future.set_exception(result)


paced_compute = PacedCompute()


class Outlet:
    """Where a paced stream's frames go once due, without coming back up its generators: the
    response's body writer (``extensions[app.serving.WRITE]``, the server's or Gzip's, bound
    by the response, app.stalls.RunStream) takes each chunk at once as ``render`` writes it,
    while the server would write it so itself (``write`` says whether it did). A paced frame
    otherwise went up three generators, the response's loop and seven ASGI senders (the
    app's, the middleware's, the server's), none of which changes a body part; where the
    writer is not there (another server, a test client) or not ready (the client's socket
    full, the response not begun), the chunk goes that way, in order with the others."""

    __slots__ = ("render", "scope")

    def __init__(self, render: Callable[[list[Frame]], bytes]):
        self.render = render
        self.scope: dict | None = None  # the response's, once it is sent

    def present(self) -> bool:
        """Whether the response has a writer at all (not ready, perhaps, for now)."""
        return bool(self.scope) and WRITE in self.scope.get("extensions", {})

    def write(self, chunk: list[Frame]) -> bool:
        writer = self.scope.get("extensions", {}).get(WRITE) if self.scope else None
        if writer is None or not writer.ready():
            return False
        writer.write(self.render(chunk))
        return True


async def _ahead(frames: Iterator[Frame], delay: float,
                 computed: Callable[[list[Frame]], None], on_loop: bool = True,
                 first_cost: Callable[[float], None] | None = None,
                 outlet: Outlet | None = None) -> AsyncIterator[list[Frame] | None]:
    """A paced stream's frames on its schedule (one per ``delay`` seconds from the first, which goes
    out as soon as it is computed; a frame late for it goes with the others already due, in one
    chunk), computed in deadline order on the loop (``on_loop``, while its frames take at most
    HEAVY_SECONDS each) or by ``paced_compute``: jobs of at most LEAD_SECONDS of the schedule (only
    the frames due, while another stream's are) and one slice of work (the first: the first frame
    alone), up to AHEAD_BYTES and AHEAD_SECONDS ahead. ``computed`` sees each chunk as it is made
    (the recording), ``first_cost`` the seconds a frame of the first job took. ``None`` comes
    instead of a frame while nothing was sent for KEEPALIVE_SECONDS. An error (a limit reached)
    comes after the frames made before it. Chunks that ``outlet`` takes are not yielded."""
    take = _taker(frames)
    loop = asyncio.get_running_loop()
    buffer: deque[Frame] = deque()
    held = 0  # bytes in ``buffer``
    arrived = time.perf_counter()
    start: float | None = None  # when the first frame went out
    sent = 0
    done, failed = False, None  # no more frames; the error that ended them
    job: asyncio.Future | None = None
    waiter: asyncio.Future | None = None
    closed = False
    here = on_loop  # computed on the event loop (LoopCompute), else by paced_compute
    lead = max(1, min(CHUNK_FRAMES, int(LEAD_SECONDS / delay)))  # frames a job computes
    # With an outlet, the generator waits (parked, in ``wake``) while ``emit`` writes the
    # frames at their times from loop callbacks: a paced frame then wakes no task and climbs
    # no generator. ``direct`` is False while a chunk the outlet would not take goes up.
    parked, direct = False, outlet is not None and outlet.present()
    emitter: asyncio.TimerHandle | asyncio.Handle | None = None

    def room() -> bool:
        return (not done and failed is None and held < AHEAD_BYTES
                and len(buffer) * delay < AHEAD_SECONDS)

    def deadline() -> float:
        """When the schedule needs the next frame to compute (the first: on arrival)."""
        return (arrived if start is None else start) + (sent + len(buffer)) * delay

    on, waiting = loop_compute(), turns()

    def submit() -> None:
        nonlocal job
        first = not (sent or buffer)
        limit, seconds = 1 if first else lead, SLICE_SECONDS if here else CHUNK_SECONDS

        def work() -> tuple[list[Frame], BaseException | None, float]:
            t0 = time.perf_counter()
            n = limit
            if not first and (on.due(t0) or paced_compute.due(t0) or waiting.waits(t0)):
                # another stream's frame is due (a first frame: on its arrival): only this
                # one's frames due by now (one at least), nothing ahead of its schedule
                due = 1 if start is None else int((t0 - start) / delay) + 1 - sent - len(buffer)
                n = max(1, min(limit, due))
            chunk, error = take(n, seconds)
            return chunk, error, (time.perf_counter() - t0) / max(1, len(chunk))

        job = (on if here else paced_compute).submit(deadline(), work)
        job.add_done_callback(finished)

    def due(now: float) -> int:
        """How many of the frames held are due by ``now`` (the first is)."""
        n = 1
        while n < len(buffer) and start + (sent + n) * delay <= now:
            n += 1
        return n

    def went(chunk: list[Frame]) -> None:
        """``chunk`` (the first frames held) is sent: the next job, if there is room."""
        nonlocal held, sent
        held -= sum(len(js) for _, js in chunk)
        sent += len(chunk)
        if job is None and room():
            submit()

    def rouse() -> None:
        if waiter is not None and not waiter.done():
            waiter.set_result(True)

    def arm() -> None:
        """``emit`` at the next frame's time (now, for the first)."""
        nonlocal emitter
        wait = 0.0 if start is None else start + sent * delay - time.perf_counter()
        emitter = loop.call_later(wait, emit) if wait > 0 else loop.call_soon(emit)

    def emit() -> None:
        """(While the generator is parked) the frames due, to the outlet; then the next
        one's time armed, or the generator roused: at the end, or for a chunk the outlet
        would not take (it goes up, in its turn)."""
        nonlocal emitter, start, direct
        emitter = None
        if closed or not parked:
            return
        if not buffer:
            if done or failed is not None:
                rouse()
            return
        now = time.perf_counter()
        if start is None:
            start = now
        if start + sent * delay > now:
            arm()
            return
        chunk = [buffer[i] for i in range(due(now))]
        if not outlet.write(chunk):
            direct = False
            rouse()
            return
        for _ in chunk:
            buffer.popleft()
        went(chunk)
        if buffer:
            arm()
        elif done or failed is not None:
            rouse()

    def finished(future: asyncio.Future) -> None:
        nonlocal job, held, done, failed, waiter, here
        job = None
        if closed or future.cancelled():
            return
        try:
            chunk, error, each = future.result()
        except BaseException as e:
            chunk, error, each = [], e, 0.0
        if first_cost is not None and not (sent or buffer) and chunk:
            first_cost(each)
        here = each <= HEAVY_SECONDS  # a heavy stream goes to the thread for good
        if chunk:
            buffer.extend(chunk)
            held += sum(len(js) for _, js in chunk)
            computed(chunk)
        else:
            done = True
        failed = failed or error
        if room():
            submit()
        if not (parked and direct):
            rouse()
        elif buffer:
            if emitter is None:
                arm()
        elif done or failed is not None:
            rouse()

    async def wake() -> bool:
        """Wait for the next chunk (parked: while ``emit`` sends what is due); False after
        KEEPALIVE_SECONDS in which nothing came or went."""
        nonlocal waiter, parked
        while True:
            # (its own timer, 2-3 us more than the future alone, where asyncio.wait's set,
            # callbacks and timer took 11 us)
            mark = sent
            waiter = loop.create_future()
            timer = loop.call_later(KEEPALIVE_SECONDS, _settle, waiter, True, False)
            parked = True
            try:
                woke = await waiter
            finally:
                parked = False
                timer.cancel()
            if woke or sent == mark:
                return woke

    try:
        submit()
        while True:
            if not buffer:
                if done or failed is not None:
                    break
                if job is None:
                    submit()
                if not await wake():  # late: it shows as lag
                    yield None
                continue
            if direct:
                if emitter is None:
                    arm()
                if not await wake():
                    yield None
                continue
            if start is None:
                start = time.perf_counter()
            wait = start + sent * delay - time.perf_counter()
            if wait > 0:
                await asyncio.sleep(wait)
            # The frame due now, and with it any others already due (a late stream catches
            # up in one write, not one send per frame, so a busy loop does less, not more).
            chunk = [buffer.popleft() for _ in range(due(time.perf_counter()))]
            went(chunk)
            if outlet is None or not outlet.write(chunk):
                yield chunk
            direct = outlet is not None and outlet.present()  # (the outlet's turn again)
        if failed is not None:
            raise failed
    finally:
        closed = True
        if job is not None:
            job.cancel()  # not yet started: skipped; started: finishes its chunk, unheard
        if emitter is not None:
            emitter.cancel()


class Frames:
    """A run's frames in chunks: replayed from a recording of the same run (this worker's or,
    shared, another's) if there is one, else computed (and recorded once the run is complete,
    so the next client asking for it gets the recording; a client that leaves early records
    nothing). A paced stream's chunks come on its schedule (a frame each, or the frames
    already due)."""

    def __init__(self, run: Run, after: int):
        self.run, self.after = run, after
        self.query = run.spec.query()
        self.recording: Recording | None = recordings.get(run.settings, ("frames", self.query))

    async def chunks(self, outlet: Outlet | None = None) -> AsyncIterator[list[Frame] | None]:
        """The chunks (``None``: a keep-alive), those of a paced stream that ``outlet`` takes
        written there instead."""
        run = self.run
        delay = run.spec["delay_ms"] / 1000
        # A paced run computes at its pace: nobody waits for it, and it waits for nobody
        # (but another worker's recording of it serves).
        if self.recording is None:
            self.recording = await recordings.find(run.settings, ("frames", self.query),
                                                   ("frames",), wait=not delay)
        if self.recording is not None:
            async for chunk in paced(self._replay(), delay, outlet):
                yield chunk
            return
        kept: list[bytes] | None = [] if self.after == 0 else None
        ends = array("Q")
        held = 0  # bytes of ``kept``, reserved from the recordings budget while streaming
        most = recordings.largest(run.settings)

        def record(chunk: list[Frame]) -> None:
            nonlocal kept, held
            if kept is None:
                return
            part = b"".join(js + b"\n" for _, js in chunk)
            kept.append(part)
            for _, js in chunk:
                ends.append((ends[-1] if ends else 0) + len(js) + 1)
            if held + len(part) > most or not recordings.reserve(run.settings, len(part)):
                kept = None  # too large to keep: do not hold it meanwhile
            else:
                held += len(part)

        try:
            with recordings.computing(run.settings, self.query, "frames", mark=not delay):
                if delay:
                    # On the loop where frames of this kind of run were light in a first
                    # job before; a resume replays the frames the client has: off the loop.
                    kind = first_costs.kind(run)
                    async for chunk in _ahead(
                            run.frames(self.after), delay, record,
                            on_loop=not self.after and first_costs.light(kind),
                            first_cost=partial(first_costs.note, kind), outlet=outlet):
                        yield chunk
                else:
                    async for chunk in computed_chunks(run.frames(self.after)):
                        if chunk is not None:
                            record(chunk)
                        yield chunk
                if kept is not None:
                    recording = Recording(kept, ends, run.summary())
                    kept = None
                    await recordings.keep(run.settings, ("frames", self.query), recording,
                                          recording.nbytes)
                if recordings.wants(run.settings, ("result", self.query)):
                    await record_result(run, self.query)  # the run is complete: at hand
        finally:
            recordings.release(held)

    async def _replay(self) -> AsyncIterator[list[Frame]]:
        for i in range(self.after, len(self.recording), CHUNK_FRAMES):
            yield self.recording.chunk(i, i + CHUNK_FRAMES)

    def summary(self) -> dict:
        if self.recording is not None:
            return {**self.recording.summary, "recorded": True}
        return self.run.summary()


async def paced(chunks: AsyncIterator[list[Frame] | None], delay: float,
                outlet: Outlet | None = None) -> AsyncIterator[list[Frame] | None]:
    """Chunks as they come, or one frame per ``delay`` seconds on a fixed schedule (waiting
    for the schedule, not for a fixed pause, so slow frames do not add up to drift); those
    ``outlet`` takes are not yielded."""
    if not delay:
        async for chunk in chunks:
            yield chunk
        return
    if outlet is not None and not outlet.present():
        outlet = None  # (no writer at all: every frame goes up)
    start: float | None = None  # the schedule starts with the first frame
    n = 0
    async for chunk in chunks:
        if chunk is None:  # a keep-alive passes straight through
            yield None
            continue
        for frame in chunk:
            if start is None:
                start = time.perf_counter()
            wait = start + n * delay - time.perf_counter()
            if wait > 0:
                await asyncio.sleep(wait)
            n += 1
            if outlet is None or not outlet.write([frame]):
                yield [frame]
