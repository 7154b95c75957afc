"""A class session's data and its rules: the code, the teacher key, the cursor, questions and
answers, each checked here (a ClassError names the field), whatever store keeps them."""

from __future__ import annotations

import hashlib
import hmac
import math
import secrets
import time
from dataclasses import asdict, dataclass, field
from typing import Any

# Codes are read aloud and typed from a projector: no 0/O, 1/I/L, 2/Z, 5/S, 6/G, 8/B.
ALPHABET = "ACDEFHJKMNPQRTUVWXY3479"
CODE_LENGTH = 5  # 23**5 = 6.4 million codes; 6 once a store holds many
KINDS = ("value", "action", "yes_no", "choice")
PAGES = ("lab", "compare", "study")
MAX_NAME = 40
MAX_QUERY = 20_000
MAX_CHOICES = 8
MAX_CHOICE_TEXT = 80
MAX_PROMPT = 200
MAX_OVERLAYS = 12


class ClassError(ValueError):
    """Bad input about a class, naming the field (the API answers 422)."""

    def __init__(self, field_name: str, message: str):
        super().__init__(message)
        self.field, self.message = field_name, message

    def detail(self) -> list[dict]:
        return [{"type": "value_error", "loc": ["body", self.field], "msg": self.message}]


def new_code(length: int = CODE_LENGTH) -> str:
    return "".join(secrets.choice(ALPHABET) for _ in range(length))


def normal_code(text: str) -> str:
    """A code as typed: case and spaces do not matter."""
    return "".join(text.split()).upper()


def new_key() -> str:
    return secrets.token_urlsafe(24)  # 192 random bits


def key_hash(key: str) -> str:
    """Stores keep only this: a leaked database does not hand out teacher keys."""
    return hashlib.sha256(key.encode()).hexdigest()


def key_matches(key: str | None, stored_hash: str) -> bool:
    return bool(key) and hmac.compare_digest(key_hash(key), stored_hash)


def new_token() -> str:
    return secrets.token_urlsafe(16)


@dataclass
class Cursor:
    """What every page of the class shows: the frame, playing or not, speed, overlays."""

    frame: int = 1  # the frame a lab opens on (0: before the first)
    playing: bool = False
    speed: float = 20.0  # frames a second (0: live, the newest frame), as the lab's timeline
    overlays: list[str] = field(default_factory=list)
    pacing: str = "follow"  # "follow": students snap to the teacher; "free": they roam

    @classmethod
    def checked(cls, raw: Any, current: Cursor | None = None) -> Cursor:
        """A cursor from a JSON body; a field left out keeps its current value."""
        if not isinstance(raw, dict):
            raise ClassError("body", "the cursor is a JSON object {frame, playing, speed, "
                             "overlays}")
        base = asdict(current or cls())
        unknown = set(raw) - set(base)
        if unknown:
            name = sorted(unknown)[0]
            raise ClassError(name, f"unknown cursor field {name!r}; the fields are "
                             f"{', '.join(base)}")
        values = {**base, **raw}
        frame = values["frame"]
        if isinstance(frame, bool) or not isinstance(frame, int) or not 0 <= frame <= 10**9:
            raise ClassError("frame", "frame must be a whole number from 0 (before the first "
                             "frame) to 1000000000")
        if not isinstance(values["playing"], bool):
            raise ClassError("playing", "playing must be true or false")
        speed = values["speed"]
        if isinstance(speed, bool) or not isinstance(speed, int | float) or not (
                math.isfinite(speed) and 0 <= speed <= 1000):
            raise ClassError("speed", "speed must be frames a second, 0 (live: the newest "
                             "frame) to 1000")
        overlays = values["overlays"]
        if not isinstance(overlays, list) or len(overlays) > MAX_OVERLAYS or not all(
                isinstance(o, str) and 0 < len(o) <= 40 for o in overlays):
            raise ClassError("overlays", f"overlays must be a list of at most {MAX_OVERLAYS} "
                             "names (strings of 1 to 40 characters)")
        if values["pacing"] not in ("follow", "free"):
            raise ClassError("pacing", "pacing must be 'follow' or 'free'")
        return cls(frame, values["playing"], float(speed), list(overlays), values["pacing"])


def checked_name(raw: Any) -> str | None:
    if raw is None:
        return None
    if not isinstance(raw, str):
        raise ClassError("name", "name must be a string (or left out: anonymous)")
    name = " ".join(raw.split())  # no line breaks or tabs in a roster
    if len(name) > MAX_NAME:
        raise ClassError("name", f"name must be at most {MAX_NAME} characters; got {len(name)}")
    return name or None


def checked_choices(raw: Any, correct: Any) -> tuple[list[str], int | None]:
    if not isinstance(raw, list) or not 2 <= len(raw) <= MAX_CHOICES or not all(
            isinstance(c, str) and 0 < len(c.strip()) <= MAX_CHOICE_TEXT for c in raw):
        raise ClassError("choices", f"choices must be a list of 2 to {MAX_CHOICES} texts of 1 "
                         f"to {MAX_CHOICE_TEXT} characters")
    choices = [c.strip() for c in raw]
    if len(set(choices)) != len(choices):
        raise ClassError("choices", "choices must differ from each other")
    if correct is not None and (isinstance(correct, bool) or not isinstance(correct, int)
                                or not 0 <= correct < len(choices)):
        raise ClassError("correct", f"correct must be the index of the right choice (0 to "
                         f"{len(choices) - 1}) or left out (no right answer)")
    return choices, correct


def checked_prompt(raw: Any, default: str) -> str:
    if raw is None or (isinstance(raw, str) and not raw.strip()):
        return default
    if not isinstance(raw, str) or len(raw) > MAX_PROMPT:
        raise ClassError("prompt", f"prompt must be a text of at most {MAX_PROMPT} characters")
    return " ".join(raw.split())


def now() -> float:
    return time.time()
