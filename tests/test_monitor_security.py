"""The monitor as a local web app that only its user drives (issue 24, item 1; docs/monitor.md).

One paused live run serves every case: a foreign Host (DNS rebinding), cross-origin and
non-JSON state changes, a missing token, malformed and oversized bodies, bad speeds, too many
event streams, and the security headers. Each is refused with a 4xx or 5xx naming why, and
the run does not move. ``pytest tests/test_monitor_security.py`` reruns the tally.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from ethobt.monitor.api import MAX_BODY
from ethobt.monitor.server import MAX_STREAMS
from tests.conftest import TASKS
from tests.monitor_client import Served, call, get, post

STATIC = Path(__file__).resolve().parents[1] / "ethobt" / "monitor" / "static"


@pytest.fixture(scope="module")
def served() -> Iterator[Served]:
    with Served("run", str(TASKS / "pbig.yaml"), "--serve", "--paused") as s:
        yield s


def _tick(served: Served) -> object:
    status = get(served, "/api/info")["status"]
    assert isinstance(status, dict)
    return status["tick"]


@pytest.mark.parametrize(
    "host",
    [
        "evil.example",
        "evil.example:{port}",
        "127.0.0.1.evil.example:{port}",
        "127.0.0.1:1",
        "localhost",
        "",
        "127.0.0.1:{port}@evil.example",
    ],  # fmt: skip
)
@pytest.mark.parametrize(
    "path", ["/", "/api/info", "/api/token", "/api/events", "/static/monitor.js"]
)
def test_a_foreign_host_gets_400_and_no_data(served: Served, host: str, path: str) -> None:
    status, body, _ = call(served, "GET", path, host=host.format(port=served.port))
    assert status == 400
    assert b"Host" in body and b"pbig" not in body and served.token.encode() not in body


@pytest.mark.parametrize("host", ["127.0.0.1:{port}", "localhost:{port}", "[::1]:{port}"])
def test_the_bound_address_by_any_of_its_names_is_served(served: Served, host: str) -> None:
    status, body, _ = call(served, "GET", "/api/info", host=host.format(port=served.port))
    assert status == 200 and json.loads(body)["api"] == 1


@pytest.mark.parametrize(
    ("headers", "status"),
    [
        ({"Origin": "null"}, 403),
        ({"Origin": "http://evil.example"}, 403),
        ({"Origin": "http://127.0.0.1:1"}, 403),
        ({"Origin": "https://127.0.0.1:{port}"}, 403),
        ({"Origin": "http://127.0.0.1:{port}", "Sec-Fetch-Site": "cross-site"}, 403),
        ({"Content-Type": "text/plain"}, 415),
        ({"Content-Type": "application/x-www-form-urlencoded"}, 415),
        ({"Content-Type": "multipart/form-data; boundary=x"}, 415),
        ({"Content-Type": ""}, 415),
        ({"X-Ethobt-Token": ""}, 403),
        ({"X-Ethobt-Token": "guessed"}, 403),
    ],
)
@pytest.mark.parametrize("path", ["/api/control", "/api/layout"])
def test_a_state_change_from_elsewhere_is_refused_and_the_run_stays(
    served: Served, headers: dict[str, str], status: int, path: str
) -> None:
    before = _tick(served)
    sent = {k.replace("-", "_"): v.format(port=served.port) for k, v in headers.items()}
    got, reply = post(served, path, {"action": "step"}, **sent)
    assert (got, reply["api"]) == (status, 1) and reply["error"]
    time.sleep(0.05)
    assert _tick(served) == before


@pytest.mark.parametrize("origin", ["", "http://127.0.0.1:{port}", "http://localhost:{port}"])
def test_a_state_change_with_the_token_from_this_origin_or_no_browser_is_done(
    served: Served, origin: str
) -> None:
    before = _tick(served)
    status, reply = post(served, "/api/control", {"action": "step"},
                         Origin=origin.format(port=served.port))  # fmt: skip
    assert status == 200 and reply["tick"] == before + 1  # type: ignore[operator]


BAD_CONTROL = [
    b"[1, 2]",
    b"null",
    b'"step"',
    b"3",
    b"",
    b"{",
    b"\xff\xfe",
    b"[" * 10_000 + b"]" * 10_000,
    b'{"a":' * 5_000 + b"1" + b"}" * 5_000,
    b"{}",
    b'{"action": "rewind"}',
    b'{"action": ["step"]}',
    b'{"action": "step", "extra": 1}',
    b'{"action": "speed"}',
    b'{"action": "speed", "speed": NaN}',
    b'{"action": "speed", "speed": Infinity}',
    b'{"action": "speed", "speed": -Infinity}',
    b'{"action": "speed", "speed": -1}',
    b'{"action": "speed", "speed": 1e-300}',
    b'{"action": "speed", "speed": 1e300}',
    b'{"action": "speed", "speed": 1e999}',
    b'{"action": "speed", "speed": "5"}',
    b'{"action": "speed", "speed": true}',
    b'{"action": "step", "speed": 0.01}',
]


@pytest.mark.parametrize("body", BAD_CONTROL, ids=lambda b: repr(b[:40]))
def test_a_malformed_control_body_is_400_with_a_message(served: Served, body: bytes) -> None:
    before = get(served, "/api/info")["status"]
    status, reply = post(served, "/api/control", body)
    assert status == 400 and reply["api"] == 1 and isinstance(reply["error"], str)
    assert "Traceback" not in reply["error"] and len(reply["error"]) < 300
    assert get(served, "/api/info")["status"] == before  # neither moved nor re-paced


BAD_LAYOUT = [
    b'{"sbm": "pbig", "collapsed": Infinity}',
    b'{"sbm": "pbig", "collapsed": [Infinity]}',
    b'{"sbm": "pbig", "collapsed": ["1"]}',
    b'{"sbm": "pbig", "collapsed": [1.5]}',
    b'{"sbm": "pbig", "collapsed": [-1]}',
    b'{"sbm": "pbig", "collapsed": [4]}',
    b'{"sbm": "pbig", "collapsed": [99999999999999999999999]}',
    b'{"sbm": "nope"}',
    b'{"sbm": 1}',
    b'{"collapsed": []}',
    b'[{"sbm": "pbig"}]',
    b'{"sbm": "pbig", "collapsed": ' + b"[" * 3000 + b"]" * 3000 + b"}",
]


@pytest.mark.parametrize("body", BAD_LAYOUT, ids=lambda b: repr(b[:40]))
def test_a_malformed_layout_body_is_400_with_a_message(served: Served, body: bytes) -> None:
    status, reply = post(served, "/api/layout", body)
    assert status == 400 and reply["api"] == 1 and isinstance(reply["error"], str)


def test_a_good_layout_body_is_laid_out(served: Served) -> None:
    status, reply = post(served, "/api/layout", {"sbm": "pbig", "collapsed": [3]})
    assert status == 200 and reply["x"][:3] == [None, None, None]


def test_a_declared_300_mb_body_is_refused_before_it_is_read(served: Served) -> None:
    with socket.create_connection(("127.0.0.1", served.port), timeout=10) as sock:
        sock.sendall(
            f"POST /api/layout HTTP/1.1\r\nHost: 127.0.0.1:{served.port}\r\n"
            f"Content-Type: application/json\r\nX-Ethobt-Token: {served.token}\r\n"
            f"Content-Length: {300_000_000}\r\n\r\n".encode()
            + b"[" * 65536
        )
        reply = b""
        while b"bytes" not in reply and (part := sock.recv(65536)):
            reply += part  # the head, then the body
    assert reply.startswith(b"HTTP/1.1 413") and b"over 1000000 bytes" in reply


def test_an_undeclared_body_over_the_limit_is_refused_as_it_streams(served: Served) -> None:
    rss = _rss(served)
    got: list[bytes] = []
    with socket.create_connection(("127.0.0.1", served.port), timeout=10) as sock:
        reader = threading.Thread(target=lambda: got.append(sock.recv(65536)), daemon=True)
        reader.start()  # the reply comes while the body is still being sent
        sock.sendall(
            f"POST /api/layout HTTP/1.1\r\nHost: 127.0.0.1:{served.port}\r\n"
            f"Content-Type: application/json\r\nX-Ethobt-Token: {served.token}\r\n"
            "Transfer-Encoding: chunked\r\n\r\n".encode()
        )
        chunk = b"a" * 65536
        try:
            for _ in range(2 * MAX_BODY // len(chunk)):
                sock.sendall(b"%x\r\n%s\r\n" % (len(chunk), chunk))
        except OSError:
            pass  # the server answered and closed
        reader.join(10)
    assert got and got[0].startswith(b"HTTP/1.1 413")
    assert _rss(served) - rss < 20_000_000


def _rss(served: Served) -> int:
    status = Path(f"/proc/{served.proc.pid}/status").read_text()
    return (
        int(next(line for line in status.splitlines() if line.startswith("VmRSS")).split()[1])
        * 1024
    )


def _open_stream(served: Served) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", served.port), timeout=10)
    sock.sendall(f"GET /api/events HTTP/1.1\r\nHost: 127.0.0.1:{served.port}\r\n\r\n".encode())
    return sock


def test_more_event_streams_than_the_limit_get_503_until_one_closes(served: Served) -> None:
    streams = [_open_stream(served) for _ in range(MAX_STREAMS)]
    try:
        assert all(s.recv(4096).startswith(b"HTTP/1.1 200") for s in streams)
        status, body, _ = call(served, "GET", "/api/events")
        assert status == 503 and f"at most {MAX_STREAMS}".encode() in body
    finally:
        for sock in streams:
            sock.close()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:  # a closed stream is noticed within a poll or two
        with _open_stream(served) as sock:
            if sock.recv(4096).startswith(b"HTTP/1.1 200"):
                return
        time.sleep(0.1)
    pytest.fail("the closed streams were not let go")


@pytest.mark.parametrize("path", ["/", "/api/info", "/api/token", "/static/monitor.js", "/nope"])
def test_every_reply_forbids_inline_script_framing_and_sniffing(served: Served, path: str) -> None:
    _, _, headers = call(served, "GET", path)
    csp = headers["content-security-policy"]
    assert "script-src 'self'" in csp and "unsafe" not in csp
    assert "frame-ancestors 'none'" in csp and "default-src 'none'" in csp
    assert headers["x-content-type-options"] == "nosniff"


def test_the_page_has_no_inline_script_or_handler() -> None:
    html = (STATIC / "index.html").read_text()
    assert html.count("<script") == html.count('<script src="/static/') == 1
    assert " on" not in html.replace(" one", "").lower().replace("button", "")
    script = (STATIC / "monitor.js").read_text()
    assert "innerHTML" not in script and "eval(" not in script and "new Function" not in script


@pytest.mark.parametrize("serve", [[], ["--serve", "--exit-when-done", "--port", "0"]])
@pytest.mark.parametrize("speed", ["nan", "inf", "-inf", "-1", "1e-300", "1e9", "0.01"])
def test_a_bad_speed_on_the_command_line_is_exit_2_with_one_line(
    speed: str, serve: list[str]
) -> None:
    from typer.testing import CliRunner

    from cli import app

    result = CliRunner().invoke(app, ["run", str(TASKS / "pbig.yaml"), *serve, "--speed", speed])
    assert result.exit_code == 2
    assert "--speed must be 0 (no limit) or from 0.1 to 1000" in result.output
    assert "Traceback" not in result.output
