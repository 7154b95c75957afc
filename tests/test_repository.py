"""The README's promises: its first two lines are the run and test commands CI uses."""

import pathlib

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_readme_starts_with_the_two_commands_and_ci_runs_the_second():
    lines = (ROOT / "README.md").read_text().splitlines()
    run, test = lines[0].strip(), lines[1].strip()
    assert run == "pip install . && rl-classroom"
    assert test == "pip install -e '.[test]' && pytest"
    assert test in (ROOT / ".ci" / "run").read_text().splitlines()
