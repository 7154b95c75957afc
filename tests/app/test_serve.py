"""The ``rl-classroom`` server command: clear errors before anything starts, and where to open."""

from __future__ import annotations

import ipaddress
import socket
import subprocess
import sys

import pytest
import uvicorn

from app.cli import main
from app.cli import serve as cli


@pytest.fixture
def no_server(monkeypatch):
    """uvicorn.run recorded, not run."""
    calls = []
    monkeypatch.setattr(uvicorn, "run", lambda *a, **k: calls.append((a, k)))
    return calls


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("port", ["99999", "0", "eighty"])
def test_bad_port_is_an_argparse_error_not_a_traceback(port):
    done = subprocess.run([sys.executable, "-m", "app.cli", "--port", port],
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "argument --port:" in done.stderr and "1 to 65535" in done.stderr
    assert "Traceback" not in done.stderr and "open http" not in done.stdout


def test_port_in_use_says_so_and_never_says_open(capsys, no_server):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["--port", str(port)]) == 1
    out, err = capsys.readouterr()
    assert "open" not in out and f"port {port} is already in use" in err
    assert not no_server


def test_free_port_prints_localhost_then_serves(capsys, no_server):
    port = free_port()
    assert main(["--port", str(port)]) == 0
    assert capsys.readouterr().out.strip() == (
        f"RL Classroom: open http://localhost:{port}/ in your browser")
    assert no_server[0][1]["port"] == port and no_server[0][1]["host"] == "127.0.0.1"


def test_all_interfaces_prints_the_lan_addresses_for_students(capsys, monkeypatch, no_server):
    monkeypatch.setattr(cli, "lan_addresses", lambda: ["192.168.1.20", "10.0.0.7"])
    port = free_port()
    assert main(["--host", "0.0.0.0", "--port", str(port)]) == 0
    out = capsys.readouterr().out
    assert f"on this machine open http://localhost:{port}/" in out
    assert (f"students on the same network open http://192.168.1.20:{port}/ or "
            f"http://10.0.0.7:{port}/") in out


def test_all_interfaces_without_a_network_says_so(capsys, monkeypatch, no_server):
    monkeypatch.setattr(cli, "lan_addresses", lambda: [])
    assert main(["--host", "0.0.0.0", "--port", str(free_port())]) == 0
    assert "only this machine can open it" in capsys.readouterr().out


def test_lan_addresses_are_this_machines_and_send_nothing(monkeypatch):
    sent = []
    real = socket.socket

    class Watched(real):
        def send(self, *a):
            sent.append(a)
            return super().send(*a)

        def sendto(self, *a):
            sent.append(a)
            return super().sendto(*a)

    monkeypatch.setattr(socket, "socket", Watched)
    addresses = cli.lan_addresses()
    assert not sent
    for text in addresses:
        ip = ipaddress.ip_address(text)
        assert ip.version == 4 and not ip.is_loopback and not ip.is_unspecified
        with real(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind((text, 0))  # an address of this machine, or bind fails


def test_run_dash_h_is_help():
    done = subprocess.run([sys.executable, "-m", "app.cli", "run", "-h"],
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stderr
    assert "usage: rl-classroom run" in done.stdout and "--algorithm" in done.stdout
