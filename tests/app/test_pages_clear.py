"""The pages say what they show: short shareable URLs, tab titles per run, every scrollable
region reachable from the keyboard, the run before its form in the tab order."""

import re
from urllib.parse import parse_qsl, urlsplit

from fastapi.testclient import TestClient

from app.lessons import LESSONS
from app.main import app

client = TestClient(app)


def test_a_submitted_form_is_sent_to_the_short_url_of_its_run():
    # what pressing Run sends: every field, most of them empty or at their default
    form = ("/lab?env=gridworld&algorithm=sarsa&preset=cliff&map=&slip=0.0&step_reward="
            "&gamma=1.0&alpha=0.5&epsilon=0.1&episodes=500&seed=0&every=1&submitted=1")
    r = client.get(form, follow_redirects=False)
    assert r.status_code == 303
    target = urlsplit(r.headers["location"])
    assert target.path == "/lab"
    kept = dict(parse_qsl(target.query, keep_blank_values=True))
    assert kept["env"] == "gridworld" and kept["algorithm"] == "sarsa"
    assert kept["preset"] == "cliff" and kept["alpha"] == "0.5"
    for dropped in ("map", "slip", "step_reward", "submitted"):
        assert dropped not in kept
    assert "" not in kept.values()
    # the short URL is the same run and is served as it is (no loop)
    again = client.get(r.headers["location"], follow_redirects=False)
    assert again.status_code == 200


def test_lesson_links_and_a_bare_lab_are_served_without_a_redirect():
    for lesson in LESSONS:
        for link in lesson.links:
            if link.page == "lab":
                assert client.get(link.url, follow_redirects=False).status_code == 200, link.url
    assert client.get("/lab", follow_redirects=False).status_code == 200


def test_tab_titles_name_the_runs():
    lab = client.get("/lab?env=frozenlake&preset=8x8&algorithm=q_learning").text
    assert "<title>Q-learning on FrozenLake 8x8 · RL Classroom</title>" in lab
    cmp = client.get("/compare?env=gridworld&preset=cliff&algorithm=sarsa"
                     "&algorithm=q_learning").text
    title = re.search(r"<title>(.*?)</title>", cmp).group(1)
    assert "Sarsa" in title and "Q-learning" in title and "cliff" in title
    # a custom map replaces the preset: the title names no preset it does not use
    custom = client.get("/lab?env=gridworld&map=S..G&algorithm=value_iteration").text
    assert "<title>Value iteration on GridWorld · RL Classroom</title>" in custom


def test_reference_tables_scroll_in_regions_the_keyboard_reaches():
    html = client.get("/reference").text
    tables = html.count("<table")
    regions = re.findall(r'<div class="table-scroll" tabindex="0" role="region" '
                         r'aria-label="([^"]+)">\s*<table', html)
    assert tables > 7 and len(regions) == tables
    assert len(set(regions)) == len(regions)  # each named apart


def test_the_form_marks_its_submissions():
    html = client.get("/lab?env=gridworld&preset=sb-4x4&algorithm=value_iteration").text
    form = html[html.index('id="run-form"'):html.index("</form>")]
    assert '<input type="hidden" name="submitted" value="1">' in form
    # a marked query with a bad value shows the form and its error, not a redirect
    r = client.get("/lab?env=gridworld&algorithm=sarsa&alpha=7&submitted=1",
                   follow_redirects=False)
    assert r.status_code == 422 and "alpha" in r.text


def test_the_timeline_comes_before_the_form_and_a_skip_link_first():
    html = client.get("/lab?env=gridworld&preset=sb-4x4&algorithm=value_iteration").text
    assert html.index('id="timeline"') < html.index('id="run-form"')
    assert html.index('class="skip-link"') < html.index('<nav')
    assert '<h1' in html
