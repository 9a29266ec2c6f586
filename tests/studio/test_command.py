"""``visionfit studio``: the sub-command through add_parser/run, and serve() from Python."""

from __future__ import annotations

import argparse
import builtins
import os
import signal
import socket
import subprocess
import sys

import httpx
import pytest

from visionfit.errors import VisionfitError
from visionfit.studio import command, serve

from .conftest import ROOT, SAMPLES

RUN_STUDIO = ("import argparse, sys\n"
              "from visionfit.studio import command\n"
              "parser = argparse.ArgumentParser(prog='visionfit')\n"
              "command.add_parser(parser.add_subparsers(dest='command', required=True))\n"
              "args = parser.parse_args(sys.argv[1:])\n"
              "sys.exit(args.func(args))\n")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="visionfit")
    command.add_parser(p.add_subparsers(dest="command", required=True))
    return p


def test_the_sub_command_and_its_defaults():
    args = parser().parse_args(["studio"])
    assert (args.files, args.host, args.port, args.no_browser) == ([], "127.0.0.1", None, False)
    assert args.func is command.run
    args = parser().parse_args(["studio", "a.txt", "b.png", "--port", "9000", "--host", "0.0.0.0", "--no-browser"])
    assert (args.files, args.host, args.port, args.no_browser) == (["a.txt", "b.png"], "0.0.0.0", 9000, True)


def _start(*argv):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-c", RUN_STUDIO, "studio", *map(str, argv)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def test_the_command_prints_its_address_with_the_token_serves_and_stops_on_ctrl_c():
    proc = _start(SAMPLES / "points" / "ptsesp2.txt", "--port", "0", "--no-browser")
    try:
        line = proc.stdout.readline()
        assert line.startswith("visionfit studio is running at http://127.0.0.1:")
        url = line.split(" at ", 1)[1].strip()
        assert "?token=" in url
        base, token = url.split("/?token=")
        session = httpx.get(f"{base}/api/session", headers={"X-Studio-Token": token}, timeout=30).json()
        assert session["files"][0]["kind"] == "points" and len(session["files"][0]["points"]) > 5
        assert httpx.get(f"{base}/api/session", timeout=30).status_code == 401
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "stopped" in out and "Traceback" not in err


def test_another_host_warns_that_other_machines_can_reach_it():
    proc = _start("--host", "0.0.0.0", "--port", "0", "--no-browser", ROOT / "missing.txt")
    try:
        assert proc.stdout.readline().startswith("visionfit studio is running at")
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    assert "warning: the studio listens on 0.0.0.0: other machines" in err
    assert "missing.txt: cannot read the point file" in err
    assert proc.returncode == 0


def test_serve_returns_the_address_and_a_handle_that_stops_it():
    url, handle = serve(port=0)
    base, token = url.split("/?token=")
    assert httpx.get(f"{base}/api/session", headers={"X-Studio-Token": token}).status_code == 200
    handle.stop()
    assert not handle.running
    with pytest.raises(httpx.ConnectError):
        httpx.get(f"{base}/api/session", headers={"X-Studio-Token": token}, timeout=2)


def test_a_port_in_use_is_an_error_in_words():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        with pytest.raises(VisionfitError, match=f"cannot listen on 127.0.0.1:{port}: the port is in use"):
            serve(port=port)


def test_without_the_extra_the_command_says_how_to_install_it(monkeypatch):
    real_import = builtins.__import__

    def no_fastapi(name, *args, **kwargs):
        if name.split(".")[0] in ("fastapi", "uvicorn"):
            raise ImportError(f"No module named {name!r}", name=name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_fastapi)
    with pytest.raises(VisionfitError, match=r"pip install 'visionfit\[studio\]'"):
        command.run(parser().parse_args(["studio", "--no-browser"]))


def test_connections_have_nagles_algorithm_off():
    """asyncio sets TCP_NODELAY only on sockets whose protocol says TCP; without it every answer
    on a kept-alive connection (the browser's) waited about 40 ms for a delayed ACK."""
    url, handle = serve(port=0)
    try:
        assert handle._socket.proto == socket.IPPROTO_TCP
        base, token = url.split("/?token=")
        with httpx.Client(headers={"X-Studio-Token": token}) as client:
            assert client.get(f"{base}/api/session").status_code == 200
    finally:
        handle.stop()


def test_without_a_browser_ci_fails_and_elsewhere_the_tests_skip(monkeypatch):
    from .conftest import _no_browser

    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI must run the browser tests, but no Chromium"):
        _no_browser("no Chromium found")
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception, match="no Chromium found"):
        _no_browser("no Chromium found")
