"""Reading a trace back (docs/trace-format.md): the one place a trace file is opened and checked.

``replay``, ``plot``, ``show-tree --at`` and the monitor read traces here. The file is read as a
stream within the limits of :func:`ethobt.base.bounded.bounded_lines` (a gzip bomb ends at the
first limit), every line is validated by its model (:mod:`ethobt.traces.models`) before it is
used, and a bad one is one :class:`TraceFormatError` ``FILE:LINE:COL: why`` naming the first bad
field. The ticks are kept compressed (:class:`ethobt.traces.store.Ticks`).
"""

from __future__ import annotations

import contextlib
import gzip
import io
import json
import zlib
from collections.abc import Generator, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TypeVar, cast

from pydantic import ValidationError

from ethobt.base.bounded import (
    MAX_DEPTH,
    MAX_PERCEPT_BYTES,
    bounded_lines,
    load_json,
    loads,
    loads_shaped,
    regular_file,
)
from ethobt.base.errors import LimitExceeded
from ethobt.dsl.world import Percepts, scene_pose
from ethobt.traces.models import (
    HeaderModel,
    ResultModel,
    TickModel,
    first_error,
    tick_fits,
)
from ethobt.traces.query import robot_xy
from ethobt.traces.records import (
    TICK_KEYS,
    TRACE_VERSION,
    RunOutcome,
    Switch,
    TickLine,
    TraceFormatError,
    TraceHeader,
)
from ethobt.traces.store import Ticks

#: a JSON object as read, before its shape is checked
JsonObject = dict[str, object]
_M = TypeVar("_M", TickModel, ResultModel)


def open_trace(path: Path) -> IO[bytes]:
    """The trace's bytes: the one place a trace file is opened for reading (a regular file
    only; ``.gz`` decompressed as it is read)."""
    regular_file(path, "trace")
    if path.suffix == ".gz":
        return cast(IO[bytes], gzip.open(path, "rb"))
    return path.open("rb")


@dataclass
class Trace:
    """A trace read back: the header, the ticks (numbered from the header's ``first_tick``, 0
    but in a rotated part after the first), the result line if the run ended, and what the
    monitor and ``plot`` ask of every tick, gathered as the file was read."""

    path: Path
    header: TraceHeader
    ticks: Ticks
    result: RunOutcome | None
    first: int = 0
    _switches: list[Switch] = field(default_factory=list)
    _path: list[tuple[float, float]] = field(default_factory=list)

    def tick(self, n: int) -> TickLine:
        """The line of tick ``n`` (numbered from :attr:`first`, one line each)."""
        if not self.first <= n < self.first + len(self.ticks):
            last = self.first + len(self.ticks) - 1
            have = f"ticks {self.first} to {last}" if self.ticks else "no ticks"
            raise TraceFormatError(f"{self.path}: no tick {n} (the trace has {have})")
        return self.ticks[n - self.first]

    def switches(self) -> list[Switch]:
        """The ticks where the selected SBM, DBM, AP or mode changed (the first tick included)."""
        return self._switches

    def path_xy(self) -> list[tuple[float, float]]:
        """The robot's path (the pose its scene names): true positions where the world reported
        them, else its estimate."""
        return self._path


def _lines(path: Path) -> Generator[tuple[int, str]]:
    """The non-blank lines of a trace file, decoded, within the bounded reader's limits."""
    if path.suffix == ".mcap":  # ROS 2 message encoding (ethobt/traces/mcapfile.py)
        from ethobt.traces.mcapfile import lines

        regular_file(path, "trace")
        yield from enumerate(lines(path), start=1)
        return
    with _GuardedReader(open_trace(path), path) as raw:
        yield from _decoded(bounded_lines(cast(IO[bytes], raw), str(path)), path)


class _GuardedReader(io.RawIOBase):
    """A stream whose read errors (truncated gzip, bad deflate data, an I/O error) are one
    :class:`TraceFormatError` naming the file and how far it was read."""

    def __init__(self, raw: IO[bytes], path: Path) -> None:
        super().__init__()
        self.inner, self.path, self.done = raw, path, 0

    def readable(self) -> bool:
        return True

    def read(self, size: int = -1) -> bytes:
        try:
            data = self.inner.read(size)
        except EOFError:
            raise self._error("the compressed data ends early (a truncated gzip file)") from None
        except gzip.BadGzipFile as err:
            raise self._error(f"not a valid gzip file ({err})") from None
        except zlib.error as err:
            raise self._error(f"bad compressed data ({err})") from None
        except OSError as err:
            raise self._error(f"cannot read the trace: {err.strerror or err}") from None
        self.done += len(data)
        return data

    def _error(self, why: str) -> TraceFormatError:
        return TraceFormatError(f"{self.path}:1:1: {why}, after {self.done} bytes")

    def close(self) -> None:
        self.inner.close()
        super().close()


def _decoded(lines: Iterable[tuple[int, bytes]], path: Path) -> Iterator[tuple[int, str]]:
    for number, line in lines:
        try:
            yield number, line.decode("utf-8")
        except UnicodeDecodeError as err:
            why = f"{path}:{number}:{err.start + 1}: not valid UTF-8 text"
            raise TraceFormatError(why) from None


def parse_line(text: str, where: str, shaped: bool = False) -> JsonObject:
    """One JSON object of a trace; ``where`` is ``FILE:LINE`` for the error message. A
    ``shaped`` line (a tick or result line) is validated by its strict model next, which
    bounds its nesting and refuses infinite numbers (:func:`loads_shaped`)."""
    try:  # the bounded reader's limits: depth, integer length, no NaN or infinity
        data = loads_shaped(text) if shaped else loads(text)
    except json.JSONDecodeError as err:
        raise TraceFormatError(f"{where}:{err.colno}: not JSON: {err.msg}") from None
    except RecursionError:
        raise TraceFormatError(f"{where}:1: JSON nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as err:
        raise TraceFormatError(f"{where}:1: not valid JSON: {err}") from None
    if not isinstance(data, dict):
        raise TraceFormatError(f"{where}:1: expected a JSON object")
    return data


def check_header(header: JsonObject, where: str) -> HeaderModel:
    """The header line, validated by its model once its version is known to be this reader's."""
    version = header.get("ethobt_trace")
    if version != TRACE_VERSION:
        why = "no 'ethobt_trace' key" if version is None else f"version {version!r}"
        raise TraceFormatError(
            f"{where}:1: not an ethobt trace of version {TRACE_VERSION} ({why}); "
            "record it again with 'ethobt run TASK --trace FILE'"
        )
    try:
        return HeaderModel.model_validate(header)
    except ValidationError as err:
        raise TraceFormatError(f"{where}:1: header: {first_error(err)}") from None


def read_trace(path: Path) -> Trace:
    """Read and check a whole trace (header first, then ticks numbered one by one)."""
    return _parse(path, _lines(path))


def read_trace_text(text: str, path: Path) -> Trace:
    """A trace held in memory (e.g. a fresh run's), checked as :func:`read_trace` does."""
    raw = io.BytesIO(text.encode("utf-8"))
    return _parse(path, _decoded(bounded_lines(raw, str(path)), path))


class _Reading:
    """The trace being read: each line checked against the header and gathered."""

    def __init__(self, path: Path, header: JsonObject, model: HeaderModel) -> None:
        self.model = model
        self.trace = Trace(path, cast(TraceHeader, header), Ticks(), None, model.first_tick)
        self.pose = scene_pose(cast(TraceHeader, header).get("scene"))
        self.last: tuple[object, ...] | None = None

    def line(self, text: str, where: str) -> None:
        """One line after the header: a tick (validated straight from its JSON text, the fast
        path of a long trace) or the result line."""
        trace = self.trace
        if trace.result is not None:
            raise TraceFormatError(f"{where}:1: a line after the result line")
        if '"result"' in text[:64]:  # the writer's result line starts {"result": ...}
            data = parse_line(text, where, shaped=True)
            if "result" in data:
                trace.result = cast(RunOutcome, data["result"])
                _valid(ResultModel, data, where)
                return
        tick = _valid(TickModel, text, where)
        expected = trace.first + len(trace.ticks)
        if tick.tick != expected:
            raise TraceFormatError(f"{where}:1: tick {tick.tick}, expected {expected}")
        if len(trace.ticks) >= self.model.max_steps:
            raise TraceFormatError(
                f"{where}:1: more ticks than the header's max_steps ({self.model.max_steps})"
            )
        misfit = tick_fits(tick, self.model)
        if misfit is not None:
            raise TraceFormatError(f"{where}:1: tick line: {misfit}")
        trace.ticks.append(text.encode("utf-8"))
        sel = tick.selected
        key = (sel.sbm, sel.dbm, sel.ap, sel.mode)  # SELECTION_KEYS
        if key != self.last:
            trace._switches.append({"tick": tick.tick, "sbm": sel.sbm, "dbm": sel.dbm,
                                    "ap": sel.ap, "mode": sel.mode})  # fmt: skip
            self.last = key
        state = {"true": tick.true, "percepts": tick.percepts}
        trace._path.append(robot_xy(cast(TickLine, state), self.pose))


def _valid(model: type[_M], line: str | JsonObject, where: str) -> _M:
    """``line`` (JSON text, or parsed) as ``model``; the first bad field as one error."""
    what = "tick line" if model is TickModel else "result line"
    try:
        if isinstance(line, str):
            return model.model_validate_json(line)
        return model.model_validate(line)
    except ValidationError as err:
        first = err.errors(include_url=False)[0]
        if first["type"] == "json_invalid" and isinstance(line, str):
            parse_line(line, where, shaped=True)  # raises the positioned JSON error
        top = {e["loc"][0] for e in err.errors() if e["type"] == "missing" and len(e["loc"]) == 1}
        if first["type"] == "missing" and len(first["loc"]) == 1 and what == "tick line":
            keys = [k for k in TICK_KEYS if k in top]
            raise TraceFormatError(f"{where}:1: a tick line without {', '.join(keys)}") from None
        raise TraceFormatError(f"{where}:1: {what}: {first_error(err)}") from None


def _parse(path: Path, lines: Iterable[tuple[int, str]]) -> Trace:
    reading: _Reading | None = None
    for number, text in lines:
        where = f"{path}:{number}"
        text = text.rstrip("\r\n")
        if reading is None:
            data = parse_line(text, where)
            reading = _Reading(path, data, check_header(data, where))
        else:
            reading.line(text, where)
    if reading is None:
        raise TraceFormatError(f"{path}:1:1: empty trace (no header line)")
    return reading.trace


def state_at(at: str, tick: int | None = None) -> tuple[Percepts, dict[str, float] | None]:
    """Percepts and drive levels for ``show-tree --at``: ``at`` is inline JSON or a file holding
    a percepts object or one trace line (at most ``MAX_PERCEPT_BYTES``), or a whole trace (then
    ``tick``, default the last). The values are as read: the evaluator reports a percept that is
    not a number or a flag."""
    data: JsonObject
    if at.lstrip().startswith("{"):
        if len(at) > MAX_PERCEPT_BYTES:
            raise LimitExceeded(f"--at: inline JSON over {MAX_PERCEPT_BYTES} bytes (the limit)")
        data = parse_line(at, "--at:1")
    else:
        path = Path(at)
        if _is_trace(path):
            trace = read_trace(path)
            if not trace.ticks:
                raise TraceFormatError(f"{path}:1:1: the trace has no ticks")
            data = dict(trace.tick(trace.first + len(trace.ticks) - 1 if tick is None else tick))
        else:
            loaded = load_json(path, MAX_PERCEPT_BYTES, "percept file")
            if not isinstance(loaded, dict):
                raise TraceFormatError(f"{path}:1:1: expected a JSON object")
            data = loaded
    percepts = data.get("percepts")
    if isinstance(percepts, dict):  # one trace line
        drives = data.get("drives")
        return cast(Percepts, percepts), drives if isinstance(drives, dict) else None
    return cast(Percepts, data), None


def _is_trace(path: Path) -> bool:
    """Whether the file's first line is a trace header (read within the line limit)."""
    with contextlib.closing(_lines(path)) as lines:
        first = next(lines, None)
    if first is None:
        raise TraceFormatError(f"{path}:1:1: empty file")
    try:
        return "ethobt_trace" in parse_line(first[1], f"{path}:{first[0]}")
    except TraceFormatError:
        return False
