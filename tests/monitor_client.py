"""A monitor served by a real ``ethobt`` process on 127.0.0.1, and raw HTTP requests to it.

Shared by the monitor's security, API and fuzz tests: :class:`Served` starts ``ethobt ARGS
--port 0``, reads the address from stderr and stops the process with SIGINT (then kills it,
if it is still there); :func:`call` sends exactly the headers given (``http.client``), so that
a test can send a foreign ``Host`` or ``Origin``.
"""

from __future__ import annotations

import http.client
import json
import os
import select
import signal
import socket
import subprocess
import sys
import time
from types import TracebackType
from urllib.parse import urlsplit

from tests.conftest import ROOT


class Served:
    """``ethobt ARGS --port 0`` as a context manager: ``url``, ``port``, ``proc``, ``token``."""

    def __init__(self, *args: str, timeout: float = 30.0) -> None:
        self.args = args
        self.timeout = timeout
        self.stderr = ""
        self.url = ""
        self.port = 0
        self.token = ""

    def __enter__(self) -> Served:
        # The read has a deadline: a served run whose address line never comes fails the test
        # instead of hanging the suite. (Twice in fresh-clone CI runs the run's end note from
        # its own thread split the address line; ``ethobt.monitor.server.say`` now writes
        # whole lines and the note waits for the address.)
        self._start()
        if not self.url:
            self.stop()
            raise AssertionError(f"the monitor did not start: {self.stderr}")
        self.port = urlsplit(self.url).port or 80
        self.token = call(self, "GET", "/api/token")[1].decode()
        return self

    def _start(self) -> None:
        self.stderr, self.url = "", ""
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "cli", *self.args, "--port", "0"],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        assert self.proc.stderr is not None
        deadline = time.monotonic() + self.timeout
        fd, seen = self.proc.stderr.fileno(), b""
        while not self.url and time.monotonic() < deadline:
            ready, _, _ = select.select([fd], [], [], 0.2)
            chunk = os.read(fd, 65536) if ready else b""
            if not chunk and self.proc.poll() is not None:
                break
            seen += chunk
            *lines, rest = seen.split(b"\n")
            for line in lines:
                text = line.decode(errors="replace") + "\n"
                self.stderr += text
                if text.startswith("monitor: ") and not self.url:
                    self.url = text.split()[1]
            seen = rest
        self.stderr += seen.decode(errors="replace")

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> tuple[int, str, str]:
        """Send ``sig``, wait; (exit status, stdout, the rest of stderr)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
        self.stderr += err
        return self.proc.returncode, out, self.stderr

    def port_closed_after(self, sig: int = signal.SIGINT, limit: float = 10.0) -> float:
        """Send ``sig``; the seconds until the port refuses connections."""
        start = time.monotonic()
        self.proc.send_signal(sig)
        while time.monotonic() - start < limit:
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=1).close()
            except OSError:
                return time.monotonic() - start
            time.sleep(0.01)
        return limit

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()


def call(
    served: Served,
    method: str,
    path: str,
    body: bytes | None = None,
    headers: dict[str, str] | None = None,
    host: str | None = None,
) -> tuple[int, bytes, dict[str, str]]:
    """One request with exactly these headers (``Host`` the bound address unless ``host``):
    (status, body, headers in lower case)."""
    conn = http.client.HTTPConnection("127.0.0.1", served.port, timeout=10)
    try:
        conn.putrequest(method, path, skip_host=True, skip_accept_encoding=True)
        conn.putheader("Host", host if host is not None else f"127.0.0.1:{served.port}")
        for key, value in (headers or {}).items():
            conn.putheader(key, value)
        if body is not None:
            conn.putheader("Content-Length", str(len(body)))
        conn.endheaders(body)
        response = conn.getresponse()
        data = response.read()
        return response.status, data, {k.lower(): v for k, v in response.getheaders()}
    finally:
        conn.close()


def post(served: Served, path: str, body: object, **headers: str) -> tuple[int, dict[str, object]]:
    """A state change as the page makes it (JSON, the token); ``headers`` override (``_``
    for ``-`` in their names) and an empty value leaves a header out."""
    sent = {"Content-Type": "application/json", "X-Ethobt-Token": served.token}
    sent.update({k.replace("_", "-"): v for k, v in headers.items()})
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    status, raw, _ = call(served, "POST", path, data, {k: v for k, v in sent.items() if v})
    return status, json.loads(raw)


def get(served: Served, path: str) -> dict[str, object]:
    status, raw, _ = call(served, "GET", path)
    assert status == 200, raw
    reply: dict[str, object] = json.loads(raw)
    return reply
