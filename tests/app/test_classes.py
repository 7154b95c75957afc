"""Classroom mode over HTTP: a class made, followed, asked, answered, revealed, exported,
expired, on both stores (SQLite in a temporary data directory; a real redis-server on a free
port). Each computed answer is recomputed here from the run's own frames (/api/runs/frames)
and the model (rl_core.make), not through app.classes."""

from __future__ import annotations

import contextlib
import json
import shutil
import subprocess
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np
import pytest

import rl_core
from app.classes.model import ALPHABET
from app.deps import get_settings
from app.main import app
from app.settings import Settings
from tests.app.live import free_port, serving

VALUE_RUN = "env=gridworld&preset=sb-4x4&algorithm=policy_evaluation&granularity=sweep&gamma=0.9"
TD_RUN = "env=frozenlake&preset=4x4&algorithm=q_learning&episodes=30&granularity=episode"


@contextlib.contextmanager
def redis_server(tmp_path):
    """A real redis-server on a free port in a temporary directory (Debian's package
    redis-server: .ci/run installs it), stopped at the end."""
    binary = shutil.which("redis-server")
    assert binary, "redis-server is not installed (apt-get install -y redis-server)"
    port = free_port()
    proc = subprocess.Popen([binary, "--port", str(port), "--bind", "127.0.0.1", "--dir",
                             str(tmp_path), "--save", "", "--appendonly", "no"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        import redis

        client = redis.Redis(port=port)
        for _ in range(200):
            try:
                client.ping()
                break
            except redis.ConnectionError:
                time.sleep(0.02)
        yield f"redis://127.0.0.1:{port}/0"
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.fixture(scope="module")
def redis_url(tmp_path_factory):
    with redis_server(tmp_path_factory.mktemp("redis")) as url:
        yield url


@pytest.fixture(params=["sqlite", "redis"])
def settings(request, tmp_path):
    if request.param == "sqlite":
        return Settings(data_dir=str(tmp_path / "data"))
    return Settings(class_store=request.getfixturevalue("redis_url"))


@pytest.fixture
def base(settings):
    """A real server (uvicorn on loopback) of the app with these settings."""
    app.dependency_overrides[get_settings] = lambda: settings
    try:
        with serving(app) as port:
            yield f"http://127.0.0.1:{port}"
    finally:
        app.dependency_overrides.clear()


def make(base: str, query: str = VALUE_RUN, page: str = "lab") -> dict:
    r = httpx.post(base + "/api/classes", json={"page": page, "query": query})
    assert r.status_code == 201, r.text
    return r.json()


def teacher(made: dict) -> dict:
    return {"X-Teacher-Key": made["teacher_key"]}


def post(base: str, made: dict, path: str, body=None, key: bool = True) -> httpx.Response:
    return httpx.post(f"{base}/api/classes/{made['code']}{path}", json=body,
                      headers=teacher(made) if key else {}, timeout=60)


def join(base: str, made: dict, name: str | None = None) -> str:
    r = post(base, made, "/students", {"name": name} if name else {}, key=False)
    assert r.status_code == 200, r.text
    return r.json()["student"]


class Events:
    """A class's event stream read event by event (a strict reading of the wire format)."""

    def __init__(self, base: str, code: str, headers: dict | None = None, **params):
        self.client = httpx.Client(timeout=httpx.Timeout(10, read=20))
        self.cm = self.client.stream("GET", f"{base}/api/classes/{code}/events",
                                     headers=headers or {}, params=params)
        self.response = self.cm.__enter__()
        self.lines = self.response.iter_lines()

    def next(self) -> dict:
        event: dict = {}
        for line in self.lines:
            if not line:
                if "data" in event:
                    return event
                event = {}
                continue
            if line.startswith(":"):
                continue
            name, _, value = line.partition(": ")
            assert name in ("event", "data", "id", "retry"), line
            event[name] = json.loads(value) if name == "data" else value
        raise AssertionError("the stream ended")

    def close(self) -> None:
        self.cm.__exit__(None, None, None)
        self.client.close()


# -- frames, recomputed independently -------------------------------------------------------

def frames(base: str, query: str) -> list[dict]:
    lines = httpx.get(f"{base}/api/runs/frames?{query}", timeout=60).text.splitlines()
    return [f for f in map(json.loads, lines) if f.get("event") not in ("meta", "done")]


def tables_at(frame_list: list[dict], upto: int) -> dict:
    tables: dict = {}
    for f in frame_list[:upto]:
        for name in ("V", "pi", "Q"):
            if name in f:
                tables[name] = list(f[name])
            elif "d" + name in f:
                for s, value in f["d" + name]:
                    tables[name][s] = value
    return tables


def advance(base: str, made: dict, frame: int) -> dict:
    r = post(base, made, "/cursor", {"frame": frame})
    assert r.status_code == 200, r.text
    return r.json()


# -- the tests -------------------------------------------------------------------------------

def test_a_class_has_a_short_code_a_secret_key_and_three_urls(base):
    made = make(base)
    code = made["code"]
    assert 4 <= len(code) <= 6 and set(code) <= set(ALPHABET)
    assert not set(ALPHABET) & set("0O1IL")  # no look-alikes
    assert len(made["teacher_key"]) * 6 >= 128  # url-safe base64: 6 bits a character
    assert made["student_url"] == f"/class/{code}"
    assert made["teacher_url"] != made["student_url"] != made["projector_url"]
    state = httpx.get(f"{base}/api/classes/{code}").json()
    assert set(state) >= {"code", "page", "query", "cursor", "version", "students",
                          "following", "question"}
    assert set(state["cursor"]) >= {"frame", "playing", "speed", "overlays"}
    assert made["teacher_key"] not in json.dumps(state)
    assert httpx.get(f"{base}/api/classes/{code.lower()}").status_code == 200  # as typed


def test_an_unknown_code_is_404(base):
    assert httpx.get(f"{base}/api/classes/QQQQQ").status_code == 404
    assert httpx.post(f"{base}/api/classes/QQQQQ/students", json={}).status_code == 404
    assert httpx.get(f"{base}/api/classes/QQQQQ/events").status_code == 404


def test_teacher_actions_need_the_key(base):
    made = make(base)
    student = join(base, made)
    for path, body in [("/cursor", {"frame": 1}), ("/questions", {"kind": "value",
                                                                  "state": 5})]:
        assert post(base, made, path, body, key=False).status_code == 403
        key = made["teacher_key"]
        wrong = key[:-1] + ("x" if key[-1] != "x" else "y")  # one character off
        r = httpx.post(f"{base}/api/classes/{made['code']}{path}", json=body,
                       headers={"X-Teacher-Key": wrong})
        assert r.status_code == 403
    qid = post(base, made, "/questions", {"kind": "value", "state": 5}).json()["id"]
    for action in ("close", "reveal"):
        assert post(base, made, f"/questions/{qid}/{action}", key=False).status_code == 403
    url = f"{base}/api/classes/{made['code']}/export"
    assert httpx.get(url).status_code == 403
    assert httpx.get(url, headers={"X-Teacher-Key": student}).status_code == 403
    assert httpx.get(url, headers=teacher(made)).status_code == 200


def test_students_follow_the_teacher_and_a_late_joiner_lands_on_the_current_frame(base):
    made = make(base)
    early = Events(base, made["code"])
    try:
        first = early.next()
        assert first["event"] == "state" and first["data"]["cursor"]["frame"] == 1
        advance(base, made, 3)
        moved = early.next()
        assert moved["event"] == "state" and moved["data"]["cursor"]["frame"] == 3
        assert int(moved["id"]) > int(first["id"])
        post(base, made, "/cursor", {"playing": True, "speed": 2, "overlays": ["values"]})
        playing = early.next()["data"]["cursor"]
        assert playing == {**playing, "frame": 3, "playing": True, "speed": 2.0,
                           "overlays": ["values"]}
    finally:
        early.close()
    late = Events(base, made["code"])
    try:
        state = late.next()
        assert state["event"] == "state" and state["data"]["cursor"]["frame"] == 3
        assert state["data"]["cursor"]["playing"] is True
        last = int(state["id"])
    finally:
        late.close()
    # A reconnect with Last-Event-ID gets what it missed, in order.
    advance(base, made, 4)
    qid = post(base, made, "/questions", {"kind": "value", "state": 6}).json()["id"]
    resumed = Events(base, made["code"], headers={"Last-Event-ID": str(last)})
    try:
        a, b = resumed.next(), resumed.next()
        assert (a["event"], b["event"]) == ("state", "question")
        assert int(a["id"]) == last + 1 and int(b["id"]) == last + 2
        assert a["data"]["cursor"]["frame"] == 4 and b["data"]["id"] == qid
        post(base, made, f"/questions/{qid}/reveal")
        c = resumed.next()
        assert c["event"] == "reveal" and int(c["id"]) == last + 3
    finally:
        resumed.close()


def test_connected_and_following_counts(base):
    made = make(base)
    a, b = join(base, made, "Ann"), join(base, made)
    streams = [Events(base, made["code"], student=a), Events(base, made["code"], student=b)]
    try:
        for s in streams:
            s.next()
        state = httpx.get(f"{base}/api/classes/{made['code']}").json()
        assert (state["students"], state["following"]) == (2, 2)
        r = post(base, made, "/presence", {"student": b, "following": False}, key=False)
        assert r.status_code == 200
        state = httpx.get(f"{base}/api/classes/{made['code']}").json()
        assert (state["students"], state["following"]) == (2, 1)
    finally:
        streams[0].close()
    for _ in range(50):  # the closed stream stops counting
        state = httpx.get(f"{base}/api/classes/{made['code']}").json()
        if state["students"] == 1:
            break
        time.sleep(0.1)
    streams[1].close()
    assert (state["students"], state["following"]) == (1, 0)


def test_answers_change_until_close_and_counts_hide_until_the_reveal(base):
    made = make(base)
    advance(base, made, 2)
    ann, bob = join(base, made, "Ann"), join(base, made, "Bob")
    qid = post(base, made, "/questions", {"kind": "value", "state": 5}).json()["id"]
    url = f"{base}/api/classes/{made['code']}/questions/{qid}"
    old = tables_at(frames(base, VALUE_RUN), 2)["V"][5]
    assert post(base, made, f"/questions/{qid}/answers", {"student": ann, "answer": -9.0},
                key=False).status_code == 200
    assert post(base, made, f"/questions/{qid}/answers", {"student": ann, "answer": old},
                key=False).status_code == 200  # changed
    assert post(base, made, f"/questions/{qid}/answers", {"student": bob, "answer": old},
                key=False).status_code == 200
    public = httpx.get(url, params={"student": ann}).json()
    assert "counts" not in public and "answer" not in public and public["answered"] == 2
    assert public["mine"] == {"answer": old}  # not yet whether it is right
    seen = httpx.get(url, headers=teacher(made)).json()
    assert seen["counts"] == [{"answer": f"{old:.2f}", "count": 2, "correct": False,
                               "mistake": "used the old value"}]
    assert post(base, made, f"/questions/{qid}/close").status_code == 200
    late = post(base, made, f"/questions/{qid}/answers", {"student": bob, "answer": 1.0},
                key=False)
    assert late.status_code == 422 and late.json()["detail"][0]["loc"][-1] == "answer"
    assert "counts" not in httpx.get(url).json()  # closed is not revealed
    revealed = post(base, made, f"/questions/{qid}/reveal").json()
    after = httpx.get(url, params={"student": ann}).json()
    assert after["counts"] == revealed["counts"] and after["mine"]["correct"] is False
    assert after["answer"]["value"] == revealed["answer"]["value"]
    assert made["teacher_key"] not in json.dumps(after)


def test_bad_input_is_422_naming_the_field(base):
    made = make(base)
    student = join(base, made)

    def field(r: httpx.Response) -> str:
        assert r.status_code == 422, r.text
        return r.json()["detail"][0]["loc"][-1]

    assert field(httpx.post(base + "/api/classes", json={"page": "lab",
                                                          "query": "env=nowhere"})) == "query"
    assert field(httpx.post(base + "/api/classes", json={"page": "x", "query": ""})) == "page"
    assert field(post(base, made, "/students", {"name": "x" * 41}, key=False)) == "name"
    assert field(post(base, made, "/cursor", {"frame": -1})) == "frame"
    assert field(post(base, made, "/cursor", {"speed": "fast"})) == "speed"
    assert field(post(base, made, "/questions", {"kind": "guess"})) == "kind"
    assert field(post(base, made, "/questions", {"kind": "value", "state": 99})) == "state"
    assert field(post(base, made, "/questions", {"kind": "yes_no"})) == "kind"  # DP: no episodes
    assert field(post(base, made, "/questions", {"kind": "choice", "choices": ["a"]})) == \
        "choices"
    qid = post(base, made, "/questions", {"kind": "value", "state": 5}).json()["id"]
    assert field(post(base, made, f"/questions/{qid}/answers",
                      {"student": student, "answer": "minus one"}, key=False)) == "answer"
    assert field(post(base, made, f"/questions/{qid}/answers",
                      {"student": "nobody", "answer": 1}, key=False)) == "student"
    aid = post(base, made, "/questions", {"kind": "action", "state": 5}).json()["id"]
    assert field(post(base, made, f"/questions/{aid}/answers",
                      {"student": student, "answer": "jump"}, key=False)) == "answer"
    assert httpx.get(f"{base}/api/classes/{made['code']}/questions/99").status_code == 404


def test_a_name_is_kept_as_given_and_escaped_only_where_shown(base):
    made = make(base)
    student = join(base, made, "<b>Ann</b> & =1+1")
    qid = post(base, made, "/questions", {"kind": "choice", "choices": ["a", "b"]}).json()["id"]
    post(base, made, f"/questions/{qid}/answers", {"student": student, "answer": "a"}, key=False)
    data = httpx.get(f"{base}/api/classes/{made['code']}/export", headers=teacher(made)).json()
    assert data["questions"][0]["answers"][0]["name"] == "<b>Ann</b> & =1+1"
    # a name given later (a student joins anonymously, then names themself)
    r = post(base, made, "/presence", {"student": student, "name": "  Ann\tB  "}, key=False)
    assert r.json() == {"name": "Ann B"}
    r = post(base, made, "/presence", {"student": student, "name": "y" * 41}, key=False)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "name"
    data = httpx.get(f"{base}/api/classes/{made['code']}/export", headers=teacher(made)).json()
    assert data["questions"][0]["answers"][0]["name"] == "Ann B"


def test_the_value_answer_is_the_next_frames_v_and_the_mistakes_are_named(base):
    made = make(base)
    advance(base, made, 3)  # frame 1 is V_0 before any sweep, frame 4 sweep 3
    qid = post(base, made, "/questions", {"kind": "value", "state": 5}).json()["id"]
    q = httpx.get(f"{base}/api/classes/{made['code']}/questions/{qid}",
                  headers=teacher(made)).json()
    run_frames = frames(base, VALUE_RUN)
    old, new = tables_at(run_frames, 3)["V"], tables_at(run_frames, 4)["V"]
    assert q["answer"]["value"] == new[5] and q["answer"]["frame"] == 4
    # The backup of sweep 3 from the model: the random policy, two arrays, gamma 0.9.
    mdp = rl_core.make_gridworld(preset="sb-4x4")
    succ, prob, rew, term = (np.asarray(x)[5] for x in (mdp.next_state, mdp.prob,
                                                         mdp.reward, mdp.terminated))
    v_next = np.where(term, 0.0, np.asarray(old)[succ])
    q_gamma = (prob * (rew + 0.9 * v_next)).sum(axis=1)
    q_one = (prob * (rew + v_next)).sum(axis=1)
    assert q_gamma.mean() == pytest.approx(new[5], abs=1e-4)
    wrong = {w["name"]: w["value"] for w in q["answer"]["wrong"]}
    assert wrong["forgot gamma"] == pytest.approx(q_one.mean(), abs=1e-4)
    assert wrong["took the max instead of the expectation"] == pytest.approx(q_gamma.max(),
                                                                             abs=1e-4)
    assert wrong["used the old value"] == old[5]
    # Graded within the tolerance the grid's two decimals justify, and the mistake named.
    student = join(base, made)
    answer = post(base, made, f"/questions/{qid}/answers",
                  {"student": student, "answer": round(q_one.mean(), 2)}, key=False)
    assert answer.status_code == 200
    right = join(base, made)
    post(base, made, f"/questions/{qid}/answers",
         {"student": right, "answer": round(new[5], 2)}, key=False)
    counts = post(base, made, f"/questions/{qid}/reveal").json()["counts"]
    assert {(c["correct"], c["mistake"]) for c in counts} == {(True, None),
                                                             (False, "forgot gamma")}


def test_the_action_answer_is_the_greedy_action_of_the_next_frame(base):
    made = make(base, TD_RUN)
    run_frames = frames(base, TD_RUN)
    for frame, state in ((10, 0), (20, 14)):
        advance(base, made, frame)
        qid = post(base, made, "/questions", {"kind": "action", "state": state}).json()["id"]
        q = httpx.get(f"{base}/api/classes/{made['code']}/questions/{qid}",
                      headers=teacher(made)).json()
        row = tables_at(run_frames, frame + 1)["Q"][state]
        labels = ["left", "down", "right", "up"]  # FrozenLake's own order
        assert q["choices"] == labels
        assert q["answer"]["accepted"] == [labels[a] for a in range(4) if row[a] == max(row)]


def test_the_yes_no_answer_follows_the_episode_to_its_end(base):
    made = make(base, TD_RUN)
    steps = frames(base, TD_RUN.replace("granularity=episode", "granularity=step"))
    kinds = httpx.get(f"{base}/api/runs/frames?{TD_RUN}").text.splitlines()
    cells = json.loads(kinds[0])["env"]["cell_kinds"]
    answers = set()
    for frame in (3, 8, 15, 29):  # after episode `frame`: the question is about the next
        advance(base, made, frame)
        qid = post(base, made, "/questions", {"kind": "yes_no"}).json()["id"]
        q = httpx.get(f"{base}/api/classes/{made['code']}/questions/{qid}",
                      headers=teacher(made)).json()
        end = next(f["tr"] for f in steps if f["iteration"] == frame + 1
                   and f["kind"] == "step" and f["tr"]["terminated"])
        expected = "yes" if cells[end["s_next"]] == "goal" else "no"
        assert q["answer"]["value"] == expected and q["answer"]["episode"] == frame + 1
        answers.add(expected)
    student = join(base, made)
    assert post(base, made, f"/questions/{qid}/answers", {"student": student, "answer": True},
                key=False).json()["answer"] == "yes"


def test_a_choice_question_has_the_teachers_mark_or_none(base):
    made = make(base, "env=gridworld&algorithm=sarsa&algorithm=q_learning&preset=cliff",
                 page="compare")
    student = join(base, made)
    assert post(base, made, "/questions", {"kind": "value", "state": 1}).status_code == 422
    qid = post(base, made, "/questions", {"kind": "choice", "choices": ["Sarsa", "Q-learning"],
                                          "correct": 0}).json()["id"]
    post(base, made, f"/questions/{qid}/answers", {"student": student, "answer": 1}, key=False)
    revealed = post(base, made, f"/questions/{qid}/reveal").json()
    assert revealed["answer"]["value"] == "Sarsa"
    assert revealed["counts"] == [{"answer": "Q-learning", "count": 1, "correct": False,
                                   "mistake": None}]
    open_ended = post(base, made, "/questions", {"kind": "choice",
                                                 "choices": ["yes", "no", "maybe"]}).json()
    post(base, made, f"/questions/{open_ended['id']}/answers", {"student": student,
                                                                "answer": "maybe"}, key=False)
    q = post(base, made, f"/questions/{open_ended['id']}/reveal").json()
    assert q["answer"]["value"] is None and q["counts"][0]["correct"] is None


def test_export_as_json_and_csv(base):
    made = make(base)
    advance(base, made, 1)
    ann = join(base, made, "=Ann")
    qid = post(base, made, "/questions", {"kind": "value", "state": 5}).json()["id"]
    post(base, made, f"/questions/{qid}/answers", {"student": ann, "answer": -1.0}, key=False)
    url = f"{base}/api/classes/{made['code']}/export"
    data = httpx.get(url, headers=teacher(made)).json()
    q = data["questions"][0]
    assert q["kind"] == "value" and q["answers"][0]["name"] == "=Ann"
    assert q["answers"][0]["correct"] == (abs(-1.0 - q["true_answer"]["value"]) <=
                                          q["true_answer"]["tolerance"])
    text = httpx.get(url, params={"format": "csv"}, headers=teacher(made)).text
    header, row = text.splitlines()[:2]
    assert header.split(",")[:6] == ["question", "kind", "prompt", "state", "frame",
                                     "true_answer"]
    assert "'=Ann" in row  # a name a spreadsheet would read as a formula, quoted
    assert made["teacher_key"] not in text


def test_limits_answer_429_or_503_with_retry_after(tmp_path):
    s = Settings(data_dir=str(tmp_path), max_students=2, max_questions=1, max_classes=2)
    app.dependency_overrides[get_settings] = lambda: s
    try:
        with serving(app) as port:
            base = f"http://127.0.0.1:{port}"
            made = make(base)
            join(base, made), join(base, made)
            r = post(base, made, "/students", {}, key=False)
            assert r.status_code == 429 and r.headers["Retry-After"]
            assert post(base, made, "/questions", {"kind": "choice",
                                                   "choices": ["a", "b"]}).status_code == 201
            r = post(base, made, "/questions", {"kind": "choice", "choices": ["a", "b"]})
            assert r.status_code == 429 and r.headers["Retry-After"]
            make(base)
            r = httpx.post(base + "/api/classes", json={"page": "lab", "query": VALUE_RUN})
            assert r.status_code == 503 and r.headers["Retry-After"]
    finally:
        app.dependency_overrides.clear()


@pytest.mark.parametrize("store", ["sqlite", "redis"])
def test_an_idle_class_expires(tmp_path, store, request):
    s = Settings(data_dir=str(tmp_path), class_idle_seconds=1.0) if store == "sqlite" else \
        Settings(class_store=request.getfixturevalue("redis_url"), class_idle_seconds=1.0)
    app.dependency_overrides[get_settings] = lambda: s
    try:
        with serving(app) as port:
            base = f"http://127.0.0.1:{port}"
            made = make(base)
            assert httpx.get(f"{base}/api/classes/{made['code']}").status_code == 200
            time.sleep(1.5)
            assert httpx.get(f"{base}/api/classes/{made['code']}").status_code == 404
            assert post(base, made, "/cursor", {"frame": 1}).status_code == 404
    finally:
        app.dependency_overrides.clear()


def test_a_burst_of_300_answers_is_all_recorded(base):
    made = make(base, "env=gridworld&preset=sb-4x4&algorithm=policy_evaluation")
    qid = post(base, made, "/questions", {"kind": "choice", "choices": ["a", "b"]}).json()["id"]
    with httpx.Client(limits=httpx.Limits(max_connections=64)) as client:
        def student(i: int) -> int:
            token = client.post(f"{base}/api/classes/{made['code']}/students", json={}).json()
            r = client.post(f"{base}/api/classes/{made['code']}/questions/{qid}/answers",
                            json={"student": token["student"], "answer": i % 2}, timeout=30)
            return r.status_code
        with ThreadPoolExecutor(32) as pool:
            codes = list(pool.map(student, range(300)))
    assert codes == [200] * 300
    q = httpx.get(f"{base}/api/classes/{made['code']}/questions/{qid}",
                  headers=teacher(made)).json()
    assert q["answered"] == 300
    assert sorted(c["count"] for c in q["counts"]) == [150, 150]


def test_the_teacher_key_is_in_no_public_answer(base):
    made = make(base)
    key = made["teacher_key"]
    advance(base, made, 2)
    student = join(base, made)
    qid = post(base, made, "/questions", {"kind": "value", "state": 5}).json()["id"]
    post(base, made, f"/questions/{qid}/reveal")
    events = Events(base, made["code"], headers={"Last-Event-ID": "0"})
    seen = []
    done = threading.Event()
    try:
        for _ in range(3):
            seen.append(json.dumps(events.next()))
    finally:
        done.set()
        events.close()
    public = [httpx.get(f"{base}/api/classes/{made['code']}").text,
              httpx.get(f"{base}/api/classes/{made['code']}/questions/{qid}",
                        params={"student": student}).text, *seen]
    for page in ("", "/projector"):
        r = httpx.get(f"{base}/class/{made['code']}{page}")
        public.append(r.text)
    assert all(key not in text for text in public)


def test_a_dropped_redis_subscription_loses_no_event(redis_url):
    """Redis drops a subscriber past its output-buffer limit (here: killed outright); the
    worker's watch reconnects and re-reads the class's log, so its students miss nothing."""
    import redis

    s = Settings(class_store=redis_url)
    app.dependency_overrides[get_settings] = lambda: s
    try:
        with serving(app) as port:
            base = f"http://127.0.0.1:{port}"
            made = make(base)
            events = Events(base, made["code"])
            try:
                events.next()
                redis.Redis.from_url(redis_url).client_kill_filter(_type="pubsub")
                advance(base, made, 5)  # published while nobody of this worker listens
                e = events.next()
                assert e["event"] == "state" and e["data"]["cursor"]["frame"] == 5
            finally:
                events.close()
    finally:
        app.dependency_overrides.clear()


def test_the_class_pages(base):
    made = make(base)
    code = made["code"]
    student = httpx.get(f"{base}/class/{code}")
    assert student.status_code == 200 and student.headers["cache-control"] == "no-store"
    assert f'data-class-code="{code}"' in student.text
    assert 'data-class-role="student"' in student.text
    assert 'data-run-view' in student.text and "class-qr" not in student.text
    teach = httpx.get(f"{base}/class/{code}/teach").text
    assert 'data-class-role="teacher"' in teach and "data-ask=" in teach
    projector = httpx.get(f"{base}/class/{code}/projector").text
    assert 'class="classroom projector"' in projector and "class-qr" in projector
    assert f"/class/{code}</a>" in projector  # the address students open, beside its QR code
    for page in (student.text, teach, projector):
        assert made["teacher_key"] not in page
    assert httpx.get(f"{base}/class/{code.lower()}", follow_redirects=True).url.path == \
        f"/class/{code}"
    missing = httpx.get(f"{base}/class/QQQQQ/teach")
    assert missing.status_code == 404 and "There is no class QQQQQ" in missing.text
    found = httpx.get(f"{base}/class", params={"code": code.lower()}, follow_redirects=True)
    assert found.url.path == f"/class/{code}"
    bad = httpx.get(f"{base}/class/%3Cscript%3E")
    assert bad.status_code == 404 and "<script>" not in bad.text  # escaped


def test_teach_this_is_on_the_lab_compare_and_study_pages(base):
    pages = {"lab": "/lab?env=gridworld&preset=sb-4x4",
             "compare": "/compare?env=gridworld&preset=cliff&algorithm=sarsa&algorithm=q_learning",
             "study": "/study?env=bandit&algorithm=epsilon_greedy&sweep=epsilon"
                      "&values=2^-7..2^-2&metric=average_reward"}
    for page, url in pages.items():
        html = httpx.get(base + url).text
        assert f'data-teach="{page}"' in html, page
        assert "js/class" in html  # its module
