"""A class's events on the wire, for every student of this worker: one watch of the store per
worker (app.classes.store), handed to each open stream of the class through a bounded queue.

A stream subscribes before it reads the class's state, so no event falls between the state
it starts with and the events that follow; ids it has already sent are skipped. A student
whose queue fills (a client that reads nothing) loses its stream, and resumes from the log
with Last-Event-ID when it comes back. Every PRESENCE seconds the worker tells the store which
students' streams are open (the teacher's connected and following counts).
"""

from __future__ import annotations

import asyncio
import functools
import json
import time
from collections.abc import AsyncIterator

import anyio
from fastapi.sse import format_sse_event

from app.classes.service import Classes
from app.classes.store import Event

PING_SECONDS = 15.0
PRESENCE = 10.0
QUEUE = 256
RETRY_MS = 3000
GONE = object()  # a queue's end: the stream must stop


class Subscription:
    def __init__(self, code: str, student: str | None):
        self.code, self.student = code, student
        self.queue: asyncio.Queue = asyncio.Queue(QUEUE)

    def put(self, item) -> None:
        try:
            self.queue.put_nowait(item)
        except asyncio.QueueFull:  # it reads nothing: end it (it resumes from the log)
            while not self.queue.empty():
                self.queue.get_nowait()
            self.queue.put_nowait(GONE)


class Hub:
    """This worker's streams of every class, fed by one watch of the store."""

    def __init__(self, classes: Classes):
        self.classes = classes
        self.subs: dict[str, set[Subscription]] = {}
        self.last: dict[str, int] = {}  # the last event id handed on, per class
        self.loop: asyncio.AbstractEventLoop | None = None
        self._stop = None
        self._presence: asyncio.Task | None = None
        self.delivered = 0  # events handed to streams (the benchmark reads it)

    def _start(self) -> None:
        loop = asyncio.get_running_loop()
        if self.loop is loop:
            return
        self.stop()  # a watch of another event loop (a server before this one)
        self.loop = loop

        def on_events(events: list[Event] | None) -> None:
            if loop.is_closed():
                return
            loop.call_soon_threadsafe(self._dispatch, events)
        self._stop = self.classes.store.watch(on_events)
        self.classes.published = lambda event: on_events([event])
        self._presence = loop.create_task(self._present())

    def stop(self) -> None:
        if self._stop is not None:
            self._stop()
        if self._presence is not None:
            self._presence.cancel()
        self.loop = self._stop = self._presence = None

    def subscribe(self, code: str, student: str | None) -> Subscription:
        self._start()
        sub = Subscription(code, student)
        self.subs.setdefault(code, set()).add(sub)
        return sub

    async def unsubscribe(self, sub: Subscription) -> None:
        subs = self.subs.get(sub.code, set())
        subs.discard(sub)
        if not subs:
            self.subs.pop(sub.code, None)
        if sub.student and not any(s.student == sub.student for s in subs):
            await anyio.to_thread.run_sync(self.classes.store.seen, sub.code, [sub.student], 0)

    def _dispatch(self, events: list[Event] | None) -> None:
        if events is None:  # the watch was away: what did it miss?
            for code in list(self.subs):
                self.loop.create_task(self._reread(code))
            return
        gaps = set()
        for e in events:
            last = self.last.get(e.code)
            if e.code in gaps or (last is not None and e.id <= last):
                continue  # handed on already (this worker's own, then its watch's copy)
            if last is not None and e.id > last + 1 and e.code in self.subs:
                gaps.add(e.code)  # another worker's event is not here yet: read the log,
                self.loop.create_task(self._reread(e.code))  # so they go out in order
                continue
            self.last[e.code] = e.id
            for sub in self.subs.get(e.code, ()):
                sub.put(e)
                self.delivered += 1

    async def _reread(self, code: str) -> None:
        missed = await anyio.to_thread.run_sync(self.classes.store.events_after, code,
                                                self.last.get(code, 0))
        self._dispatch(missed)

    async def _present(self) -> None:
        while True:
            await asyncio.sleep(PRESENCE)
            now = time.time()
            for code, subs in list(self.subs.items()):
                tokens = sorted({s.student for s in subs if s.student})
                try:
                    await anyio.to_thread.run_sync(self.classes.store.seen, code, tokens, now)
                except Exception:  # a class that ended meanwhile, a store restarting
                    continue


@functools.lru_cache(maxsize=64)
def wire(e: Event) -> bytes:
    """An event as SSE, written once for all the class's streams on this worker."""
    return format_sse_event(event=e.kind, data_str=e.data, id=str(e.id))


def sse(e: Event, **fields) -> bytes:
    return format_sse_event(event=e.kind, data_str=e.data, id=str(e.id), **fields) if fields \
        else wire(e)


PING = format_sse_event(comment="ping")


async def class_events(hub: Hub, code: str, after: int | None,
                       student: str | None) -> AsyncIterator[bytes]:
    """``state`` first (or, resuming after event ``after``, the events since), then every
    event of the class as it comes, a ping comment every PING_SECONDS."""
    sub = hub.subscribe(code, student)
    store = hub.classes.store
    try:
        if student:
            await anyio.to_thread.run_sync(store.seen, code, [student], time.time())
        state = await anyio.to_thread.run_sync(hub.classes.state_event, code)
        if after is None or after > state.id:  # new, or ids this class never had: the state
            backlog = [state]
        else:  # resuming: what it missed (nothing, if it missed nothing)
            backlog = await anyio.to_thread.run_sync(store.events_after, code, after)
        sent = after or 0
        if not backlog:
            yield format_sse_event(comment="resumed", retry=RETRY_MS)
        for i, e in enumerate(backlog):
            yield sse(e, retry=RETRY_MS) if i == 0 else sse(e)
            sent = e.id
        while True:
            try:
                e = await asyncio.wait_for(sub.queue.get(), PING_SECONDS)
            except TimeoutError:
                yield PING
                continue
            if e is GONE:
                return
            if e.id > sent:
                sent = e.id
                yield sse(e)
    finally:
        await unsubscribe_shielded(hub, sub)


async def unsubscribe_shielded(hub: Hub, sub: Subscription) -> None:
    with anyio.CancelScope(shield=True):
        try:
            await hub.unsubscribe(sub)
        except Exception:
            pass


def event_json(e: Event) -> dict:
    return {"event": e.kind, "id": e.id, "data": json.loads(e.data)}
