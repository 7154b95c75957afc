"""The browser's code as ES modules: versioned imports, a view module per view kind named by
the server, no globals between files, none over about 400 lines (over HTTP, no browser)."""

from __future__ import annotations

import json
import re

import pytest
from fastapi.testclient import TestClient

from app.assets import Assets, assets
from app.main import app
from app.paths import STATIC_DIR, TEMPLATES_DIR
from app.settings import settings
from rl_core.core.protocol import environments

client = TestClient(app)
SCRIPTS = sorted(p for p in (STATIC_DIR / "js").rglob("*.js"))


def test_modules_import_each_other_by_versioned_urls_cached_for_a_year():
    served = [n for n in assets.by_name if n.startswith("js/")]
    assert "js/lab.js" in served and "js/views/grid.js" in served
    for name in served:
        body = client.get(assets.url(name)).text
        assert not re.search(r"""["']\.\.?/[\w./-]+\.js["']""", body), name  # all rewritten
        for url in re.findall(r"""["'](/static/js/[\w./-]+\.[0-9a-f]{12}\.js)["']""", body):
            r = client.get(url)
            assert r.status_code == 200, (name, url)
            assert "immutable" in r.headers["cache-control"]
            assert r.headers["content-type"].startswith("text/javascript")


def test_a_changed_module_renames_every_module_that_imports_it(tmp_path):
    js = tmp_path / "js"
    js.mkdir()
    (js / "a.js").write_text('import { b } from "./b.js";\nexport const a = b;\n')
    (js / "b.js").write_text('import { c } from "./lib/c.js";\nexport const b = c;\n')
    (js / "lib").mkdir()
    (js / "lib" / "c.js").write_text("export const c = 1;\n")
    (js / "d.js").write_text("export const d = 1;\n")
    before = Assets(tmp_path)
    urls = {n: before.url(f"js/{n}.js") for n in ("a", "b", "lib/c", "d")}
    assert before.by_name["js/a.js"].body.decode().startswith(
        f'import {{ b }} from "{urls["b"]}"')
    assert before.preloads("js/a.js") == [urls["b"], urls["lib/c"]]
    (js / "lib" / "c.js").write_text("export const c = 2;\n")
    after = Assets(tmp_path)
    changed = {n for n in urls if after.url(f"js/{n}.js") != urls[n]}
    assert changed == {"a", "b", "lib/c"}  # d imports nothing that changed


def test_modules_that_import_each_other_in_a_cycle_or_a_missing_file_are_refused(tmp_path):
    js = tmp_path / "js"
    js.mkdir()
    (js / "a.js").write_text('import "./b.js";\n')
    (js / "b.js").write_text('import "./a.js";\n')
    with pytest.raises(ValueError, match="cycle"):
        Assets(tmp_path)
    (js / "b.js").write_text('import "./nope.js";\n')
    with pytest.raises(ValueError, match="nope.js"):
        Assets(tmp_path)


def test_the_page_names_a_view_module_for_every_view_kind_an_environment_declares():
    views = assets.modules("js/views")
    assert views == {p.stem: assets.url(f"js/views/{p.name}")
                     for p in (STATIC_DIR / "js" / "views").glob("*.js")}
    for name, env in environments().items():
        kind = env.build({p.name: p.default for p in env.params}, settings).describe()["view"]
        assert kind in views, (name, kind)
    for page in ("/lab", "/compare?algorithm=sarsa&algorithm=td0"):
        html = client.get(page).text
        manifest = re.search(r"<meta name=\"rlc-views\" content='([^']*)'>", html).group(1)
        assert json.loads(manifest) == views


def test_scripts_are_modules_that_share_no_global_and_none_is_over_400_lines():
    for path in SCRIPTS:
        text = path.read_text()
        name = path.relative_to(STATIC_DIR)
        assert len(text.splitlines()) <= 400, name
        assert "use strict" not in text, name  # a module is strict already
        for m in re.finditer(r"\b(window|self|globalThis)\.(\w+)\s*=(?!=)", text):
            assert (m.group(1), m.group(2)) == ("self", "onmessage"), (name, m.group(0))
        assert not re.search(r"\bwindow\.RLC", text), name
    for path in TEMPLATES_DIR.rglob("*.html"):
        for tag in re.findall(r"<script\b[^>]*>", path.read_text()):
            # our own code is a module; only vendored files (htmx, Plotly) load as scripts
            assert 'type="module"' in tag or "vendor/" in tag or "plotly.js" in tag, (path, tag)


def test_a_worker_serves_every_versioned_file_whatever_urls_it_made_before():
    # Another worker rendered the page: this one has made the URL of one file (its own
    # page, say) and is asked for all the others by their versioned names.
    from app.assets import Assets

    reference = Assets()
    names = sorted(reference.by_name)
    urls = [reference.url(n) for n in names]
    fresh = Assets()
    fresh.url(names[0])
    for name, url in zip(names, urls, strict=True):
        found = fresh.find(url.removeprefix("/static/"))
        assert found is not None and found.path == reference.by_name[name].path, name
    assert fresh.find("js/lab.000000000000.js") is None
