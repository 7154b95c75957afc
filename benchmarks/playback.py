"""What playing a run costs the browser: main-thread busy time per second of /lab.

Run: python benchmarks/playback.py [--tools /tmp/tools] [--seconds 10] [--size 1280x800]
Needs node and puppeteer-core (``npm i puppeteer-core`` in the --tools folder, not in the
repo) and Chromium (CHROME_PATH, default /usr/bin/chromium). It starts the app on a free
loopback port, opens a 10x10 grid's Q-learning run (one frame per episode, 2000 episodes),
waits for the whole run, replays it from frame 0 at 20 frames/s and prints the page's
main-thread busy time per second of wall time from the DevTools protocol
(Performance.getMetrics TaskDuration, measured in thread ticks): 0.25 is a quarter of one
core. The target is under 0.25 for a 10x10 grid at 20 frames/s. It also prints the CPU of the
page's renderer process (all its threads: the worker that paints the grids, raster and
compositor threads) and of the whole browser, from /proc: work moved off the main thread
still costs the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stream import Server  # noqa: E402 (the uvicorn launcher beside this script)

GRID_10 = "/".join(["S........."] + [".........."] * 8 + [".........G"])
RUNS = {
    "10x10 grid, Q-learning, values shown": f"/lab?env=gridworld&map={GRID_10}"
                                            "&algorithm=q_learning&episodes=2000",
    "10x10 grid, Q-learning, Q triangles": f"/lab?env=gridworld&map={GRID_10}"
                                           "&algorithm=q_learning&episodes=2000#q",
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tools", default="/tmp/tools", help="folder with node_modules/puppeteer-core")
    ap.add_argument("--seconds", type=float, default=10)
    ap.add_argument("--size", default="1280x800")
    args = ap.parse_args()
    script = Path(__file__).resolve().parent / "playback.js"
    env = {**os.environ, "NODE_PATH": str(Path(args.tools) / "node_modules")}
    with Server() as server:
        for label, path in RUNS.items():
            out = subprocess.run(["node", str(script), server.base + path, str(args.seconds),
                                  args.size], env=env, capture_output=True, text=True,
                                 timeout=300)
            if out.returncode:
                print(f"{label}: failed\n{out.stderr}", file=sys.stderr)
                continue
            m = json.loads(out.stdout.strip().splitlines()[-1])
            fps = m["frames_advanced"] / m["wall_s"]
            print(f"{label} at {args.size}: main thread busy {m['task_per_s']:.3f} s per s "
                  f"({100 * m['task_per_s']:.0f}% of one core; script {m['script_per_s']:.3f}, "
                  f"layout {m['layout_per_s']:.3f}, style {m['style_per_s']:.3f}); "
                  f"{fps:.1f} frames/s shown; the page's renderer process (all its threads, "
                  f"the painting worker's too) {100 * m['renderer_cpu_per_s']:.0f}% of one core, "
                  f"the whole browser {100 * m['browser_cpu_per_s']:.0f}%")


if __name__ == "__main__":
    main()
