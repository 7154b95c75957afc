"""Finished runs kept in memory, so that a class opening one lesson computes it once.

A run is a pure function of its parameters, so the frames, summary and result of a run that
finished can stand in for computing it again: the teacher's first view computes a lesson's
run, and the thirty students who open the same URL get the recording. Nothing else depends on
it. A worker that has no recording computes the run as before, so any worker can still serve
any request. Entries are keyed by the limits too (a run that finished under one set of
settings may not under another). The store is least-recently-used, bounded in bytes by
RLC_CACHE_MB, and touched only from the event loop's thread.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

from app.settings import Settings

ENTRY_OVERHEAD = 64  # bytes counted per stored piece beyond its text


class Recordings:
    def __init__(self) -> None:
        self._items: OrderedDict[tuple, tuple[Any, int]] = OrderedDict()
        self.nbytes = 0
        self.hits = self.misses = 0

    def get(self, settings: Settings, key: tuple) -> Any:
        item = self._items.get((settings, key))
        if item is None:
            self.misses += 1
            return None
        self._items.move_to_end((settings, key))
        self.hits += 1
        return item[0]

    @staticmethod
    def largest(settings: Settings) -> int:
        """The largest entry kept: a quarter of the budget."""
        return settings.cache_mb * 1_000_000 // 4

    def put(self, settings: Settings, key: tuple, value: Any, nbytes: int) -> None:
        """Keep ``value`` (about ``nbytes`` large) unless it is larger than ``largest``; drop
        the least recently used entries to make room."""
        budget = settings.cache_mb * 1_000_000
        if nbytes > self.largest(settings) or (settings, key) in self._items:
            return
        self._items[(settings, key)] = (value, nbytes)
        self.nbytes += nbytes
        while self.nbytes > budget:
            _, (_, dropped) = self._items.popitem(last=False)
            self.nbytes -= dropped

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> None:
        self._items.clear()
        self.nbytes = 0


recordings = Recordings()
