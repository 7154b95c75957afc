"""The ASGI app: assembles routers, the security headers and a warm-up at start-up."""

from contextlib import asynccontextmanager

import anyio
from fastapi import FastAPI

from app.compression import Gzip
from app.routes import api, health, pages, static
from app.runner import Run
from app.settings import Settings
from app.spec import parse

# 'unsafe-inline' for styles only: Plotly sets style attributes and injects its own <style>
# rules at run time. Scripts stay 'self' (no inline scripts or handlers anywhere); images allow
# data: and blob: for Plotly's "download as PNG" button.
CSP = ("default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
       "img-src 'self' data: blob:; connect-src 'self'; font-src 'self'; object-src 'none'; "
       "base-uri 'self'; form-action 'self'; frame-ancestors 'self'")


def warm_up() -> None:
    """One tiny run through every layer (spec, environment, algorithm, frames, result), so
    that the first student's request does not pay for first-use imports and set-up."""
    run = Run(parse({"max_sweeps": 2, "granularity": "state"}, Settings()), Settings())
    for frame in run.frames():
        api._dumps(frame)
    run.result()


@asynccontextmanager
async def lifespan(_app: FastAPI):
    await anyio.to_thread.run_sync(warm_up)  # also starts the worker threads
    yield


# No /docs or /redoc: FastAPI's pages load Swagger UI and ReDoc from a CDN, and a classroom must
# work offline. /reference is our own page from the catalog; /openapi.json stays.
app = FastAPI(title="RL Classroom", version="0.1.0", docs_url=None, redoc_url=None,
              lifespan=lifespan,
              description="Tabular reinforcement learning, step by step (Sutton & Barto 2-6).")


class SecurityHeaders:
    """Pure ASGI middleware (it leaves streaming and disconnects untouched)."""

    HEADERS = [(b"content-security-policy", CSP.encode()),
               (b"x-content-type-options", b"nosniff"), (b"referrer-policy", b"same-origin")]

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def send_with_headers(message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []),
                                                  *self.HEADERS]}
            await send(message)

        await self.app(scope, receive, send_with_headers)


app.add_middleware(SecurityHeaders)
app.add_middleware(Gzip)
app.include_router(health.router)
app.include_router(api.router)
app.include_router(pages.router)
app.include_router(static.router)
