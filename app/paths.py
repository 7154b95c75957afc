"""Where templates/ and static/ are, in a source checkout and in an installed wheel."""

from pathlib import Path

_HERE = Path(__file__).resolve().parent


def _find(name: str) -> Path:
    # Source checkout or editable install: top-level folder beside app/.
    # Installed wheel: shipped inside the app package (see pyproject.toml).
    for candidate in (_HERE.parent / name, _HERE / name):
        if candidate.is_dir():
            return candidate
    raise RuntimeError(f"cannot find the {name}/ folder next to {_HERE}")


TEMPLATES_DIR = _find("templates")
STATIC_DIR = _find("static")
