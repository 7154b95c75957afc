"""A strict parser of the text/event-stream wire format, for tests."""

from __future__ import annotations

import json

FIELDS = {"event", "data", "id", "retry"}


def parse_sse(text: str) -> list[dict]:
    """Events as dicts (event, data parsed as JSON, id, retry); raises on anything malformed."""
    assert text.endswith("\n\n"), "the stream must end with a blank line"
    events = []
    for block in text[:-2].split("\n\n"):
        event: dict = {}
        data_lines = []
        for line in block.split("\n"):
            assert line, f"stray blank line in {block!r}"
            if line.startswith(":"):
                continue  # a comment (keep-alive)
            name, sep, value = line.partition(":")
            assert sep, f"line without a colon: {line!r}"
            assert name in FIELDS, f"unknown field {name!r}"
            value = value[1:] if value.startswith(" ") else value
            if name == "data":
                data_lines.append(value)
            else:
                assert name not in event, f"field {name} twice in one event"
                event[name] = value
        if not data_lines and set(event) <= {"retry"}:
            continue  # comment-only block
        event["data"] = json.loads("\n".join(data_lines))
        events.append(event)
    return events
