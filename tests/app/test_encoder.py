"""The frame encoder writes its JSON itself (app.encoder): the bytes must be what
``json.dumps`` makes of the same frame built as a dict, the straightforward way below."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from app.catalog import ALGORITHMS, ENVIRONMENTS, fits
from app.encoder import FULL, SIGNIFICANT, FrameEncoder, _tables_bytes, rows_json
from app.runner import Run
from app.settings import Settings
from app.spec import parse

from .test_api import ENV, small


class Reference:
    """Frames as dicts, each table rounded with numpy and written by ``json``."""

    def __init__(self, precision: int):
        self.precision = precision
        self.tables: dict[str, np.ndarray | None] = {"V": None, "pi": None, "Q": None,
                                                     "visits": None, "td_error": None,
                                                     "greedy": None}

    def num(self, x: Any) -> Any:
        if x is None or isinstance(x, bool | int | str):
            return x
        x = float(x)
        if not np.isfinite(x):
            return None
        return x if self.precision >= FULL else round(x, self.precision)

    def arr(self, a: Any) -> Any:
        a = np.asarray(a, dtype=np.float64)
        if self.precision < FULL:
            a = np.round(a, self.precision)
        return np.where(np.isfinite(a), a, None).tolist()

    def row(self, x: Any) -> Any:
        return self.arr(x) if np.ndim(x) else self.num(x)

    def obj(self, d: Any) -> Any:
        if isinstance(d, dict):
            return {k: self.obj(v) for k, v in d.items()}
        if isinstance(d, list | tuple):
            return [self.obj(v) for v in d]
        return self.num(d)

    def table(self, out: dict, name: str, whole: Any, rows: dict) -> None:
        old = self.tables[name]
        if whole is None:
            if rows and old is not None:
                for s, row in rows.items():
                    old[s] = row
                out["d" + name] = [[int(s), self.row(row)] for s, row in rows.items()]
            return
        a = np.array(whole, dtype=np.float64)
        if old is not None and old.shape == a.shape:
            changed = [s for s in range(a.shape[0]) if not np.array_equal(old[s], a[s])]
            if not changed:
                return
            if len(changed) <= max(8, a.shape[0] // 4):
                out["d" + name] = [[s, self.row(a[s])] for s in changed]
                self.tables[name] = a
                return
        out[name] = self.arr(a)
        self.tables[name] = a

    def counts(self, out: dict, whole: Any, rows: dict) -> None:
        """The visits: whole numbers, written as ints."""
        old = self.tables["visits"]
        if whole is None:
            if rows and old is not None:
                for s, row in rows.items():
                    old[s] = row
                out["dvisits"] = [[int(s), [int(x) for x in row]] for s, row in rows.items()]
            return
        a = np.array(whole, dtype=np.int64)
        self.tables["visits"] = a
        if old is not None and old.shape == a.shape:
            changed = [s for s in range(a.shape[0]) if not np.array_equal(old[s], a[s])]
            if not changed:
                return
            if len(changed) <= max(8, a.shape[0] * 3 // 5):
                out["dvisits"] = [[s, a[s].tolist()] for s in changed]
                return
        out["visits"] = a.tolist()

    def encode(self, snap, fid: int) -> dict:
        f: dict[str, Any] = {"id": fid, "kind": snap.kind, "iteration": snap.iteration,
                             "note": snap.note}
        if snap.step is not None:
            f["step"] = snap.step
        if snap.updated:
            f["updated"] = list(snap.updated)
        if snap.terms is not None:
            f["tr"] = self.obj(dict(snap.terms))
        for name, attr in (("V", "v"), ("pi", "pi"), ("Q", "q")):
            self.table(f, name, getattr(snap, attr), getattr(snap, attr + "_rows"))
        self.counts(f, snap.visits, snap.visits_rows)
        self.table(f, "td_error", snap.td_error, snap.td_error_rows)
        self.table(f, "greedy", snap.greedy, {})
        if snap.metrics:
            f["m"] = {k: (None if not np.isfinite(v) else float(
                f"{v:.{max(1, self.precision)}g}") if self.precision < FULL else float(v))
                if k in SIGNIFICANT else self.num(v) for k, v in snap.metrics.items()}
        if snap.arms is not None:
            f["arms"] = self.obj(dict(snap.arms))
        if snap.status:
            f["status"] = snap.status
        if snap.results:
            f["results"] = self.obj(dict(snap.results))
        return f


def dumps(frame: dict) -> bytes:
    return json.dumps(frame, separators=(",", ":"), allow_nan=False).encode()


def snapshots(query: dict) -> list:
    settings = Settings()
    return list(Run(parse(query, settings), settings))


PAIRS = [(e, a) for e in ENVIRONMENTS for a in fits(e)]
SMALLER = {"car_rental": {"max_cars": 6, "max_move": 2}}  # quicker to build, same code
GRANULARITY = {"value_iteration": "state", "policy_evaluation": "state", "td0": "step",
               "sarsa": "step", "q_learning": "episode"}


@pytest.mark.parametrize("env, algorithm", PAIRS)
def test_every_pair_encodes_as_json_would(env, algorithm):
    query = {"env": env, "algorithm": algorithm, **ENV.get(env, {}), **SMALLER.get(env, {}),
             **small(algorithm)}
    if algorithm in GRANULARITY:
        query["granularity"] = GRANULARITY[algorithm]
    snaps = snapshots(query)
    for precision in (4, 17):
        fast, ref = FrameEncoder(precision), Reference(precision)
        for i, snap in enumerate(snaps, 1):
            assert fast.encode(snap, i) == dumps(ref.encode(snap, i)), (precision, i)


@pytest.mark.parametrize("precision", [0, 1, 2, 3, 4, 5])
def test_a_paced_class_run_encodes_as_json_would(precision, writer):
    # Cliff Sarsa by episode: whole tables, most rows changing, some not (the class's run).
    snaps = snapshots({"env": "gridworld", "preset": "cliff", "algorithm": "sarsa",
                       "episodes": 30, "seed": precision})
    fast, ref = FrameEncoder(precision), Reference(precision)
    for i, snap in enumerate(snaps, 1):
        assert fast.encode(snap, i) == dumps(ref.encode(snap, i)), i


@pytest.fixture(params=["numpy", "compiled"])
def writer(request, monkeypatch) -> str:
    """The tables' digits written by numpy, or by the compiled loop (app/digits.py) where
    numba is installed: the same bytes."""
    from app import encoder

    if request.param == "numpy":
        monkeypatch.setattr(encoder, "digits", None)
    elif encoder.digits is None:
        pytest.skip("numba is not installed")
    else:
        encoder.digits.warm()
    return request.param


def test_numbers_are_written_as_repr_writes_them(writer):
    rng = np.random.default_rng(5)
    special = [0.0, -0.0, 0.00005, -0.00005, 0.00015, 1.23445, 2.675, 9999.99995, 9999.4,
               -9999.99994, 10000.0, 1e15, -1e300, 123456789.0, 0.5, -0.5, 1.0, np.inf,
               -np.inf, np.nan, 5e-5, 4.9999e-5, 1e-4, -1e-4]
    for trial in range(120):
        a = rng.standard_normal(rng.integers(1, 60)) * 10.0 ** rng.integers(-6, 6)
        if trial % 3 == 0:
            a[: len(special)] = special[: len(a)]
        if trial % 5 == 0:
            a = np.round(a, int(rng.integers(0, 5)))
        for shape in ((a.size,), (1, a.size)):
            b = a.reshape(shape)
            for precision in (0, 1, 2, 3, 4, 5, 17):
                got = rows_json(b, precision)
                r = np.round(b, precision) if precision < FULL else b
                want = [json.dumps(x, separators=(",", ":")) for x in
                        np.where(np.isfinite(r), r, None).tolist()]
                assert got == want, (precision, b)
        # Several tables written at once (a frame's V, pi and Q), each as json writes it.
        tables = [a, np.abs(a[: len(a) // 2 + 1]), a.reshape(1, -1), np.ones((3, 2)) * a[0]]
        for precision in (0, 1, 2, 3, 4):
            got = _tables_bytes(tables, precision)
            if got is None:  # NaN, inf or too large for the fast path (rows_json above)
                assert not all(np.all(np.abs(np.round(t, precision)) < 9999.5)
                               for t in tables)
                continue
            want = [json.dumps(np.round(t, precision).tolist(), separators=(",", ":"))[1:-1]
                    for t in tables]
            assert [g.decode() for g in got] == want, (precision, a)


@pytest.mark.parametrize("every", [1, 7, 64, 5000])
def test_frames_of_a_run_made_in_blocks_are_its_episodes_one_by_one(every):
    """mc_prediction makes blocks of episodes: the frames are those of its episodes one by one
    (one in ``every`` and the last), and the result's curves have every episode's point."""
    settings = Settings()
    spec = parse({"env": "blackjack", "algorithm": "mc_prediction", "episodes": 1500,
                  "every": every}, settings)
    run = Run(spec, settings)
    frames = list(run.frames())
    alg = ALGORITHMS["mc_prediction"]
    episodes = list(alg.run(run.problem, run.options, spec["seed"]))
    shown = [e for i, e in enumerate(episodes, 1) if i % every == 0 or i == len(episodes)]
    encoder = FrameEncoder(spec["precision"])
    assert [fid for fid, _ in frames] == list(range(1, len(shown) + 1))
    assert [js for _, js in frames] == [encoder.encode(e, i) for i, e in enumerate(shown, 1)]
    curves = run.result()["curves"]
    assert curves["episode_return"] == [e.metrics["episode_return"] for e in episodes]
    assert len(curves["rms_error"]) == 1500
    resumed = Run(spec, settings)
    assert list(resumed.frames(after=len(frames) - 2)) == frames[-2:]


def test_int_rows_are_written_as_json_writes_them(writer):
    from app.encoder import int_rows_json
    rng = np.random.default_rng(1)
    for shape in ((1, 1), (3, 2), (48, 4), (5, 7), (4, 3)):
        a = rng.integers(-10**18 if shape == (4, 3) else 0, 10**18 if shape == (4, 3)
                         else 10**7, shape)
        a[0, 0] = 0
        assert int_rows_json(a) == dumps(a.tolist()).decode()
        index = sorted(rng.choice(100, shape[0], replace=False).tolist())
        assert int_rows_json(a, index) == dumps([[i, r] for i, r in zip(
            index, a.tolist(), strict=True)]).decode()


def test_the_compiled_digits_are_numpy_s_byte_for_byte(monkeypatch):
    """Random tables of every shape the frames have, at every fast precision, with the
    numbers that need care (-0.0, halves, 9999.99995, NaN, inf, 1e15): the compiled writer
    gives numpy's bytes, or None exactly where numpy's path gives None."""
    from app import encoder

    if encoder.digits is None:
        pytest.skip("numba is not installed")
    encoder.digits.warm()
    special = np.array([0.0, -0.0, 0.00005, -0.00005, 0.00015, 1.23445, 2.675, 9999.99995,
                        9999.4, -9999.99994, 10000.0, 0.5, -0.5, 1.0, 5e-5, 4.9999e-5, 1e-4])
    rng = np.random.default_rng(11)
    for trial in range(400):
        tables = []
        for _ in range(int(rng.integers(1, 6))):
            shape = ((int(rng.integers(1, 40)),) if rng.random() < 0.5 else
                     (int(rng.integers(1, 40)), int(rng.integers(1, 5))))
            a = rng.standard_normal(shape) * 10.0 ** rng.uniform(-6, 4.5)
            flat = a.reshape(-1)
            if trial % 3 == 0:
                flat[:len(special)] = special[:flat.size]
            if trial % 29 == 0:
                flat[-1] = [np.nan, np.inf, -np.inf, 1e15][trial % 4]
            tables.append(a)
        for precision in range(5):
            got = encoder.digits.tables_bytes(tables, precision, encoder.HEADS)
            with monkeypatch.context() as m:
                m.setattr(encoder, "digits", None)
                want = _tables_bytes(tables, precision)
            assert got == want, (trial, precision)


def test_the_compiled_changed_rows_are_numpy_s(monkeypatch):
    """The rows a frame sends as changed: the compiled loop finds numpy's, in order, for 1-D
    and 2-D tables of floats and ints, read-only or not, a NaN differing from itself."""
    from app import encoder

    if encoder.digits is None:
        pytest.skip("numba is not installed")
    encoder.digits.warm()
    rng = np.random.default_rng(3)
    for trial in range(600):
        shape = ((int(rng.integers(1, 40)),) if trial % 3 == 0 else
                 (int(rng.integers(1, 40)), int(rng.integers(1, 5))))
        dtype = np.int64 if trial % 4 == 0 else np.float64
        old = rng.integers(0, 3, size=shape).astype(dtype)
        new = old.copy()
        new[rng.random(shape) < 0.1] += 1
        if dtype is np.float64 and trial % 5 == 0:
            old.reshape(-1)[0] = new.reshape(-1)[0] = np.nan
        for x in (old, new):
            if rng.random() < 0.5:
                x.setflags(write=False)
        got = encoder.digits.changed_rows(old, new)
        with monkeypatch.context() as m:
            m.setattr(encoder, "digits", None)
            assert got == encoder._changed_rows(old, new), trial


def _like(a: np.ndarray) -> np.ndarray:
    """A copy of ``a``, read-only if ``a`` is."""
    b = a.copy()
    b.setflags(write=a.flags.writeable)
    return b


def test_one_encoder_s_frames_in_a_row_are_the_numpy_path_s(monkeypatch):
    """A stream's whole tables frame after frame through one encoder, which keeps what it
    wrote (digits.FrameTables) for the next: read-only tables (kept), writable ones (not),
    a table's shape changing, rows written in between (into a copy of a read-only table,
    or in place) and the same arrays sent again: every frame's members are the numpy path's."""
    from app import encoder

    if encoder.digits is None:
        pytest.skip("numba is not installed")
    encoder.digits.warm()
    rng = np.random.default_rng(5)
    for trial in range(40):
        shapes = [(int(rng.integers(1, 40)),), (int(rng.integers(1, 40)), 4)]
        frames, current = [], [np.round(rng.standard_normal(s), 2) for s in shapes]
        for _ in range(12):
            current = [a.copy() for a in current]
            for a in current:  # some rows change
                a[rng.random(a.shape[0]) < rng.choice([0.05, 0.3, 1.0])] += 0.5
            if rng.random() < 0.1:  # a table of another shape
                current[0] = np.round(rng.standard_normal(int(rng.integers(1, 40))), 2)
            if rng.random() < 0.7:
                for a in current:
                    a.setflags(write=False)
            arrays = current if rng.random() < 0.9 or not frames else frames[-1][0]
            rows = ({int(rng.integers(0, arrays[0].shape[0])): float(rng.integers(9))}
                    if rng.random() < 0.3 else None)
            frames.append((arrays, rows))
        members = []
        for compiled in (True, False):
            enc = FrameEncoder(4)
            tables = [encoder.Table("V"), encoder.Table("Q")]
            written = []
            with monkeypatch.context() as m:
                if not compiled:
                    m.setattr(encoder, "digits", None)
                copies: dict[int, np.ndarray] = {}  # each pass its own arrays (rows write
                for arrays, rows in frames:          # into writable ones), the same ones alike
                    arrays = [copies.setdefault(id(a), _like(a)) for a in arrays]
                    out: dict = {}
                    enc._whole(out, list(zip(tables, arrays, strict=True)))
                    if rows:  # a partial update after it: into the client's copy of V
                        tables[0].rows(out, rows, enc)
                    written.append({t.name: text for t, text in out.items()})
            members.append(written)
        assert members[0] == members[1], trial


def test_the_compiled_frame_tables_are_the_numpy_path_s(monkeypatch):
    """A frame's whole tables against what the client has (nothing, another shape, few rows
    changed, most, none; NaN, inf, -0.0, halves, 1e15 among them) at every precision: the
    encoder's one compiled call (digits.frame_tables) writes the members its numpy path
    writes, and leaves the client with the same tables."""
    from app import encoder

    if encoder.digits is None:
        pytest.skip("numba is not installed")
    encoder.digits.warm()
    special = np.array([0.0, -0.0, 0.00005, -0.00005, 0.00015, 1.23445, 2.675, 9999.99995,
                        -9999.99994, 10000.0, 0.5, -0.5, 1e-4, np.nan, np.inf, 1e15])
    rng = np.random.default_rng(17)
    modes = set()
    for trial in range(300):
        olds, news = [], []
        for _ in range(int(rng.integers(1, 5))):
            n = int(rng.integers(1, 80))  # changed rows of 48 or more: above the 8 rows' floor
            shape = (n,) if rng.random() < 0.4 else (n, int(rng.integers(1, 5)))
            new = np.round(rng.standard_normal(shape) * 10.0 ** rng.uniform(-3, 3), 3)
            if trial % 5 == 0:
                flat = new.reshape(-1)
                flat[:min(2, flat.size)] = rng.choice(special, size=min(2, flat.size))
            old = new.copy()
            old[rng.random(n) < rng.choice([0.0, 0.1, 0.2, 0.3, 0.5, 1.0])] += 1.0
            kind = int(rng.integers(0, 6))
            olds.append(None if kind == 0 else old[:-1] if kind == 1 else old)
            news.append(new)
        for precision in range(5):
            members = []
            for compiled in (True, False):
                enc = FrameEncoder(precision)
                tables = [encoder.Table(f"t{i}") for i in range(len(news))]
                for t, old in zip(tables, olds, strict=True):
                    t.a = old
                out: dict = {}
                with monkeypatch.context() as m:
                    if not compiled:
                        m.setattr(encoder, "digits", None)
                    enc._whole(out, list(zip(tables, news, strict=True)))
                assert all(t.a is a for t, a in zip(tables, news, strict=True))
                members.append({t.name: text for t, text in out.items()})
            assert members[0] == members[1], (trial, precision)
            modes.update(text.split(":")[0][1] == "d" for text in members[0].values())
    assert modes == {True, False}  # both changed rows and whole tables were written


def test_the_compiled_counts_are_the_template_path_s(monkeypatch):
    """The visits against what the client has (nothing, another shape, no row changed, a few,
    about the 3/5 threshold, all; negative and large counts): the one compiled call
    (digits.counts_frame) writes the member the template path writes, or none, and leaves
    the client with the new table."""
    from app import encoder

    if encoder.digits is None:
        pytest.skip("numba is not installed")
    encoder.digits.warm()
    rng = np.random.default_rng(23)
    kinds = set()
    for trial in range(400):
        n, m = int(rng.integers(1, 60)), int(rng.integers(1, 6))
        new = rng.integers(-5, 10 ** int(rng.integers(1, 12)), (n, m))
        old = new.copy()
        changed = rng.random(n) < rng.choice([0.0, 0.05, 0.5, 0.6, 0.65, 1.0])
        old[changed, int(rng.integers(0, m))] += 1
        before = [None, old[:-1], old, old.astype(np.int32)][trial % 4]
        if trial % 7 == 0:
            new.setflags(write=False)  # a snapshot's own array
        members = []
        for compiled in (True, False):
            counts = encoder.Counts("visits")
            counts.a = before
            out: dict = {}
            with monkeypatch.context() as mp:
                if not compiled:
                    mp.setattr(encoder, "digits", None)
                counts.whole(out, new)
            assert counts.a is new
            members.append(out.get(counts))
        assert members[0] == members[1], trial
        kinds.add(None if members[0] is None else members[0][1])
    assert kinds == {None, "d", "v"}  # unchanged, changed rows and whole tables all met


def test_a_frame_s_members_from_one_compiled_call_are_the_encoder_s_own(monkeypatch):
    """Frame after frame of whole tables (V, pi, Q, the visits, the TD errors and the greedy
    choice, any of them missing), with few, many, all or no rows changing, a table's shape
    changing, read-only arrays or writable ones, the same arrays again, NaN, inf and huge
    numbers, partial updates between (rows of V or the visits): every frame through
    digits.FrameMembers (FrameEncoder._fast_members) is the bytes of the encoder's own path
    (FrameTables and counts_frame), and many go by the compiled call."""
    from app import encoder

    if encoder.digits is None:
        pytest.skip("numba is not installed")
    encoder.digits.warm()
    calls = []
    real = encoder.digits.FrameMembers.__call__

    def counted(self, *args, **kwargs):
        text = real(self, *args, **kwargs)
        calls.append(text is not None)
        return text

    monkeypatch.setattr(encoder.digits.FrameMembers, "__call__", counted)
    for trial in range(120):
        frames, precision = [], trial % 5
        for fast in (True, False):  # each pass its own arrays (rows write into writable ones)
            enc = FrameEncoder(precision)
            enc._fast = fast
            frames.append([enc.encode(snap, i) for i, snap in enumerate(_frames(trial), 1)])
        assert frames[0] == frames[1], trial
    assert sum(calls) > 0.4 * len(calls)  # many frames went through the compiled call
    assert not all(calls)  # and some fell back (a 1-D table's few rows, a NaN)


def _frames(seed: int) -> list:
    """Snapshots of random whole tables frame after frame (see the test below)."""
    from rl_core.core.snapshot import Snapshot

    rng = np.random.default_rng(seed)
    names = ("v", "pi", "q", "td_error", "greedy")
    n = int(rng.integers(1, 50))
    shapes = {"v": (n,), "pi": (n, 4), "q": (n, 4), "td_error": (n, 4), "greedy": (n,)}
    present = {k for k in names if rng.random() < 0.7}
    with_visits = rng.random() < 0.7
    current = {k: np.round(rng.standard_normal(shapes[k]), 3) for k in names}
    visits = rng.integers(0, 50, (n, 4))
    snaps = []
    for _ in range(10):
        if rng.random() < 0.15:  # a partial update between whole frames
            s = int(rng.integers(0, min(n, current["v"].shape[0])))
            snaps.append(Snapshot("step", 1, "x", v_rows={s: float(rng.integers(9))},
                                  visits_rows={s: [1, 2, 3, 4]} if with_visits else {}))
            continue
        fraction = rng.choice([0.0, 0.05, 0.2, 0.3, 1.0])
        for k in names:
            a = current[k] = current[k].copy()
            a[rng.random(a.shape[0]) < fraction] += 0.25
            if rng.random() < 0.05:
                a.reshape(-1)[0] = rng.choice([np.nan, np.inf, 1e15, -0.0])
        if rng.random() < 0.05:  # another shape
            current["v"] = np.round(rng.standard_normal(int(rng.integers(1, 50))), 3)
        visits = visits + (rng.random((n, 4)) < fraction)
        fields = {k: current[k] for k in present}
        if with_visits:
            fields["visits"] = visits
        if rng.random() < 0.7:
            for a in fields.values():
                a.setflags(write=False)
        snaps.append(Snapshot("episode", 1, "x", metrics={"r": 1.0}, **fields))
    return snaps
