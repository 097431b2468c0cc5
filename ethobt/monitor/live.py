"""The live side of the monitor: an observer of the tick loop, and its run control.

The observer's ``tick`` only stores the record and appends to the switch list and the path
(O(1)), so an unwatched run is barely slowed; the server turns the latest record into a trace
line when a page asks for it (:class:`Snapshotter`). Pause, step and speed block or pace the
loop inside ``tick``, before the action reaches the world; the loop runs in a worker thread
beside uvicorn (:func:`ethobt.monitor.session.serve_run`).
"""

from __future__ import annotations

import threading
import time

from ethobt.dsl.spec import Task
from ethobt.dsl.world import pose_xy, scene_pose
from ethobt.engine.interpreter import RunStopped
from ethobt.engine.observers import RunInfo, RunResult, TickRecord
from ethobt.engine.settings import check_speed
from ethobt.traces.records import SELECTION_KEYS, RunOutcome, TraceHeader
from ethobt.traces.writer import TraceEncoder, TraceSource, dumps


class Stopped(RunStopped):
    """The monitor stopped the run (Ctrl-C while serving)."""

    def __init__(self) -> None:
        super().__init__("the monitor was stopped")


class RunControl:
    """Pause, single steps and a speed limit (ticks per second, 0: none) for the tick loop.
    Speeds are checked (:func:`~ethobt.engine.settings.check_speed`): a NaN, an infinity or
    1e-300 would crash or stall the loop."""

    def __init__(self, speed: float = 0.0, paused: bool = False) -> None:
        self.speed = check_speed(speed)
        self.paused = paused
        self.closing = False
        self._steps = 0
        self._next = 0.0
        self._cond = threading.Condition()

    def command(self, action: str, speed: float | None = None) -> None:
        """From the page: ``pause``, ``resume``, ``step`` (one tick, then paused), ``speed``."""
        if speed is not None:
            speed = check_speed(speed)
        with self._cond:
            if action == "pause":
                self.paused = True
            elif action == "resume":
                self.paused = False
            elif action == "step":
                self.paused = True
                self._steps += 1
            elif action != "speed":
                raise ValueError(f"unknown control '{action}' (pause, resume, step, speed)")
            if speed is not None:
                self.speed = speed
            self._cond.notify_all()

    def stop(self) -> None:
        """The server is going away (Ctrl-C): the loop stops at its next turn."""
        with self._cond:
            self.closing = True
            self._cond.notify_all()

    def wait_turn(self) -> None:
        """Called by the loop once per tick: blocks while paused, paces to the speed; raises
        :class:`Stopped` once :meth:`stop` was called."""
        if self.closing:
            raise Stopped
        if not self.paused and self.speed == 0.0:
            return
        with self._cond:
            while self.paused and self._steps == 0 and not self.closing:
                self._cond.wait()
            if self._steps:
                self._steps -= 1
                return
            while self.speed > 0.0 and not self.closing:
                delay = self._next - time.perf_counter()
                if delay <= 0.0 or self.paused:
                    break
                self._cond.wait(delay)
            if self.closing:
                raise Stopped
            self._next = time.perf_counter() + (1.0 / self.speed if self.speed else 0.0)


class LiveMonitor:
    """An observer that keeps what the page needs: the latest record, switches and path."""

    def __init__(self, source: TraceSource, control: RunControl, task: Task | None = None) -> None:
        """``task``: build the trace encoder now, before the run (else on the first request)."""
        self.source = source
        self._pose = scene_pose(source.scene)  # the pose percepts the world's scene names
        self.control = control
        self.info: RunInfo | None = None
        self.record: TickRecord | None = None
        self.switches: list[dict[str, object]] = []
        self.path: list[tuple[float, float]] = []
        self.result: RunOutcome | None = None
        self._last: tuple[str | None, ...] | None = None
        self._encoder: TraceEncoder | None = None if task is None else TraceEncoder(task)
        self._header: TraceHeader | None = None
        self._lock = threading.Lock()
        self.started = threading.Event()

    def start(self, info: RunInfo) -> None:
        self.info = info
        self.started.set()

    @property
    def encoder(self) -> TraceEncoder | None:
        """Built when a page first asks (a 4,000-DBM task takes a while), not in the loop."""
        with self._lock:
            if self.info is None:
                return None
            if self._encoder is None or self._encoder.task is not self.info.task:
                self._encoder = TraceEncoder(self.info.task)
            if self._header is None:
                self._header = self._encoder.header(self.info, self.source)
            return self._encoder

    @property
    def header(self) -> TraceHeader | None:
        return self._header if self.encoder is not None else None

    def tick(self, record: TickRecord) -> None:
        key = (record.sbm, record.dbm, record.ap, record.mode)
        if key != self._last:
            self._last = key
            self.switches.append(
                {"tick": record.tick, **dict(zip(SELECTION_KEYS, key, strict=True))}
            )
        p, pose = record.percepts, self._pose
        true = None if pose is None else (f"true.{pose[0]}", f"true.{pose[1]}", pose[2])
        self.path.append(pose_xy(p, true if true and true[0] in p else pose))
        self.record = record
        self.control.wait_turn()

    def end(self, result: RunResult) -> None:
        self.result = TraceEncoder.result(result)["result"]

    def fail(self, message: str) -> None:
        self.result = {"success": False, "reason": "error", "steps": len(self.path),
                       "message": message}  # fmt: skip


class Snapshotter:
    """Turns the monitor's latest record into a JSON trace line, at most ``rate`` times a second
    and spending at most ``budget`` of the wall time on it (the encoding competes for the GIL
    with the run)."""

    def __init__(self, monitor: LiveMonitor, rate: float = 10.0, budget: float = 0.02) -> None:
        self.monitor = monitor
        self.period = 1.0 / rate
        self.budget = budget
        self._sent: TickRecord | None = None
        self._due = 0.0

    def poll(self, force: bool = False) -> str | None:
        """A new trace line if the run moved on and one is due (or ``force``), else None."""
        record, now = self.monitor.record, time.perf_counter()
        encoder = self.monitor.encoder
        if record is None or encoder is None or record is self._sent:
            return None
        if now < self._due and not force:
            return None
        self._sent = record
        line = dumps(encoder.tick(record))
        spent = time.perf_counter() - now
        self._due = now + max(self.period, spent / self.budget)
        return line
