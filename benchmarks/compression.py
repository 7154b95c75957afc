"""Gzip on the wire, against a real uvicorn on 127.0.0.1 (started and stopped by this script).

Run: python benchmarks/compression.py
Prints: the bytes of the cliff compare page and of the streams it opens (one per algorithm,
the queries read from the page itself), without and with ``Accept-Encoding: gzip``; the first
frame's latency of a stream without and with gzip (median of repeated requests, recordings off
so that every request computes); and how late a paced stream's frames arrive behind their
schedule with gzip (a frame held in a compressor's buffer would show here as a whole delay).
"""

from __future__ import annotations

import html
import re
import statistics
import sys
import time
import zlib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's code

import httpx  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stream import Server  # noqa: E402 (the uvicorn launcher beside this script)

COMPARE = ("/compare?env=gridworld&preset=cliff&algorithm=sarsa&algorithm=q_learning"
           "&alpha=0.5&epsilon=0.1&episodes=500&runs=20")
FIRST_FRAMES = ["/api/runs/stream?env=gridworld&preset=sb-4x4&algorithm=value_iteration",
                "/api/runs/stream?env=gridworld&preset=cliff&algorithm=q_learning&episodes=500"]
PACED = ("/api/runs/stream?env=gridworld&preset=sb-4x4&algorithm=policy_evaluation"
         "&granularity=sweep&max_sweeps=40&delay_ms=50")


def fetch(base: str, path: str, gzip: bool):
    """(bytes on the wire, decoded text, seconds to the first frame, arrival of each frame)."""
    headers = {"Accept-Encoding": "gzip" if gzip else "identity"}
    decoder = zlib.decompressobj(31) if gzip else None
    wire, text, arrivals = 0, "", []
    with httpx.Client(timeout=120) as client:
        t0 = time.perf_counter()  # after the client's set-up, which is not the server's
        with client.stream("GET", base + path, headers=headers) as r:
            r.raise_for_status()
            assert (r.headers.get("content-encoding") == "gzip") == gzip, r.headers
            for raw in r.iter_raw():
                wire += len(raw)
                chunk = (decoder.decompress(raw) if decoder else raw).decode()
                now = time.perf_counter() - t0
                arrivals += [now] * chunk.count("event: frame")
                text += chunk
    return wire, text, (arrivals[0] if arrivals else None), arrivals


def untimed(text: str) -> str:
    """The stream without the done event's computing time, which differs between requests."""
    return re.sub(r'"seconds":[0-9.e+-]+', "", text)


def kb(n: int) -> str:
    return f"{n:,} B"


def main() -> None:
    with Server(RLC_CACHE_MB="0") as server:
        base = server.base
        page_plain, page, _, _ = fetch(base, COMPARE, gzip=False)
        page_gzip, _, _, _ = fetch(base, COMPARE, gzip=True)
        print(f"cliff compare page {COMPARE}: {kb(page_plain)} -> {kb(page_gzip)} with gzip")
        total = [0, 0]
        for query in (html.unescape(q) for q in re.findall(r'data-query="([^"]*)"', page)):
            plain, text_plain, _, _ = fetch(base, "/api/runs/stream?" + query, gzip=False)
            packed, text_gzip, _, _ = fetch(base, "/api/runs/stream?" + query, gzip=True)
            assert untimed(text_plain) == untimed(text_gzip), "gzip changed the stream"
            total[0] += plain
            total[1] += packed
            print(f"  stream ?{query}: {kb(plain)} -> {kb(packed)} "
                  f"({100 * packed / plain:.1f}%)")
        print(f"  both streams: {kb(total[0])} -> {kb(total[1])} "
              f"({100 * total[1] / total[0]:.1f}%)")

        for path in FIRST_FRAMES:
            for gzip in (False, True):
                fetch(base, path, gzip)  # warm
                firsts = [fetch(base, path, gzip)[2] * 1e3 for _ in range(15)]
                print(f"first frame of {path} {'with' if gzip else 'without'} gzip: median "
                      f"{statistics.median(firsts):.1f} ms, max {max(firsts):.1f} ms "
                      f"(15 requests)")

        for gzip in (False, True):
            _, _, _, arrivals = fetch(base, PACED, gzip)
            late = [1e3 * (t - arrivals[0] - i * 0.05) for i, t in enumerate(arrivals)]
            print(f"paced stream (a frame every 50 ms, {len(arrivals)} frames) "
                  f"{'with' if gzip else 'without'} gzip: first frame after "
                  f"{arrivals[0] * 1e3:.1f} ms, frames behind schedule by median "
                  f"{statistics.median(late):.1f} ms, at most {max(late):.1f} ms")


if __name__ == "__main__":
    main()
