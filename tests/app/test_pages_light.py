"""What the live pages rely on to stay light, over HTTP (no browser): the grid drawn on a
canvas with a text alternative, and the stream read with fetch and resumed by Last-Event-ID."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient

from app.main import app

client = TestClient(app)

CLIFF = "env=gridworld&preset=cliff&algorithm=q_learning&alpha=0.5&episodes=30"


def script(page: str, name: str) -> str:
    """The text of the versioned module ``name`` (e.g. "js/plot") the page loads: its script,
    or a module the page preloads because its script imports it."""
    html = client.get(page).text
    url = re.search(rf'(?:src|href)="(/static/{name}\.[0-9a-f]{{12}}\.js)"', html)
    assert url, f"{page} does not load {name}.js"
    r = client.get(url.group(1))
    assert r.status_code == 200
    return r.text


def stylesheet(page: str) -> str:
    html = client.get(page).text
    url = re.search(r'href="(/static/css/app\.[0-9a-f]{12}\.css)"', html).group(1)
    return client.get(url).text


@pytest.mark.parametrize("page", [f"/lab?{CLIFF}",
                                  "/compare?env=gridworld&preset=cliff&algorithm=sarsa"
                                  "&algorithm=q_learning&episodes=30"])
def test_grid_pages_draw_cells_on_a_canvas_with_a_table_for_screen_readers(page):
    plot, paint = script(page, "js/plot"), script(page, "js/paint")
    assert 'getContext("2d"' in paint and "Path2D" in paint
    assert "devicePixelRatio" in plot  # sharp on phones and projectors
    # painted in a worker where the browser can hand the canvas over, on the page elsewhere
    assert "transferControlToOffscreen" in plot and "new Worker(" in plot
    assert "new Painter(c)" in plot
    assert "export { FONT, merge, paintShapes, Painter, same }" in paint
    # the worker is a module that imports the very paint.js the page has (versioned URLs)
    worker_url = re.search(r'new Worker\(new URL\("(/static/js/paint-worker\.[0-9a-f]{12}\.js)", '
                           r'import\.meta\.url\), \{ type: "module" \}\)', plot).group(1)
    worker = client.get(worker_url).text
    paint_url = re.search(r'href="(/static/js/paint\.[0-9a-f]{12}\.js)"', client.get(page).text)
    assert f'import {{ Painter }} from "{paint_url.group(1)}"' in worker
    assert "self.onmessage" in worker and "convertToBlob" in worker
    # the text alternative: a visually hidden table of the cells' values
    assert 'className = "visually-hidden"' in plot and "createCaption()" in plot
    css = stylesheet(page)
    hidden = re.search(r"\.visually-hidden\s*\{([^}]*)\}", css)
    assert hidden and "position: absolute" in hidden.group(1) and "clip-path" in hidden.group(1)
    # the SVG over the canvas gets the pointer
    assert re.search(r"\.rlc-canvas\s*\{[^}]*pointer-events:\s*none", css)


def test_pages_read_the_stream_with_fetch_and_resume_where_it_stopped():
    stream, run = script(f"/lab?{CLIFF}", "js/stream"), script(f"/lab?{CLIFF}", "js/run")
    # one DOM event per frame is what made the page heavy
    assert "new EventSource" not in stream + run
    assert "fetch(url, " in stream and '"Last-Event-ID"' in stream
    assert 'readEvents("/api/runs/stream?" + this.streamQuery, this.timeline.count' in run
    # what the page sends is what the server resumes from
    whole = client.get(f"/api/runs/stream?{CLIFF}").text
    resumed = client.get(f"/api/runs/stream?{CLIFF}", headers={"Last-Event-ID": "20"}).text
    ids = [int(x) for x in re.findall(r"^id: (\d+)$", resumed, re.M)]
    assert ids[0] == 21 and ids == list(range(21, 31))
    frames = lambda text: re.findall(r"^event: frame\ndata: (.*)$", text, re.M)  # noqa: E731
    assert len(frames(whole)) == 30 and frames(resumed) == frames(whole)[20:]
    assert "event: meta" in resumed and resumed.rstrip().split("\n\n")[-1].startswith("event: done")


def test_compare_asks_each_run_for_one_frame_in_ten_and_its_curves_whole_from_the_result():
    page = "/compare?env=gridworld&preset=cliff&algorithm=sarsa&algorithm=q_learning"
    html = client.get(page + "&episodes=40&runs=2").text
    queries = [q.replace("&amp;", "&") for q in re.findall(r'data-query="([^"]+)"', html)]
    assert len(queries) == 2 and not any("every=" in q for q in queries)
    assert "every: 10" in script(page, "js/compare")
    assert "&every=${this.opts.every}" in script(page, "js/run")
    for q in queries:
        thin = client.get(f"/api/runs/stream?{q}&every=10").text
        assert re.findall(r"^id: (\d+)$", thin, re.M) == [str(i) for i in range(1, 5)]
        assert "event: done" in thin
        # the curves the page then draws: every episode's, the same numbers as the whole run's
        whole = client.get(f"/api/runs/result?{q}").json()["curves"]
        thinned = client.get(f"/api/runs/result?{q}&every=10").json()["curves"]
        assert thinned == whole and len(whole["episode_return"]) == 40


@pytest.mark.parametrize("page", ["/lab?algorithm=value_iteration",
                                  "/compare?algorithm=sarsa&algorithm=td0",
                                  "/study?env=bandit&algorithm=epsilon_greedy&sweep=epsilon&values=0.1,0.2"
                                  "&metric=average_reward"])
def test_a_named_plot_box_has_a_role_that_may_be_named(page):
    # axe (aria-prohibited-attr): a div without a role may not carry aria-label; a plot box
    # is empty until its stream draws, when that is all a screen reader would find
    html = client.get(page).text
    boxes = re.findall(r'<div [^>]*class="plot [^"]*"[^>]*>', html)
    named = [b for b in boxes if "aria-label=" in b]
    assert named and all('role="group"' in b for b in named), named


def test_compare_loads_no_htmx_and_the_lab_still_does():
    # compare swaps nothing; its module starts its runs once the page is parsed
    compare = client.get("/compare?algorithm=sarsa&algorithm=td0").text
    assert "vendor/htmx" not in compare and "js/compare." in compare and "js/lab." not in compare
    assert "vendor/htmx" in client.get("/lab").text
    assert 'document.querySelectorAll("[data-compare]").forEach(initCompare)' in script(
        "/compare?algorithm=sarsa&algorithm=td0", "js/compare")
    assert "if (window.htmx) window.htmx.onLoad(boot);" in script("/lab", "js/lab")


def test_a_grid_has_its_height_before_its_first_frame():
    """The page is sent the grid's shape, so the box does not jump when the run starts."""
    def grid_box(query: str) -> tuple[str, str]:
        html = client.get(f"/lab?{query}").text
        plots = re.search(r'<div class="(plots[^"]*)">', html).group(1)
        box = re.search(r'<div id="grid-plot" class="([^"]*)"\s*(style="[^"]*")?', html)
        return plots, box.group(1) + " " + (box.group(2) or "")

    plots, box = grid_box(CLIFF)  # 4 x 12: the whole width, a height that fits
    assert plots == "plots wide-env" and "shaped fit" in box and "--rows: 4; --cols: 12" in box
    plots, box = grid_box("env=gridworld&preset=sb-5x5&algorithm=value_iteration")
    assert plots == "plots" and "shaped" in box and " fit" not in box
    assert "--rows: 5; --cols: 5" in box
    plots, box = grid_box("env=blackjack&algorithm=mc_prediction&episodes=100")  # not a grid
    assert "shaped" not in box and "--rows" not in box
    # a map the problem refuses (no start cell): the page still renders, the stream says why
    assert client.get("/lab?env=gridworld&map=..../....&algorithm=sarsa").status_code == 200
    css = stylesheet(f"/lab?{CLIFF}")
    assert "container-type: inline-size" in css and re.search(r"\.grid-plot\.shaped \{ --fit:", css)
