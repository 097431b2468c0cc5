"""Reading a trace back (docs/trace-format.md): the one place a trace file is opened and checked.

``replay``, ``plot``, ``show-tree --at`` and the monitor read traces here. Every line is checked
for its shape (header version, tick keys and order, nothing after the result) and a bad one is
one :class:`TraceFormatError` ``FILE:LINE:COL: why``.
"""

from __future__ import annotations

import gzip
import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, cast

from ethobt.base.bounded import MAX_DEPTH, loads, regular_file
from ethobt.dsl.world import Percepts, scene_pose
from ethobt.traces.query import robot_xy, switches
from ethobt.traces.records import (
    TICK_KEYS,
    TRACE_VERSION,
    ResultLine,
    RunOutcome,
    Switch,
    TickLine,
    TraceFormatError,
    TraceHeader,
)

#: a JSON object as read, before its shape is checked
JsonObject = dict[str, object]


def open_trace(path: Path) -> IO[str]:
    """The trace as text: the one place a trace file is opened for reading (a regular file
    only; ``.gz`` decompressed as it is read)."""
    regular_file(path, "trace")
    if path.suffix == ".gz":
        return gzip.open(path, "rt", encoding="utf-8")
    return path.open("r", encoding="utf-8")


@dataclass
class Trace:
    """A trace read back: the header, one dict per tick, and the result line if the run ended."""

    path: Path
    header: TraceHeader
    ticks: list[TickLine]
    result: RunOutcome | None

    def tick(self, n: int) -> TickLine:
        """The line of tick ``n`` (ticks are numbered from 0, one line each)."""
        if not 0 <= n < len(self.ticks):
            raise TraceFormatError(f"{self.path}: no tick {n} (the trace has {len(self.ticks)})")
        return self.ticks[n]

    def switches(self) -> list[Switch]:
        """The ticks where the selected SBM, DBM, AP or mode changed (the first tick included)."""
        return switches(self.ticks)

    def path_xy(self) -> list[tuple[float, float]]:
        """The robot's path (the pose its scene names): true positions where the world reported
        them, else its estimate."""
        pose = scene_pose(self.header.get("scene"))
        return [robot_xy(t, pose) for t in self.ticks]


def _lines(path: Path) -> Iterator[tuple[int, str]]:
    if path.suffix == ".mcap":  # ROS 2 message encoding (ethobt/traces/mcapfile.py)
        from ethobt.traces.mcapfile import lines

        regular_file(path, "trace")
        yield from enumerate(lines(path), start=1)
        return
    try:
        with open_trace(path) as handle:
            yield from enumerate(handle, start=1)
    except UnicodeDecodeError:
        raise TraceFormatError(f"{path}:1:1: not valid UTF-8 text") from None
    except OSError as err:
        raise TraceFormatError(f"{path}:1:1: cannot read the trace: {err}") from None


def parse_line(text: str, where: str) -> JsonObject:
    """One JSON object of a trace; ``where`` is ``FILE:LINE`` for the error message."""
    try:  # the bounded reader's limits: depth, integer length, no NaN or infinity
        data = loads(text)
    except json.JSONDecodeError as err:
        raise TraceFormatError(f"{where}:{err.colno}: not JSON: {err.msg}") from None
    except RecursionError:
        raise TraceFormatError(f"{where}:1: JSON nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as err:
        raise TraceFormatError(f"{where}:1: not valid JSON: {err}") from None
    if not isinstance(data, dict):
        raise TraceFormatError(f"{where}:1: expected a JSON object")
    return data


def check_header(header: JsonObject, where: str) -> TraceHeader:
    """The header line, once its version is known to be this reader's."""
    version = header.get("ethobt_trace")
    if version != TRACE_VERSION:
        why = "no 'ethobt_trace' key" if version is None else f"version {version!r}"
        raise TraceFormatError(
            f"{where}:1: not an ethobt trace of version {TRACE_VERSION} ({why}); "
            "record it again with 'ethobt run TASK --trace FILE'"
        )
    return cast(TraceHeader, header)


def read_trace(path: Path) -> Trace:
    """Read and check a whole trace (header first, ticks numbered 0, 1, ...)."""
    return _parse(path, _lines(path))


def read_trace_text(text: str, path: Path) -> Trace:
    """A trace held in memory (e.g. a fresh run's), checked as :func:`read_trace` does."""
    return _parse(path, enumerate(text.splitlines(keepends=True), start=1))


def _parse(path: Path, lines: Iterable[tuple[int, str]]) -> Trace:
    header: TraceHeader | None = None
    ticks: list[TickLine] = []
    result: RunOutcome | None = None
    for number, text in lines:
        where = f"{path}:{number}"
        if not text.strip():
            continue
        data = parse_line(text.rstrip("\r\n"), where)
        if header is None:
            header = check_header(data, where)
        elif result is not None:
            raise TraceFormatError(f"{where}:1: a line after the result line")
        elif "result" in data:
            result = cast(ResultLine, data)["result"]
        else:
            missing = [k for k in TICK_KEYS if k not in data]
            if missing:
                raise TraceFormatError(f"{where}:1: a tick line without {', '.join(missing)}")
            if data["tick"] != len(ticks):
                raise TraceFormatError(f"{where}:1: tick {data['tick']}, expected {len(ticks)}")
            ticks.append(cast(TickLine, data))
    if header is None:
        raise TraceFormatError(f"{path}:1:1: empty trace (no header line)")
    return Trace(path, header, ticks, result)


def state_at(at: str, tick: int | None = None) -> tuple[Percepts, dict[str, float] | None]:
    """Percepts and drive levels for ``show-tree --at``: ``at`` is inline JSON or a file holding
    a percepts object, one trace line, or a whole trace (then ``tick``, default the last).
    The values are as read: the evaluator reports a percept that is not a number or a flag."""
    data: JsonObject
    if at.lstrip().startswith("{"):
        data = parse_line(at, "--at:1")
    else:
        path = Path(at)
        lines = [text for _, text in _lines(path) if text.strip()]
        if not lines:
            raise TraceFormatError(f"{path}:1:1: empty file")
        where = f"{path}:1"
        data = parse_line(lines[0].rstrip("\r\n"), where)
        if "ethobt_trace" in data:
            trace = read_trace(path)
            if not trace.ticks:
                raise TraceFormatError(f"{path}:1:1: the trace has no ticks")
            data = dict(trace.tick(len(trace.ticks) - 1 if tick is None else tick))
        elif len(lines) > 1:
            data = parse_line("".join(lines), where)
    percepts = data.get("percepts")
    if isinstance(percepts, dict):  # one trace line
        drives = data.get("drives")
        return cast(Percepts, percepts), drives if isinstance(drives, dict) else None
    return cast(Percepts, data), None
