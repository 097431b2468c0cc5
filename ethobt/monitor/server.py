"""The monitor's web application (starlette), served by uvicorn on 127.0.0.1 only.

Routes, the same for a live run and a replay: ``/`` the page, ``/static/*`` its script and
style (package data), ``/api/info`` the trace header, the layout of every SBM's in-tree
(:mod:`ethobt.views.layout`), the switches and the path so far. Live: ``/api/events`` streams
server-sent events (the latest tick as a trace line, new switches and path points, run status)
and ``POST /api/control`` pauses, steps and sets the speed. Replay: ``/api/tick/N``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import signal
import socket
import sys
import threading
from collections.abc import AsyncIterator, Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Literal, NotRequired, TypedDict

import uvicorn
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response, StreamingResponse
from starlette.routing import BaseRoute, Mount, Route
from starlette.staticfiles import StaticFiles

from ethobt.base.errors import EthobtError
from ethobt.monitor.live import LiveMonitor, RunControl, Snapshotter
from ethobt.traces.reader import Trace
from ethobt.traces.records import RunOutcome, TraceFormatError, TraceHeader
from ethobt.traces.writer import dumps
from ethobt.views.layout import LayoutJson, layout_json, relayout, structure_layout

STATIC = Path(__file__).resolve().parent / "static"
#: How often an event stream looks for a new tick (seconds).
POLL = 0.1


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


def _json(data: object) -> Response:
    return Response(dumps(data), media_type="application/json")


def _base_routes(info: Callable[[], Described | None]) -> list[BaseRoute]:
    """The page, its files, ``/api/info`` and ``POST /api/layout`` (one SBM laid out again
    with some nodes collapsed: ``{"sbm": name, "collapsed": [index, ...]}``)."""

    async def page(request: Request) -> FileResponse:
        return FileResponse(STATIC / "index.html")

    async def info_route(request: Request) -> Response:
        data = info()
        if data is None:
            return JSONResponse({"ready": False}, status_code=503)
        return _json(data)

    async def no_icon(request: Request) -> Response:
        return Response(status_code=204)

    async def layout_route(request: Request) -> Response:
        data = info()
        try:
            body = json.loads(await request.body())
            sbm = data["header"]["sbms"][body["sbm"]] if data else None
            collapsed = {int(i) for i in body.get("collapsed", [])}
        except (ValueError, TypeError, KeyError) as err:
            return JSONResponse({"error": f"bad layout request: {err}"}, status_code=400)
        if sbm is None:
            return JSONResponse({"ready": False}, status_code=503)
        return _json(relayout(sbm, collapsed))

    return [
        Route("/", page),
        Route("/favicon.ico", no_icon),
        Route("/api/info", info_route),
        Route("/api/layout", layout_route, methods=["POST"]),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]


def _layout(header: TraceHeader) -> list[LayoutJson]:
    return layout_json(structure_layout(header["sbms"]))


def live_app(monitor: LiveMonitor, control: RunControl) -> Starlette:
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

    async def events(request: Request) -> StreamingResponse:
        async def stream() -> AsyncIterator[str]:
            snap = Snapshotter(monitor)
            switches = path = 0
            while not control.closing and not await request.is_disconnected():
                finished = monitor.result is not None
                line = snap.poll(force=finished)
                if line is not None or len(monitor.switches) > switches or finished:
                    new_switches, new_path = monitor.switches[switches:], monitor.path[path:]
                    switches, path = switches + len(new_switches), path + len(new_path)
                    rest = {"switches": new_switches, "path": new_path,
                            "status": _status(monitor, control)}  # fmt: skip
                    yield f'data: {{"tick": {line or "null"}, {dumps(rest)[1:]}\n\n'
                    if finished:
                        break
                await asyncio.sleep(POLL)

        headers = {"Cache-Control": "no-cache"}
        return StreamingResponse(stream(), media_type="text/event-stream", headers=headers)

    async def control_route(request: Request) -> Response:
        try:
            body = json.loads(await request.body() or b"{}")
            control.command(str(body.get("action", "speed")), body.get("speed"))
        except (ValueError, TypeError) as err:
            return JSONResponse({"error": str(err)}, status_code=400)
        return _json(_status(monitor, control))

    routes = [
        *_base_routes(info),
        Route("/api/events", events),
        Route("/api/control", control_route, methods=["POST"]),
    ]
    return Starlette(routes=routes)


def _status(monitor: LiveMonitor, control: RunControl) -> Status:
    record = monitor.record
    return {"paused": control.paused, "speed": control.speed,
            "tick": None if record is None else record.tick,
            "finished": monitor.result is not None, "result": monitor.result}  # fmt: skip


def replay_app(trace: Trace) -> Starlette:
    """The application over a recorded trace."""
    described: Described = {"mode": "replay", "header": trace.header,
                            "layout": _layout(trace.header), "ticks": len(trace.ticks),
                            "switches": trace.switches(), "path": trace.path_xy(),
                            "result": trace.result}  # fmt: skip

    async def tick(request: Request) -> Response:
        try:
            return _json(trace.tick(int(request.path_params["n"])))
        except TraceFormatError as err:
            return JSONResponse({"error": str(err)}, status_code=404)

    routes = [*_base_routes(lambda: described), Route("/api/tick/{n:int}", tick)]
    return Starlette(routes=routes)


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
    """uvicorn's server, except that Ctrl-C / SIGTERM end serving without being raised again
    afterwards, so that ``run --serve`` still prints its summary and exit status."""

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        old = {sig: signal.signal(sig, self.handle_exit) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)


def serve(app: Starlette, port: int, on_ready: Callable[[], None] | None = None) -> None:
    """Serve until Ctrl-C (or SIGTERM); print the address once listening."""
    sock = bind(port)
    config = uvicorn.Config(app, log_level="warning", timeout_graceful_shutdown=1)
    server = _Server(config)
    address = f"http://127.0.0.1:{sock.getsockname()[1]}/"

    async def main() -> None:
        task = asyncio.create_task(server.serve(sockets=[sock]))
        while not server.started and not task.done():
            await asyncio.sleep(0.01)
        if server.started:
            if on_ready is not None:
                on_ready()
            print(f"monitor: {address}  (Ctrl-C to stop)", file=sys.stderr, flush=True)
        await task

    asyncio.run(main())


def serve_replay(trace: Trace, port: int) -> None:
    serve(replay_app(trace), port)
