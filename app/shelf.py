"""With several workers (``rl-classroom --workers N``), the workers also share their recordings
through files in one directory (RLC_RECORDINGS_DIR, made and removed by the command): a worker
that has no recording in memory looks there before computing, so the run a student's request
lands on worker 2 for is not computed again after worker 1 computed it for the teacher. Files
are written whole (a temporary file, then renamed), the directory is bounded by the same
RLC_CACHE_MB (least recently used files go first), and the request computing a run holds a
lock on a file named after it, so a request on another worker waits for it as it would for one
on its own (at most WAIT_SECONDS) instead of computing it too. Nothing depends on the
directory: an entry missing, half gone or unreadable is computed as before (and written
again). A file is served only if it says it holds this run (its name inside), is as long as
it says, and its content has the SHA-256 digest it carries: a file cut short by a full disk,
overwritten with other bytes or copied from another run's fails one of the three.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import struct
import tempfile
import threading
from contextlib import suppress
from typing import Any

from app.recording import Recording
from app.settings import Settings

MAGIC = b"rl-classroom shelf 1\n"
HEADER = struct.Struct("<40sQ32s")  # the entry's name, its content's length and SHA-256


def _encode(name: str, value: Any) -> bytes:
    """The file of ``value`` kept under ``name``: a header (the name, the content's length and
    digest), then the content: ``B`` and bytes (a JSON body) or ``R`` and a Recording."""
    content = b"B" + value if isinstance(value, bytes) else b"R" + value.to_bytes()
    return MAGIC + HEADER.pack(name.encode(), len(content),
                               hashlib.sha256(content).digest()) + content


def _decode(name: str, data: bytes) -> Any:
    """The value in a file made by ``_encode(name, ...)``; ValueError if it is not one whole
    (another run's, cut short, or other bytes)."""
    if not data.startswith(MAGIC) or len(data) < len(MAGIC) + HEADER.size:
        raise ValueError("not a recording")
    own, length, digest = HEADER.unpack_from(data, len(MAGIC))
    content = memoryview(data)[len(MAGIC) + HEADER.size:]
    if own != name.encode() or len(content) != length:
        raise ValueError("another run's recording, or one cut short")
    if hashlib.sha256(content).digest() != digest:
        raise ValueError("a damaged recording")
    if content[:1] == b"B":
        return bytes(content[1:])
    if content[:1] == b"R":
        return Recording.from_bytes(bytes(content[1:]))
    raise ValueError("not a recording")


class Shelf:
    """Recordings in files of one directory that the workers share (see the module's text).
    Used from worker threads (reads and writes) and the event loop (locks: no waiting)."""

    # The directory is looked over (every file's size and age; the least recently used go
    # while it holds more than the budget) once this worker has written an eighth of the
    # budget since it last looked: looking after every write cost a class its streams' ends
    # (300 paced students with recordings on: every stream's end wrote its frames and its
    # result, and each write listed and stat-ed the up to 300 files there, a fifth of a
    # worker's CPU). So the directory holds at most an eighth of the budget (and a file)
    # more a worker, until the worker's next look.
    LOOK_SHARE = 8

    def __init__(self, root: str) -> None:
        self.root = root
        self.locks = os.path.join(root, "locks")
        os.makedirs(self.locks, exist_ok=True)
        self._since = 0  # bytes this worker wrote since it last looked over the directory
        self._count = threading.Lock()  # (writes come from worker threads)

    @staticmethod
    def name(settings: Settings, key: tuple) -> str:
        # repr, not hash(): the same name in every worker process
        return hashlib.sha256(repr((settings, key)).encode()).hexdigest()[:40]

    def read(self, settings: Settings, key: tuple) -> Any:
        name = self.name(settings, key)
        path = os.path.join(self.root, name)
        try:
            with open(path, "rb") as f:
                value = _decode(name, f.read())
            os.utime(path)  # the most recently used
        except (OSError, ValueError, struct.error):
            return None  # missing, dropped meanwhile or damaged: computed (and written) again
        return value

    def write(self, settings: Settings, key: tuple, value: Any) -> None:
        """Keep ``value`` under ``key`` (written whole, then renamed into place), then drop the
        least recently used files while the directory holds more than the budget."""
        budget = settings.cache_mb * 1_000_000
        name = self.name(settings, key)
        data = _encode(name, value)
        if len(data) > budget // 4:
            return
        fd, part = tempfile.mkstemp(dir=self.root, prefix=".part-")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(part, os.path.join(self.root, name))
        except OSError:
            with suppress(OSError):
                os.unlink(part)
            return
        with self._count:
            self._since += len(data)
            look = self._since >= budget // self.LOOK_SHARE
            if look:
                self._since = 0
        if look:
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
