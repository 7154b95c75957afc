"""Each test starts with no recordings of finished runs (app.recordings), so that a test that
patches how runs compute, or what limits they meet, really computes."""

import pytest

from app.recordings import recordings


@pytest.fixture(autouse=True)
def no_recordings():
    recordings.clear()
    yield
    recordings.clear()
