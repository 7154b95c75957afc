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
    # Every module, the registry's environment and algorithm files included.
    code = ("import importlib, sys, pkgutil, rl_core, rl_core.core.protocol\n"
            "names = [m.name for m in pkgutil.walk_packages(rl_core.__path__, 'rl_core.')]\n"
            "assert 'rl_core.algorithms.sarsa' in names and 'rl_core.envs.frozenlake' in names\n"
            "[importlib.import_module(n) for n in names]\n"
            "assert rl_core.core.protocol.algorithms() and rl_core.core.protocol.environments()\n"
            f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_no_algorithm_file_imports_another():
    """What algorithms share lives in their family's package (rl_core/dp, modelfree, bandits):
    an algorithm file is its box, read alone."""
    root = pathlib.Path(rl_core.__file__).parent / "algorithms"
    files = [p for p in root.glob("*.py") if p.name != "__init__.py"]
    assert len(files) > 10
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for name in names:
                assert not name.startswith("rl_core.algorithms"), f"{path.name} imports {name}"
