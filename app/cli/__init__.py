"""The ``rl-classroom`` command: ``rl-classroom [--host --port --workers]`` serves the app
(:mod:`app.cli.serve`); ``rl-classroom run ...`` runs one algorithm in the terminal
(:mod:`app.cli.run`)."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "run":
        from app.cli.run import run_cli

        # -h as --help, as every argparse command takes it.
        return run_cli(["--help" if a == "-h" else a for a in argv[1:]])
    from app.cli.serve import serve

    return serve(argv)
