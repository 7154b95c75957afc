"""The ASGI app: assembles routers, the middleware (app.middleware) and a warm-up."""

import gc
import logging
import threading
from contextlib import asynccontextmanager

import anyio
from fastapi import FastAPI

from app import encoder, middleware
from app.compression import Gzip
from app.encoder import dumps
from app.routes import api, classes, health, pages, static, studies, worlds
from app.runner import Run
from app.settings import Settings
from app.spec import parse
from rl_core.modelfree import lockstep

# How long a worker waits at its start for the compiled kernels to load (from numba's cache:
# half a second) before it serves: a request in that half second ran at half speed beside the
# loading and the collection after it (the first stream of benchmarks/stream.py's one client,
# 70 ms after the server answered: 42 us a frame of server CPU against 19). A first install
# compiles them (minutes): the worker serves after this long, runs meanwhile take the box.
WARM_WAIT_SECONDS = 3.0


def warm_up() -> threading.Thread:
    """One tiny run through every layer (spec, environment, algorithm, frames, result), so
    that the first student's request does not pay for first-use imports and set-up; the
    compiled kernel of runs in lockstep is loaded beside (a first install compiles it).
    Once all that is loaded, :func:`settle` (its thread, returned)."""
    warming = [lockstep.warm_in_background()]  # runs meanwhile take the box or numpy: the same
    if encoder.digits is not None:  # frames meanwhile get their digits from numpy: the same
        warming.append(threading.Thread(target=encoder.digits.warm, name="warm-digits",
                                        daemon=True))
        warming[-1].start()
    run = Run(parse({}, Settings()), Settings())  # the default run: a few frames
    for _ in run.frames():
        pass
    dumps(run.summary())
    run.result()
    settling = threading.Thread(target=settle, args=(warming,), name="settle", daemon=True)
    settling.start()
    return settling


YOUNG_OBJECTS = 10_000  # the collector's first threshold (settle)


def settle(warming: list[threading.Thread]) -> None:
    """After the warm-up's threads: the objects alive then (the modules, numpy's, numba's and
    the kernels', the catalogue: 176,000 that the collector tracks) out of its way for good
    (``gc.freeze``). A full collection walks every object it tracks, with the interpreter
    held: under a class of 150 paced students on one worker it came once, 139 ms in which
    every stream of the worker stalled; frozen, it walks only what came since (the runs' and
    requests' own objects): 27 ms.

    And the youngest generation is collected after YOUNG_OBJECTS more objects than died,
    not Python's 700: the streams hold their frames a while (each frame's snapshot, its chunk
    in the stream's buffer, its recording), and at 700 a worker with 150 paced students made
    116 young collections a class, each walking what the streams held then and promoting it,
    then 11 of the middle generation and a full one (100 ms in all, gc callbacks). Measured
    A/B in one server (300 paced students on two workers, the two thresholds alternated by
    class, five classes each, twice): 18.0 -> 17.0 and 20.0 -> 18.8 ms of CPU a student."""
    for thread in warming:
        thread.join()
    gc.collect()
    gc.freeze()
    gc.set_threshold(YOUNG_OBJECTS, *gc.get_threshold()[1:])


async def first_request(asgi) -> None:
    """A request for a stream asked of ``asgi`` in process, with a parameter out of its range
    (answered 422: no run, no recording, no slot, nothing in /healthz's counts): FastAPI
    sets a route up on its first request (its dependencies' analysis, the middleware stack)
    and the first student's stream waited for that, 62 ms to its first frame against 2 ms
    for the next one's (8 ms after this)."""
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1",
             "method": "GET", "scheme": "http", "path": "/api/runs/stream",
             "raw_path": b"/api/runs/stream", "root_path": "", "query_string": b"delay_ms=-1",
             "headers": [(b"host", b"localhost"), (b"accept-encoding", b"gzip")],
             "client": ("127.0.0.1", 0), "server": ("127.0.0.1", 0), "state": {}}
    ended = anyio.Event()

    async def receive() -> dict:
        await ended.wait()  # (the response is whole before this is asked again)
        return {"type": "http.disconnect"}

    async def send(message: dict) -> None:
        if message["type"] == "http.response.body" and not message.get("more_body"):
            ended.set()

    await asgi(scope, receive, send)


@asynccontextmanager
async def lifespan(_app: FastAPI):
    settling = await anyio.to_thread.run_sync(warm_up)  # also starts the worker threads
    await anyio.to_thread.run_sync(settling.join, WARM_WAIT_SECONDS)
    try:
        await first_request(_app)
    except Exception:  # pragma: no cover (a broken route shows on its first request anyway)
        logging.getLogger("rl_classroom").exception("the warm-up request failed")
    yield
    classes.shutdown()  # the class stores' watches and writer threads


# No /docs or /redoc: FastAPI's pages load Swagger UI and ReDoc from a CDN, and a classroom must
# work offline. /reference is our own page from the catalog; /openapi.json stays.
app = FastAPI(title="RL Classroom", version="0.1.0", docs_url=None, redoc_url=None,
              lifespan=lifespan,
              description="Tabular reinforcement learning, step by step (Sutton & Barto 2-6).")


middleware.install(app)
app.add_middleware(Gzip)  # it compresses what the others answer
app.add_middleware(middleware.TakeTurns)  # outermost: requests begin in turns
app.include_router(health.router)
app.include_router(api.router)
app.include_router(studies.router)
app.include_router(worlds.router)
app.include_router(worlds.challenges_router)
app.include_router(classes.router)
app.include_router(classes.pages_router)
app.include_router(pages.router)
app.include_router(static.router)
