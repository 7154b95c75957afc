"""Finished runs kept in memory (and shared by the workers), so that a class opening one lesson
computes it once.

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
The shared directory of several workers is app.shelf.
"""

from __future__ import annotations

import asyncio
import gzip
import sys
from collections import OrderedDict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import anyio
from fastapi.responses import JSONResponse

from app.compression import LEVEL  # as the responses it sends are compressed
from app.recording import Recording
from app.settings import Settings
from app.shelf import Shelf

WAIT_SECONDS = 3.0  # how long a request waits for another that is computing the same run
POLL_SECONDS = 0.02  # how often a request looks whether another worker has finished

class Recordings:
    def __init__(self) -> None:
        self._items: OrderedDict[tuple, tuple[Any, int]] = OrderedDict()
        self.nbytes = 0
        self.hits = 0  # look-ups answered from a recording
        self.reserved = 0  # bytes held by recordings in progress
        # (settings, query, kind) being computed now -> set when it is done
        self._computing: dict[tuple, asyncio.Event] = {}
        self._shelves: dict[str, Shelf] = {}

    def shelf(self, settings: Settings) -> Shelf | None:
        """The directory shared with the other workers, if there is one."""
        root = settings.recordings_dir
        if not root or settings.cache_mb <= 0:
            return None
        if root not in self._shelves:
            try:
                self._shelves[root] = Shelf(root)
            except OSError:
                return None
        return self._shelves[root]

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

    async def find(self, settings: Settings, key: tuple, kinds: tuple[str, ...] = (),
                   wait: bool = True) -> Any:
        """The recording under ``key`` from memory, else (after waiting for another request
        computing one of ``kinds`` of this run, if ``wait``) from memory or the shared
        directory; None if there is none."""
        value = self.get(settings, key)
        if value is not None:
            return value
        if wait and kinds:
            await self.wait_for_others(settings, key[1], kinds)
            value = self.get(settings, key)
            if value is not None:
                return value
        shelf = self.shelf(settings)
        if shelf is None:
            return None
        value = await anyio.to_thread.run_sync(shelf.read, settings, key)
        if value is not None:
            self.hits += 1
            self.put(settings, key, value, value.nbytes if isinstance(value, Recording)
                     else sys.getsizeof(value))
        return value

    async def gzipped(self, settings: Settings, key: tuple, body: Callable[[], bytes]) -> bytes:
        """``body()`` gzipped, made once (off the loop) and kept beside the recording it is
        made from: thirty students replaying a lesson's run then cost no compression."""
        packed = self.get(settings, key)
        if packed is None:
            packed = await anyio.to_thread.run_sync(lambda: gzip.compress(body(), LEVEL))
            self.put(settings, key, packed, sys.getsizeof(packed))
        return packed

    async def keep(self, settings: Settings, key: tuple, value: Any, nbytes: int) -> None:
        """``put``, and the same in the shared directory (written off the loop)."""
        new = self.wants(settings, key) and nbytes <= self.largest(settings)
        self.put(settings, key, value, nbytes)
        shelf = self.shelf(settings)
        if new and shelf is not None:
            await anyio.to_thread.run_sync(shelf.write, settings, key, value)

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
        shelf = self.shelf(settings)
        with anyio.move_on_after(WAIT_SECONDS):
            for kind in kinds:
                done = self._computing.get((settings, query, kind))
                if done is not None:
                    await done.wait()
            # and for another worker's request (it holds the lock named after the run)
            while shelf is not None and any(shelf.busy(settings, (query, kind))
                                            for kind in kinds):
                await asyncio.sleep(POLL_SECONDS)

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
        shelf = self.shelf(settings)
        lock = shelf.lead(settings, (query, kind)) if shelf is not None else None
        try:
            yield
        finally:
            if lock is not None:
                shelf.unlock(lock)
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

GZIP_HEADERS = {"Content-Encoding": "gzip", "Vary": "Accept-Encoding"}


async def record_result(run: Any, query: str) -> bytes:
    """The finished run's result as JSON (rendered off the loop: a 100x100 grid's is over a
    megabyte), kept for the next request for it."""
    body = await anyio.to_thread.run_sync(lambda: JSONResponse(run.result()).body)
    await recordings.keep(run.settings, ("result", query), body, sys.getsizeof(body))
    return body
