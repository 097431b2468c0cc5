"""A live run behind the monitor page: the run in a worker thread, the page served by uvicorn.

It joins :mod:`ethobt.monitor.live` (the observer and run control) and
:mod:`ethobt.monitor.server` (the web application), which do not import each other's module.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

from ethobt.dsl.world import World
from ethobt.engine.interpreter import Interpreter, RunStopped
from ethobt.engine.observers import Observer, RunResult
from ethobt.engine.settings import RunSettings, ServeOptions
from ethobt.monitor.live import LiveMonitor, RunControl
from ethobt.monitor.server import live_app, serve
from ethobt.traces.writer import TraceSource


def serve_run(
    interp: Interpreter,
    world: World,
    source: TraceSource,
    settings: RunSettings,
    observers: Sequence[Observer] = (),
) -> RunResult:
    """Run the task in a worker thread while the monitor page is served (``settings.serve``,
    or the default port and speed); return its result once the run has ended and the server
    was stopped (Ctrl-C)."""
    options = settings.serve or ServeOptions()
    control = RunControl(options.speed, options.paused)
    monitor = LiveMonitor(source, control, interp.task)
    outcome: dict[str, RunResult] = {}
    failure: dict[str, Exception] = {}

    def work() -> None:
        try:
            outcome["result"] = settings.run(interp, world, [*observers, monitor])
        except Exception as err:  # shown on the page, raised again below
            failure["error"] = err
            monitor.fail(str(err))
            monitor.started.set()

    worker = threading.Thread(target=work, name="ethobt-run", daemon=True)

    def begin() -> None:  # once listening: start the run, announce the page with its header
        worker.start()
        monitor.started.wait(timeout=30)

    serve(live_app(monitor, control), options.port, on_ready=begin)
    control.close()
    if worker.is_alive():
        worker.join()
    if "error" in failure:
        raise failure["error"]
    if "result" not in outcome:
        raise RunStopped("the monitor was stopped before the run began")
    return outcome["result"]
