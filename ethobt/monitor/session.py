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
from ethobt.monitor.live import LiveMonitor, RunControl, Stopped
from ethobt.monitor.server import announce, live_app, say, serve
from ethobt.traces.writer import TraceSource


def serve_run(
    interp: Interpreter,
    world: World,
    source: TraceSource,
    settings: RunSettings,
    observers: Sequence[Observer] = (),
) -> RunResult:
    """Run the task in a worker thread while the monitor page is served (``settings.serve``,
    or the default port and speed); return its result once the run has ended, with
    ``exit_when_done`` at once (the pages get a moment to show the end), else when Ctrl-C
    stops the server. Ctrl-C or SIGTERM before that stops the run at its next tick and raises
    ``KeyboardInterrupt`` (exit 130), once the port is closed."""
    options = settings.serve or ServeOptions()
    control = RunControl(options.speed, options.paused)
    monitor = LiveMonitor(source, control, interp.task)
    outcome: dict[str, RunResult] = {}
    failure: dict[str, Exception] = {}

    def work() -> None:
        try:
            outcome["result"] = result = settings.run(interp, world, [*observers, monitor])
        except Exception as err:  # shown on the page, raised again below
            failure["error"] = err
            monitor.fail(str(err))
            monitor.started.set()
            announced.wait(timeout=30)
            if not isinstance(err, Stopped) and not options.exit_when_done:
                say(f"the run stopped: {err}; the page stays served until Ctrl-C")
            return
        announced.wait(timeout=30)  # the end's note comes after the address, never inside it
        if not options.exit_when_done:
            verdict = "success" if result.success else "failure"
            say(f"the run ended ({verdict}: {result.message} after {result.steps}"
                " primitives); the page stays served until Ctrl-C (exit 130)")  # fmt: skip

    worker = threading.Thread(target=work, name="ethobt-run", daemon=True)

    announced = threading.Event()

    def begin(address: str) -> None:  # once listening: start the run, announce its page
        worker.start()
        monitor.started.wait(timeout=30)  # the page has the task's header by then
        announce(address)
        announced.set()

    done = (lambda: not worker.is_alive()) if options.exit_when_done else None
    interrupted = False
    try:
        serve(live_app(monitor, control), options.port, on_ready=begin, until=done)
    except KeyboardInterrupt:
        interrupted = True
    finally:  # stop the run, if it goes on, before the observers close
        control.stop()
        if worker.is_alive():
            worker.join()
    error = failure.get("error")
    if error is not None and not isinstance(error, Stopped):
        raise error  # the run's own error, even if Ctrl-C came after it
    if interrupted or error is not None:
        raise KeyboardInterrupt
    if "result" not in outcome:
        raise RunStopped("the monitor was stopped before the run began")
    return outcome["result"]
