"""Limits and knobs, read once from environment variables (documented in the README)."""

from __future__ import annotations

import os
from dataclasses import dataclass, fields

from rl_core import Limits


@dataclass(frozen=True)
class Settings(Limits):
    # rl_core's limits (RLC_MAX_CELLS, RLC_MAX_EPISODES, RLC_MAX_RUNS_X_STEPS, RLC_MAX_SWEEPS)
    # with their defaults, then the app's own:
    max_study_values: int = 32  # RLC_MAX_STUDY_VALUES: values one parameter study runs
    max_study_work: int = 60_000_000  # RLC_MAX_STUDY_WORK: runs x steps (or episodes) x values
    max_frames: int = 1_000_000  # RLC_MAX_FRAMES: frames one stream may send
    max_streams: int = 512  # RLC_MAX_STREAMS: concurrent streams (and result runs) per worker
    max_seconds: float = 120.0  # RLC_MAX_SECONDS: computing time of one run (not pacing)
    retry_after: int = 5  # RLC_RETRY_AFTER: seconds a client is told to wait when full
    cache_mb: int = 64  # RLC_CACHE_MB: memory for recordings of finished runs (0: none)
    stall_seconds: float = 30.0  # RLC_STALL_SECONDS: a stream whose client read nothing ends
    recordings_dir: str = ""  # RLC_RECORDINGS_DIR: recordings shared by workers (set by --workers)
    # Classroom mode (app.classes)
    data_dir: str = ""  # RLC_DATA_DIR: the class database ("": ~/.local/share/rl-classroom)
    class_store: str = ""  # RLC_CLASS_STORE: "" (SQLite in RLC_DATA_DIR) or redis://host:port/db
    max_classes: int = 100  # RLC_MAX_CLASSES: live classes in the store
    max_students: int = 500  # RLC_MAX_STUDENTS: students who may join one class
    max_questions: int = 200  # RLC_MAX_QUESTIONS: questions one class may ask
    class_idle_seconds: float = 14_400.0  # RLC_CLASS_IDLE_SECONDS: a class with no activity ends

    @classmethod
    def from_env(cls) -> Settings:
        values = {}
        for f in fields(cls):
            raw = os.environ.get(f"RLC_{f.name.upper()}")
            if raw is not None:
                values[f.name] = type(f.default)(raw)
        return cls(**values)


settings = Settings.from_env()
