"""The per-tick trace, format version 2 (docs/trace-format.md): JSON Lines, written and read here.

Line 1 is a header (``"ethobt_trace": 2``): the task file and its sha256, the world backend, its
parameters and seed, the start, and the task's structure (signal names, per SBM its DBMs, their
links, PFs, releasers and APs), so that a trace can be drawn, replayed and checked against a
fresh run without guessing. Every further line is one tick (:meth:`TraceEncoder.tick`); the last
line is the result. ``run --trace`` writes it, ``replay``, ``plot``, ``show-tree --at`` and the
monitor read it, all through this module.
"""

from __future__ import annotations

import datetime
import gzip
import hashlib
import json
import math
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from ethobt.base.bounded import MAX_DEPTH, loads, regular_file
from ethobt.base.errors import EthobtError
from ethobt.base.version import __version__
from ethobt.dsl.spec import Task, dbm_children
from ethobt.dsl.world import pose_xy, scene_pose
from ethobt.engine.evaluation import signal_names
from ethobt.engine.motivation import DbmGraph
from ethobt.engine.observers import RunInfo, RunResult, TickRecord

TRACE_VERSION = 2
TRUE_PREFIX = "true."


class TraceFormatError(EthobtError, ValueError):
    """A trace file that is not a version-2 ethobt trace; ``str()`` is ``FILE:LINE:COL: why``."""


@dataclass(frozen=True)
class TraceSource:
    """What the run was built from, beyond :class:`RunInfo`: recorded in the header."""

    task_file: Path | None = None
    backend: str | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    world_seed: int | None = None
    #: static geometry for drawing (the world kind's ``scene``): walls, zones and bodies of a
    #: plane, or the links of an arm
    scene: Mapping[str, Any] | None = None


def _created() -> str:
    """When the trace was made (UTC); ``SOURCE_DATE_EPOCH`` fixes it, so that the same run
    gives the same bytes (the reproducible-builds convention)."""
    fixed = os.environ.get("SOURCE_DATE_EPOCH")
    now = (
        datetime.datetime.fromtimestamp(int(fixed), datetime.UTC)
        if fixed and fixed.isdigit()
        else datetime.datetime.now(datetime.UTC)
    )
    return now.isoformat(timespec="seconds")


def file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def dumps(data: Any) -> str:
    """One JSON line; non-finite numbers (not JSON) become ``null``."""
    try:
        return json.dumps(data, allow_nan=False, default=_plain)
    except ValueError:
        return json.dumps(_finite(data), allow_nan=False, default=_plain)


def _plain(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    return float(value)  # numpy scalars


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def structure(task: Task) -> dict[str, Any]:
    """The task's SBMs and DBMs as the header records them (the order of the tick arrays)."""
    out: dict[str, Any] = {}
    for name, sbm in task.sbms.items():
        children = dbm_children(sbm)
        out[name] = {
            "dbms": [d.name for d in sbm.dbms],
            "next": [None if c is None else sbm.dbms[c].name for c in children],
            "pf": [d.pf for d in sbm.dbms],
            "releaser": [d.releaser_name for d in sbm.dbms],
            "ap": [d.ap for d in sbm.dbms],
            "drives": list(sbm.drives),
            "perception": list(sbm.perception),
            "effect_gain": sbm.effect_gain,
            "goal": sbm.goal,
            "terminal": sbm.terminal,
            "explore": sbm.explore,
        }
    return out


@dataclass(frozen=True)
class _Sbm:
    name: str
    graph: DbmGraph
    pf: tuple[int, ...]
    releaser: tuple[int, ...]
    drives: tuple[str, ...]
    perception: tuple[int, ...]
    effect_gain: float


class TraceEncoder:
    """Turns the records of one task's ticks into trace lines (the writer and the monitor)."""

    def __init__(self, task: Task) -> None:
        self.task = task
        self.signals = signal_names(task)
        index = {name: i for i, name in enumerate(self.signals)}
        self.sbms = [
            _Sbm(
                name,
                DbmGraph.from_children(dbm_children(sbm)),
                tuple(index[d.pf] for d in sbm.dbms),
                tuple(index[d.releaser_name] for d in sbm.dbms),
                tuple(sbm.drives),
                tuple(index[p] for p in sbm.perception),
                sbm.effect_gain,
            )
            for name, sbm in task.sbms.items()
        ]

    def header(self, info: RunInfo, source: TraceSource) -> dict[str, Any]:
        spec = info.task.world
        path = source.task_file
        return {
            "ethobt_trace": TRACE_VERSION,
            "ethobt_version": __version__,
            "created": _created(),
            "task": info.task.name,
            "task_file": None if path is None else str(path),
            "task_sha256": None if path is None else file_sha256(path),
            "world": {
                "name": spec.name,
                "backend": source.backend or spec.backend,
                "params": dict(source.params),
                "seed": spec.seed if source.world_seed is None else source.world_seed,
                "start": spec.start,
            },
            "seed": info.seed,
            "start": info.start,
            "max_steps": info.max_steps,
            "scene": None if source.scene is None else dict(source.scene),
            "signals": self.signals,
            "sbms": structure(self.task),
        }

    def tick(self, record: TickRecord) -> dict[str, Any]:
        """One tick: percepts, true state, drives, every signal, eq. (5) terms, eqs. (1)-(2) per
        DBM with the STEP gates, and the selection of eq. (4) with its reason."""
        ev = record.evaluation
        sig = ev.signals
        percepts: dict[str, Any] = {}
        true: dict[str, Any] = {}
        for key, value in record.percepts.items():
            if key.startswith(TRUE_PREFIX):
                true[key[len(TRUE_PREFIX) :]] = value
            else:
                percepts[key] = value
        sbms: dict[str, Any] = {}
        dbms: dict[str, Any] = {}
        for i, sbm in enumerate(self.sbms):
            v, vh = ev.dbm_values[i], ev.dbm_passed[i]
            sbms[sbm.name] = {
                "V": ev.sbm_values[i],
                "drives": sum(record.drives[d] for d in sbm.drives),
                "perception": sum(sig[k] for k in sbm.perception),
                "effect": sbm.effect_gain * max(v, default=0.0),
            }
            dbms[sbm.name] = {
                "V": v,
                "V_hat": vh,
                "STEP": [1 if sig[k] > 0.0 else 0 for k in sbm.pf],  # eq. (3), as 0/1
                "released": _released(sbm, sig),
            }
        chosen = self.sbms[ev.sbm]
        action = record.action
        return {
            "tick": record.tick,
            "percepts": percepts,
            "true": true,
            "drives": dict(record.drives),
            "signals": sig,
            "sbms": sbms,
            "dbms": dbms,
            "selected": {
                "sbm": record.sbm,
                "sbm_reason": _reason(ev.sbm_values),
                "dbm": record.dbm,
                "reason": "explore"
                if record.mode == "explore"
                else _reason(dbms[chosen.name]["V"]),
                "ap": record.ap,
                "mode": record.mode,
                "action": action if isinstance(action, str) else _joints(action),
            },
        }

    @staticmethod
    def result(result: RunResult) -> dict[str, Any]:
        keys = ("success", "reason", "steps", "message")
        return {"result": {k: getattr(result, k) for k in keys}}


def _joints(action: Any) -> list[float]:
    """Joint targets (an rnnpb AP's numpy array, or a sequence) as a JSON list."""
    return [] if action is None else [float(a) for a in action]


def _released(sbm: _Sbm, sig: Sequence[float]) -> list[int]:
    """Eq. (2)'s gate per DBM: STEP of the releasers summed strictly downstream of it, D(i)."""
    below = [0.0] * len(sbm.graph.child)
    for i, c in sbm.graph.down_links:  # children before parents
        below[i] = sig[sbm.releaser[c]] + below[c]
    return [1 if t > 0.0 else 0 for t in below]


def _reason(values: Sequence[float]) -> str:
    """``argmax`` for a unique maximum, ``tie`` where the tie rule of eq. (4) decided."""
    if not len(values):
        return "argmax"
    best = max(values)
    return "tie" if sum(1 for x in values if x == best) > 1 else "argmax"


class TraceWriter:
    """An observer that writes the trace to an open text stream."""

    def __init__(self, out: IO[str], source: TraceSource | None = None) -> None:
        self.out = out
        self.source = source or TraceSource()
        self.encoder: TraceEncoder | None = None

    def start(self, info: RunInfo) -> None:
        self.encoder = TraceEncoder(info.task)
        self.out.write(dumps(self.encoder.header(info, self.source)) + "\n")

    def tick(self, record: TickRecord) -> None:
        assert self.encoder is not None, "start() comes first"
        self.out.write(dumps(self.encoder.tick(record)) + "\n")

    def end(self, result: RunResult) -> None:
        self.out.write(dumps(TraceEncoder.result(result)) + "\n")
        self.out.flush()


# --- reading -------------------------------------------------------------------------------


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
    header: dict[str, Any]
    ticks: list[dict[str, Any]]
    result: dict[str, Any] | None

    def tick(self, n: int) -> dict[str, Any]:
        """The line of tick ``n`` (ticks are numbered from 0, one line each)."""
        if not 0 <= n < len(self.ticks):
            raise TraceFormatError(f"{self.path}: no tick {n} (the trace has {len(self.ticks)})")
        return self.ticks[n]

    def switches(self) -> list[dict[str, Any]]:
        """The ticks where the selected SBM, DBM, AP or mode changed (the first tick included)."""
        return switches(self.ticks)

    def path_xy(self) -> list[tuple[float, float]]:
        """The robot's path (the pose its scene names): true positions where the world reported
        them, else its estimate."""
        pose = scene_pose(self.header.get("scene"))
        return [robot_xy(t, pose) for t in self.ticks]


SELECTION_KEYS = ("sbm", "dbm", "ap", "mode")


def switches(ticks: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    last: tuple[Any, ...] | None = None
    for t in ticks:
        sel = t["selected"]
        key = tuple(sel[k] for k in SELECTION_KEYS)
        if key != last:
            out.append({"tick": t["tick"], **{k: sel[k] for k in SELECTION_KEYS}})
            last = key
    return out


def robot_xy(tick: Mapping[str, Any], pose: tuple[str, str, str] | None) -> tuple[float, float]:
    src = tick["true"] if pose is not None and pose[0] in tick["true"] else tick["percepts"]
    return pose_xy(src, pose)


def dbm_rows(header: Mapping[str, Any], tick: Mapping[str, Any], sbm: str) -> dict[str, Any]:
    """One SBM's DBMs at a tick, by name: V, V̂, STEP and the released gate."""
    names = header["sbms"][sbm]["dbms"]
    cols = tick["dbms"][sbm]
    return {n: {k: cols[k][j] for k in cols} for j, n in enumerate(names)}


def _lines(path: Path) -> Iterator[tuple[int, str]]:
    try:
        with open_trace(path) as handle:
            yield from enumerate(handle, start=1)
    except UnicodeDecodeError:
        raise TraceFormatError(f"{path}:1:1: not valid UTF-8 text") from None
    except OSError as err:
        raise TraceFormatError(f"{path}:1:1: cannot read the trace: {err}") from None


def parse_line(text: str, where: str) -> dict[str, Any]:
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


def check_header(header: Mapping[str, Any], where: str) -> None:
    version = header.get("ethobt_trace")
    if version != TRACE_VERSION:
        why = "no 'ethobt_trace' key" if version is None else f"version {version!r}"
        raise TraceFormatError(
            f"{where}:1: not an ethobt trace of version {TRACE_VERSION} ({why}); "
            "record it again with 'ethobt run TASK --trace FILE'"
        )


TICK_KEYS = ("tick", "percepts", "true", "drives", "signals", "sbms", "dbms", "selected")


def read_trace(path: Path) -> Trace:
    """Read and check a whole trace (header first, ticks numbered 0, 1, ...)."""
    return _parse(path, _lines(path))


def read_trace_text(text: str, path: Path) -> Trace:
    """A trace held in memory (e.g. a fresh run's), checked as :func:`read_trace` does."""
    return _parse(path, enumerate(text.splitlines(keepends=True), start=1))


def _parse(path: Path, lines: Iterable[tuple[int, str]]) -> Trace:
    header: dict[str, Any] | None = None
    ticks: list[dict[str, Any]] = []
    result: dict[str, Any] | None = None
    for number, text in lines:
        where = f"{path}:{number}"
        if not text.strip():
            continue
        data = parse_line(text.rstrip("\r\n"), where)
        if header is None:
            check_header(data, where)
            header = data
        elif result is not None:
            raise TraceFormatError(f"{where}:1: a line after the result line")
        elif "result" in data:
            result = data["result"]
        else:
            missing = [k for k in TICK_KEYS if k not in data]
            if missing:
                raise TraceFormatError(f"{where}:1: a tick line without {', '.join(missing)}")
            if data["tick"] != len(ticks):
                raise TraceFormatError(f"{where}:1: tick {data['tick']}, expected {len(ticks)}")
            ticks.append(data)
    if header is None:
        raise TraceFormatError(f"{path}:1:1: empty trace (no header line)")
    return Trace(path, header, ticks, result)


def state_at(at: str, tick: int | None = None) -> tuple[dict[str, Any], dict[str, float] | None]:
    """Percepts and drive levels for ``show-tree --at``: ``at`` is inline JSON or a file holding
    a percepts object, one trace line, or a whole trace (then ``tick``, default the last)."""
    if at.lstrip().startswith("{"):
        where, data = "--at:1", parse_line(at, "--at:1")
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
            data = trace.tick(len(trace.ticks) - 1 if tick is None else tick)
            where = f"{path}:{data['tick'] + 2}"
        elif len(lines) > 1:
            data = parse_line("".join(lines), where)
    if "percepts" in data and isinstance(data["percepts"], dict):  # one trace line
        drives = data.get("drives")
        return data["percepts"], drives if isinstance(drives, dict) else None
    return data, None
