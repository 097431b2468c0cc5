"""Fuzzing the monitor's API bodies (issue 24, items 1 and 5): hypothesis, seeded.

Generated bodies (any JSON value, near-miss control and layout requests, deep nesting, raw
bytes) go to ``POST /api/control`` and ``POST /api/layout`` of a live app, called in-process
through ASGI with the page's headers. Each reply must be 200, 400 or 413 with a JSON body
``{"api": 1, ...}`` that names the error when it is not 200: never a 500, never an exception.
The suite runs 150 examples; ``ETHOBT_FUZZ_EXAMPLES=10000 pytest tests/test_fuzz_monitor_api.py``
runs 10,000 (docs/monitor.md).
"""

from __future__ import annotations

import asyncio
import json
import os
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ethobt import Interpreter, load_task
from ethobt.monitor.live import LiveMonitor, RunControl
from ethobt.monitor.server import MonitorApp, live_app
from ethobt.sims.kinematic import KinematicWorld
from ethobt.traces.writer import TraceSource
from tests.conftest import TASKS

EXAMPLES = int(os.environ.get("ETHOBT_FUZZ_EXAMPLES", "150"))
PORT = 8765


def _app() -> MonitorApp:
    loaded = load_task(TASKS / "pbig.yaml")
    control = RunControl()
    monitor = LiveMonitor(TraceSource(), control, loaded.task)
    Interpreter(loaded.task).run(KinematicWorld(), max_steps=3, observers=[monitor])
    app = live_app(monitor, control)
    app.guard.port = PORT
    return app


APP = _app()


async def _post(path: str, body: bytes) -> tuple[int, bytes]:
    headers = [
        (b"host", f"127.0.0.1:{PORT}".encode()),
        (b"origin", f"http://127.0.0.1:{PORT}".encode()),
        (b"content-type", b"application/json"),
        (b"x-ethobt-token", APP.guard.token.encode()),
        (b"content-length", str(len(body)).encode()),
    ]
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1",
             "method": "POST", "scheme": "http", "path": path, "raw_path": path.encode(),
             "query_string": b"", "root_path": "", "headers": headers,
             "server": ("127.0.0.1", PORT), "client": ("127.0.0.1", 50000)}  # fmt: skip
    chunks = [{"type": "http.request", "body": body, "more_body": False}]
    out: list[dict[str, Any]] = []

    async def receive() -> dict[str, Any]:
        return chunks.pop(0) if chunks else {"type": "http.disconnect"}

    async def send(message: dict[str, Any]) -> None:
        out.append(message)

    await APP(scope, receive, send)
    status = next(m["status"] for m in out if m["type"] == "http.response.start")
    return status, b"".join(m.get("body", b"") for m in out if m["type"] == "http.response.body")


def check(path: str, body: bytes) -> int:
    """The status of one request, after checking the reply's shape."""
    status, raw = asyncio.run(_post(path, body))
    assert status in (200, 400, 413), (status, raw[:300])
    reply = json.loads(raw)
    assert reply["api"] == 1
    if status != 200:
        assert isinstance(reply["error"], str) and reply["error"]
    return status


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=10), inner, max_size=5)
    ),
    max_leaves=30,
)
numbers = st.integers(-(10**30), 10**30) | st.floats() | st.sampled_from([0, 0.1, 1000, 1e-300])
control_like = st.fixed_dictionaries(
    {"action": st.sampled_from(["pause", "resume", "step", "speed", "", "x"]) | json_values},
    optional={"speed": numbers | json_values, "extra": json_values},
)
layout_like = st.fixed_dictionaries(
    {"sbm": st.sampled_from(["pbig", "", "nope"]) | json_values},
    optional={"collapsed": st.lists(numbers, max_size=8) | json_values},
)
bodies = (
    (json_values | control_like | layout_like).map(lambda v: json.dumps(v).encode())
    | st.binary(max_size=200)
    | st.integers(0, 20_000).map(lambda n: b"[" * n + b"]" * n)
    | st.integers(0, 20_000).map(lambda n: b'{"a":' * n + b"1" + b"}" * n)
)


@settings(max_examples=EXAMPLES, derandomize=True, database=None, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(path=st.sampled_from(["/api/control", "/api/layout"]), body=bodies)
def test_no_api_body_gives_a_500_or_an_exception(path: str, body: bytes) -> None:
    check(path, body)


def test_the_fuzz_target_does_accept_good_bodies() -> None:
    assert check("/api/control", b'{"action": "speed", "speed": 5}') == 200
    assert check("/api/layout", b'{"sbm": "pbig", "collapsed": [2]}') == 200
    assert check("/api/layout", b'{"sbm": "pbig", "collapsed": [' + b"1," * 600_000 + b"1]}") == 413
