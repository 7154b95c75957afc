"""The lab's world editor and what-if over HTTP (no browser): what an environment declares for
the editor, that an edited world's parameters make the world the editor drew, and that the
lab page of an edited world renders with the editor's parts and runs its own parameters."""

from __future__ import annotations

import html
import json
import re
from urllib.parse import urlencode

import pytest
from fastapi.testclient import TestClient

from app.main import app
from app.settings import settings
from rl_core.envs.gridworld import PRESETS, GridWorldEnv

client = TestClient(app)


def result(query: str) -> dict:
    r = client.get("/api/runs/result?" + query)
    assert r.status_code == 200, r.text[:400]
    return r.json()


def editing(env: str) -> dict:
    return result(f"env={env}&algorithm=value_iteration")["env"]["view_options"]["editor"]


def declared(env: str) -> dict:
    return {p["name"]: p for e in client.get("/api/environments").json() if e["name"] == env
            for p in e["params"]}


@pytest.mark.parametrize("env", ["gridworld", "frozenlake"])
def test_an_editable_world_names_its_own_parameters_and_paints_its_own_letters(env):
    spec, params = editing(env), declared(env)
    assert spec["map"] in params and params[spec["map"]]["kind"] == "text"
    assert set(spec["replaces"]) <= set(params) and spec["replaces"]
    chars = [k["char"] for k in spec["paint"]]
    assert len(chars) == len(set(chars)) and all(len(c) == 1 for c in chars)
    for n in spec["numbers"]:  # a slider stays inside its parameter's range
        p = params[n["name"]]
        assert p["kind"] == "float" and n["min"] < n["max"] and n["step"] > 0
        assert p["min"] <= n["min"] and n["max"] <= p["max"]
        assert n["min"] <= n["value"] <= n["max"]  # where the slider starts: the world's own
    # every map character of the default world is one the palette (or a pair) paints
    letters = set("".join(spec["rows"]))
    pairs = "".join(p["chars"] + p["chars"].lower() for p in spec["pairs"])
    assert letters <= set(chars) | set(pairs)


def test_the_grid_declares_its_pairs_its_columns_and_its_cells():
    spec = editing("gridworld")
    names = {k["name"] for k in spec["paint"]}
    assert spec["pairs"] and all({p["source"], p["target"]} <= names for p in spec["pairs"])
    assert spec["columns"] and spec["cells"] and spec["column_title"]


def world_of(preset: str) -> tuple[str, dict]:
    """What the editor writes for a preset's world: its map and the declared world values."""
    body = result(urlencode({"env": "gridworld", "preset": preset,
                             "algorithm": "value_iteration"}))
    spec = body["env"]["view_options"]["editor"]
    assert len(spec["rows"]) * len(spec["rows"][0]) == body["env"]["n_states"]
    return "/".join(spec["rows"]), spec["world"]


UNSAID = {"uniform_start", "teleport_rewards"}  # preset options no API parameter carries


@pytest.mark.parametrize("preset", [p for p, v in PRESETS.items() if not UNSAID & set(v.options)])
def test_a_presets_map_and_world_values_make_the_same_world(preset):
    rows, world = world_of(preset)
    wind = world.pop("wind")
    edited = GridWorldEnv(map=rows, wind=[int(w) for w in wind.split(",")], **world)
    original = GridWorldEnv(preset=preset)
    assert edited.P == original.P
    assert (edited.initial_state_distrib == original.initial_state_distrib).all()


@pytest.mark.parametrize("preset", [p for p, v in PRESETS.items() if not UNSAID & set(v.options)])
def test_an_edited_world_through_the_api_is_the_world_drawn(preset):
    # what the editor writes when a preset becomes a map: the map, the world values the env
    # declares as parameters, the wind only where some column has one
    rows, world = world_of(preset)
    params = declared("gridworld")
    wind = world.pop("wind")
    query = {"env": "gridworld", "map": rows, "algorithm": "value_iteration", "gamma": 0.9,
             **{k: v for k, v in world.items() if k in params}}
    if any(int(w) for w in wind.split(",")):
        query["wind"] = wind
    edited, original = result(urlencode(query)), result(
        f"env=gridworld&preset={preset}&algorithm=value_iteration&gamma=0.9")
    assert edited["V"] == original["V"] and edited["policy"] == original["policy"]


def test_the_lab_of_an_edited_world_renders_the_editor_and_runs_its_own_parameters():
    rows = "S..#/.#.G/...."
    query = urlencode({"env": "gridworld", "map": rows, "algorithm": "value_iteration",
                       "gamma": 0.8, "wind": "0,1,0,0", "rewards": "2,1:5"})
    page = client.get("/lab?" + query)
    assert page.status_code == 200
    text = page.text
    for needle in ('id="world-editor"', 'data-action="edit"', 'data-overlay="vdiff"',
                   'id="what-if"', 'id="run-blocked"', 'id="run-button"'):
        assert needle in text, needle
    assert f'data-max-cells="{settings.max_cells}"' in text
    shown = html.unescape(re.search(r'data-query="([^"]*)"', text).group(1))
    body = result(shown)
    assert "/".join(body["env"]["view_options"]["editor"]["rows"]) == rows
    assert (body["spec"]["gamma"], body["spec"]["wind"], body["spec"]["rewards"]) == (
        0.8, "0,1,0,0", "2,1:5")
    # the cell's own reward is in the world solved: entering (2, 1) pays 5, not the step's -1
    plain = result(shown.replace("rewards=2%2C1%3A5", ""))
    assert body["V"] != plain["V"] and body["V"][2 * 4 + 1] > plain["V"][2 * 4 + 1]
    # the run's stream says it plans (a what-if re-solves it); a learning run does not
    for algorithm, extra, plans in (("value_iteration", "", True),
                                    ("q_learning", "&episodes=2", False)):
        with client.stream("GET", "/api/runs/stream?" + query.replace(
                "value_iteration", algorithm) + extra) as r:
            assert r.status_code == 200
            first = next(line for line in r.iter_lines() if line.startswith("data:"))
        assert json.loads(first[5:])["algorithm"]["plans"] is plans
