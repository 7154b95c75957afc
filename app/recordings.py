"""Finished runs kept in memory, so that a class opening one lesson computes it once.

A run is a pure function of its parameters, so the frames, summary and result of a run that
finished can stand in for computing it again: the teacher's first view computes a lesson's
run, and the thirty students who open the same URL get the recording. Nothing else depends on
it. A worker that has no recording computes the run as before, so any worker can still serve
any request. Entries are keyed by the limits too (a run that finished under one set of
settings may not under another). The store is least-recently-used, bounded in bytes by
RLC_CACHE_MB, and touched only from the event loop's thread. A request for a run that another
request is computing at that moment waits a little for its recording instead of computing it
too. Recordings being made (a stream's frames so far) count against the same budget.

The LRU is this small class rather than cachetools' LRUCache with a getsizeof: the store also
tracks what is being computed and the bytes reserved by recordings in progress, and a
dependency for twenty lines is not worth it.
"""

from __future__ import annotations

import asyncio
import sys
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import anyio
from fastapi.responses import JSONResponse

from app.settings import Settings

WAIT_SECONDS = 3.0  # how long a request waits for another that is computing the same run


class Recordings:
    def __init__(self) -> None:
        self._items: OrderedDict[tuple, tuple[Any, int]] = OrderedDict()
        self.nbytes = 0
        self.hits = 0  # look-ups answered from a recording
        self.reserved = 0  # bytes held by recordings in progress
        # (settings, query, kind) being computed now -> set when it is done
        self._computing: dict[tuple, asyncio.Event] = {}

    def get(self, settings: Settings, key: tuple) -> Any:
        item = self._items.get((settings, key))
        if item is None:
            return None
        self._items.move_to_end((settings, key))
        self.hits += 1
        return item[0]

    @staticmethod
    def largest(settings: Settings) -> int:
        """The largest entry kept: a quarter of the budget."""
        return settings.cache_mb * 1_000_000 // 4

    def wants(self, settings: Settings, key: tuple) -> bool:
        """Whether ``put`` could keep something new under ``key`` (recordings on, none yet)."""
        return settings.cache_mb > 0 and (settings, key) not in self._items

    def put(self, settings: Settings, key: tuple, value: Any, nbytes: int) -> None:
        """Keep ``value`` (about ``nbytes`` large) unless it is larger than ``largest``; drop
        the least recently used entries to make room."""
        if nbytes > self.largest(settings) or not self.wants(settings, key):
            return
        budget = settings.cache_mb * 1_000_000
        self._items[(settings, key)] = (value, nbytes)
        self.nbytes += nbytes
        while self.nbytes > budget:
            _, (_, dropped) = self._items.popitem(last=False)
            self.nbytes -= dropped

    def reserve(self, settings: Settings, nbytes: int) -> bool:
        """Take ``nbytes`` for a recording in progress, if all of them together stay within
        the budget (so that a hundred streams that never finish cannot each hold a quarter)."""
        if self.reserved + nbytes > settings.cache_mb * 1_000_000:
            return False
        self.reserved += nbytes
        return True

    def release(self, nbytes: int) -> None:
        self.reserved -= nbytes

    async def wait_for_others(self, settings: Settings, query: str,
                              kinds: tuple[str, ...]) -> None:
        """If another request is computing this very run, wait for it (at most WAIT_SECONDS),
        so that a class opening a lesson at the same moment computes it once, and everyone
        else gets the recording. A longer run is computed by each request, as before.
        ``kinds`` are the computations that record what this request needs: a stream records
        frames and the result, a result request only the result."""
        if settings.cache_mb <= 0:
            return  # nothing will be recorded to wait for
        with anyio.move_on_after(WAIT_SECONDS):
            for kind in kinds:
                done = self._computing.get((settings, query, kind))
                if done is not None:
                    await done.wait()

    @contextmanager
    def computing(self, settings: Settings, query: str, kind: str,
                  mark: bool = True) -> Iterator[None]:
        """Mark the run as being computed (``frames`` or ``result``) while the block runs;
        ``mark=False`` for a computation nobody should wait for."""
        key = (settings, query, kind)
        if not mark or key in self._computing:  # or another request leads: it keeps the mark
            yield
            return
        self._computing[key] = done = asyncio.Event()
        try:
            yield
        finally:
            del self._computing[key]
            done.set()

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> None:
        self._items.clear()
        for done in self._computing.values():
            done.set()
        self._computing.clear()
        self.nbytes = self.hits = self.reserved = 0


recordings = Recordings()


async def record_result(run: Any, query: str) -> bytes:
    """The finished run's result as JSON (rendered off the loop: a 100x100 grid's is over a
    megabyte), kept for the next request for it."""
    body = await anyio.to_thread.run_sync(lambda: JSONResponse(run.result()).body)
    recordings.put(run.settings, ("result", query), body, sys.getsizeof(body))
    return body
