"""Static files under versioned names, gzip-compressed, with long cache lifetimes.

``asset_url("css/app.css")`` gives ``/static/css/app.<hash>.css``; the content hash in the
name lets browsers cache every file for a year. Plotly.js comes from the installed ``plotly``
package, so the page always uses the bundle that package ships. Every file is read when the
server starts: pip upgrading or reinstalling a package under a running server must not change
or take away what its pages already link to.

The browser's code is ES modules that import each other by relative path (``"./timeline.js"``).
Each such path is rewritten to the versioned URL of the module it names, and a module's hash is
taken after the rewriting: a change to one module changes the names of every module that
imports it, so no page mixes an old module with a new one, and each stays cached for a year.
"""

from __future__ import annotations

import gzip
import hashlib
import mimetypes
import posixpath
import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import plotly

from app.paths import STATIC_DIR

PLOTLY_FILE = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"


def plotly_js_version() -> str:
    head = PLOTLY_FILE.read_bytes()[:200].decode("ascii", "ignore")
    match = re.search(r"plotly\.js v([0-9][0-9A-Za-z.\-]*)", head)
    return match.group(1) if match else "unknown"


# A module path in a script: a quoted "./name.js" or "../dir/name.js" (imports, import(),
# new URL(..., import.meta.url) for a worker)
MODULE_PATH = re.compile(r"""(["'])(\.\.?/[\w./-]+\.js)\1""")
STATIC_IMPORT = re.compile(r"""^(?:import|export)\b[^;]*?\bfrom\s*(["'])(\.\.?/[\w./-]+\.js)\1"""
                           r"""|^import\s*(["'])(\.\.?/[\w./-]+\.js)\3""", re.M)


@dataclass
class Asset:
    path: Path
    body: bytes = b""
    linked: bool = False  # its module paths are versioned URLs
    imports: tuple[str, ...] = ()  # the modules it imports statically (names in static/)

    @cached_property
    def gzipped(self) -> bytes:
        return gzip.compress(self.body, compresslevel=9, mtime=0)

    @cached_property
    def digest(self) -> str:
        return hashlib.sha256(self.body).hexdigest()[:12]

    @property
    def media_type(self) -> str:
        kind = mimetypes.guess_type(self.path.name)[0] or "application/octet-stream"
        return kind + ("; charset=utf-8" if kind.startswith("text/") or kind.endswith(
            "javascript") else "")


class Assets:
    def __init__(self, root: Path = STATIC_DIR) -> None:
        self.by_name: dict[str, Asset] = {}
        for path in sorted(root.rglob("*")):
            if path.is_file() and path.suffix in (".js", ".css", ".svg", ".png", ".ico"):
                self.by_name[path.relative_to(root).as_posix()] = Asset(
                    path, path.read_bytes())  # read now, see above
        self.by_name[f"vendor/plotly-{plotly_js_version()}.min.js"] = Asset(
            PLOTLY_FILE, PLOTLY_FILE.read_bytes())
        self.by_url: dict[str, Asset] = {}
        self.urls: dict[str, str] = {}
        for name in self.by_name:
            if name.endswith(".js") and not name.startswith("vendor/"):
                self._link(name, ())

    def _link(self, name: str, importers: tuple[str, ...]) -> None:
        """Rewrite the module paths in ``name`` to versioned URLs (theirs first)."""
        asset = self.by_name[name]
        if asset.linked:
            return
        if name in importers:
            raise ValueError("modules import each other in a cycle: " +
                             " -> ".join((*importers, name)))

        def versioned(m: re.Match) -> str:
            target = posixpath.normpath(posixpath.join(posixpath.dirname(name), m.group(2)))
            if target not in self.by_name:
                raise ValueError(f"{name} refers to {m.group(2)}, which is not in static/")
            self._link(target, (*importers, name))
            return m.group(1) + self.url(target) + m.group(1)

        text = asset.body.decode("utf-8")
        asset.imports = tuple(posixpath.normpath(posixpath.join(posixpath.dirname(name),
                                                                m.group(2) or m.group(4)))
                              for m in STATIC_IMPORT.finditer(text))
        asset.body = MODULE_PATH.sub(versioned, text).encode("utf-8")
        asset.linked = True

    def preloads(self, name: str) -> list[str]:
        """The versioned URLs of every module ``name`` imports, directly or not: a page names
        them all (modulepreload), so the browser fetches them at once rather than one level
        of imports after another."""
        seen: dict[str, None] = {}

        def visit(n: str) -> None:
            for dep in self.by_name[n].imports:
                if dep not in seen:
                    seen[dep] = None
                    visit(dep)

        visit(name)
        return [self.url(n) for n in seen]

    def modules(self, folder: str) -> dict[str, str]:
        """The versioned URL of each module in a folder of static/, by its file's stem (the
        views: ``{"grid": "/static/js/views/grid.<hash>.js", ...}``)."""
        prefix = folder.rstrip("/") + "/"
        return {posixpath.basename(name)[:-3]: self.url(name) for name in sorted(self.by_name)
                if name.startswith(prefix) and name.endswith(".js")
                and "/" not in name[len(prefix):]}

    def url(self, name: str) -> str:
        """The versioned URL of a static file (``plotly.js`` names the Plotly bundle)."""
        if name == "plotly.js":
            name = f"vendor/plotly-{plotly_js_version()}.min.js"
        if name not in self.urls:
            asset = self.by_name[name]
            stem, dot, suffix = name.rpartition(".")
            versioned = f"{stem}.{asset.digest}.{suffix}"
            self.urls[name] = f"/static/{versioned}"
            self.by_url[versioned] = asset
        return self.urls[name]

    def find(self, versioned: str) -> Asset | None:
        """The asset a versioned name names, whether or not this process has made its URL
        yet: with several workers, one renders a page and another serves the files it links
        (a worker that had made some other URLs knew only those, and answered 404 for the
        page's script: the lab page stayed at "Connecting...")."""
        found = self.by_url.get(versioned)
        if found is None and len(self.urls) < len(self.by_name):
            for name in self.by_name:
                self.url(name)
            found = self.by_url.get(versioned)
        return found


assets = Assets()
