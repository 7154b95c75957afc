"""A finished run's frames and summary: one block of JSON lines in memory, and its bytes on
disk."""

from __future__ import annotations

import json
import struct
import sys
from array import array

from app.encoder import dumps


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
