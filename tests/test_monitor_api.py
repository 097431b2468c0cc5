"""The monitor from a script (issue 25, item 7) and its clean stop (issue 24, item 1).

A headless ``run --serve`` session is stepped and read with ``curl`` alone, every JSON reply
has ``"api": 1``, ``--exit-when-done`` ends with the run, and Ctrl-C ends a served run at any
moment with exit 130, the one line ``interrupted``, no traceback and the port closed.
"""

from __future__ import annotations

import json
import shutil
import signal
import socket
import subprocess
import time

import pytest

from tests.conftest import TASKS
from tests.monitor_client import Served, call, get, post

CURL = shutil.which("curl")


def _curl(*args: str) -> str:
    assert CURL is not None
    done = subprocess.run([CURL, "-sS", "--fail-with-body", *args], capture_output=True,
                          text=True, timeout=20, check=True)  # fmt: skip
    return done.stdout


@pytest.mark.skipif(CURL is None, reason="no curl on this machine")
def test_a_headless_session_is_stepped_and_read_with_curl_alone() -> None:
    with Served("run", str(TASKS / "pbig.yaml"), "--serve", "--paused") as s:
        url = s.url.rstrip("/")
        token = _curl(f"{url}/api/token")
        step = ["-X", "POST", "-H", "Content-Type: application/json", "-H",
                f"X-Ethobt-Token: {token}", "-d", '{"action": "step"}']  # fmt: skip
        ticks = [json.loads(_curl(*step, f"{url}/api/control"))["tick"] for _ in range(3)]
        assert ticks == [1, 2, 3]
        line = json.loads(_curl(f"{url}/api/tick/latest"))
        assert (line["api"], line["tick"], line["selected"]["dbm"]) == (1, 3, "move_to_box")
        assert line["dbms"]["pbig"]["V"][1] > 0
        info = json.loads(_curl(f"{url}/api/info"))
        assert info["status"]["paused"] and [d["dbm"] for d in info["switches"]] == ["move_to_box"]
        with pytest.raises(subprocess.CalledProcessError):  # no token: refused, not done
            _curl("-X", "POST", "-H", "Content-Type: application/json", "-d",
                  '{"action": "step"}', f"{url}/api/control")  # fmt: skip
        assert json.loads(_curl(f"{url}/api/tick/latest"))["tick"] == 3


def test_every_json_reply_carries_the_api_version() -> None:
    with Served("run", str(TASKS / "pbig.yaml"), "--serve", "--paused") as s:
        replies = [get(s, path) for path in ("/api/info", "/api/tick/latest", "/api/tick/0")]
        replies.append(post(s, "/api/control", {"action": "pause"})[1])
        replies.append(post(s, "/api/layout", {"sbm": "pbig"})[1])
        replies.append(post(s, "/api/control", [])[1])
        replies.append(json.loads(call(s, "GET", "/api/tick/7")[1]))  # not the latest: 404
        replies.append(json.loads(call(s, "GET", "/nowhere")[1]))
        with socket.create_connection(("127.0.0.1", s.port), timeout=10) as sock:
            sock.sendall(f"GET /api/events HTTP/1.1\r\nHost: 127.0.0.1:{s.port}\r\n\r\n".encode())
            data = b""
            while b"\n\n" not in data.split(b"data: ", 1)[-1]:
                data += sock.recv(65536)
        replies.append(json.loads(data.split(b"data: ", 1)[1].split(b"\n\n")[0]))
        assert [r["api"] for r in replies] == [1] * len(replies)


@pytest.mark.parametrize(("task", "code", "verdict"), [("pbig.yaml", 0, "success")])
def test_exit_when_done_ends_with_the_run_and_its_exit_status(
    task: str, code: int, verdict: str
) -> None:
    with Served("run", str(TASKS / task), "--serve", "--speed", "0", "--exit-when-done") as s:
        s.proc.wait(timeout=30)
        status, out, err = s.stop()
    assert status == code and f"{verdict}: " in out
    assert "Traceback" not in err and "interrupted" not in err


def test_exit_when_done_needs_serve() -> None:
    from typer.testing import CliRunner

    from cli import app

    result = CliRunner().invoke(app, ["run", str(TASKS / "pbig.yaml"), "--exit-when-done"])
    assert result.exit_code == 2 and "--exit-when-done needs --serve" in result.output


def _streams(s: Served, n: int) -> list[socket.socket]:
    """``n`` clients reading the event stream, each having had its first event."""
    socks = []
    for _ in range(n):
        sock = socket.create_connection(("127.0.0.1", s.port), timeout=10)
        sock.sendall(f"GET /api/events HTTP/1.1\r\nHost: 127.0.0.1:{s.port}\r\n\r\n".encode())
        data = b""
        while b"data: " not in data:
            data += sock.recv(65536)
        socks.append(sock)
    return socks


CASES = {
    "paused, 10 event streams": (["--paused"], 10),
    "paced at 0.5 ticks/s, unfinished, 2 event streams": (["--speed", "0.5"], 2),
    "paced, no client": (["--speed", "1"], 0),
    "the run ended, still serving": (["--speed", "0"], 1),
}


SIGNALS = [(case, signal.SIGINT) for case in CASES] + [
    ("paced at 0.5 ticks/s, unfinished, 2 event streams", signal.SIGTERM)
]


@pytest.mark.parametrize(("case", "sig"), SIGNALS, ids=[f"{c}-{s.name}" for c, s in SIGNALS])
def test_a_signal_ends_a_served_run_cleanly_with_exit_130(case: str, sig: signal.Signals) -> None:
    args, clients = CASES[case]
    with Served("run", str(TASKS / "pbig.yaml"), "--serve", *args) as s:
        socks = _streams(s, clients)
        if "ended" in case:
            deadline = time.monotonic() + 20
            while not get(s, "/api/info")["status"]["finished"]:  # type: ignore[index]
                assert time.monotonic() < deadline
                time.sleep(0.05)
        closed = s.port_closed_after(sig)
        start = time.monotonic()
        status, out, err = s.stop(sig)
        exited = closed + time.monotonic() - start
        for sock in socks:
            sock.close()
    assert status == 130 and err.rstrip().endswith("interrupted"), err
    assert "Traceback" not in err and "Cancel" not in err and "ERROR" not in err, err
    lines = err.splitlines()
    assert lines[0].startswith("monitor: http://127.0.0.1:"), err  # a whole line, and first
    if "ended" in case:
        assert lines[1].startswith("the run ended (success: goal of 'pbig' reached"), err
    # the port closes at once; the exit follows Python's own clean-up (0.7 s after a plain
    # run's verdict at load 11 on this machine), so it gets more room
    assert closed < 2.0 and exited < 5.0, f"port closed after {closed:.2f} s, exit {exited:.2f} s"


def test_ctrl_c_in_a_replay_is_exit_130_too(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from typer.testing import CliRunner

    from cli import app

    trace = tmp_path / "t.jsonl"
    assert (
        CliRunner().invoke(app, ["run", str(TASKS / "pbig.yaml"), "--trace", str(trace)]).exit_code
        == 0
    )
    with Served("replay", str(trace)) as s:
        assert get(s, "/api/tick/latest")["tick"] == get(s, "/api/info")["ticks"] - 1  # type: ignore[operator]
        status, _, err = s.stop()
    assert status == 130 and "Traceback" not in err and err.rstrip().endswith("interrupted")
