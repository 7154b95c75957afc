import ast
import pathlib
import subprocess
import sys

import rl_core

FORBIDDEN = ("app", "fastapi", "starlette", "jinja2", "uvicorn")


def test_rl_core_source_imports_nothing_from_the_app_side():
    root = pathlib.Path(rl_core.__file__).parent
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                assert name.split(".")[0] not in FORBIDDEN, f"{path.name} imports {name}"


def test_importing_rl_core_loads_no_web_modules():
    code = ("import sys, rl_core, rl_core.dp, rl_core.environments, pkgutil\n"
            "[__import__('rl_core.' + m.name) for m in pkgutil.iter_modules(rl_core.__path__)]\n"
            f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)
