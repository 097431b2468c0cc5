"""Writing a trace (docs/trace-format.md): the encoder of its lines and the writer observer.

``run --trace`` and the live monitor both turn the loop's records into lines with
:class:`TraceEncoder`; :class:`TraceWriter` is the observer that writes them to a stream.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, SupportsFloat

from ethobt.base.bounded import finite_json
from ethobt.base.version import __version__
from ethobt.dsl.registry import Action
from ethobt.dsl.spec import Task, dbm_children
from ethobt.engine.evaluation import signal_names
from ethobt.engine.motivation import DbmGraph
from ethobt.engine.observers import RunInfo, RunResult, TickRecord
from ethobt.traces.records import (
    TRACE_VERSION,
    DbmColumns,
    Reason,
    ResultLine,
    SbmStructure,
    SbmTerms,
    TickLine,
    TraceHeader,
)

TRUE_PREFIX = "true."


@dataclass(frozen=True)
class TraceSource:
    """What the run was built from, beyond :class:`RunInfo`: recorded in the header."""

    task_file: Path | None = None
    backend: str | None = None
    params: Mapping[str, object] = field(default_factory=dict)
    world_seed: int | None = None
    #: static geometry for drawing (the world kind's ``scene``): walls, zones and bodies of a
    #: plane, or the links of an arm
    scene: Mapping[str, object] | None = None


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


def dumps(data: object) -> str:
    """One JSON line; non-finite numbers (not JSON) become ``null``."""
    try:
        return json.dumps(data, allow_nan=False, default=_plain)
    except ValueError:
        return json.dumps(finite_json(data), allow_nan=False, default=_plain)


def _plain(value: object) -> str | float:
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, SupportsFloat):  # numpy scalars
        return float(value)
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def structure(task: Task) -> dict[str, SbmStructure]:
    """The task's SBMs and DBMs as the header records them (the order of the tick arrays)."""
    out: dict[str, SbmStructure] = {}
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

    def header(self, info: RunInfo, source: TraceSource) -> TraceHeader:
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

    def tick(self, record: TickRecord) -> TickLine:
        """One tick: percepts, true state, drives, every signal, eq. (5) terms, eqs. (1)-(2) per
        DBM with the STEP gates, and the selection of eq. (4) with its reason."""
        ev = record.evaluation
        sig = ev.signals
        percepts: dict[str, float | bool] = {}
        true: dict[str, float | bool] = {}
        for key, value in record.percepts.items():
            if key.startswith(TRUE_PREFIX):
                true[key[len(TRUE_PREFIX) :]] = value
            else:
                percepts[key] = value
        sbms: dict[str, SbmTerms] = {}
        dbms: dict[str, DbmColumns] = {}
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
    def result(result: RunResult) -> ResultLine:
        return {
            "result": {
                "success": result.success,
                "reason": result.reason,
                "steps": result.steps,
                "message": result.message,
            }
        }


def _joints(action: Action) -> list[float]:
    """Joint targets (an rnnpb AP's numpy array, or a sequence) as a JSON list."""
    return [] if action is None else [float(a) for a in action]


def _released(sbm: _Sbm, sig: Sequence[float]) -> list[int]:
    """Eq. (2)'s gate per DBM: STEP of the releasers summed strictly downstream of it, D(i)."""
    below = [0.0] * len(sbm.graph.child)
    for i, c in sbm.graph.down_links:  # children before parents
        below[i] = sig[sbm.releaser[c]] + below[c]
    return [1 if t > 0.0 else 0 for t in below]


def _reason(values: Sequence[float]) -> Reason:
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
