"""What-if latency: from a dragged slider's input event to the redrawn grid, on /lab.

Run: python benchmarks/whatif.py [--tools /tmp/tools] [--size 1280x800] [--repeat 1]
Needs node and puppeteer-core (``npm i puppeteer-core`` in the --tools folder, not in the
repo) and Chromium (CHROME_PATH, default /usr/bin/chromium). It starts the app on a free
loopback port (recordings off: every answer is computed), opens value iteration on the 10x10
``maze`` preset and drags gamma (0.50 ... 0.99) and slip (0.01 ... 0.50): 100 inputs, each a
new query, each waited for until the grid's ``drawn`` event and the next animation frame.
The target is p95 under 100 ms. It also prints the server's part (the result request's
duration in the page), a fast drag (an input every 16 ms: stale requests cancelled, latency
until the first redraw showing that input or a later one), an empty request's round trip
from the page (GET /healthz: the browser's and the machine's own cost) and the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stream import Server, load  # noqa: E402 (the uvicorn launcher beside this script)

URL = "/lab?env=gridworld&preset=maze&algorithm=value_iteration"


def pct(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, round(p / 100 * (len(xs) - 1))))] if xs else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tools", default="/tmp/tools", help="folder with node_modules/puppeteer-core")
    ap.add_argument("--size", default="1280x800")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    script = Path(__file__).resolve().parent / "whatif.js"
    env = {**os.environ, "NODE_PATH": str(Path(args.tools) / "node_modules")}
    with Server(RLC_CACHE_MB="0") as server:
        for _ in range(args.repeat):
            before = load()
            out = subprocess.run(["node", str(script), server.base + URL, args.size], env=env,
                                 capture_output=True, text=True, timeout=600)
            if out.returncode:
                print(f"failed\n{out.stderr}", file=sys.stderr)
                continue
            m = json.loads(out.stdout.strip().splitlines()[-1])
            s, d, r, f, a = m["steady"], m["drawing"], m["server"], m["fast"], m["answered"]
            split = m["split"]  # per input: to the request's start, the request, after it
            parts = [pct([x[i] for x in split], 50) for i in range(3)]
            print(f"maze 10x10 value iteration at {args.size}, {len(s)} inputs: input -> redrawn "
                  f"grid p50 {pct(s, 50):.1f} ms, p95 {pct(s, 95):.1f} ms, max {max(s):.1f} ms "
                  f"(target p95 < 100); to the answer (its JSON read) p50 {pct(a, 50):.1f} ms, "
                  f"to the drawn event p50 {pct(d, 50):.1f} ms; the result "
                  f"request p50 {pct(r, 50):.1f} ms, p95 {pct(r, 95):.1f} ms; fast drag (an input "
                  f"every 16 ms) p50 {pct(f, 50):.1f} ms, p95 {pct(f, 95):.1f} ms over "
                  f"{m['fast_answered']}/{m['fast_sent']} inputs; {before} before, {load()} after"
                  + f"; an empty request from the page (GET /healthz) p50 "
                  f"{pct(m['empty'], 50):.1f} ms"
                  + f"; split p50: to the request {parts[0]:.1f} ms, the request {parts[1]:.1f} "
                  f"ms, from its response to the answer {parts[2]:.1f} ms"
                  + (f"; page errors: {m['errors']}" if m["errors"] else ""))


if __name__ == "__main__":
    main()
