"""The app and the browser know no environment, algorithm or family by name: they loop over
rl_core's protocol (lessons aside: they are the book's examples, written as links)."""

import pathlib
import re

from app.catalog import ALGORITHMS, ENVIRONMENTS

ROOT = pathlib.Path(__file__).resolve().parents[2]
FAMILIES = ("dp", "mc", "td", "bandit", "bandits", "family")


def names() -> set[str]:
    return set(ENVIRONMENTS) | set(ALGORITHMS) | set(FAMILIES)


def sources():
    for path in sorted((ROOT / "app").rglob("*.py")):
        if path.name != "lessons.py":
            yield path
    yield from sorted((ROOT / "static" / "js").rglob("*.js"))


def test_no_name_of_an_environment_algorithm_or_family_outside_rl_core():
    pattern = re.compile(r"(?<![\w-])(" + "|".join(sorted(map(re.escape, names()))) +
                         r")(?![\w-])", re.IGNORECASE)
    found = []
    for path in sources():
        for n, line in enumerate(path.read_text().splitlines(), 1):
            for m in pattern.finditer(line):
                found.append(f"{path.relative_to(ROOT)}:{n}: {m.group(0)}")
    assert not found, "\n".join(found)


def test_the_check_finds_a_name_where_there_is_one(tmp_path):
    # The pattern must catch a name in code, in a string and in a comment.
    pattern = re.compile(r"(?<![\w-])(" + "|".join(sorted(map(re.escape, names()))) +
                         r")(?![\w-])", re.IGNORECASE)
    for line in ('if env == "gridworld":', "family = 'td'", "// draw the bandit arms",
                 "alg.name === 'q_learning'"):
        assert pattern.search(line), line
    assert not pattern.search("const tdError = target - old; grid-plot, compare-run")
