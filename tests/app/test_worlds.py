"""A world over HTTP: the editor's parameters round trip (page URL -> API -> the same MDP as
the environment built directly), and every problem of a world, all at once, from
/api/worlds/problems and in a run's 422."""

from __future__ import annotations

import html
import re
from urllib.parse import parse_qsl, urlencode, urlsplit

import numpy as np
import pytest
from fastapi.testclient import TestClient

import rl_core
from app.main import app
from app.runner import build_problem
from app.settings import settings
from app.spec import parse
from rl_core.envs.gridworld import GridWorldEnv

client = TestClient(app)

WORLD = dict(map="S...X/.#.../...C./....G", slip=0.2, wind="0,1,0,1,0", step_reward=-0.5,
             goal_reward=4.0, hole_reward=-3.0, cliff_reward=-20.0, penalty_reward=-2.0,
             bump_reward=-0.25, rewards="1,2:6;3,3:-1")


def problems(**query) -> list[dict]:
    r = client.get("/api/worlds/problems?" + urlencode(query))
    assert r.status_code == 200, r.text
    return r.json()["problems"]


def test_a_page_url_runs_the_world_built_directly():
    query = urlencode({"env": "gridworld", **WORLD, "algorithm": "value_iteration",
                       "gamma": 0.9})
    page = client.get("/lab?" + query)
    assert page.status_code == 200
    link = html.unescape(re.search(r'href="(/api/runs/result\?[^"]+)">JSON', page.text)[1])
    result = client.get(link)
    assert result.status_code == 200, result.text
    direct = GridWorldEnv(**WORLD).to_mdp()
    # the problem the API's query builds is the env built directly, array for array
    built = build_problem(parse(dict(parse_qsl(urlsplit(link).query)), settings), settings)
    for name in ("next_state", "prob", "reward", "terminated", "start"):
        assert np.array_equal(getattr(built, name), getattr(direct, name)), name
    expected = rl_core.run("value_iteration", rl_core.make("gridworld", **WORLD), gamma=0.9)
    assert np.allclose(result.json()["V"], expected.V, atol=0, rtol=0)
    assert result.json()["env"]["column_labels"] == ["0", "1", "0", "1", "0"]


def test_the_catalog_documents_the_new_parameters():
    env = next(e for e in client.get("/api/environments").json() if e["name"] == "gridworld")
    names = [p["name"] for p in env["params"]]
    assert {"wind", "goal_reward", "hole_reward", "cliff_reward", "penalty_reward",
            "bump_reward", "rewards"} <= set(names)
    page = client.get("/reference").text
    assert "row,col:value" in page and "upward push per column" in page


def test_a_world_that_can_run_has_no_problems():
    assert problems(env="gridworld", preset="cliff") == []
    assert problems(env="gridworld", **WORLD) == []
    assert problems(env="frozenlake", map="SF/HG", slippery="false") == []
    assert problems(env="frozenlake", random_size=5, seed=3) == []


@pytest.mark.parametrize("query, parameter, cell, words", [
    (dict(env="gridworld", map="..../...G"), "map", None, "no start cell 'S'"),
    (dict(env="gridworld", map="S.#G"), "map", [0, 0], "no episode can end from the start"),
    (dict(env="frozenlake", map="SFS/FFG"), "map", [0, 2], "a second start 'S'"),
    (dict(env="frozenlake", map="SFF/FFF"), "map", None, "no goal cell 'G'"),
    (dict(env="gridworld", map="S#G", rewards="0,1:3"), "rewards", [0, 1], "is a wall"),
    (dict(env="gridworld", preset="windy", wind="0,1"), "wind", None,
     "wind has 2 columns, the map has 10"),
    (dict(env="gridworld", map="/".join(["S" + "." * 100] * 101)), "map", None,
     "over the limit of 10000 (RLC_MAX_CELLS)"),
    (dict(env="gridworld", map="S.?G"), "map", [0, 2], "unknown letter '?'"),
    (dict(env="gridworld", map="SA.G"), "map", [0, 1], "needs exactly one destination 'a'"),
])
def test_each_problem_over_http_and_the_same_in_a_runs_422(query, parameter, cell, words):
    found = problems(**query)
    assert found[0]["parameter"] == parameter and found[0]["cell"] == cell
    assert words in found[0]["message"]
    run = client.get("/api/runs/result?" + urlencode(query))
    assert run.status_code == 422
    assert [(d["loc"][-1], d["cell"], d["msg"]) for d in run.json()["detail"]] == [
        (p["parameter"], p["cell"], p["message"]) for p in found]


def test_every_problem_at_once():
    found = problems(env="gridworld", map="S#../...G", wind="1", rewards="0,1:2;x")
    assert [(p["parameter"], p["cell"]) for p in found] == [
        ("wind", None), ("rewards", None), ("rewards", [0, 1])]


@pytest.mark.parametrize("query, name", [
    (dict(env="gridworld", gamma=0.9), "gamma"),  # not the world's
    (dict(env="nowhere"), "env"),
    (dict(env="gridworld", slip=2), "slip"),  # its declaration refuses it
    (dict(env="gridworld", goal_reward="lots"), "goal_reward"),
    (dict(env="frozenlake", wind="0,0"), "wind"),  # another world's parameter
])
def test_a_parameter_that_is_not_the_worlds_or_out_of_range_is_a_422(query, name):
    r = client.get("/api/worlds/problems?" + urlencode(query))
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", name]


def test_the_lab_form_shows_how_each_text_value_is_written():
    page = client.get("/lab?env=gridworld").text
    assert 'name="wind" type="text" value="" placeholder="0,0,1,1,0 (one a column)"' in page
    assert 'name="rewards" type="text" value="" placeholder="row,col:value; ..."' in page
    assert 'name="map" type="text" value="" placeholder="rows joined by /"' in page
