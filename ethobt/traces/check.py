"""``ethobt replay TRACE --check``: run a trace's task again as its header says, and compare.

The header names the task file with its sha256, the world backend, parameters and seed, and
the run's seed, start and step limit (docs/trace-format.md), which is all a fresh run needs.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path

from ethobt.base.errors import EthobtError
from ethobt.dsl.loading import LoadedTask, load_task
from ethobt.dsl.world import World
from ethobt.engine.interpreter import Interpreter
from ethobt.traces.reader import Trace, read_trace_text
from ethobt.traces.records import TICK_KEYS
from ethobt.traces.writer import TraceSource, TraceWriter, file_sha256

#: (task, backend, world seed, world parameters) -> the world and what the header records
WorldFactory = Callable[[LoadedTask, str, int | None, dict[str, object]], tuple[World, TraceSource]]
#: parameters that only show the run (a window, picture files): left out of a check
DISPLAY_ONLY = ("gui", "snapshots")


class TraceCheckError(EthobtError, ValueError):
    """The trace cannot be checked (no task file, or the file changed); says why."""


def rerun(recorded: Trace, build: WorldFactory) -> Trace:
    """The trace of a fresh run of the recorded task, world, seed and start."""
    h = recorded.header
    task_file = h.get("task_file")
    if not task_file:
        raise TraceCheckError(f"{recorded.path}: the trace does not name its task file")
    w = h["world"]
    loaded = load_task(Path(task_file), w["backend"])  # the run's world, its declaration
    if file_sha256(loaded.path) != h["task_sha256"]:
        raise TraceCheckError(
            f"{recorded.path}: {loaded.path} changed since the trace was recorded (sha256)"
        )
    params = {k: v for k, v in w["params"].items() if k not in DISPLAY_ONLY}
    world, source = build(loaded, w["backend"], w["seed"], params)
    out = io.StringIO()
    try:
        Interpreter(loaded.task, loaded.path.parent).run(
            world,
            seed=h["seed"],
            start=h["start"],
            max_steps=h["max_steps"],
            observers=[TraceWriter(out, source)],
        )
    finally:
        world.close()
    return read_trace_text(out.getvalue(), recorded.path)


def first_difference(recorded: Trace, fresh: Trace) -> str | None:
    """Where a fresh run's trace departs from a recorded one (the header's time aside)."""
    for key in ("task", "task_sha256", "world", "seed", "start", "max_steps", "signals", "sbms"):
        if recorded.header.get(key) != fresh.header.get(key):
            old, new = recorded.header.get(key), fresh.header.get(key)
            return f"header '{key}': recorded {old!r}, now {new!r}"
    for old, new in zip(recorded.ticks, fresh.ticks, strict=False):
        for key in TICK_KEYS:
            if old[key] != new[key]:
                return f"tick {old['tick']}, '{key}': recorded {old[key]!r}, now {new[key]!r}"
    if len(recorded.ticks) != len(fresh.ticks):
        return f"recorded {len(recorded.ticks)} ticks, now {len(fresh.ticks)}"
    if recorded.result != fresh.result:
        return f"result: recorded {recorded.result!r}, now {fresh.result!r}"
    return None
