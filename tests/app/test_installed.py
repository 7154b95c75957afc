"""A server installed from a wheel keeps serving when pip removes the package under it, as the
README's second line (``pip install -e '.[test]'``) does after its first (``pip install .``)."""

from __future__ import annotations

import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import httpx

from tests.app.live import free_port, wait_until_up

ROOT = Path(__file__).resolve().parents[2]
PAGES = ["/", "/lab?env=gridworld&preset=sb-4x4&algorithm=value_iteration", "/reference",
         "/compare?env=gridworld&preset=cliff&algorithm=sarsa&algorithm=q_learning",
         "/api/runs/result?env=frozenlake&algorithm=sarsa&episodes=50"]

SERVER = """
import sys, uvicorn, app, app.paths
print(app.__file__, app.paths.TEMPLATES_DIR, app.paths.STATIC_DIR, sep="\\n", flush=True)
uvicorn.run("app.main:app", host="127.0.0.1", port=int(sys.argv[1]), log_level="warning")
"""


def wheel_layout(site: Path) -> None:
    """What ``pip install .`` puts in site-packages (pyproject.toml's package-dir)."""
    ignore = shutil.ignore_patterns("__pycache__")
    shutil.copytree(ROOT / "app", site / "app", ignore=ignore)
    shutil.copytree(ROOT / "rl_core", site / "rl_core", ignore=ignore)
    shutil.copytree(ROOT / "templates", site / "app" / "templates")
    shutil.copytree(ROOT / "static", site / "app" / "static")


def statuses(base: str) -> dict[str, int]:
    with httpx.Client(base_url=base, timeout=30) as c:
        got = {}
        for path in PAGES:
            r = c.get(path)
            got[path] = r.status_code
            for src in re.findall(r'(/static/[^"]+)"', r.text):
                got[src] = c.get(src).status_code
    return got


def test_pages_survive_the_installed_package_being_removed(tmp_path):
    site = tmp_path / "site-packages"
    wheel_layout(site)
    port = free_port()
    server = subprocess.Popen([sys.executable, "-c", SERVER, str(port)], cwd=tmp_path,
                              env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"},
                              stdout=subprocess.PIPE, text=True)
    try:
        package, templates, static = (Path(server.stdout.readline().strip()) for _ in range(3))
        assert package.is_relative_to(site)  # the copy, not the checkout
        assert not templates.is_relative_to(site) and not static.is_relative_to(site)
        base = f"http://127.0.0.1:{port}"
        wait_until_up(base, tries=200)
        before = statuses(base)
        assert len(before) > len(PAGES) and set(before.values()) == {200}, before

        shutil.rmtree(site)  # pip uninstalls the wheel

        after = statuses(base)
        assert after == before
    finally:
        server.send_signal(signal.SIGINT)  # Ctrl-C, as a teacher stops it
        server.wait(timeout=10)
    assert not templates.exists()  # the server's copy goes with it
