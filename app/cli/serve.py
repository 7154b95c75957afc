"""``rl-classroom`` (no subcommand): start the server, on one worker or several."""

from __future__ import annotations

import argparse
import errno
import ipaddress
import os
import shutil
import signal
import socket
import sys
import tempfile
import time
from contextlib import suppress

ALL_INTERFACES = ("0.0.0.0", "::", "")
# A class's event streams never end by themselves: on Ctrl-C a server gives open requests this
# long, then closes them (rather than waiting for every student to leave).
GRACE_SECONDS = 3


def port_number(text: str) -> int:
    """An argparse type: a TCP port, 1 to 65535."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number (1 to 65535)") from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{port} is not a port number (1 to 65535)")
    return port


def positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n} must be at least 1")
    return n


def check_bind(host: str, port: int) -> str | None:
    """Why ``host:port`` cannot be served (None if it can), found by binding it as uvicorn
    will (SO_REUSEADDR, so a port left in TIME_WAIT by a stopped server counts as free)."""
    try:
        infos = socket.getaddrinfo(host or None, port, type=socket.SOCK_STREAM,
                                   flags=socket.AI_PASSIVE)
    except socket.gaierror as e:
        return f"cannot find the address {host!r} ({e.strerror})"
    address_family, kind, proto, _, address = infos[0]
    with socket.socket(address_family, kind, proto) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(address)
        except OSError as e:
            if e.errno == errno.EADDRINUSE:
                return (f"port {port} is already in use on {host} (is RL Classroom already "
                        f"running? then open it; or choose another port with --port)")
            if e.errno == errno.EACCES:
                return (f"port {port} needs administrator rights on this system; "
                        f"choose one above 1023 with --port")
            if e.errno == errno.EADDRNOTAVAIL:
                return f"{host} is not an address of this machine"
            return f"cannot listen on {host}:{port} ({e.strerror})"
    return None


def lan_addresses() -> list[str]:
    """This machine's IPv4 addresses on its networks, for students' laptops to open.

    Only local look-ups: the host name's addresses, and the source address the routing table
    picks for a connected UDP socket (connecting a UDP socket sends no packet)."""
    found: list[str] = []
    try:
        found += [info[4][0] for info in socket.getaddrinfo(
            socket.gethostname(), None, socket.AF_INET, socket.SOCK_STREAM)]
    except OSError:
        pass
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
        try:
            udp.connect(("192.0.2.1", 9))  # TEST-NET-1 (RFC 5737): only a route look-up
            found.append(udp.getsockname()[0])
        except OSError:  # no route: no network
            pass
    usable = []
    for text in found:
        ip = ipaddress.ip_address(text)
        if not (ip.is_loopback or ip.is_unspecified or ip.is_link_local) and text not in usable:
            usable.append(text)
    return usable


def url(host: str, port: int) -> str:
    return f"http://[{host}]:{port}/" if ":" in host else f"http://{host}:{port}/"


def where_to_open(host: str, port: int) -> str:
    """What to open, for the teacher on this machine and, bound to every interface, for
    students on the same network."""
    if host in ("127.0.0.1", "localhost", "::1"):
        return f"RL Classroom: open {url('localhost', port)} in your browser"
    if host not in ALL_INTERFACES:
        return f"RL Classroom: open {url(host, port)} in your browser"
    lines = [f"RL Classroom: on this machine open {url('localhost', port)}"]
    addresses = lan_addresses()
    if addresses:
        lines += ["  students on the same network open " +
                  " or ".join(url(a, port) for a in addresses)]
    else:
        lines += ["  (no network address found: this machine seems not to be on a network, "
                  "so only this machine can open it)"]
    return "\n".join(lines)


def serve(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="rl-classroom", description=(
        "Start the RL Classroom server. 'rl-classroom run --help' runs an algorithm headless."))
    parser.add_argument("--host", default="127.0.0.1", help=(
        "address to bind (default 127.0.0.1, this machine only; 0.0.0.0 lets students on the "
        "same network connect)"))
    parser.add_argument("--port", type=port_number, default=8000, help="port (default 8000)")
    parser.add_argument("--workers", type=positive, default=1,
                        help="worker processes (default 1)")
    parser.add_argument("--reload", action="store_true", help="restart on code changes")
    args = parser.parse_args(argv)

    problem = check_bind(args.host, args.port)
    if problem:
        print(f"rl-classroom: error: {problem}", file=sys.stderr)
        return 1
    remove_stale_recordings()  # of a command killed before it could remove its own
    import uvicorn

    print(where_to_open(args.host, args.port), flush=True)
    reload = {}
    if args.reload:  # watch the code, wherever the command is started from
        from pathlib import Path

        import rl_core
        from app.paths import STATIC_DIR, TEMPLATES_DIR

        dirs = [Path(__file__).parent.parent, Path(rl_core.__file__).parent, TEMPLATES_DIR,
                STATIC_DIR]
        reload = {"reload": True, "reload_dirs": [str(d) for d in dirs]}
    from app.serving import HeaderTimeoutH11Protocol  # a deadline for request headers

    if args.reload or args.workers == 1:
        uvicorn.run("app.main:app", host=args.host, port=args.port,
                    http=HeaderTimeoutH11Protocol, log_level="info",
                    timeout_graceful_shutdown=GRACE_SECONDS, **reload)
        return 0
    return serve_workers(args.host, args.port, args.workers)


def listening_socket(host: str, port: int) -> socket.socket:
    """A socket listening on ``host:port``, for the command to accept the workers' connections
    on."""
    address_family, kind, proto, _, address = socket.getaddrinfo(
        host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)[0]
    sock = socket.socket(address_family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if address_family == socket.AF_INET6:
        sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 0)
    sock.bind(address)
    sock.listen(2048)
    sock.setblocking(False)
    return sock


PR_SET_PDEATHSIG = 1  # linux/prctl.h
ORPHAN_GRACE_SECONDS = 5.0  # an orphaned worker's time to close its connections, then it exits


def end_with_parent(parent: int) -> None:
    """End this worker when ``parent`` (the command) dies, even by SIGKILL, rather than go on
    serving with nobody to restart or stop it: on Linux the kernel sends SIGTERM at once
    (PR_SET_PDEATHSIG); everywhere, a thread that sees the parent gone sends it too and, if
    the worker has not ended ORPHAN_GRACE_SECONDS later, ends it."""
    import ctypes
    import threading

    with suppress(OSError, AttributeError):  # not Linux: the thread alone
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGTERM)  # uvicorn's own shutdown
        time.sleep(ORPHAN_GRACE_SECONDS)
        os._exit(1)
    threading.Thread(target=watch, name="rl-parent-watch", daemon=True).start()


def run_worker(channel: socket.socket, index: int, closed, host: str, port: int,
               parent: int) -> None:
    """One worker process: uvicorn serving the connections ``parent`` (the command) hands it
    over ``channel``, while ``parent`` lives, counting those it has closed in
    ``closed[index]``."""
    end_with_parent(parent)
    import uvicorn

    from app import serving

    serving.closed = (closed, index)
    config = uvicorn.Config("app.main:app", host=host, port=port,
                            http=serving.HeaderTimeoutH11Protocol, log_level="info",
                            timeout_graceful_shutdown=GRACE_SECONDS)
    serving.HandedServer(config, channel).run()


RECORDINGS_PREFIX = "rl-classroom-recordings-"  # then the command's PID: its owner


def remove_stale_recordings(root: str | None = None) -> None:
    """Remove the recordings directories (in ``root``, the temporary directory by default)
    that this user's commands left when they were killed: those whose owner PID is gone. (A
    PID taken again by another process keeps its directory: nothing depends on it.)"""
    root = root or tempfile.gettempdir()
    try:
        found = list(os.scandir(root))
    except OSError:
        return
    for entry in found:
        owner = entry.name.removeprefix(RECORDINGS_PREFIX).split("-", 1)[0]
        if not (entry.name.startswith(RECORDINGS_PREFIX) and owner.isascii()
                and owner.isdigit()):
            continue
        with suppress(OSError):
            if (not entry.is_dir(follow_symlinks=False)
                    or entry.stat(follow_symlinks=False).st_uid != os.getuid()):
                continue
            try:
                os.kill(int(owner), 0)
                continue  # alive (a process of ours)
            except PermissionError:
                continue  # alive (another user's)
            except ProcessLookupError:
                shutil.rmtree(entry.path, ignore_errors=True)


STARTING_SECONDS = 10.0  # a worker that dies sooner than this after starting is not restarted


def serve_workers(host: str, port: int, workers: int) -> int:
    """``workers`` processes serving the connections this command accepts: each new one goes
    to the worker with the fewest open (:func:`hand_over`), so a class arriving at once is
    split evenly between them (the kernel's spread over a listening socket per worker, by a
    hash of each connection's addresses, is uneven: 165 and 135 of 300; and one socket shared
    by all hands most connections to whichever worker is awake). The workers share their
    recordings of finished runs through a temporary directory, removed at the end. A worker
    that dies is started again (connections handed to it meanwhile wait in its channel);
    Ctrl-C (or SIGTERM) stops them all."""
    import multiprocessing
    import selectors

    spawn = multiprocessing.get_context("spawn")  # the workers import this same code afresh
    shared = None
    if not os.environ.get("RLC_RECORDINGS_DIR"):
        shared = tempfile.mkdtemp(prefix=f"{RECORDINGS_PREFIX}{os.getpid()}-")
        os.environ["RLC_RECORDINGS_DIR"] = shared  # inherited by the workers
    listener = listening_socket(host, port)
    # Each worker's channel (this end, the worker's end) and its count of closed connections.
    channels = [socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM) for _ in range(workers)]
    for mine, _ in channels:
        mine.setblocking(False)
    closed = spawn.RawArray("q", workers)
    given = [0] * workers  # connections handed to each worker
    stopping: list[int] = []
    failed = 0

    def stop(signum, frame) -> None:
        stopping.append(signum)
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)

    def start(i: int):
        proc = spawn.Process(target=run_worker, name="rl-worker", args=(
            channels[i][1], i, closed, host, port, os.getpid()))
        proc.start()
        proc.started = time.monotonic()
        given[i] = closed[i]  # (a worker that died took its connections with it)
        return proc
    procs = [start(i) for i in range(workers)]
    selector = selectors.DefaultSelector()
    selector.register(listener, selectors.EVENT_READ)
    try:
        while not stopping:
            if selector.select(timeout=0.2):
                hand_over(listener, [mine for mine, _ in channels], given, closed)
            for i, proc in enumerate(procs):
                if proc.is_alive() or stopping:
                    continue
                if time.monotonic() - proc.started < STARTING_SECONDS:
                    print(f"rl-classroom: error: a worker stopped while starting (exit code "
                          f"{proc.exitcode}); see its messages above", file=sys.stderr)
                    stopping.append(0)
                    failed = 1
                    break
                print(f"rl-classroom: worker {proc.pid} stopped (exit code {proc.exitcode}); "
                      "starting another", file=sys.stderr, flush=True)
                procs[i] = start(i)
    finally:
        selector.close()
        listener.close()  # no more connections: the workers finish theirs
        for proc in procs:  # (a Ctrl-C in the terminal reached them too: this is the same)
            if proc.is_alive():
                proc.terminate()
        deadline = time.monotonic() + 10
        for proc in procs:
            proc.join(max(0.1, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join()
        for pair in channels:
            for end in pair:
                end.close()
        if shared:
            shutil.rmtree(shared, ignore_errors=True)
            del os.environ["RLC_RECORDINGS_DIR"]
    return failed


def hand_over(listener: socket.socket, channels: list[socket.socket], given: list[int],
              closed) -> int:
    """Accept the connections waiting on ``listener`` and hand each to the worker with the
    fewest open (``given[i] - closed[i]``; those tied in turn, so one client's requests one
    after another go to each worker), over its channel, or the next fewest if that one's
    channel is full (a worker starting or stuck). How many were handed."""
    handed = 0
    while True:
        try:
            conn, _ = listener.accept()
        except (BlockingIOError, InterruptedError):
            return handed
        except OSError:  # out of descriptors, say: the rest wait in the queue
            return handed
        with conn:  # (the worker has its own descriptor once it is sent)
            n, turn = len(channels), sum(given)
            for i in sorted(range(n), key=lambda i: (given[i] - closed[i], (i - turn) % n)):
                try:
                    socket.send_fds(channels[i], [b"c"], [conn.fileno()])
                except OSError:  # full (or its worker is being restarted)
                    continue
                given[i] += 1
                handed += 1
                break
