"""Notes write powers of ten as the book does (issue 20: "largest change 9.49e−07",
"θ = 1e−06"): 9.49 × 10⁻⁷ and θ = 10⁻⁶, in the frames a stream sends."""

import re

from fastapi.testclient import TestClient

from app.main import app
from tests.app.sse import parse_sse


def test_example_4_1s_notes_write_powers_of_ten_as_the_book():
    with TestClient(app) as client:
        events = parse_sse(client.get("/api/runs/stream", params={
            "env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
            "gamma": 1}).text)
    notes = [e["data"]["note"] for e in events if e.get("event") == "frame"]
    assert notes[-1].endswith(". Converged: change below θ = 10⁻⁶.")
    assert re.match(r"Sweep \d+: largest change \d\.\d\d × 10⁻⁷ at ", notes[-1]), notes[-1]
    small = [n for n in notes if re.search(r"largest change \d\.\d+ × 10⁻[⁴⁵⁶⁷]", n)]
    assert small, notes[-5:]  # Example 4.1's last sweeps change V by less than 10⁻⁴
    assert not any(re.search(r"\de[\u2212+-]?\d", n) for n in notes)
