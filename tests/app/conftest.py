"""Each test starts with no recordings of finished runs (app.recordings), so that a test that
patches how runs compute, or what limits they meet, really computes. ``base_url`` is a real
uvicorn serving the app on 127.0.0.1, for tests of sockets, disconnects and compression."""

import pytest

from app.recordings import recordings
from tests.app.live import serving


@pytest.fixture(autouse=True)
def no_recordings():
    recordings.clear()
    yield
    recordings.clear()


@pytest.fixture(scope="module")
def base_url():
    from app.main import app

    with serving(app) as port:
        yield f"http://127.0.0.1:{port}"
