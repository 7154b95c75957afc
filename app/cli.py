"""The ``rl-classroom`` command: start the server, or run an algorithm headless."""

from __future__ import annotations

import argparse
import sys


def serve(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="rl-classroom", description=(
        "Start the RL Classroom server. 'rl-classroom run --help' runs an algorithm headless."))
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    parser.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--reload", action="store_true", help="restart on code changes")
    args = parser.parse_args(argv)
    import uvicorn

    host = "localhost" if args.host in ("127.0.0.1", "0.0.0.0") else args.host
    print(f"RL Classroom: open http://{host}:{args.port}/ in your browser", flush=True)
    reload = {}
    if args.reload:  # watch the code, wherever the command is started from
        from pathlib import Path

        import rl_core
        from app.paths import STATIC_DIR, TEMPLATES_DIR

        dirs = [Path(__file__).parent, Path(rl_core.__file__).parent, TEMPLATES_DIR, STATIC_DIR]
        reload = {"reload": True, "reload_dirs": [str(d) for d in dirs]}
    from app.serving import HeaderTimeoutH11Protocol  # a deadline for request headers

    uvicorn.run("app.main:app", host=args.host, port=args.port, http=HeaderTimeoutH11Protocol,
                workers=None if args.reload else args.workers, log_level="info", **reload)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "run":
        from app.headless import run_cli

        return run_cli(argv[1:])
    return serve(argv)


if __name__ == "__main__":
    raise SystemExit(main())
