"""Classes in Redis (RLC_CLASS_STORE=redis://host:port/db), for servers on several machines.

A class is a few keys under ``rlc:{code}:`` that expire together after the idle time; its
events are a list (the log a reconnecting client resumes from) and each one is also published
on one channel, which every worker subscribes to ONCE (not once per student): one reader per
worker, reading all the time in a thread of its own, keeps far below the pub/sub output-buffer
limit (client-output-buffer-limit pubsub, 32 MB hard / 8 MB for 60 s by default) that would
make Redis drop a slow subscriber. If it is dropped anyway, the watcher reconnects and tells
the worker to re-read the logs (``on_events(None)``). Whatever changes a class and its log
together runs as one Lua script, so it is atomic.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import redis

from app.classes.store import Closed, Event, Full, Store, Watcher

log = logging.getLogger("rl_classroom.classes")
CHANNEL = "rlc:events"
LIVE = "rlc:classes"  # sorted set: code -> last activity
PARTS = ("class", "students", "seen", "questions", "answers", "events")

# KEYS: the class's parts (PARTS order), LIVE. ARGV: kind, data template, cursor or "",
# now, idle seconds, channel. The data's "@ID@" is the new event's id.
APPEND = """
if redis.call('EXISTS', KEYS[1]) == 0 then return redis.error_reply('no class') end
local eid = redis.call('HINCRBY', KEYS[1], 'version', 1)
if ARGV[3] ~= '' then redis.call('HSET', KEYS[1], 'cursor', ARGV[3]) end
redis.call('HSET', KEYS[1], 'touched', ARGV[4])
local data = string.gsub(ARGV[2], '"@ID@"', tostring(eid))
local event = cjson.encode({code = redis.call('HGET', KEYS[1], 'code'), id = eid,
                            kind = ARGV[1], data = data})
redis.call('RPUSH', KEYS[6], event)
redis.call('ZADD', KEYS[7], ARGV[4], redis.call('HGET', KEYS[1], 'code'))
for i = 1, 6 do redis.call('EXPIRE', KEYS[i], ARGV[5]) end
redis.call('PUBLISH', ARGV[6], event)
return event
"""

# KEYS: questions, answers, class, LIVE. ARGV: question id, student, answer JSON, now, code.
ANSWER = """
local q = redis.call('HGET', KEYS[1], ARGV[1])
if not q or cjson.decode(q).status ~= 'open' then return 0 end
redis.call('HSET', KEYS[2], ARGV[1] .. ':' .. ARGV[2], ARGV[3])
redis.call('HSET', KEYS[3], 'touched', ARGV[4])
redis.call('ZADD', KEYS[4], ARGV[4], ARGV[5])
return 1
"""


class RedisStore(Store):
    def __init__(self, url: str):
        self.url = url
        self.r = redis.Redis.from_url(url, decode_responses=True, health_check_interval=30)
        self.r.ping()
        self._append = self.r.register_script(APPEND)
        self._answer = self.r.register_script(ANSWER)

    @staticmethod
    def _keys(code: str) -> list[str]:
        return [f"rlc:{code}:{part}" for part in PARTS]

    def _touch(self, pipe, code: str, at: float, idle: float) -> None:
        pipe.hset(f"rlc:{code}:class", "touched", at)
        pipe.zadd(LIVE, {code: at})
        for key in self._keys(code):
            pipe.expire(key, max(1, int(idle) + 1))

    def _idle(self, code: str) -> float:
        return float(self.r.hget(f"rlc:{code}:class", "idle") or 3600)

    def create(self, record: dict, max_classes: int, idle: float) -> bool:
        now = record["created"]
        self.r.zremrangebyscore(LIVE, "-inf", now - idle)
        if self.r.zcard(LIVE) >= max_classes:
            raise Full(f"{max_classes} classes are running (limit RLC_MAX_CLASSES)", 503)
        fields = {**record, "cursor": json.dumps(record["cursor"]), "version": 0,
                  "touched": now, "idle": idle}
        key = f"rlc:{record['code']}:class"
        if not self.r.hsetnx(key, "code", record["code"]):
            return False
        with self.r.pipeline() as pipe:
            pipe.hset(key, mapping=fields)
            self._touch(pipe, record["code"], now, idle)
            pipe.execute()
        return True

    def get(self, code: str, idle: float) -> dict | None:
        row = self.r.hgetall(f"rlc:{code}:class")
        if not row or "query" not in row or float(row["touched"]) < time.time() - idle:
            return None
        return {**row, "cursor": json.loads(row["cursor"]), "version": int(row["version"]),
                "touched": float(row["touched"]), "created": float(row["created"])}

    def count_classes(self, idle: float) -> int:
        return self.r.zcount(LIVE, time.time() - idle, "+inf")

    def _event(self, code: str, kind: str, data: dict, cursor: dict | None) -> Event:
        text = json.dumps(data, separators=(",", ":"))
        raw = self._append(keys=[*self._keys(code), LIVE],
                           args=[kind, text, "" if cursor is None else json.dumps(cursor),
                                 time.time(), max(1, int(self._idle(code)) + 1), CHANNEL])
        e = json.loads(raw)
        return Event(e["code"], e["id"], e["kind"], e["data"])

    def append(self, code: str, kind: str, data: Callable[[int], dict],
               cursor: dict | None = None) -> Event:
        return self._event(code, kind, data("@ID@"), cursor)

    def events_after(self, code: str, after: int) -> list[Event]:
        # Event i is at index i - 1 of the log.
        raw = self.r.lrange(f"rlc:{code}:events", max(after, 0), -1)
        return [Event(e["code"], e["id"], e["kind"], e["data"]) for e in map(json.loads, raw)]

    def add_student(self, code: str, token: str, name: str | None, at: float,
                    max_students: int) -> None:
        key = f"rlc:{code}:students"
        if self.r.hlen(key) >= max_students:
            raise Full(f"this class has {max_students} students (limit RLC_MAX_STUDENTS)", 429)
        with self.r.pipeline() as pipe:
            pipe.hset(key, token, json.dumps({"name": name, "joined": at, "following": True}))
            self._touch(pipe, code, at, self._idle(code))
            pipe.execute()

    def students(self, code: str) -> dict[str, dict]:
        with self.r.pipeline() as pipe:
            pipe.hgetall(f"rlc:{code}:students")
            pipe.hgetall(f"rlc:{code}:seen")
            students, seen = pipe.execute()
        return {t: {**json.loads(v), "seen": float(seen.get(t, 0))} for t, v in students.items()}

    def _update(self, code: str, token: str, **changes: Any) -> bool:
        key = f"rlc:{code}:students"
        raw = self.r.hget(key, token)
        if raw is None:
            return False
        self.r.hset(key, token, json.dumps({**json.loads(raw), **changes}))
        return True

    def set_following(self, code: str, token: str, following: bool) -> bool:
        return self._update(code, token, following=following)

    def rename(self, code: str, token: str, name: str | None) -> bool:
        return self._update(code, token, name=name)

    def seen(self, code: str, tokens: list[str], at: float) -> None:
        if tokens:
            with self.r.pipeline() as pipe:
                pipe.hset(f"rlc:{code}:seen", mapping=dict.fromkeys(tokens, at))
                if at:
                    self._touch(pipe, code, at, self._idle(code))
                pipe.execute()

    def add_question(self, code: str, question: dict, max_questions: int,
                     event: Callable[[int, int], dict]) -> tuple[int, Event]:
        key = f"rlc:{code}:questions"
        with self.r.pipeline() as pipe:  # one teacher asks: WATCH guards a second tab
            while True:
                try:
                    pipe.watch(key)
                    asked = pipe.hgetall(key)
                    if len(asked) >= max_questions:
                        raise Full(f"this class has asked {max_questions} questions (limit "
                                   "RLC_MAX_QUESTIONS)", 429)
                    qid = len(asked) + 1
                    pipe.multi()
                    for i, body in asked.items():
                        q = json.loads(body)
                        if q["status"] == "open":
                            pipe.hset(key, i, json.dumps({**q, "status": "closed"}))
                    pipe.hset(key, qid, json.dumps({**question, "status": "open"}))
                    pipe.execute()
                    break
                except redis.WatchError:
                    continue
        return qid, self._event(code, "question", event(qid, "@ID@"), None)

    def questions(self, code: str) -> list[dict]:
        rows = self.r.hgetall(f"rlc:{code}:questions")
        return [{**json.loads(rows[i]), "id": int(i)} for i in sorted(rows, key=int)]

    def set_status(self, code: str, qid: int, status: str,
                   event: Callable[[int], tuple[str, dict]]) -> Event:
        key = f"rlc:{code}:questions"
        q = json.loads(self.r.hget(key, qid))
        self.r.hset(key, qid, json.dumps({**q, "status": status}))
        kind, data = event("@ID@")
        return self._event(code, kind, data, None)

    def answer(self, code: str, qid: int, student: str, answer: Any, correct: bool | None,
               at: float) -> None:
        row = json.dumps({"answer": answer, "correct": correct, "at": at})
        done = self._answer(keys=[f"rlc:{code}:questions", f"rlc:{code}:answers",
                                  f"rlc:{code}:class", LIVE], args=[qid, student, row, at, code])
        if not done:
            raise Closed()

    def answers(self, code: str, qid: int | None = None) -> list[dict]:
        out = []
        for field, raw in self.r.hgetall(f"rlc:{code}:answers").items():
            q, student = field.split(":", 1)
            if qid is None or int(q) == qid:
                out.append({"question": int(q), "student": student, **json.loads(raw)})
        return sorted(out, key=lambda a: (a["question"], a["at"]))

    def watch(self, on_events: Watcher) -> Callable[[], None]:
        stop = threading.Event()

        def loop() -> None:
            first = True
            while not stop.is_set():
                try:
                    client = redis.Redis.from_url(self.url, decode_responses=True)
                    pubsub = client.pubsub(ignore_subscribe_messages=True)
                    pubsub.subscribe(CHANNEL)
                    if not first:
                        on_events(None)  # events published while away: re-read the logs
                    first = False
                    while not stop.is_set():
                        message = pubsub.get_message(timeout=0.5)
                        if message and message["type"] == "message":
                            e = json.loads(message["data"])
                            on_events([Event(e["code"], e["id"], e["kind"], e["data"])])
                    pubsub.close()
                except redis.RedisError as e:
                    log.warning("class store: the Redis subscription broke (%s); "
                                "reconnecting", e)
                    time.sleep(0.5)

        threading.Thread(target=loop, name="rlc-class-watch", daemon=True).start()
        return stop.set

    def close(self) -> None:
        self.r.close()
