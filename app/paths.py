"""Where templates/ and static/ are, in a source checkout and in an installed wheel.

Installed from a wheel, a server works from its own copy of both folders, made when it starts:
pip may remove the installed package under a running server (``pip install -e '.[test]'``
after ``pip install .``, the README's two lines in order, uninstalls the wheel), and Jinja
reads a template, and the static route a file, only when first asked for it. In a source
checkout the folders are used where they are, so an edited template shows without a restart.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_copies: Path | None = None


def _copy(folder: Path) -> Path:
    """A copy of ``folder`` that lives as long as this process (one per worker)."""
    global _copies
    if _copies is None:
        _copies = Path(tempfile.mkdtemp(prefix="rl-classroom-"))
        atexit.register(shutil.rmtree, _copies, ignore_errors=True)
    return Path(shutil.copytree(folder, _copies / folder.name))


def _find(name: str) -> Path:
    # Source checkout or editable install: the top-level folder beside app/.
    checkout = _HERE.parent / name
    if checkout.is_dir() and (_HERE.parent / "pyproject.toml").is_file():
        return checkout
    # Installed wheel: shipped inside the app package (see pyproject.toml).
    if (_HERE / name).is_dir():
        return _copy(_HERE / name)
    raise RuntimeError(f"cannot find the {name}/ folder next to {_HERE}")


TEMPLATES_DIR = _find("templates")
STATIC_DIR = _find("static")
