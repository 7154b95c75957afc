"""The class API (classroom mode): make a class, follow it as events, join, ask, answer,
close, reveal, export. Handlers parse, call app.classes.service in a thread, answer."""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from typing import Annotated, Any

import anyio
from fastapi import APIRouter, Depends, Header, HTTPException, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response

from app.classes.events import Hub, class_events
from app.classes.model import ALPHABET, ClassError, normal_code
from app.classes.qr import encode as qr_encode
from app.classes.qr import svg_path
from app.classes.service import Classes, Forbidden, NotFound
from app.classes.store import Full
from app.deps import SettingsDep
from app.routes import pages
from app.routes.api import last_event_id
from app.settings import Settings
from app.stalls import RunStream

router = APIRouter(prefix="/api/classes", tags=["classes"], responses={
    403: {"description": "a teacher's action without the class's key (X-Teacher-Key)"},
    404: {"description": "no such class (or it ended), or no such question"},
    422: {"description": "a field is not allowed: detail[0].loc names it"},
    429: {"description": "a class's limit is reached (students, questions)"},
    503: {"description": "the server runs RLC_MAX_CLASSES classes already"}})

MAX_BODY = 64_000
_made: dict[Settings, tuple[Classes, Hub]] = {}
_lock = threading.Lock()


def served(s: Settings) -> tuple[Classes, Hub]:
    """The classes (and this worker's hub of their streams) under these settings."""
    with _lock:
        if s not in _made:
            classes = Classes(s)
            _made[s] = (classes, Hub(classes))
        return _made[s]


def shutdown() -> None:
    """Stop every watch and close every store (the server is stopping)."""
    with _lock:
        for classes, hub in _made.values():
            hub.stop()
            classes.close()
        _made.clear()


def get_classes(s: SettingsDep) -> Classes:
    return served(s)[0]


ClassesDep = Annotated[Classes, Depends(get_classes)]
KeyDep = Annotated[str | None, Header(alias="X-Teacher-Key")]


async def json_body(request: Request) -> Any:
    """The JSON body (None if empty), at most MAX_BODY bytes."""
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_BODY:
            raise HTTPException(413, detail=f"the body is over {MAX_BODY} bytes")
        chunks.append(chunk)
    text = b"".join(chunks)
    if not text.strip():
        return None
    try:
        return json.loads(text)
    except (ValueError, RecursionError):
        raise RequestValidationError([{"type": "json_invalid", "loc": ["body"],
                                       "msg": "the body is not valid JSON"}]) from None


BodyDep = Annotated[Any, Depends(json_body)]


async def call(fn: Callable, *args: Any) -> Any:
    """``fn(*args)`` in a thread (the stores block), its errors as HTTP answers."""
    try:
        return await anyio.to_thread.run_sync(fn, *args)
    except ClassError as e:
        raise RequestValidationError(e.detail()) from None
    except NotFound as e:
        raise HTTPException(404, detail=str(e)) from None
    except Forbidden as e:
        raise HTTPException(403, detail=str(e)) from None
    except Full as e:
        raise HTTPException(e.status, detail=str(e),
                            headers={"Retry-After": str(get_settings_retry(fn))}) from None


def get_settings_retry(fn: Callable) -> int:
    owner = getattr(fn, "__self__", None)
    return getattr(getattr(owner, "settings", None), "retry_after", 5)


@router.post("", status_code=201)
async def create(classes: ClassesDep, body: BodyDep) -> dict:
    """A new class on a page's run: ``{"page": "lab", "query": "<the run's query>"}`` ->
    its code, the teacher's key (keep it in the teacher's browser only) and its three URLs."""
    return await call(classes.create, body)


@router.get("/{code}")
async def state(classes: ClassesDep, code: str) -> dict:
    """The public state: page, query, cursor, version, connected and following students,
    the latest question (no key, no answers before the reveal)."""
    return await call(classes.state, code)


@router.get("/{code}/events", responses={200: {"content": {"text/event-stream": {}}}})
async def events(request: Request, code: str, s: SettingsDep,
                 after: Annotated[int, Depends(last_event_id)],
                 student: Annotated[str | None, Query(max_length=64)] = None) -> Response:
    """Server-Sent Events: ``state`` first, then ``state``, ``question`` and ``reveal``
    events with increasing ids; ``Last-Event-ID`` resumes; a ping comment every 15 s.
    ``student`` (a token) counts the stream as that student's (connected, following)."""
    classes, hub = served(s)
    found = await call(classes.find, code)
    resume = after if request.headers.get("last-event-id", "").strip() else None
    return RunStream(class_events(hub, found["code"], resume, student),
                     stall_seconds=s.stall_seconds, media_type="text/event-stream",
                     headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


@router.post("/{code}/students")
async def join(classes: ClassesDep, code: str, body: BodyDep) -> dict:
    """A student joins (``{"name"?}``, at most 40 characters) -> ``{"student": token}``."""
    return await call(classes.join, code, body)


@router.post("/{code}/presence")
async def presence(classes: ClassesDep, code: str, body: BodyDep) -> dict:
    """A student follows the teacher or wanders (``{"student", "following": bool}``), or
    gives a display name (``{"student", "name"}``)."""
    return await call(classes.follow, code, body)


@router.post("/{code}/cursor")
async def cursor(classes: ClassesDep, code: str, body: BodyDep, key: KeyDep = None) -> dict:
    """Teacher only: move everyone (``{"frame", "playing", "speed", "overlays"}``, each
    optional) -> the new state."""
    return await call(classes.set_cursor, code, key, body)


@router.post("/{code}/questions", status_code=201)
async def ask(classes: ClassesDep, code: str, body: BodyDep, key: KeyDep = None) -> dict:
    """Teacher only: ask about the frame shown (``{"kind": value|action|yes_no|choice,
    "state"?, "choices"?, "correct"?, "prompt"?}``); the answer is computed from the run."""
    return await call(classes.ask, code, key, body)


@router.get("/{code}/questions/{qid}")
async def question(classes: ClassesDep, code: str, qid: int, key: KeyDep = None,
                   student: Annotated[str | None, Query(max_length=64)] = None) -> dict:
    """The question; its ``counts`` and ``answer`` only after the reveal (with the teacher's
    key: always). ``student`` adds that student's own answer as ``mine``."""
    return await call(classes.question, code, qid, key, student)


@router.post("/{code}/questions/{qid}/answers")
async def answer(classes: ClassesDep, code: str, qid: int, body: BodyDep) -> dict:
    """A student's answer (``{"student", "answer"}``), changeable until the question closes."""
    return await call(classes.answer, code, qid, body)


@router.post("/{code}/questions/{qid}/close")
async def close(classes: ClassesDep, code: str, qid: int, key: KeyDep = None) -> dict:
    """Teacher only: no more answers."""
    return await call(classes.set_status, code, key, qid, "closed")


@router.post("/{code}/questions/{qid}/reveal")
async def reveal(classes: ClassesDep, code: str, qid: int, key: KeyDep = None) -> dict:
    """Teacher only: everyone sees the true answer and the class's distribution."""
    return await call(classes.set_status, code, key, qid, "revealed")


@router.get("/{code}/export")
async def export(classes: ClassesDep, code: str, key: KeyDep = None,
                 format: Annotated[str, Query(pattern="^(csv|json)$")] = "json") -> Response:
    """Teacher only: every question, the true answer, each student's answer and whether it
    is right, as JSON or CSV."""
    data = await call(classes.export, code, key)
    name = f"class-{data['code']}.{format}"
    headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    if format == "csv":
        return Response(Classes.export_csv(data), media_type="text/csv; charset=utf-8",
                        headers=headers)
    return JSONResponse(data, headers=headers)


# -- the pages: /class/CODE (students), /class/CODE/teach, /class/CODE/projector -------------

pages_router = APIRouter(include_in_schema=False)
ROLES = {"": "student", "/teach": "teacher", "/projector": "projector"}
ASKED = {"lab": [("value", "V(s) after the next backup"), ("action", "the greedy action"),
                 ("yes_no", "reaches the goal?")]}


def student_url(request: Request, code: str) -> str:
    """The address students open: this one, or, when the teacher's browser is on this machine
    (localhost), this machine's address on its network (what a phone can reach)."""
    host = request.url.hostname or "localhost"
    port = request.url.port
    if host in ("localhost", "127.0.0.1", "::1"):
        from app.cli.serve import lan_addresses

        found = lan_addresses()
        host = found[0] if found else host
    netloc = f"[{host}]" if ":" in host else host
    return f"{request.url.scheme}://{netloc}{f':{port}' if port else ''}/class/{code}"


@pages_router.get("/class", response_class=HTMLResponse)
async def find(request: Request, s: SettingsDep, code: str = "") -> Response:
    """The form of the 404 page: a typed code, to its class."""
    typed = normal_code(code)
    if typed and all(c.isalnum() for c in typed):
        return RedirectResponse(f"/class/{typed}", status_code=303)
    return missing(request, s, code)


def missing(request: Request, s: Settings, code: str) -> HTMLResponse:
    hours = s.class_idle_seconds / 3600
    idle = f"{hours:g} hours" if hours >= 1 else f"{s.class_idle_seconds / 60:g} minutes"
    return pages.templates.TemplateResponse(request, "class_missing.html", {
        "code": code[:12], "alphabet": " ".join(ALPHABET), "idle": idle}, status_code=404)


@pages_router.get("/class/{code}{role:path}", response_class=HTMLResponse)
async def class_page(request: Request, s: SettingsDep, code: str, role: str) -> Response:
    """The class's page: its lab (compare, study) page with the class bar, for a student, the
    teacher or the projector."""
    if role not in ROLES:
        raise HTTPException(404)
    classes = served(s)[0]
    try:
        found = await anyio.to_thread.run_sync(classes.find, code)
    except NotFound:
        return missing(request, s, code)
    if found["code"] != code:  # as typed (lower case, spaces): the class's own address
        return RedirectResponse(f"/class/{found['code']}{role}", status_code=303)
    url = student_url(request, found["code"])
    width, path = svg_path(qr_encode(url))
    scope = {**request.scope, "query_string": found["query"].encode(), "state": {}}
    page = Request(scope, request.receive)
    page.state.classroom = {
        "code": found["code"], "role": ROLES[role], "student_url": url,
        "projector_path": f"/class/{found['code']}/projector",
        "qr": {"width": width, "path": path}, "kinds": ASKED.get(found["page"], [])}
    handler = {"lab": pages.lab, "compare": pages.compare, "study": pages.study}[found["page"]]
    response = await anyio.to_thread.run_sync(handler, page, s)
    response.headers["Cache-Control"] = "no-store"  # a class's page follows its class
    response.headers["Referrer-Policy"] = "no-referrer"
    return response
