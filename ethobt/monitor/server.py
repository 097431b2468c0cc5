"""The monitor's web application (starlette), served by uvicorn on 127.0.0.1 only.

Routes, the same for a live run and a replay: ``/`` the page (with its tick as text,
:mod:`~ethobt.monitor.snapshot`), ``/static/*`` its script and style (package data),
``/api/token`` the session's token, ``/api/info`` the trace header, the layout of every SBM's
in-tree (:mod:`ethobt.views.layout`), the switches and the path so far, ``/api/tick/latest``
and ``/api/tick/N``, ``POST /api/layout``. Live: ``/api/events`` streams server-sent events
(the latest tick as a trace line, new switches and path points, run status) and
``POST /api/control`` pauses, steps and sets the speed. All behind
:class:`~ethobt.monitor.guard.Guard`; the replies and bodies are :mod:`~ethobt.monitor.api`'s
(docs/monitor.md, "The JSON API").
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
import socket
import sys
import threading
from collections.abc import AsyncIterator, Callable, Iterator, Mapping, Sequence
from pathlib import Path
from types import FrameType
from typing import Literal, NotRequired, TypedDict

import uvicorn
from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import HTMLResponse, PlainTextResponse, Response, StreamingResponse
from starlette.routing import BaseRoute, Mount, Route
from starlette.staticfiles import StaticFiles

from ethobt.base.errors import EthobtError
from ethobt.monitor.api import API, BodyRefused, ControlBody, LayoutBody, read_body, refuse, reply
from ethobt.monitor.guard import Guard, Receive, Scope, Send
from ethobt.monitor.live import LiveMonitor, RunControl, Snapshotter
from ethobt.monitor.snapshot import EMPTY, PLACEHOLDER, render
from ethobt.traces.reader import Trace
from ethobt.traces.records import RunOutcome, TickLine, TraceFormatError, TraceHeader
from ethobt.traces.writer import dumps
from ethobt.views.layout import LayoutJson, layout_json, relayout, structure_layout

STATIC = Path(__file__).resolve().parent / "static"
#: How often an event stream looks for a new tick (seconds).
POLL = 0.1
_SAY = threading.Lock()  # one note at a time on stderr (see say)


class Status(TypedDict):
    """A live run's state for the page: paused, speed, the latest tick, and how it ended."""

    paused: bool
    speed: float
    tick: int | None
    finished: bool
    result: RunOutcome | None


class Described(TypedDict):
    """``/api/info``: the trace header, every SBM's layout, the switches and path so far."""

    mode: Literal["live", "replay"]
    header: TraceHeader
    layout: list[LayoutJson]
    ticks: NotRequired[int]  # replay
    switches: Sequence[Mapping[str, object]]
    path: list[tuple[float, float]]
    result: NotRequired[RunOutcome | None]  # replay
    status: NotRequired[Status]  # live


#: How many event streams may be open at once (a page holds one): more get 503.
MAX_STREAMS = 16
#: How long ``POST /api/control`` with ``step`` waits for the tick it makes (seconds).
STEP_WAIT = 2.0
#: With ``--exit-when-done``: how long the open pages get to receive the run's end (seconds).
LINGER = 2.0


class MonitorApp:
    """The routes behind the :class:`~ethobt.monitor.guard.Guard`, and what serving shares
    with them: the open event streams, and whether the server is going away."""

    def __init__(self, routes: list[BaseRoute]) -> None:
        handlers = {HTTPException: _http_error}
        self.guard = Guard(Starlette(routes=routes, exception_handlers=handlers))
        self.closing = False
        self.streams = 0

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        await self.guard(scope, receive, send)


async def _http_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, HTTPException)
    return refuse(exc.status_code, str(exc.detail))


def _base_routes(
    info: Callable[[], Described | None],
    shown: Callable[[], Mapping[str, object] | None],
    app: Callable[[], MonitorApp],
) -> list[BaseRoute]:
    """The page with the ``shown`` tick as text (:mod:`~ethobt.monitor.snapshot`), its files,
    the token, ``/api/info`` and ``POST /api/layout`` (one SBM laid out again with some nodes
    collapsed: ``{"sbm": name, "collapsed": [index, ...]}``)."""
    html = (STATIC / "index.html").read_text(encoding="utf-8")

    async def page(request: Request) -> Response:
        data = info()
        text = EMPTY if data is None else render(data["header"], shown())
        headers = {"Cache-Control": "no-store"}
        return HTMLResponse(html.replace(PLACEHOLDER, text), headers=headers)

    async def token(request: Request) -> Response:
        return PlainTextResponse(app().guard.token, headers={"Cache-Control": "no-store"})

    async def info_route(request: Request) -> Response:
        data = info()
        if data is None:
            return reply({"ready": False}, 503)
        return reply(data)

    async def no_icon(request: Request) -> Response:
        return Response(status_code=204)

    async def layout_route(request: Request) -> Response:
        try:
            body = await read_body(request, LayoutBody)
        except BodyRefused as err:
            return refuse(err.status, err.message)
        data = info()
        if data is None:
            return reply({"ready": False}, 503)
        sbm = data["header"]["sbms"].get(body.sbm)
        if sbm is None:
            return refuse(400, f"sbm: no SBM named {body.sbm[:100]!r}")
        size = len(sbm["dbms"])
        if any(i >= size for i in body.collapsed):
            return refuse(400, f"collapsed: an index over {size - 1}, the SBM's last DBM")
        return reply(relayout(sbm, set(body.collapsed)))

    return [
        Route("/", page),
        Route("/favicon.ico", no_icon),
        Route("/api/token", token),
        Route("/api/info", info_route),
        Route("/api/layout", layout_route, methods=["POST"]),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]


def _layout(header: TraceHeader) -> list[LayoutJson]:
    return layout_json(structure_layout(header["sbms"]))


def _tick_line(line: str) -> Response:
    """A trace line (already JSON) as a reply with ``"api"`` first."""
    return Response(f'{{"api": {API}, {line[1:]}', media_type="application/json")


def live_app(monitor: LiveMonitor, control: RunControl) -> MonitorApp:
    """The application over a running task."""
    cache: dict[str, list[LayoutJson]] = {}

    def info() -> Described | None:
        header = monitor.header
        if header is None:
            return None
        if "layout" not in cache:
            cache["layout"] = _layout(header)
        return {"mode": "live", "header": header, "layout": cache["layout"],
                "switches": list(monitor.switches), "path": list(monitor.path),
                "status": _status(monitor, control)}  # fmt: skip

    def latest() -> TickLine | None:
        record, encoder = monitor.record, monitor.encoder
        return None if record is None or encoder is None else encoder.tick(record)

    async def events(request: Request) -> Response:
        if app.streams >= MAX_STREAMS:
            return refuse(503, f"at most {MAX_STREAMS} event streams at once")

        async def stream() -> AsyncIterator[str]:  # counted once started: then finally runs
            snap = Snapshotter(monitor)
            switches = path = 0
            app.streams += 1
            try:
                while not app.closing and not await request.is_disconnected():
                    finished = monitor.result is not None
                    line = snap.poll(force=finished)
                    if line is not None or len(monitor.switches) > switches or finished:
                        new_switches, new_path = monitor.switches[switches:], monitor.path[path:]
                        switches, path = switches + len(new_switches), path + len(new_path)
                        rest = {"switches": new_switches, "path": new_path,
                                "status": _status(monitor, control)}  # fmt: skip
                        tick = line or "null"
                        yield f'data: {{"api": {API}, "tick": {tick}, {dumps(rest)[1:]}\n\n'
                        if finished:
                            break
                    await asyncio.sleep(POLL)
            finally:
                app.streams -= 1

        headers = {"Cache-Control": "no-cache"}
        return StreamingResponse(stream(), media_type="text/event-stream", headers=headers)

    async def control_route(request: Request) -> Response:
        try:
            body = await read_body(request, ControlBody)
        except BodyRefused as err:
            return refuse(err.status, err.message)
        if body.action == "speed" and body.speed is None:
            return refuse(400, "speed: the action 'speed' needs a speed")
        before = monitor.record
        control.command(body.action, body.speed)
        if body.action == "step":  # answer with the tick the step made (a script reads it)
            waited = 0.0
            while monitor.record is before and monitor.result is None and waited < STEP_WAIT:
                await asyncio.sleep(0.005)
                waited += 0.005
        return reply(_status(monitor, control))

    async def tick(request: Request) -> Response:
        line = latest()
        if line is None:
            return reply({"ready": False}, 503)
        if request.path_params.get("n", line["tick"]) != line["tick"]:
            return refuse(404, f"a live run keeps only its latest tick, {line['tick']}")
        return _tick_line(dumps(line))

    routes = [
        *_base_routes(info, latest, lambda: app),
        Route("/api/events", events),
        Route("/api/control", control_route, methods=["POST"]),
        Route("/api/tick/latest", tick),
        Route("/api/tick/{n:int}", tick),
    ]
    app = MonitorApp(routes)
    return app


def _status(monitor: LiveMonitor, control: RunControl) -> Status:
    record = monitor.record
    return {"paused": control.paused, "speed": control.speed,
            "tick": None if record is None else record.tick,
            "finished": monitor.result is not None, "result": monitor.result}  # fmt: skip


def replay_app(trace: Trace) -> MonitorApp:
    """The application over a recorded trace."""
    described: Described = {"mode": "replay", "header": trace.header,
                            "layout": _layout(trace.header), "ticks": len(trace.ticks),
                            "switches": trace.switches(), "path": trace.path_xy(),
                            "result": trace.result}  # fmt: skip

    async def tick(request: Request) -> Response:
        n = request.path_params.get("n", len(trace.ticks) - 1)
        try:
            return _tick_line(dumps(trace.tick(n)))
        except TraceFormatError as err:
            return refuse(404, str(err))

    routes = [
        *_base_routes(
            lambda: described, lambda: trace.ticks[0] if trace.ticks else None, lambda: app
        ),  # fmt: skip
        Route("/api/tick/latest", tick),
        Route("/api/tick/{n:int}", tick),
    ]
    app = MonitorApp(routes)
    return app


class MonitorError(EthobtError, ValueError):
    """The monitor cannot be served: the ``--port`` is taken or not allowed (bad input)."""


def bind(port: int) -> socket.socket:
    """A listening socket on 127.0.0.1 (port 0: a free one)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(("127.0.0.1", port))
    except (OSError, OverflowError) as err:
        sock.close()
        why = getattr(err, "strerror", None) or str(err)
        raise MonitorError(f"cannot serve the monitor on 127.0.0.1:{port}: {why}") from None
    return sock


class _Server(uvicorn.Server):
    """uvicorn's server, except that Ctrl-C / SIGTERM first end the app's event streams (so
    that no task is left to cancel) and are remembered, to be raised once serving ended; a
    repeated one is ignored while the (bounded) shutdown runs. :func:`serve` installs the
    handlers around the whole event loop, its teardown included."""

    def __init__(self, config: uvicorn.Config, app: MonitorApp) -> None:
        super().__init__(config)
        self.app = app
        self.interrupted = False

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        if self.interrupted:
            return
        self.interrupted = True
        self.app.closing = True
        super().handle_exit(sig, frame)

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        yield  # serve() has them

    @contextlib.contextmanager
    def signals(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        old = {sig: signal.signal(sig, self.handle_exit) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)


def say(line: str) -> None:
    """A note on stderr, beside the monitor's address: one write, so that a note from the
    run's thread never splits the address line (seen in a fresh-clone CI run)."""
    with _SAY:
        sys.stderr.write(line + "\n")
        sys.stderr.flush()


def announce(address: str) -> None:
    """The line that tells the user (and the tests) where the page is."""
    say(f"monitor: {address}  (Ctrl-C to stop)")


def serve(
    app: MonitorApp,
    port: int,
    on_ready: Callable[[str], None] = announce,
    until: Callable[[], bool] | None = None,
) -> None:
    """Serve until Ctrl-C or SIGTERM (then raise ``KeyboardInterrupt``, once the
    streams and the port are closed), or until ``until()`` holds and the open pages had
    :data:`LINGER` seconds to read the end; once listening, ``on_ready(address)`` (by
    default :func:`announce`)."""
    sock = bind(port)
    app.guard.port = sock.getsockname()[1]
    config = uvicorn.Config(app, log_level="warning", timeout_graceful_shutdown=1)
    server = _Server(config, app)
    address = f"http://127.0.0.1:{app.guard.port}/"

    async def main() -> None:
        task = asyncio.create_task(server.serve(sockets=[sock]))
        while not server.started and not task.done():
            await asyncio.sleep(0.01)
        if server.started:
            on_ready(address)
        if until is not None:
            while not task.done() and not until():
                await asyncio.sleep(POLL)
            lingered = 0.0
            while app.streams and lingered < LINGER:  # a stream ends after the run's end
                await asyncio.sleep(POLL)
                lingered += POLL
            app.closing = server.should_exit = True
        await task

    try:
        with server.signals():
            asyncio.run(main())
    finally:
        sock.close()
    if server.interrupted:
        raise KeyboardInterrupt


def serve_replay(trace: Trace, port: int) -> None:
    serve(replay_app(trace), port)
