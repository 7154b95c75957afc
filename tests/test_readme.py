"""The README's Python blocks run as written, each in a fresh interpreter from this checkout.

A block that calls the API (``http://localhost:8000``) runs against a real server on a free
loopback port: only the address is changed, because port 8000 may be taken on the machine
running the tests. Starting one server costs well under a second, and it is the only way the
block's own query and the keys it prints are checked (a test that skipped it would let the
README's API example rot)."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
SERVER = "http://localhost:8000"


def python_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.MULTILINE | re.DOTALL)


def run_block(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.fixture(scope="module")
def server():
    from app.main import app
    from tests.app.live import serving

    with serving(app) as port:
        yield f"http://127.0.0.1:{port}"


def test_the_readme_has_a_library_block_and_an_api_block():
    blocks = python_blocks()
    assert any(SERVER not in b and "rl_core" in b for b in blocks)
    assert any(SERVER in b for b in blocks)


@pytest.mark.parametrize("index", range(len(python_blocks())))
def test_a_readme_python_block_runs_as_written(index, request):
    code = python_blocks()[index]
    if SERVER in code:
        code = code.replace(SERVER, request.getfixturevalue("server"))
    printed = run_block(code)
    assert printed.strip(), "the block prints what it is for"
