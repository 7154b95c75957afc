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

With several workers (``rl-classroom --workers N``), the workers also share their recordings
through files in one directory (RLC_RECORDINGS_DIR, made and removed by the command): a worker
that has no recording in memory looks there before computing, so the run a student's request
lands on worker 2 for is not computed again after worker 1 computed it for the teacher. Files
are written whole (a temporary file, then renamed), the directory is bounded by the same
RLC_CACHE_MB (least recently used files go first), and the request computing a run holds a
lock on a file named after it, so a request on another worker waits for it as it would for one
on its own (at most WAIT_SECONDS) instead of computing it too. Nothing depends on the
directory: an entry missing, half gone or unreadable is computed as before.

The LRU is this small class rather than cachetools' LRUCache with a getsizeof: the store also
tracks what is being computed and the bytes reserved by recordings in progress, and a
dependency for twenty lines is not worth it.
"""

from __future__ import annotations

import asyncio
import fcntl
import gzip
import hashlib
import json
import os
import struct
import sys
import tempfile
from array import array
from collections import OrderedDict
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from typing import Any

import anyio
from fastapi.responses import JSONResponse

from app.compression import LEVEL  # as the responses it sends are compressed
from app.presenters import dumps
from app.settings import Settings

WAIT_SECONDS = 3.0  # how long a request waits for another that is computing the same run
POLL_SECONDS = 0.02  # how often a request looks whether another worker has finished


class Recording:
    """A finished run's frames (ids 1..n) as one block of JSON lines, and its summary: about
    a third of the memory of a list of strings, and ``nbytes`` is what it really takes."""

    def __init__(self, parts: list[bytes], ends: array, summary: dict):
        self.blob = b"".join(parts)  # the frames' JSON, each followed by a newline
        self.ends = ends  # where each frame's line ends in ``blob``
        self.summary = summary
        self.nbytes = (sys.getsizeof(self.blob) + sys.getsizeof(self.ends) +
                       2 * sys.getsizeof(dumps(summary)))  # a small dict: about twice its JSON

    def __len__(self) -> int:
        return len(self.ends)

    def chunk(self, start: int, stop: int) -> list[tuple[int, bytes]]:
        """Frames start+1 .. stop (ids), as in a computed chunk."""
        blob, ends = self.blob, self.ends
        begin = ends[start - 1] if start else 0
        out = []
        for i in range(start, min(stop, len(ends))):
            out.append((i + 1, blob[begin:ends[i] - 1]))  # without its newline
            begin = ends[i]
        return out

    def to_bytes(self) -> bytes:
        """The summary's JSON, the frames' line ends and the frames, each after its length."""
        summary = dumps(self.summary).encode()
        ends = self.ends.tobytes()
        return struct.pack("<QQ", len(summary), len(ends)) + summary + ends + self.blob

    @classmethod
    def from_bytes(cls, data: bytes) -> Recording:
        n_summary, n_ends = struct.unpack_from("<QQ", data)
        at = struct.calcsize("<QQ")
        summary = json.loads(data[at:at + n_summary])
        ends = array("Q")
        ends.frombytes(data[at + n_summary:at + n_summary + n_ends])
        blob = data[at + n_summary + n_ends:]
        if len(blob) != (ends[-1] if ends else 0):
            raise ValueError("a truncated recording")
        return cls([blob], ends, summary)


def _encode(value: Any) -> bytes:
    return b"B" + value if isinstance(value, bytes) else b"R" + value.to_bytes()


def _decode(data: bytes) -> Any:
    if data[:1] == b"B":
        return data[1:]
    if data[:1] == b"R":
        return Recording.from_bytes(data[1:])
    raise ValueError("not a recording")


class Shelf:
    """Recordings in files of one directory that the workers share (see the module's text).
    Used from worker threads (reads and writes) and the event loop (locks: no waiting)."""

    def __init__(self, root: str) -> None:
        self.root = root
        self.locks = os.path.join(root, "locks")
        os.makedirs(self.locks, exist_ok=True)

    @staticmethod
    def name(settings: Settings, key: tuple) -> str:
        # repr, not hash(): the same name in every worker process
        return hashlib.sha256(repr((settings, key)).encode()).hexdigest()[:40]

    def read(self, settings: Settings, key: tuple) -> Any:
        path = os.path.join(self.root, self.name(settings, key))
        try:
            with open(path, "rb") as f:
                value = _decode(f.read())
            os.utime(path)  # the most recently used
        except (OSError, ValueError, struct.error):
            return None  # missing, dropped meanwhile or damaged: computed as before
        return value

    def write(self, settings: Settings, key: tuple, value: Any) -> None:
        """Keep ``value`` under ``key`` (written whole, then renamed into place), then drop the
        least recently used files while the directory holds more than the budget."""
        budget = settings.cache_mb * 1_000_000
        data = _encode(value)
        if len(data) > budget // 4:
            return
        fd, part = tempfile.mkstemp(dir=self.root, prefix=".part-")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(part, os.path.join(self.root, self.name(settings, key)))
        except OSError:
            with suppress(OSError):
                os.unlink(part)
            return
        self._trim(budget)

    def _trim(self, budget: int) -> None:
        entries = []
        with os.scandir(self.root) as found:
            for entry in found:
                if entry.name.startswith(".") or not entry.is_file():
                    continue
                with suppress(OSError):
                    st = entry.stat()
                    entries.append((st.st_mtime, st.st_size, entry.path))
        total = sum(size for _, size, _ in entries)
        for _, size, path in sorted(entries):
            if total <= budget:
                break
            with suppress(OSError):
                os.unlink(path)
            total -= size

    def nbytes(self) -> int:
        with os.scandir(self.root) as found:
            return sum(e.stat().st_size for e in found
                       if e.is_file() and not e.name.startswith("."))

    def _lock_path(self, settings: Settings, key: tuple) -> str:
        return os.path.join(self.locks, self.name(settings, key))

    def lead(self, settings: Settings, key: tuple) -> int | None:
        """Lock ``key`` for this process's computation; None if another process holds it
        (or the lock cannot be had: then nobody waits for this one)."""
        try:
            fd = os.open(self._lock_path(settings, key), os.O_RDWR | os.O_CREAT, 0o600)
        except OSError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return None
        return fd

    @staticmethod
    def unlock(fd: int) -> None:
        os.close(fd)  # closing the file releases its lock

    def busy(self, settings: Settings, key: tuple) -> bool:
        """Whether another process is computing ``key`` now (holds its lock)."""
        try:
            fd = os.open(self._lock_path(settings, key), os.O_RDONLY)
        except OSError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        except OSError:
            return False
        finally:
            os.close(fd)
        return False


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
