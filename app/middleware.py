"""What every response gets, whatever answered it: security headers (on errors and 500s too),
a 405 that lists every method of its path, and trailing-slash redirects to a relative path."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.responses import PlainTextResponse, RedirectResponse, Response
from starlette.exceptions import HTTPException
from starlette.routing import Match

from app.scheduling import turns

# 'unsafe-inline' for styles only: Plotly sets style attributes and injects its own <style>
# rules at run time. Scripts stay 'self' (no inline scripts or handlers anywhere); images allow
# data: and blob: for Plotly's "download as PNG" button.
CSP = ("default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
       "img-src 'self' data: blob:; connect-src 'self'; font-src 'self'; object-src 'none'; "
       "base-uri 'self'; form-action 'self'; frame-ancestors 'self'")
HEADERS = {"Content-Security-Policy": CSP, "X-Content-Type-Options": "nosniff",
           "Referrer-Policy": "same-origin"}


class TakeTurns:
    """Pure ASGI middleware: each HTTP request begins in its turn (app.scheduling.Turns)."""

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] == "http":
            await turns().take()
        await self.app(scope, receive, send)


class SecurityHeaders:
    """Pure ASGI middleware (it leaves streaming and disconnects untouched)."""

    RAW = [(k.lower().encode(), v.encode()) for k, v in HEADERS.items()]

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def send_with_headers(message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []), *self.RAW]}
            await send(message)

        await self.app(scope, receive, send_with_headers)


METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")


def _matches(app: FastAPI, scope: dict, full: bool = False) -> bool:
    wanted = (Match.FULL,) if full else (Match.FULL, Match.PARTIAL)
    return any(route.matches(scope)[0] in wanted for route in app.router.routes)


def install(app: FastAPI) -> None:
    """Add the middleware and the handlers to ``app``."""
    # Starlette's own slash redirect copies the Host header into an absolute Location.
    app.router.redirect_slashes = False

    async def not_found(request: Request, exc: HTTPException) -> Response:
        path = request.url.path
        # Only where no route took the path (a handler's own 404 stands, /static/x/ too).
        if path != "/" and not _matches(app, request.scope):
            other = path.rstrip("/") if path.endswith("/") else path + "/"
            if _matches(app, {**request.scope, "path": other}):
                query = request.url.query
                # Relative, and never "//host" (which a browser reads as another site).
                location = request.scope.get("root_path", "") + "/" + other.lstrip("/")
                return RedirectResponse(location + (f"?{query}" if query else ""), 307)
        return await http_exception_handler(request, exc)

    async def not_allowed(request: Request, exc: HTTPException) -> Response:
        # Starlette names the methods of the first route of the path only (GET of GET+POST).
        allowed = [m for m in METHODS if _matches(app, {**request.scope, "method": m}, True)]
        return PlainTextResponse("Method Not Allowed", 405, headers={"Allow": ", ".join(allowed)})

    async def server_error(request: Request, exc: Exception) -> Response:
        # Starlette answers a 500 outside every user middleware: the headers go on here.
        return PlainTextResponse("Internal Server Error", 500, headers=HEADERS)

    app.add_exception_handler(404, not_found)
    app.add_exception_handler(405, not_allowed)
    app.add_exception_handler(Exception, server_error)
    app.add_middleware(SecurityHeaders)
