"""Computing a run off the event loop for one request, and stopping when its client leaves.

Every endpoint that computes (the result, the explain partial, the CSV export) goes through
:func:`off_loop`: the work runs in a worker thread; meanwhile the request is watched, and once
its client has gone the run stops at its next snapshot, so nobody's slot or core is held for
a page that was closed.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import anyio
from fastapi import Request

from app.runner import Run

T = TypeVar("T")
WATCH_SECONDS = 0.1  # how often a computing request looks for its client


class ClientGone(Exception):
    """The client disconnected: the run stopped."""


class StoppableRun(Run):
    """A run whose snapshots stop (``ClientGone``) once ``stop`` is set, from any thread."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.stop = threading.Event()

    def guarded(self, snapshots: Iterator[Any]) -> Iterator[Any]:
        for snap in super().guarded(snapshots):
            if self.stop.is_set():
                raise ClientGone
            yield snap


async def off_loop(request: Request, run: StoppableRun, work: Callable[[], T]) -> T:
    """``work()`` (which iterates ``run``) in a worker thread; raises ``ClientGone`` if the
    client disconnects first (the thread stops at the run's next snapshot)."""
    task = asyncio.ensure_future(anyio.to_thread.run_sync(work))
    try:
        while not (await asyncio.wait({task}, timeout=WATCH_SECONDS))[0]:
            if await request.is_disconnected():
                run.stop.set()
        return task.result()
    finally:
        run.stop.set()  # also when this request is cancelled (server shutting down)


def finish(run: Run) -> Run:
    """Iterate the run to its end (its curves and last snapshot make the result)."""
    for _ in run:
        pass
    return run
