import json

from app.cli import main


def test_run_prints_values_and_arrows(capsys):
    assert main(["run", "--env", "gridworld", "--preset", "sb-4x4", "--algorithm",
                 "value_iteration", "--gamma", "1"]) == 0
    out = capsys.readouterr().out
    assert "converged" in out and "-3.00" in out and "\u2190" in out and "G" in out


def test_run_json_and_frames(capsys):
    assert main(["run", "--algorithm", "policy_evaluation", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "converged"
    assert main(["run", "--max-sweeps", "2", "--frames"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert lines[0]["event"] == "meta" and lines[-1]["event"] == "done" and len(lines) == 4


def test_run_bad_parameter_says_which(capsys):
    assert main(["run", "--gamma", "3"]) == 2
    assert "gamma must be" in capsys.readouterr().err


def test_run_help_lists_the_algorithms_options(capsys):
    assert main(["run", "--env", "gridworld", "--algorithm", "sarsa", "--help"]) == 0
    assert "--alpha" in capsys.readouterr().out


def connections_of(pid, port, peers):
    """How many of the TCP connections to ``port`` from the local ports ``peers`` the process
    ``pid`` holds (its descriptors whose socket the kernel's tables list with those ends)."""
    import os

    inodes = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            with open(table) as f:
                rows = f.read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            fields = row.split()
            local, remote, inode = fields[1], fields[2], fields[9]
            if (int(local.rsplit(":", 1)[1], 16) == port
                    and int(remote.rsplit(":", 1)[1], 16) in peers):
                inodes.add(inode)
    count = 0
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except FileNotFoundError:  # closed between the listing and the look
            continue
        count += link.startswith("socket:[") and link[8:-1] in inodes
    return count


def test_workers_split_a_class_evenly_share_recordings_and_stop_together():
    import glob
    import os
    import signal
    import socket
    import subprocess
    import time

    import httpx

    from .live import process

    before = set(glob.glob("/tmp/rl-classroom-recordings-*"))
    with process("app.cli", "--port", "{port}", "--workers", "2") as (proc, port):
        out = subprocess.run(["pgrep", "-P", str(proc.pid), "-f", "spawn_main"],
                             capture_output=True, text=True).stdout
        workers = [int(p) for p in out.split()]
        assert len(workers) == 2
        # Forty students connect at once: the command hands each to the worker with the
        # fewest open, 20 each (not whichever is awake all of them, nor a hash's 24 and 16).
        held = [socket.create_connection(("127.0.0.1", port)) for _ in range(40)]
        peers = {s.getsockname()[1] for s in held}
        for _ in range(300):  # until both have taken theirs (one may still be starting)
            taken = [connections_of(w, port, peers) for w in workers]
            if sum(taken) >= 40:
                break
            time.sleep(0.1)
        for s in held:
            s.close()
        # (+-1: the start's readiness check may be open on one still)
        assert sum(taken) == 40 and max(taken) - min(taken) <= 2, taken
        query = {"env": "gridworld", "preset": "cliff", "algorithm": "sarsa", "episodes": 20}
        done = [httpx.get(f"http://127.0.0.1:{port}/api/runs/stream", params=query,
                          timeout=30).text.rsplit("data: ", 1)[1] for _ in range(8)]
        # computed once, on one worker
        assert sum('"recorded":true' in d for d in done) == 7, done
        made = set(glob.glob("/tmp/rl-classroom-recordings-*")) - before
        assert len(made) == 1, (made, before)
        (shared,) = made
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C in the terminal: the whole group
        assert proc.wait(timeout=15) == 0
        assert not any(alive(w) for w in workers)
        assert not os.path.exists(shared)  # the recordings directory is removed


def test_a_connection_goes_to_the_worker_with_the_fewest_open():
    # Worker 0 holds 3 open (5 handed, 2 closed), worker 1 none: the next three go to 1, then
    # one each in turn (ties too); a channel that cannot take one (its worker gone) passes
    # it on.
    import socket

    from app.cli.serve import hand_over

    listener = socket.create_server(("127.0.0.1", 0))
    listener.setblocking(False)
    channels = [socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM) for _ in range(2)]
    for mine, _ in channels:
        mine.setblocking(False)
    given, closed = [5, 0], [2, 0]
    clients = []

    def connect(n):
        for _ in range(n):
            clients.append(socket.create_connection(listener.getsockname()))
        import time
        time.sleep(0.05)  # (in the listener's queue)
        return hand_over(listener, [mine for mine, _ in channels], given, closed)

    def taken(i):
        theirs = channels[i][1]
        theirs.setblocking(False)
        n = 0
        while True:
            try:
                _, fds, _, _ = socket.recv_fds(theirs, 16, 1)
            except BlockingIOError:
                return n
            for fd in fds:
                socket.socket(fileno=fd).close()
            n += len(fds)

    try:
        assert connect(5) == 5
        assert given == [6, 4] and (taken(0), taken(1)) == (1, 4)
        channels[1][1].close()  # worker 1's end is gone
        assert connect(2) == 2
        assert given == [8, 4] and taken(0) == 2
        closed[:] = [8, 4]  # all closed: one each in turn
        channels[1] = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
        channels[1][0].setblocking(False)
        assert connect(4) == 4
        assert given == [10, 6] and (taken(0), taken(1)) == (2, 2)
    finally:
        for c in clients:
            c.close()
        listener.close()
        for mine, theirs in channels:
            mine.close()
            theirs.close()


def alive(pid):
    """Whether ``pid`` runs (a zombie, ended but not yet reaped, does not)."""

    try:
        with open(f"/proc/{pid}/status") as f:
            return "zombie" not in f.read()
    except OSError:
        return False


def test_killing_the_command_ends_its_workers_and_the_next_start_cleans_up():
    # kill -9 of `rl-classroom --workers 2`: its workers (and multiprocessing's resource
    # tracker) end within seconds rather than go on serving unwatched, the port is free, and
    # the next start removes the recordings directory the killed command left.
    import glob
    import os
    import signal
    import subprocess
    import time

    import httpx

    from app.cli.serve import check_bind

    from .live import process

    with process("app.cli", "--port", "{port}", "--workers", "2") as (proc, port):
        children = [int(p) for p in subprocess.run(["pgrep", "-P", str(proc.pid)],
                                                   capture_output=True, text=True).stdout.split()]
        try:
            assert len(children) >= 2  # the workers (and the resource tracker, if any)
            (left,) = glob.glob(f"/tmp/rl-classroom-recordings-{proc.pid}-*")
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)
            deadline = time.monotonic() + 8
            while any(map(alive, children)) and time.monotonic() < deadline:
                time.sleep(0.1)
            assert not [pid for pid in children if alive(pid)]
            assert check_bind("127.0.0.1", port) is None  # nobody listens on it any more
        finally:
            os.killpg(proc.pid, signal.SIGKILL)  # (what was left: before the fix, everything)
    assert os.path.isdir(left)  # the killed command could not remove it
    with process("app.cli", "--port", str(port), "--workers", "2", port=port) as (again, _):
        assert httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=5).status_code == 200
        assert not os.path.exists(left)
        assert glob.glob(f"/tmp/rl-classroom-recordings-{again.pid}-*")  # its own
