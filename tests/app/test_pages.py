"""Pages and partials over HTTP: ids, the form swap, explain numbers, assets, CSP, offline."""

from __future__ import annotations

import gzip
import json
import pathlib
import re

import pytest
from fastapi.testclient import TestClient

from app.lessons import LESSONS
from app.main import app
from app.paths import STATIC_DIR, TEMPLATES_DIR

client = TestClient(app)


def ids(html: str) -> set[str]:
    return set(re.findall(r'\bid="([^"]+)"', html))


def assets_of(html: str) -> list[str]:
    # content=: the Plotly bundle, which plot.js loads only for a figure it cannot draw
    return re.findall(r'(?:src|href|content)="(/static/[^"]+)"', html)


def test_lessons_page_has_every_lesson_one_click_from_running():
    r = client.get("/")
    assert r.status_code == 200
    for lesson in LESSONS:
        assert f'id="lesson-{lesson.id}"' in r.text
        for link in lesson.links:
            page = client.get(link.url)
            assert page.status_code == 200, (link.url, page.text[:300])
    for example in ("Example 3.5", "Example 4.1", "FrozenLake 4x4", "FrozenLake 8x8",
                    "Cliff walking", "Windy gridworld", "random walk", "Figure 2.2",
                    "Figure 2.3", "Figure 2.4", "Non-stationary"):
        assert example.lower() in r.text.lower(), example


def test_lab_page_elements():
    r = client.get("/lab?env=gridworld&preset=sb-4x4&algorithm=policy_evaluation&gamma=1")
    assert r.status_code == 200
    assert [v.strip() for v in r.headers["vary"].split(",")] == ["HX-Request", "Accept-Encoding"]
    assert {"run-form", "run-fields", "run-view", "grid-plot", "curves-plot", "timeline",
            "scrub", "speed", "frame-number", "frame-note", "explain-panel", "export",
            "show-values", "show-q"} <= ids(r.text)
    assert 'data-query="env=gridworld&amp;algorithm=policy_evaluation' in r.text
    assert 'hx-get="/lab/fields"' in r.text
    assert "/api/runs/result?env=gridworld" in r.text  # JSON export of the same run


def test_lab_with_bad_parameter_shows_the_form_and_a_clear_422():
    r = client.get("/lab?algorithm=sarsa&gamma=7")
    assert r.status_code == 422
    assert "run-error" in ids(r.text) and "gamma must be" in r.text and "run-form" in ids(r.text)


@pytest.mark.parametrize("env, algorithm, present, absent", [
    ("gridworld", "value_iteration", {"f-theta", "f-preset", "f-in_place"}, {"f-alpha"}),
    ("gridworld", "sarsa", {"f-alpha", "f-epsilon", "f-episodes", "f-runs"}, {"f-theta"}),
    ("frozenlake", "q_learning", {"f-slippery", "f-alpha"}, {"f-slip"}),
    ("bandit", "ucb", {"f-c", "f-testbed", "f-k"}, {"f-epsilon", "f-preset"}),
    ("bandit", "value_iteration", {"f-epsilon"}, {"f-theta"}),  # falls back to one that fits
    ("randomwalk", "td0", {"f-n_states", "f-alpha"}, {"f-epsilon"}),
])
def test_form_partial_swaps_the_fields_per_algorithm(env, algorithm, present, absent):
    r = client.get("/lab/fields", params={"env": env, "algorithm": algorithm},
                   headers={"HX-Request": "true"})
    assert r.status_code == 200 and r.text.lstrip().startswith('<div id="run-fields"')
    found = ids(r.text)
    assert present <= found and not (absent & found), found
    assert "<html" not in r.text


def test_form_partial_keeps_values_that_still_apply():
    r = client.get("/lab/fields", params={"env": "gridworld", "algorithm": "q_learning",
                                          "alpha": "0.37", "theta": "0.5"})
    assert 'value="0.37"' in r.text


def test_form_partial_carries_changed_values_and_resets_defaults():
    base = {"from_env": "gridworld", "from_algorithm": "sarsa", "env": "bandit",
            "algorithm": "epsilon_greedy", "epsilon": "0.1", "seed": "7"}
    # sarsa's default alpha (0.1) must not switch epsilon-greedy's sample averages off ...
    r = client.get("/lab/fields", params={**base, "alpha": "0.1"})
    alpha = re.search(r'<input id="f-alpha"[^>]*>', r.text).group(0)
    assert 'value=""' in alpha and 'value="7"' in r.text
    # ... but an alpha the user chose carries over.
    r = client.get("/lab/fields", params={**base, "alpha": "0.25"})
    assert 'value="0.25"' in re.search(r'<input id="f-alpha"[^>]*>', r.text).group(0)
    assert "hx-vals" in r.text and '"from_env": "bandit"' in r.text


def explain_value(html: str) -> float:
    return float(re.search(r'id="explain-value">([^<]+)<', html).group(1).replace("\u2212", "-"))


def test_explain_example_4_1_first_sweeps():
    base = {"env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
            "gamma": 1}
    # frame 1 is V_0 = 0 before any sweep (Figure 4.1's k = 0): no backup to explain yet
    k0 = client.get("/lab/explain", params={**base, "frame": 1, "state": 1})
    assert k0.status_code == 200 and "before the first sweep" in k0.text
    k1 = client.get("/lab/explain", params={**base, "frame": 2, "state": 1})
    assert k1.status_code == 200 and explain_value(k1.text) == -1.0
    assert "(0, 0) (end)" in k1.text  # the terminal corner, not bootstrapped
    # k = 2 from v_1: 0.25 * (-1 + 0) + 0.75 * (-1 + -1) = -1.75 (the book prints -1.7)
    k2 = client.get("/lab/explain", params={**base, "frame": 3, "state": 1})
    assert explain_value(k2.text) == -1.75 and "the frame shows V = \u22121.75" in k2.text
    assert client.get("/lab/explain", params={**base, "frame": 2, "state": 0}).text.count(
        "terminal state") == 1


@pytest.mark.parametrize("algorithm", ["policy_evaluation", "value_iteration"])
def test_explain_in_place_sweep_rebuilds_the_values_each_backup_read(algorithm):
    # In place, one frame per sweep: state s was backed up from this sweep's values for the
    # states before it and the last sweep's for the rest; the terms must give the frame's V(s).
    base = {"env": "gridworld", "preset": "sb-4x4", "algorithm": algorithm, "gamma": 1,
            "in_place": "true", "granularity": "sweep"}
    first = 2 if algorithm == "policy_evaluation" else 1  # an evaluation's frame 1 is V_0
    for frame in (first, first + 1, first + 2):
        for state in range(1, 15):
            html = client.get("/lab/explain", params={**base, "frame": frame,
                                                      "state": state}).text
            shown = re.search(r"the frame shows V = ([^.<]+(?:\.\d+)?)\.", html).group(1)
            assert explain_value(html) == float(shown.replace("\u2212", "-")), (frame, state)


def test_explain_td_step_shows_target_error_alpha():
    r = client.get("/lab/explain", params={"env": "gridworld", "preset": "cliff",
                                           "algorithm": "q_learning", "episodes": 1,
                                           "granularity": "step", "alpha": 0.5, "frame": 1,
                                           "state": 36})
    assert r.status_code == 200
    assert "TD target" in r.text and "TD error" in r.text
    assert "<dt>step size α</dt><dd>constant = <strong>0.5</strong>" in r.text


def test_explain_td_target_is_built_term_by_term():
    # Optimistic q0 = 2, so the first target bootstraps from a value that is not 0:
    # target = r + gamma * max_a Q(s', a) = r + 1 * 2, error = target - Q(s, a) = target - 2.
    run = {"env": "gridworld", "preset": "cliff", "algorithm": "q_learning", "episodes": 1,
           "granularity": "step", "alpha": 0.5, "q0": 2}
    lines = client.get("/api/runs/frames", params=run).text.splitlines()
    tr = json.loads(lines[1])["tr"]
    r = client.get("/lab/explain", params={**run, "frame": 1, "state": tr["s"]})
    text = r.text.replace("\u00d7", "x").replace("\u2212", "-")
    assert "R + γ x maxₐ Q(S′, a)" in text
    assert f"= {tr['r']:.4g} + 1 x 2 = <strong>{tr['r'] + 2:.4g}</strong>" in text
    assert f"= {tr['r'] + 2:.4g} - 2 = <strong>{tr['r']:.4g}</strong>" in text
    sarsa = client.get("/lab/explain", params={**run, "algorithm": "sarsa", "frame": 1,
                                               "state": tr["s"]}).text
    assert "Q(S′, A′)" in sarsa and "(a′ = " in sarsa


def test_explain_bad_input_is_422():
    r = client.get("/lab/explain", params={"frame": "soon", "state": 1})
    assert r.status_code == 422 and "frame must be" in r.text


def test_compare_page_and_its_errors():
    r = client.get("/compare?env=gridworld&preset=cliff&algorithm=sarsa&algorithm=q_learning"
                   "&alpha=0.5&episodes=10")
    assert r.status_code == 200
    assert {"compare-view", "compare-curves", "compare-run-0", "compare-run-1"} <= ids(r.text)
    assert "Sarsa" in r.text and "Q-learning" in r.text
    bad = client.get("/compare?algorithm=sarsa&algorithm=q_learning&alpha=0.1&alpha=0.2"
                     "&alpha=0.3")
    assert bad.status_code == 422 and "same number of times" in bad.text
    # A repeated value that does not apply to its run is left empty for it, or named.
    mixed = ("/compare?env=bandit&runs=5&steps=20&algorithm=epsilon_greedy"
             "&algorithm=epsilon_greedy&algorithm=ucb&epsilon=0&epsilon=0.1&epsilon={}")
    ok = client.get(mixed.format(""))
    assert ok.status_code == 200 and "compare-run-2" in ids(ok.text)
    assert re.findall(r'data-title="([^"]*)"', ok.text) == [
        "ε-greedy, ε = 0.0", "ε-greedy, ε = 0.1", "UCB"]
    ucb = client.get("/compare?env=bandit&runs=5&steps=10&algorithm=ucb"
                     "&algorithm=epsilon_greedy&c=2&epsilon=0.1")  # Figure 2.4's legend
    assert re.findall(r'data-title="([^"]*)"', ucb.text) == [
        "UCB, c = 2.0", "ε-greedy, ε = 0.1"]
    wrong = client.get(mixed.format("0.2"))
    assert wrong.status_code == 422 and "epsilon does not apply to ucb" in wrong.text
    assert "run 3" in wrong.text
    five = "&".join(f"epsilon={e}" for e in (0, 0.1, 0.2, 0.3, 0.4))
    assert client.get(f"/compare?env=bandit&{five}").status_code == 422


def test_export_csv():
    r = client.get("/lab/export.csv", params={"env": "gridworld", "preset": "sb-4x4",
                                              "algorithm": "value_iteration", "table": "values"})
    assert r.headers["content-type"].startswith("text/csv")
    lines = r.text.splitlines()
    assert lines[0].startswith("state,kind,V") and len(lines) == 17
    curves = client.get("/lab/export.csv", params={"env": "bandit", "runs": 20, "steps": 10})
    assert curves.text.splitlines()[0].startswith("index,average_reward")


def test_reference_page_lists_every_parameter_and_no_cdn_docs():
    r = client.get("/reference")
    assert r.status_code == 200
    assert {"endpoints", "environments", "algorithms", "env-gridworld", "alg-sarsa"} <= ids(r.text)
    assert "<code>epsilon</code>" in r.text and "<code>n_states</code>" in r.text
    # FastAPI's /docs and /redoc load their scripts from a CDN: they are switched off.
    assert client.get("/docs").status_code == 404 and client.get("/redoc").status_code == 404
    assert client.get("/openapi.json").status_code == 200


@pytest.mark.parametrize("path", ["/", "/lab", "/compare?algorithm=sarsa&algorithm=td0",
                                  "/reference"])
def test_pages_load_only_versioned_assets_from_this_app(path):
    html = client.get(path).text
    urls = assets_of(html)
    assert urls, "a page must load its assets"
    for url in urls:
        plain = client.get(url, headers={"accept-encoding": "identity"})
        assert plain.status_code == 200, url
        assert "max-age=31536000" in plain.headers["cache-control"]
        assert "immutable" in plain.headers["cache-control"]
        zipped = client.get(url, headers={"accept-encoding": "gzip"})
        assert zipped.headers.get("content-encoding") == "gzip"
        assert re.search(r"\.[0-9a-f]{12}\.(js|css|svg)$", url), url


def test_plotly_comes_from_the_installed_package_and_gzips_well():
    html = client.get("/lab?algorithm=value_iteration").text
    url = next(u for u in assets_of(html) if "plotly" in u)
    import plotly

    assert re.search(r"/static/vendor/plotly-\d+\.\d+\.\d+\.min\.[0-9a-f]{12}\.js", url)
    body = client.get(url, headers={"accept-encoding": "identity"}).content
    assert body == (pathlib.Path(plotly.__file__).parent / "package_data" /
                    "plotly.min.js").read_bytes()
    raw = TestClient(app).get(url, headers={"accept-encoding": "gzip"}).headers
    assert raw["content-encoding"] == "gzip"
    assert len(gzip.compress(body)) < len(body) / 2


def test_unknown_static_file_is_404():
    assert client.get("/static/css/app.css").status_code == 404  # only versioned names
    assert client.get("/static/nope.0123456789ab.js").status_code == 404


def test_content_security_policy_header():
    for path in ("/", "/lab", "/api/environments", "/healthz"):
        csp = client.get(path).headers["content-security-policy"]
        assert "script-src 'self'" in csp and "default-src 'self'" in csp
        assert "unsafe-eval" not in csp


def test_templates_refer_to_no_other_host_and_have_no_inline_scripts():
    for path in TEMPLATES_DIR.rglob("*.html"):
        text = path.read_text()
        assert not re.search(r'(src|href|action)="(https?:)?//', text), path
        assert not re.search(r"<script(?![^>]*\bsrc=)[^>]*>", text), path  # no inline script
        assert not re.search(r"\son[a-z]+=", text), path  # no inline handlers
    for path in STATIC_DIR.rglob("*.js"):
        if "vendor" not in path.parts:
            assert "http://" not in path.read_text() and "https://" not in path.read_text()


def test_vendored_htmx_has_its_version_and_provenance():
    vendor = STATIC_DIR / "vendor"
    assert list(vendor.glob("htmx-2.*.min.js"))
    assert "npm pack htmx.org@" in (vendor / "README.md").read_text()


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from app.catalog import ALGORITHMS, ENVIRONMENTS  # noqa: E402

JUNK = st.one_of(st.text(max_size=8), st.integers(-10**6, 10**6).map(str),
                 st.sampled_from(["", "nan", "inf", "-1", "0", "1e9", "true", "S.G", "4x4"]))
NAMES = st.sampled_from(["env", "algorithm", "preset", "map", "gamma", "alpha", "epsilon",
                         "episodes", "runs", "steps", "every", "seed", "frame", "state",
                         "table", "from_env", "from_algorithm", "granularity", "k", "bogus"])


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(["/lab", "/lab/fields", "/lab/explain", "/compare",
                             "/lab/export.csv"]),
       env=st.sampled_from(list(ENVIRONMENTS)), algorithm=st.sampled_from(list(ALGORITHMS)),
       extra=st.lists(st.tuples(NAMES, JUNK), max_size=5))
def test_pages_and_partials_never_answer_500(path, env, algorithm, extra):
    query = [("env", env), ("algorithm", algorithm), ("episodes", "2"), ("steps", "5"),
             ("runs", "2"), ("max_sweeps", "3")] + extra
    r = client.get(path, params=query)
    assert r.status_code in (200, 422), (path, query, r.status_code, r.text[:300])
