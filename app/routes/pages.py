"""The classroom pages: lessons, the lab, compare, and their htmx partials."""

from __future__ import annotations

import json
import re
from typing import Any

import anyio
from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from fastapi.templating import Jinja2Templates
from starlette.datastructures import QueryParams

from app.assets import assets
from app.catalog import (
    ALGORITHMS,
    ENVIRONMENTS,
    STREAM,
    TOP,
    describe_algorithms,
    describe_environments,
    fits,
    run_params,
)
from app.challenges_data import CHALLENGES
from app.compute import ClientGone, StoppableRun, finish, off_loop
from app.deps import SettingsDep, SlotDep
from app.export import csv_of
from app.lessons import LESSONS, lesson_of
from app.paths import TEMPLATES_DIR
from app.queries import (
    compare_specs,
    env_and_algorithm,
    lenient_values,
    page_value,
    study_queries,
)
from app.recordings import recordings
from app.runner import RunTimeout, build_problem, curves_of
from app.spec import RunSpec, SpecError, parse, single_values
from app.titles import compared_title, comparison_title, run_title
from rl_core.core.explain import fmt
from rl_core.core.protocol import Param

router = APIRouter(include_in_schema=False)
templates = Jinja2Templates(directory=str(TEMPLATES_DIR))
templates.env.globals["asset"] = assets.url
templates.env.globals["fmt"] = fmt
templates.env.globals["preloads"] = assets.preloads
templates.env.globals["views"] = assets.modules("js/views")  # view kind -> its module's URL
# The lessons' first comparison and first study: the navigation's and the error pages' examples
templates.env.globals["examples"] = {
    page: next({"url": link.url, "title": lesson.title, "book": lesson.book}
               for lesson in LESSONS for link in lesson.links if link.page == page)
    for page in ("compare", "study")}
SUBMITTED = "submitted"  # the lab form's hidden field: this query is a pressed Run
FRAME = Param("frame", "int", 1, "the frame whose update to explain", lo=1, hi=10**9)
STATE = Param("state", "int", 0, "the state (cell index, row-major)", lo=0, hi=10**9)


def _render(request: Request, name: str, context: dict, *, block: str | None = None,
            status: int = 200) -> HTMLResponse:
    if block is None:
        response = templates.TemplateResponse(request, name, context, status_code=status)
    else:
        template = templates.env.get_template(name)
        html = "".join(template.blocks[block](template.new_context({"request": request,
                                                                    **context})))
        response = HTMLResponse(html, status_code=status)
    response.headers["Vary"] = "HX-Request"
    return response


def _form(env: str, algorithm: str, values: dict[str, Any]) -> dict:
    """What the parameter form shows: the applicable parameters and their current values."""
    hidden = {p.name for p in TOP + STREAM}
    params = [p for p in run_params(env, algorithm) if p.name not in hidden]
    return {"env": env, "algorithm": algorithm, "params": params, "values": values,
            "stream_params": STREAM, "environments": ENVIRONMENTS,
            "algorithms": [ALGORITHMS[a] for a in fits(env)]}


@router.get("/reference", response_class=HTMLResponse)
def reference(request: Request) -> HTMLResponse:
    """The API and every parameter, from the catalog (served here: no CDN-hosted docs)."""
    return _render(request, "reference.html", {"environments": describe_environments(),
                                               "algorithms": describe_algorithms(),
                                               "stream": STREAM})


@router.get("/", response_class=HTMLResponse)
def index(request: Request) -> HTMLResponse:
    return _render(request, "index.html", {"lessons": LESSONS, "challenges": [
        c.describe() for c in CHALLENGES]})


@router.get("/lab", response_class=HTMLResponse)
def lab(request: Request, s: SettingsDep) -> Response:
    """One live run; the query string is the run."""
    error, spec = None, None
    # The form marks its submissions (a hidden field): pressing Run sends every field, most
    # at their defaults (name=&other=0.0...), and such a query is sent on to the short form of
    # its run, so a shared URL says only what differs. Lesson links are served as they are.
    params = [(k, v) for k, v in request.query_params.multi_items() if k != SUBMITTED]
    submitted = len(params) != len(request.query_params.multi_items())
    try:
        raw = single_values(QueryParams(params))
        spec = parse(raw, s)
    except SpecError as e:
        raw = dict(params)
        error = e
    if spec and submitted:
        return RedirectResponse("/lab?" + spec.query(), status_code=303)
    env, algorithm = (spec.env, spec.algorithm) if spec else env_and_algorithm(raw)
    values = dict(spec.values) if spec else lenient_values(raw, env, algorithm, s)
    title = run_title(spec) if spec else None
    context = {"spec": spec, "error": error, "query": spec.query() if spec else "",
               "title": title, "layout": _view_layout(spec, s) if spec else None,
               "max_cells": s.max_cells,  # the world editor's limit
               "overlays": ALGORITHMS[algorithm].overlays if algorithm in ALGORITHMS else (),
               "marks": _marks(spec, s) if spec else None, **_form(env, algorithm, values)}
    return _render(request, "lab.html", context, status=422 if error else 200)


def _marks(spec: RunSpec, settings: Any) -> dict | None:
    """The moments a lesson marks on this run's timeline (the book's figure's rows), when the
    run is that lesson's."""
    for lesson in LESSONS:
        for link in lesson.links:
            if link.page != "lab" or not link.marks:
                continue
            try:
                theirs = parse(single_values(QueryParams(link.url.split("?", 1)[1])), settings)
            except SpecError:
                continue
            if theirs.query() == spec.query():
                return {"title": link.marks_title,
                        "marks": [{"label": label, "iteration": k} for label, k in link.marks]}
    return None


def _view_layout(spec: RunSpec, settings: Any) -> dict | None:
    """How the page lays out the run's view before its first frame arrives: whether it takes
    the page's whole width and, for a grid, its rows and columns (the grid box takes the
    height that shape needs at once, so nothing below it moves when the run starts)."""
    try:  # the same problem the run builds (kept by the shared cache)
        problem = build_problem(spec, settings)
    except SpecError:
        return None  # the stream says what is wrong
    view = problem.describe()
    shape = view["layout"]["shape"]
    # curves of three panels or more get a taller box (its height is known before they draw)
    return {**view["layout"], "view": view["view"], "rows": shape[0] if shape else None,
            "cols": shape[1] if shape else None,
            "panels": len({c.panel for c in curves_of(spec.algorithm, problem)})}


@router.get("/lab/fields", response_class=HTMLResponse)
def lab_fields(request: Request, s: SettingsDep) -> HTMLResponse:
    """The form's fields for the chosen environment and algorithm (an htmx partial).

    ``from_env``/``from_algorithm`` name the fields the values came from: a value the user
    changed from that form's default carries over; one left at its default takes the new
    default (one method's default step size 0.1 must not turn another's sample averages, a
    step size left empty, off).
    """
    raw = {k: v for k, v in request.query_params.items()}
    env, algorithm = env_and_algorithm(raw)
    old_env, old_alg = raw.pop("from_env", None), raw.pop("from_algorithm", None)
    if old_env in ENVIRONMENTS and old_alg in fits(old_env):
        old = lenient_values(raw, old_env, old_alg, s)
        defaults = {p.name: p.default for p in run_params(old_env, old_alg)}
        raw = {k: v for k, v in raw.items() if k in ("env", "algorithm") or
               (k in old and old[k] != defaults[k])}
    if old_env is not None and raw.get("env") != old_env:  # another env: its own default
        raw.pop("algorithm", None)
    env, algorithm = env_and_algorithm(raw)
    return _render(request, "lab.html", _form(env, algorithm, lenient_values(raw, env,
                                                                               algorithm, s)),
                   block="run_fields")


@router.get("/lab/explain", response_class=HTMLResponse)
async def lab_explain(request: Request, s: SettingsDep, _slot: SlotDep) -> HTMLResponse:
    """The update of a state at one frame, term by term (an htmx partial)."""
    try:
        raw = single_values(request.query_params)
        frame = page_value(FRAME, raw.pop("frame", None))
        state = page_value(STATE, raw.pop("state", None))
        spec = parse(raw, s)
        run = await anyio.to_thread.run_sync(StoppableRun, spec, s)
        info = {**await off_loop(request, run, lambda: run.explain(state, frame)),
                "frame": frame}
    except ClientGone:
        return HTMLResponse(status_code=499)  # nobody is listening: the work stopped
    except (SpecError, RunTimeout) as e:
        return _render(request, "lab.html", {"explain": None, "error": e},
                       block="explain", status=422)
    return _render(request, "lab.html", {"explain": info, "error": None}, block="explain")


@router.get("/lab/export.csv")
async def lab_export(request: Request, s: SettingsDep, _slot: SlotDep) -> Response:
    """The finished run as CSV: ``table=values`` (per state) or ``table=curves``."""
    table_param = Param("table", "choice", "curves", "values (one row per state) or curves",
                        choices=("values", "curves"))
    try:
        raw = single_values(request.query_params)
        table = page_value(table_param, raw.pop("table", None))
        spec = parse(raw, s)
        recorded = recordings.get(s, ("result", spec.query()))  # the run the page just showed
        if recorded is not None:
            result = json.loads(recorded)
        else:
            run = await anyio.to_thread.run_sync(StoppableRun, spec, s)
            result = await off_loop(request, run, lambda: finish(run).result())
        if table == "values" and "V" not in result:
            raise SpecError("table", f"table=values needs state values; {spec.algorithm} has "
                            "none (use table=curves)", table)
    except ClientGone:
        return Response(status_code=499)  # nobody is listening: the work stopped
    except (SpecError, RunTimeout) as e:
        return Response(str(e), status_code=422, media_type="text/plain")
    text = csv_of(result, table)
    # Validated names only, and still reduced to [A-Za-z0-9_-]: nothing to close the quotes.
    name = "-".join(re.sub(r"[^A-Za-z0-9_]", "_", part)
                    for part in (spec.algorithm, spec.env, table))
    return Response(text, media_type="text/csv",
                    headers={"Content-Disposition": f'attachment; filename="{name}.csv"'})


@router.get("/study", response_class=HTMLResponse)
def study(request: Request, s: SettingsDep) -> HTMLResponse:
    """Parameter studies on one plot (points appear as each value finishes)."""
    try:
        studies, error = study_queries(request.query_params, s), None
    except SpecError as e:
        studies, error = [], e
    lesson, names = _lesson(request, "study", len(studies))
    for st, name in zip(studies, names, strict=False):
        st["title"] = name
    return _render(request, "study.html", {"studies": studies, "error": error,
                                           "lesson": lesson}, status=422 if error else 200)


def _lesson(request: Request, page: str, n: int):
    """The lesson this page is (its figure's number and title), and its runs' names as the
    figure has them when it names all ``n`` (else none)."""
    found = lesson_of(page, request.query_params.multi_items())
    if found is None:
        return None, ()
    lesson, link = found
    return lesson, link.names if len(link.names) == n else ()


@router.get("/compare", response_class=HTMLResponse)
def compare(request: Request, s: SettingsDep) -> HTMLResponse:
    """Two to four runs on the same environment and seeds, curves overlaid."""
    try:
        specs = compare_specs(request.query_params, s)
        error = None
    except SpecError as e:
        specs, error = [], e
    given = set(request.query_params.keys())
    lesson, names = _lesson(request, "compare", len(specs))
    runs = [{"spec": sp, "query": sp.query(), "title": compared_title(sp, specs, given)}
            for sp in specs]
    for run, name in zip(runs, names, strict=False):
        run["title"] = name
    title = comparison_title(specs, [r["title"] for r in runs]) if specs else None
    layout = _view_layout(specs[0], s) if specs else None
    return _render(request, "compare.html", {"runs": runs, "error": error, "title": title,
                                             "layout": layout, "lesson": lesson},
                   status=422 if error else 200)


