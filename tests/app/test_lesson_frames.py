"""Every lesson's runs stream the same bytes as when this file was written: a refactoring of
rl_core or of the encoder that changes a frame fails here (regenerate the digests with
``python tests/app/test_lesson_frames.py`` only for a change that is meant to alter frames,
and say why in its commit).

Each run a lesson link opens (a lab's run, each of a comparison's runs, each value of a
study's first study) is streamed as the page asks for it, and the first FRAMES frames and
the run's frame count up to then are digested with SHA-256.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import pathlib
import subprocess
import sys

import pytest
from starlette.datastructures import QueryParams

from app.lessons import LESSONS
from app.queries import compare_specs, study_queries
from app.runner import Run
from app.settings import Settings
from app.spec import parse, single_values
from app.studies import parse_study

FRAMES = 40  # enough to cover the first episodes or sweeps of every run; the CPU stays ~20 s
DIGESTS = pathlib.Path(__file__).with_name("data") / "lesson_frames.json"
SETTINGS = Settings()


def lesson_runs() -> list[tuple[str, object]]:
    """(a name, its RunSpec) for every run of every lesson link."""
    out = []
    for lesson in LESSONS:
        for link in lesson.links:
            query = QueryParams(link.url.split("?", 1)[1])
            if link.page == "lab":
                out.append((link.url, parse(single_values(query), SETTINGS)))
            elif link.page == "compare":
                out += [(f"{link.url} #{i}", spec)
                        for i, spec in enumerate(compare_specs(query, SETTINGS))]
            else:
                first = study_queries(query, SETTINGS)[0]["query"]
                study = parse_study(single_values(QueryParams(first)), SETTINGS)
                out += [(f"{link.url} #{i}", spec) for i, spec in enumerate(study.specs)]
    return out


def digest(spec) -> str:
    h = hashlib.sha256()
    n = 0
    for fid, js in itertools.islice(Run(spec, SETTINGS).frames(), FRAMES):
        h.update(b"%d:" % fid + js + b"\n")
        n += 1
    return f"{n}:{h.hexdigest()}"


RUNS = lesson_runs()


@pytest.fixture(scope="module")
def recorded() -> dict[str, str]:
    return json.loads(DIGESTS.read_text())


def test_every_lesson_run_is_recorded():
    assert len(RUNS) > 30
    assert sorted(json.loads(DIGESTS.read_text())) == sorted(name for name, _ in RUNS)


@pytest.mark.parametrize("name,spec", RUNS, ids=[name for name, _ in RUNS])
def test_a_lesson_run_streams_the_recorded_frames(name, spec, recorded):
    assert digest(spec) == recorded[name]


@pytest.mark.parametrize("kernels", ["Prescott", "Haswell"])
def test_the_lesson_frames_are_the_same_with_other_linear_algebra_kernels(kernels, recorded):
    # OpenBLAS picks its kernels by the CPU (this one's AVX-512, another's AVX2, an old one's
    # SSE), and they round differently: a frame computed through them (batch TD's solve was
    # LAPACK's lstsq) differed in its last bits from machine to machine, and with it which
    # rows a frame lists as changed. Every lesson run, its kernels forced to another CPU's.
    script = ("import json; from tests.app.test_lesson_frames import RUNS, digest; "
              "print(json.dumps({name: digest(spec) for name, spec in RUNS}))")
    root = pathlib.Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", script], cwd=root, capture_output=True,
                         text=True, timeout=600,
                         env={**os.environ, "OPENBLAS_CORETYPE": kernels}, check=True)
    assert json.loads(out.stdout.splitlines()[-1]) == recorded


if __name__ == "__main__":
    DIGESTS.parent.mkdir(exist_ok=True)
    DIGESTS.write_text(json.dumps({name: digest(spec) for name, spec in RUNS}, indent=1) + "\n")
    print(f"{len(RUNS)} runs written to {DIGESTS}", file=sys.stderr)
