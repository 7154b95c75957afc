"""Declaring a hyperparameter once: default, range and one line of help, next to the field.

The app reads these declarations (``dataclasses.fields(...)[i].metadata``) to validate
requests, build the OpenAPI schema and draw the forms.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any


def param(default: Any, help: str, *, lo: float | None = None, hi: float | None = None,  # noqa: A002
          choices: tuple | None = None, lo_open: bool = False, hi_open: bool = False,
          nullable: bool = False) -> Any:
    """A dataclass field with its range and help as metadata."""
    return field(default=default, metadata={
        "help": help, "lo": lo, "hi": hi, "choices": choices, "lo_open": lo_open,
        "hi_open": hi_open, "nullable": nullable,
    })


def check(obj: Any) -> None:
    """Raise ValueError naming the first field of a params dataclass that is out of range."""
    from dataclasses import fields

    for f in fields(obj):
        m = f.metadata
        if not m:
            continue
        value = getattr(obj, f.name)
        if value is None and m.get("nullable"):
            continue
        if m.get("choices") is not None and value not in m["choices"]:
            raise ValueError(f"{f.name} must be one of {', '.join(map(str, m['choices']))}")
        lo, hi = m.get("lo"), m.get("hi")
        if lo is not None and (value < lo or (m.get("lo_open") and value == lo)):
            raise ValueError(f"{f.name} must be {'>' if m.get('lo_open') else '>='} {lo}")
        if hi is not None and (value > hi or (m.get("hi_open") and value == hi)):
            raise ValueError(f"{f.name} must be {'<' if m.get('hi_open') else '<='} {hi}")
