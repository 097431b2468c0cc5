"""The per-tick trace: one JSON object per line (JSON Lines), written by an observer.

Line 1 is a header ``{"ethobt_trace": VERSION, "task": ..., "seed": ..., "start": ...}``; every
further line is one tick (see :func:`tick_record_json`). ``run --trace`` writes it; readers of
the format live here too, so that there is one definition of it.
"""

from __future__ import annotations

import json
from typing import IO, Any

from ethobt.interpreter import RunResult
from ethobt.observers import RunInfo, TickRecord
from ethobt.spec import Task

TRACE_VERSION = 1


def tick_record_json(task: Task, record: TickRecord) -> dict[str, Any]:
    """One tick as plain JSON data: percepts, V_SBM, V and V̂ of every DBM, the selection."""
    ev = record.evaluation
    action = record.action  # a primitive's name, joint targets (an array: no truth value) or None
    joints = [] if action is None or isinstance(action, str) else list(map(float, action))
    return {
        "tick": record.tick,
        "percepts": dict(record.percepts),
        "drives": dict(record.drives),
        "sbms": {name: ev.sbm_values[i] for i, name in enumerate(task.sbms)},
        "dbms": {
            name: {
                d.name: {"V": ev.dbm_values[i][j], "V_hat": ev.dbm_passed[i][j]}
                for j, d in enumerate(sbm.dbms)
            }
            for i, (name, sbm) in enumerate(task.sbms.items())
        },
        "selected": {"sbm": record.sbm, "dbm": record.dbm, "ap": record.ap, "mode": record.mode},
        "action": action if isinstance(action, str) else joints,
    }


class TraceWriter:
    """An observer that writes the trace to an open text stream."""

    def __init__(self, out: IO[str]) -> None:
        self.out = out
        self.task: Task | None = None

    def start(self, info: RunInfo) -> None:
        self.task = info.task
        header = {
            "ethobt_trace": TRACE_VERSION,
            "task": info.task.name,
            "seed": info.seed,
            "start": info.start,
            "max_steps": info.max_steps,
        }
        self.out.write(json.dumps(header) + "\n")

    def tick(self, record: TickRecord) -> None:
        assert self.task is not None, "start() comes first"
        self.out.write(json.dumps(tick_record_json(self.task, record), default=float) + "\n")

    def end(self, result: RunResult) -> None:
        self.out.flush()
