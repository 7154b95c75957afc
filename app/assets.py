"""Static files under versioned names, gzip-compressed, with long cache lifetimes.

``asset_url("css/app.css")`` gives ``/static/css/app.<hash>.css``; the content hash in the
name lets browsers cache every file for a year. Plotly.js comes from the installed ``plotly``
package, so the page always uses the bundle that package ships. Every file is read when the
server starts: pip upgrading or reinstalling a package under a running server must not change
or take away what its pages already link to.
"""

from __future__ import annotations

import gzip
import hashlib
import mimetypes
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


@dataclass
class Asset:
    path: Path

    @cached_property
    def body(self) -> bytes:
        return self.path.read_bytes()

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
    def __init__(self) -> None:
        self.by_name: dict[str, Asset] = {}
        for path in sorted(STATIC_DIR.rglob("*")):
            if path.is_file() and path.suffix in (".js", ".css", ".svg", ".png", ".ico"):
                self.by_name[path.relative_to(STATIC_DIR).as_posix()] = Asset(path)
        self.by_name[f"vendor/plotly-{plotly_js_version()}.min.js"] = Asset(PLOTLY_FILE)
        for asset in self.by_name.values():
            asset.body  # noqa: B018 (read now, see above)
        self.by_url: dict[str, Asset] = {}
        self.urls: dict[str, str] = {}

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
        if not self.by_url:
            for name in self.by_name:
                self.url(name)
        return self.by_url.get(versioned)


assets = Assets()
