"""A class of paced students against a real server on 127.0.0.1 (started and stopped here).

Run:  python benchmarks/load.py [--clients 300] [--workers 2] [--max-streams N] [--repeat 3]
      [--same] [--recordings]
      python benchmarks/load.py --lesson   (30 students opening one lesson, from recordings)

The server is the real command, ``python -m app.cli --workers N`` (what a teacher runs). Each
client opens its own run (cliff Sarsa, episodes=60, delay_ms=50, a distinct seed) and reads
it to the end over a raw socket, asking for gzip as a browser does (and un-chunking and
decompressing the stream to count its frames); the lag of frame i is its arrival minus (arrival of
frame 1 + i x 50 ms). Printed: p50/p99 lag (median over repeats; target p99 under 100 ms), the
time to the first frame (median, p99: target under 1 s, and the last), 503 answers, the
server's CPU a student (target under 25 ms) and this client's own CPU (a saturated client would
look like a slow server). The machine may be shared: each repeat prints the load average and
the plain reference of benchmarks/stream.py (``reference()``) measured before it, and each
figure's ratio to that reference. Bounded: at most 1000 clients, 127.0.0.1 only, every read has a
timeout, the servers are killed at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import os
import statistics
import subprocess
import sys
import time
import zlib

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from stream import ROOT, Server, cpu_seconds, load, reference  # noqa: E402  (same folder)

HOST = "127.0.0.1"  # loopback only, by design
MAX_CLIENTS = 1000
READ_TIMEOUT = 60.0
DELAY_MS = 50
QUERY = "env=gridworld&preset=cliff&algorithm=sarsa&episodes=60&delay_ms={delay}&seed={seed}"


REQUEST = ("GET {path} HTTP/1.1\r\nHost: {host}\r\nAccept-Encoding: gzip, deflate, br\r\n"
           "Connection: close\r\n\r\n")


def inflater():
    """A gzip decompressor: ISA-L's where it is installed (the server's dependency), the same
    bytes out for a third less of this client's CPU (it shares the server's cores; a
    student's browser does not), else zlib's."""
    try:
        from isal import isal_zlib
    except ImportError:
        return zlib.decompressobj(16 + zlib.MAX_WBITS)
    return isal_zlib.decompressobj(16 + zlib.MAX_WBITS)


class Body:
    """A response body as it arrives: chunked transfer coding removed, gzip decompressed."""

    def __init__(self, head: bytes):
        lower = head.lower()
        self.chunked = b"transfer-encoding: chunked" in lower
        self.gzip = inflater() if b"content-encoding: gzip" in lower else None
        self.raw = b""

    def feed(self, data: bytes) -> bytes:
        if self.chunked:
            raw, out, at = self.raw + data if self.raw else data, [], 0
            while True:
                line_end = raw.find(b"\r\n", at)
                if line_end < 0:
                    break
                size = int(raw[at:line_end].split(b";")[0], 16)
                if len(raw) < line_end + 2 + size + 2:
                    break
                out.append(raw[line_end + 2:line_end + 2 + size])
                at = line_end + 2 + size + 2
            self.raw = raw[at:]
            data = out[0] if len(out) == 1 else b"".join(out)
        return self.gzip.decompress(data) if self.gzip else data


class Student(asyncio.Protocol):
    """One student's stream, read to its end: the arrival time of each frame (when its bytes
    came off the socket), the status, whether it came gzipped. A protocol rather than a
    StreamReader with a timeout around every read, and the bytes kept with their arrival
    times during the class, un-chunked, decompressed and counted after it (``arrivals``):
    this client shares the server's two cores, and its own work per frame is CPU the server
    does not get; a browser on a student's laptop costs the server nothing. READ_TIMEOUT
    bounds the quiet between two reads (one watch for the whole class, in ``one_class``);
    the server closes the connection at the stream's end (the request says
    ``Connection: close``)."""

    def __init__(self, path: str, out: dict, done: asyncio.Future):
        self.path, self.out, self.done = path, out, done
        self.head, self.response_head, self.reads = b"", None, []
        self.status = 0
        self.last = time.perf_counter()

    def connection_made(self, transport) -> None:
        self.transport = transport
        transport.write(REQUEST.format(path=self.path, host=HOST).encode())

    def data_received(self, data: bytes) -> None:
        self.last = now = time.perf_counter()
        if self.response_head is None:
            self.head += data
            end = self.head.find(b"\r\n\r\n")
            if end < 0:
                return
            head, data = self.head[:end + 4], self.head[end + 4:]
            self.status = self.out["status"] = int(head.split(b" ", 2)[1])
            self.out["gzip"] = b"content-encoding: gzip" in head.lower()
            self.response_head = head
            if self.status != 200:
                return self.transport.close()
        self.reads.append((now, data))

    def connection_lost(self, exc) -> None:
        if not self.done.done():
            self.done.set_result(None)

    def arrivals(self) -> list[float]:
        """Each frame's arrival: the time of the read that completed its bytes."""
        out: list[float] = []
        if self.response_head is None or self.status != 200:
            return out
        body, tail = Body(self.response_head), b""
        for now, data in self.reads:
            buf = tail + body.feed(data) if tail else body.feed(data)
            out += [now] * buf.count(b"event: frame\n")
            # (a marker split between two reads: its start kept, too short to count twice)
            tail = buf[-12:] if not buf.endswith(b"\n\n") else b""
            if b"event: done" in buf or b"event: error" in buf:
                break
        return out


async def student(port: int, path: str, out: dict) -> Student:
    """Connect one student (its stream then runs on the loop; ``done`` says when it ended)."""
    loop = asyncio.get_running_loop()
    done = loop.create_future()
    out["t0"] = time.perf_counter()
    _, proto = await loop.create_connection(lambda: Student(path, out, done), HOST, port)
    return proto


async def watch(students: list[Student]) -> None:
    """Until every stream has ended; a stream quiet for READ_TIMEOUT is closed."""
    while True:
        left = [s for s in students if not s.done.done()]
        if not left:
            return
        now = time.perf_counter()
        for s in left:
            if now - s.last > READ_TIMEOUT:
                s.transport.close()
        await asyncio.wait([s.done for s in left], timeout=1.0)


async def one_class(port: int, n: int, delay_ms: int, same: bool = False,
                    seeds: int = 1000) -> dict:
    results = [{} for _ in range(n)]
    # This client's own garbage collector stays out of the class: a full collection of its
    # heap (numpy's, asyncio's) held it 105-110 ms once a class, a pause every stream's frames
    # would have shown as the server's lag.
    gc.collect()
    gc.disable()
    try:
        own0, t0 = time.process_time(), time.perf_counter()
        students = await asyncio.gather(*(student(port, "/api/runs/stream?" + QUERY.format(
            delay=delay_ms, seed=seeds + (0 if same else i)), results[i]) for i in range(n)))
        await watch(students)
        wall, own = time.perf_counter() - t0, time.process_time() - own0
    finally:
        gc.enable()
    for s, r in zip(students, results, strict=True):
        r["arrivals"] = s.arrivals()
    lags, firsts, refused = [], [], 0
    assert all(r.get("gzip") for r in results if r.get("status") == 200), "not gzipped"
    for r in results:
        if r.get("status") == 503:
            refused += 1
            continue
        a = r.get("arrivals") or []
        if a:
            firsts.append(a[0] - r["t0"])
            lags += [t - (a[0] + i * delay_ms / 1000) for i, t in enumerate(a)]
    return {"p50": np.percentile(lags, 50) * 1e3 if lags else float("nan"),
            "p99": np.percentile(lags, 99) * 1e3 if lags else float("nan"),
            "first": statistics.median(firsts) * 1e3 if firsts else float("nan"),
            "first_p99": np.percentile(firsts, 99) * 1e3 if firsts else float("nan"),
            "last": max(firsts) * 1e3 if firsts else float("nan"),
            "refused": refused, "wall": wall, "own": own}


def children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def server_cpu(pid: int) -> float:
    return cpu_seconds(pid) + sum(cpu_seconds(c) for c in children(pid))


def worker_cpu(pid: int) -> list[float]:
    """Each worker process's CPU seconds (the server itself when it has no children; not
    multiprocessing's resource tracker)."""
    workers = []
    for c in children(pid):
        with open(f"/proc/{c}/cmdline", "rb") as f:
            if b"resource_tracker" not in f.read():
                workers.append(c)
    return [cpu_seconds(c) for c in workers] or [cpu_seconds(pid)]


def in_process(students: int = 20) -> None:
    """A student's frames computed, encoded, written as events and gzipped as the server
    does, in this process (no server, no sockets): the server's own CPU for a student
    without the serving, and its ratio to the reference (what a regression moves)."""
    sys.path.insert(0, ROOT)
    from app import encoder
    from app.compression import stream_compressor
    from app.formats import sse_frames
    from app.runner import Run
    from app.settings import Settings
    from app.spec import parse
    from rl_core.modelfree import lockstep

    lockstep.warm()  # the compiled kernels and digits, loaded as a server loads them
    if encoder.digits is not None:
        encoder.digits.warm()
    settings = Settings()
    ref, best = reference(), float("inf")
    for _ in range(3):
        t0 = time.process_time()
        for i in range(students):
            query = dict(part.split("=") for part in QUERY.format(delay=DELAY_MS,
                                                                   seed=1000 + i).split("&"))
            gzip = stream_compressor()
            for frame in Run(parse(query, settings), settings).frames():
                gzip.compress(sse_frames([frame]))
                gzip.flush(zlib.Z_SYNC_FLUSH)
        best = min(best, (time.process_time() - t0) / students)
    print(f"in process, a student's frames (compute, encode, gzip): {best * 1e3:.1f} ms of CPU "
          f"(/ reference {best * 1e3 / (ref * 1e3):.3f}); reference {ref * 1e3:.1f} ms; {load()}")


def paced(args: argparse.Namespace) -> None:
    in_process()
    # Distinct seeds: nothing to replay anyway, so recordings off, unless --recordings (the
    # server's default: every stream's end records its frames and its result, shared between
    # the workers in files; each repeat then has seeds of its own). --same: one run for all,
    # replayed from the recording (what is left is the cost of serving frames).
    env = {} if args.same or args.recordings else {"RLC_CACHE_MB": "0"}
    load_before = load()
    if args.max_streams:
        env["RLC_MAX_STREAMS"] = str(args.max_streams)
    with Server(workers=args.workers, **env) as server:
        port = server.port
        asyncio.run(one_class(port, 10, DELAY_MS, args.same))  # warm-up (and the recording)
        rows, shares = [], []
        for i in range(args.repeat):
            ref, now = reference(), load()
            cpu0, each0 = server_cpu(server.proc.pid), worker_cpu(server.proc.pid)
            row = asyncio.run(one_class(port, args.clients, DELAY_MS, args.same,
                                        seeds=1000 if args.same else 100_000 * (i + 1)))
            row["cpu"] = server_cpu(server.proc.pid) - cpu0
            row["ref"] = ref * 1e3
            shares.append([round(b - a, 1) for a, b in zip(each0, worker_cpu(server.proc.pid),
                                                            strict=False)])
            rows.append(row)
            student = 1000 * row["cpu"] / args.clients
            print(f"  repeat {i + 1}: first frame p99 {row['first_p99']:.0f} ms (/ reference "
                  f"{row['first_p99'] / row['ref']:.1f}), lag p99 {row['p99']:.0f} ms (/ "
                  f"reference {row['p99'] / row['ref']:.2f}), server CPU {student:.1f} ms a "
                  f"student (/ reference {student / row['ref']:.2f}), 503s {row['refused']}; "
                  f"reference {row['ref']:.1f} ms; {now}", flush=True)
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    student = 1000 * med["cpu"] / args.clients
    print(f"{args.clients} clients{' (one run: replayed)' if args.same else ''}"
          f"{' (recordings on)' if args.recordings else ''}, "
          f"{args.workers} worker(s), RLC_MAX_STREAMS={args.max_streams or 'default'}: p99 lag "
          f"{med['p99']:.0f} ms (p50 {med['p50']:.0f} ms, median of {args.repeat}; target 100), "
          f"first frame p99 {med['first_p99']:.0f} ms (target 1000; median {med['first']:.0f} "
          f"ms, last {med['last']:.0f} ms), 503s {[r['refused'] for r in rows]}, server CPU "
          f"{100 * med['cpu'] / med['wall']:.0f}% of one core = {student:.1f} ms a student "
          f"(target 25), this client {100 * med['own'] / med['wall']:.0f}%; CPU s by worker "
          f"{shares}; p99 lag by run {[round(r['p99']) for r in rows]} ms; reference "
          f"{med['ref']:.1f} ms (ratios: first frame p99 {med['first_p99'] / med['ref']:.1f}, "
          f"lag p99 {med['p99'] / med['ref']:.2f}, CPU a student {student / med['ref']:.2f}); "
          f"before: {load_before}, after: {load()}")


# The Figure 2.2 lesson's compare page: three runs, each a stream and (every > 1) a result.
FIGURE_2_2 = ["env=bandit&runs=2000&steps=1000&every=5&algorithm=epsilon_greedy&epsilon=" + e
              for e in ("0", "0.01", "0.1")]


async def fetch(port: int, path: str) -> int:
    reader, writer = await asyncio.open_connection(HOST, port)
    try:
        writer.write(REQUEST.format(path=path, host=HOST).encode())
        head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), READ_TIMEOUT)
        while await asyncio.wait_for(reader.read(1 << 16), READ_TIMEOUT):
            pass
        return int(head.split(b" ", 2)[1])
    finally:
        writer.close()


async def open_lesson(port: int) -> list[int]:
    async def one_run(q: str) -> list[int]:
        return [await fetch(port, "/api/runs/stream?" + q),
                await fetch(port, "/api/runs/result?" + q)]
    return sum(await asyncio.gather(*(one_run(q) for q in FIGURE_2_2)), [])


def lesson(args: argparse.Namespace, students: int = 30) -> None:
    load_before = " ".join(f"{x:.1f}" for x in os.getloadavg())
    with Server(workers=args.workers) as server:
        t0 = time.perf_counter()
        asyncio.run(open_lesson(server.port))  # the teacher, on the projector
        teacher = time.perf_counter() - t0
        cpu0, t0, own0 = server_cpu(server.proc.pid), time.perf_counter(), time.process_time()

        async def klass():
            return await asyncio.gather(*(open_lesson(server.port) for _ in range(students)))
        codes = asyncio.run(klass())
        wall, cpu = time.perf_counter() - t0, server_cpu(server.proc.pid) - cpu0
        own = time.process_time() - own0
    bad = sum(c != 200 for cs in codes for c in cs)
    print(f"Figure 2.2 lesson, {args.workers} worker(s): teacher {teacher:.2f} s, then "
          f"{students} students at once served in {wall:.2f} s (non-200: {bad}), server CPU "
          f"{cpu:.2f} s, this client's CPU {own:.2f} s; load average {load_before}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--clients", type=int, default=100)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--max-streams", type=int, default=0)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--lesson", action="store_true")
    p.add_argument("--recordings", action="store_true", help="the server's recordings on, "
                   "as it starts by default (RLC_CACHE_MB unset)")
    p.add_argument("--same", action="store_true", help="every student the same run (replayed "
                   "from the recording): the cost of serving alone")
    args = p.parse_args()
    if not 1 <= args.clients <= MAX_CLIENTS or not 1 <= args.repeat <= 5:
        p.error(f"--clients 1..{MAX_CLIENTS}, --repeat 1..5")
    lesson(args) if args.lesson else paced(args)


if __name__ == "__main__":
    main()
