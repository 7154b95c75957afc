"""The book's words and symbols on the pages a student reads: figure numbers, legends as the
figures have them, ε and α rather than their spellings, no developer notes in help."""

import re

from fastapi.testclient import TestClient

from app.lessons import LESSONS
from app.main import app

client = TestClient(app)


def link(book: str):
    return next(lesson for lesson in LESSONS if lesson.book == book).links[0]


def titles(html: str) -> list[str]:
    return re.findall(r'data-title="([^"]*)"', html)


def test_figure_5_3_is_named_and_its_legend_reads_as_the_book():
    html = client.get(link("Example 5.4, Figure 5.3").url).text
    assert '<p class="book-ref">Example 5.4, Figure 5.3</p>' in html
    assert "<h1>Ordinary against weighted importance sampling</h1>" in html
    assert titles(html) == ["Ordinary importance sampling", "Weighted importance sampling"]


def test_figure_2_6_names_the_optimistic_greedy_line_as_the_book():
    html = client.get(link("Figure 2.6").url).text
    assert '<p class="book-ref">Figure 2.6</p>' in html
    assert titles(html)[-1] == "greedy with optimistic initialization α = 0.1"


def test_a_compare_page_not_a_lesson_names_runs_by_symbols():
    html = client.get("/compare?env=bandit&runs=5&steps=20&algorithm=epsilon_greedy"
                      "&algorithm=epsilon_greedy&epsilon=0&epsilon=0.1").text
    assert "<h1>Compare</h1>" in html and "book-ref" not in html
    assert titles(html) == ["ε-greedy, ε = 0.0", "ε-greedy, ε = 0.1"]


def test_every_compare_and_study_lesson_says_its_figure_or_example():
    for lesson in LESSONS:
        for ln in lesson.links:
            if ln.page in ("compare", "study"):
                html = client.get(ln.url).text
                assert f'<p class="book-ref">{lesson.book}</p>' in html, ln.url


def test_the_form_and_the_lessons_write_the_books_symbols():
    form = client.get("/lab?env=gridworld&preset=cliff&algorithm=q_learning").text
    assert '<span class="symbol">ε</span> epsilon' in form
    assert '<span class="symbol">α</span> alpha' in form
    index = client.get("/").text
    for spelled in ("v_pi", "pi_4", "p_h ", "epsilon-greedy", "alpha."):
        assert spelled not in index, spelled
    for symbol in ("v_π", "π₄", "pₕ = 0.4", "ε-greedy"):
        assert symbol in index, symbol


def test_no_developer_notes_in_a_students_help():
    for path in ("/lab?env=car_rental&algorithm=policy_iteration",
                 "/lab?env=gridworld&preset=cliff&algorithm=q_learning",
                 "/lab?env=frozenlake&algorithm=value_iteration"):
        help_text = " ".join(re.findall(r'<small class="help">(.*?)</small>',
                                        client.get(path).text, re.S))
        assert help_text and "RLC_" not in help_text, path


def test_example_4_1s_corners_are_terminal_not_goals_and_its_states_numbered_as_the_book():
    env = client.get("/api/runs/result", params={"env": "gridworld", "preset": "sb-4x4",
                                                "algorithm": "value_iteration"}).json()["env"]
    kinds = env["cell_kinds"]
    assert kinds[0] == kinds[15] == "terminal" and "goal" not in kinds
    assert env["view_options"]["cell_numbers"] == [""] + [str(k) for k in range(1, 15)] + [""]
    legend = {k["name"]: k for k in env["kinds"]}
    assert "goal" not in legend["terminal"]["legend"]
    # a cliff's G is still its goal, and an edited map is numbered by nobody
    cliff = client.get("/api/runs/result", params={"env": "gridworld", "preset": "cliff",
                                                  "algorithm": "value_iteration"}).json()["env"]
    assert cliff["cell_kinds"][-1] == "goal" and "cell_numbers" not in cliff.get("view_options", {})


def test_notes_write_thousands_with_separators():
    import json
    lines = client.get("/api/runs/frames", params={
        "env": "blackjack", "algorithm": "mc_prediction",
                                                    "policy": "stick_20", "episodes": 2000,
                                                    "every": 1000}).text.splitlines()
    notes = [json.loads(line).get("note") for line in lines if line.startswith("{")]
    assert any(n and n.startswith("Episode 1,000:") for n in notes), notes[:3]
    assert not any(n and "Episode 1000" in n for n in notes)


def test_the_explain_panel_names_example_4_1s_state_as_the_book_does():
    html = client.get("/lab/explain", params={"env": "gridworld", "preset": "sb-4x4",
                                              "algorithm": "policy_evaluation", "gamma": 1,
                                              "frame": 2, "state": 5}).text
    assert "<h2>State 5 (1, 1)<small>" in html
    cliff = client.get("/lab/explain", params={"env": "gridworld", "preset": "cliff",
                                               "algorithm": "value_iteration", "frame": 2,
                                               "state": 13}).text
    assert "<h2>State (1, 1)<small>" in cliff


def test_the_explain_table_names_example_4_1s_next_states_as_the_book_does():
    """The table's s′ carries the book's number as the heading's s does (issue 20: the
    heading said "State 1" while the table wrote "(0, 1)"); a world the book does not number
    keeps its coordinates."""
    def next_states(params):
        html = client.get("/lab/explain", params=params).text
        rows = [[re.sub("<[^>]+>", "", c) for c in re.findall(r"<td>(.*?)</td>", tr)]
                for tr in re.findall(r"<tr[^>]*>(.*?)</tr>", html, re.S)]
        at = [re.sub("<[^>]+>", "", c) for c in re.findall(r"<th>(.*?)</th>", html)].index("s′")
        return {r[0]: r[at] for r in rows if r}

    assert next_states({"env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
                        "gamma": 1, "frame": 2, "state": 1}) == {
        "up": "1 (0, 1)", "right": "2 (0, 2)", "down": "5 (1, 1)", "left": "(0, 0) (end)"}
    assert next_states({"env": "gridworld", "preset": "cliff", "algorithm": "value_iteration",
                        "frame": 2, "state": 1})["right"] == "(0, 2)"
