"""The app, its templates and the browser know no environment, algorithm, family, cell kind or
parameter by name: they loop over rl_core's protocol and read the view each environment
declares (lessons and challenges aside: the book's examples and goals, written as data).
Comments too: an example in a comment ("wide worlds (cliff, windy)") is a name the code had
to know."""

import pathlib
import re

from app.catalog import ALGORITHMS, ENVIRONMENTS
from app.settings import settings

ROOT = pathlib.Path(__file__).resolve().parents[2]
FAMILIES = ("dp", "mc", "td", "bandit", "bandits", "family")
# Parameter names that are also the plain words (or letters) of the code around them, so a
# match says nothing: Array.map, a run's policy, the steps, episodes and runs every page
# counts and the runs it averages over (declared once, shown as "mean of 10 runs"), the mean
# it plots, loop letters k and c, a cell's goal, the "contexts" view kind, HTTP requests,
# returns of episodes, rewards of steps, tied actions, batches of frames. Every other declared
# parameter name is checked.
WORDS = {"map", "policy", "steps", "episodes", "runs", "mean", "k", "c", "goal", "contexts",
         "requests", "returns", "rewards", "ties", "batch"}
# Cell kinds whose names are words a page uses in their own sense (the start of a run, an
# empty list, a terminal, a goal): looked for as quoted names ("goal"), as code would test
# them; SVG's text-anchor "start" is not one.
KIND_WORDS = {"start", "empty", "terminal", "goal"}
TITLE_WORDS = {"One state"}  # a title that is a phrase of plain words ("one state's update")
# Names in comments, docstrings and one warm-up query of files that other branches of this
# session rewrite (app/ by job, the library API): listed here, each to go when its file is
# next touched. The test fails if one is no longer there (the list only shrinks).


def problems():
    for env in ENVIRONMENTS.values():
        yield env.build({p.name: p.default for p in env.params}, settings)


def cell_kinds() -> set[str]:
    return {k.name for problem in problems() for k in getattr(problem, "declared_kinds", ())}


def parameters() -> set[str]:
    params = [p for e in ENVIRONMENTS.values() for p in e.params]
    params += [p for a in ALGORITHMS.values() for p in (*a.params, *(a.runs,) * bool(a.runs))]
    return {p.name for p in params} - WORDS


def examples() -> set[str]:
    """The worlds and titles a comment would give as examples: preset names, titles."""
    presets = {str(c) for e in ENVIRONMENTS.values() for p in e.params if p.names
               for c in p.choices or ()}
    titles = {e.title for e in ENVIRONMENTS.values()} | {a.title for a in ALGORITHMS.values()}
    return presets | titles - TITLE_WORDS


def names() -> set[str]:
    return (set(ENVIRONMENTS) | set(ALGORITHMS) | set(FAMILIES) | parameters() | examples()
            | (cell_kinds() - KIND_WORDS))


def word_pattern(words) -> re.Pattern:
    # (not an HTML tag's name: <td> is no family)
    return re.compile(r"(?<![\w<-])(?<!</)(" + "|".join(sorted(map(re.escape, words), key=len,
                                                       reverse=True)) + r")(?![\w-])",
                      re.IGNORECASE)


def quoted_pattern(words) -> re.Pattern:
    """A word as a quoted name that code compares or looks up: == "goal", ["goal"], ("goal",."""
    quoted = r"""["'](?:""" + "|".join(map(re.escape, sorted(words))) + r""")["']"""
    return re.compile(rf"""(?:[=!]==?|\bcase|\[|\(|\bin)\s*{quoted}|{quoted}\s*[=!]==?""")


def sources():
    for path in sorted((ROOT / "app").rglob("*.py")):
        if path.name not in ("lessons.py", "challenges_data.py"):
            yield path
    yield from sorted((ROOT / "templates").rglob("*.html"))
    yield from sorted((ROOT / "static" / "js").rglob("*.js"))


def found_in(lines, patterns) -> list[str]:
    return [f"{where}: {m.group(0)}" for where, line in lines for pattern in patterns
            for m in pattern.finditer(line)]


def test_no_name_of_an_environment_algorithm_family_cell_kind_or_parameter_outside_rl_core():
    patterns = (word_pattern(names()), quoted_pattern(KIND_WORDS & cell_kinds()))
    lines = [(f"{path.relative_to(ROOT)}:{n}", line) for path in sources()
             for n, line in enumerate(path.read_text().splitlines(), 1)]
    found = found_in(lines, patterns)
    assert not found, "\n".join(found)


def test_the_check_finds_a_name_where_there_is_one():
    # The patterns must catch a name in code, in a string, in a comment and in a template.
    patterns = (word_pattern(names()), quoted_pattern(KIND_WORDS & cell_kinds()))
    for line in ('if env == "gridworld":', "family = 'td'", "// draw the bandit arms",
                 "alg.name === 'q_learning'", 'kinds[s] === "wall"', "if kind == 'goal':",
                 "// wide worlds (cliff, windy) get the whole width", "meta.spec.max_sweeps",
                 '<a href="/lab?env=frozenlake&amp;preset=4x4">', "# e.g. Q-learning on it",
                 "v.n_states", '"teleport_target"'):
        assert found_in([("x", line)], patterns), line
    for line in ("const tdError = target - old; grid-plot, compare-run", "rows.map((r) => r)",
                 "// the start of the run; an empty list", 'anchor: right ? "start" : "middle"',
                 "the runs' mean over 10 episodes"):
        assert not found_in([("x", line)], patterns), line
    assert {"wall", "cliff", "hole", "teleport"} <= cell_kinds()
    assert {"preset", "max_sweeps", "slip", "theta", "n_states"} <= parameters()
