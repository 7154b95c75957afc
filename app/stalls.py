"""A streaming response that ends when its client has read nothing for RLC_STALL_SECONDS."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator

import anyio
from fastapi.responses import StreamingResponse

log = logging.getLogger("rl_classroom.streaming")


class RunStream(StreamingResponse):
    """A streaming response that gives up on a client that stopped reading.

    The server's ``send`` waits while the connection's write buffer is full (uvicorn's flow
    control), so a send that has not completed after ``stall_seconds`` means the client has
    read nothing for that long: the response ends there (the server closes the connection)
    and the stream's generator is closed, which frees the run and its slot. A watch that
    looks a few times per ``stall_seconds`` does that, not a timeout around each send (a
    paced class makes thousands of sends a second).
    """

    def __init__(self, content: AsyncIterator[bytes], *, stall_seconds: float,
                 media_type: str, headers: dict[str, str] | None = None):
        super().__init__(content, media_type=media_type, headers=headers)
        self.stall_seconds = stall_seconds

    async def stream_response(self, send) -> None:
        loop = asyncio.get_running_loop()
        sending: list[float | None] = [None]  # when the send in progress began
        stalled = False

        async def watched(message) -> None:
            sending[0] = loop.time()
            await send(message)
            sending[0] = None

        def look() -> None:
            nonlocal stalled, timer
            began = sending[0]
            if began is not None and loop.time() - began >= self.stall_seconds:
                stalled = True
                scope.cancel()
            else:
                timer = loop.call_later(every, look)

        every = max(0.01, self.stall_seconds / 4)
        try:
            with anyio.CancelScope() as scope:
                timer = loop.call_later(every, look)
                try:
                    await super().stream_response(watched)
                finally:
                    timer.cancel()
            if stalled:
                log.info("a client read nothing for %g s: its stream ends "
                         "(RLC_STALL_SECONDS)", self.stall_seconds)
        finally:
            await self.body_iterator.aclose()
