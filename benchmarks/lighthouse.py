"""Lighthouse performance (mobile preset) of the lessons' /lab and /compare pages.

Run: python benchmarks/lighthouse.py [--tools /tmp/tools] [--only SUBSTRING] [--repeat N]
Needs node with Lighthouse installed in the --tools folder (``npm i lighthouse``, not in the
repo) and Chromium (CHROME_PATH, default /usr/bin/chromium). It starts the app on a free
loopback port and prints, per URL, the performance score, total blocking time, largest
contentful paint, cumulative layout shift and the main thread's script time, with the
machine's load average (Lighthouse's simulated 4x CPU slowdown multiplies what this machine
measures, so a loaded machine scores lower). Targets: performance >= 80, layout shift < 0.1.

The first load of a URL is the teacher's: the server computes its runs on the same two cores
that run Chromium (on a real class the server is another machine), so its score is lower;
later loads (``--repeat 2``) are a student's after the teacher's, served from the recordings.
Each line says which it was.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stream import Server  # noqa: E402 (the uvicorn launcher beside this script)

PAGES = [
    "/lab",
    "/lab?env=gridworld&preset=sb-5x5&gamma=0.9&algorithm=value_iteration",
    "/lab?env=frozenlake&preset=4x4&algorithm=q_learning&gamma=0.99&episodes=3000&every=10",
    "/lab?env=gridworld&preset=windy&algorithm=sarsa&alpha=0.5&epsilon=0.1&episodes=170",
    "/lab?env=gridworld&preset=cliff&algorithm=q_learning&alpha=0.5&episodes=500",
    "/compare?env=gridworld&preset=cliff&algorithm=sarsa&algorithm=q_learning&alpha=0.5"
    "&epsilon=0.1&episodes=500&runs=20",
    "/compare?env=bandit&runs=2000&steps=1000&every=5&algorithm=epsilon_greedy&epsilon=0"
    "&epsilon=0.01&epsilon=0.1",
]


def lighthouse(tools: Path, url: str, save: Path | None = None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "lh.json"
        env = {**os.environ, "CHROME_PATH": os.environ.get("CHROME_PATH", "/usr/bin/chromium")}
        subprocess.run(["node", str(tools / "node_modules/lighthouse/cli/index.js"), url, "--quiet",
                        "--chrome-flags=--headless --no-sandbox --disable-gpu",
                        "--only-categories=performance", "--output=json",
                        f"--output-path={out}"], env=env, check=True, timeout=300)
        report = json.loads(out.read_text())
        if save:
            save.write_text(out.read_text())
    a = report["audits"]
    scripting = sum(item["duration"] for item in a["mainthread-work-breakdown"]["details"]["items"]
                    if item["group"] == "scriptEvaluation")
    return {"score": round(100 * report["categories"]["performance"]["score"]),
            "tbt_ms": a["total-blocking-time"]["numericValue"],
            "lcp_ms": a["largest-contentful-paint"]["numericValue"],
            "cls": a["cumulative-layout-shift"]["numericValue"],
            "script_ms": scripting}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tools", default="/tmp/tools", help="folder with node_modules/lighthouse")
    ap.add_argument("--only", default="", help="only the URLs containing this")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--save", default="", help="folder to keep each report's JSON in (lh-N.json)")
    args = ap.parse_args()
    if args.save:
        Path(args.save).mkdir(parents=True, exist_ok=True)
    with Server() as server:
        for number, path in enumerate(PAGES):
            if args.only not in path:
                continue
            for k in range(args.repeat):
                load = os.getloadavg()[0]
                save = Path(args.save) / f"lh-{number}-{k}.json" if args.save else None
                r = lighthouse(Path(args.tools), server.base + path, save)
                print(f"{r['score']:3d}  TBT {r['tbt_ms']:6.0f} ms  "
                      f"LCP {r['lcp_ms'] / 1e3:5.1f} s  CLS {r['cls']:.3f}  "
                      f"script {r['script_ms'] / 1e3:5.1f} s  "
                      f"(load {load:.1f}, {'first' if k == 0 else 'recorded'})  {path}",
                      flush=True)


if __name__ == "__main__":
    main()
