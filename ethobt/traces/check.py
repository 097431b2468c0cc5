"""``ethobt replay TRACE --check``: run a trace's task again as its header says, and compare.

The header names the task file with its sha256, the world backend, parameters and seed, and
the run's seed, start and step limit (docs/trace-format.md), which is all a fresh run needs.
The task file is the one the user names (``--task``), else the header's ``task_file``; either
way its bytes must have the header's sha256 *before* a byte of it is parsed, so that a trace
naming another file (``~/.ssh/id_rsa``) learns nothing of it: the error names only the path.
"""

from __future__ import annotations

import hashlib
import io
from collections.abc import Callable
from pathlib import Path

from ethobt.base.bounded import read_bytes
from ethobt.base.errors import EthobtError, PathError
from ethobt.dsl.loading import LoadedTask, load_task
from ethobt.dsl.world import World
from ethobt.dsl.yamlio.reader import MAX_BYTES
from ethobt.engine.interpreter import Interpreter
from ethobt.traces.reader import Trace, read_trace_text
from ethobt.traces.records import TICK_KEYS
from ethobt.traces.writer import TraceSource, TraceWriter

#: (task, backend, world seed, world parameters) -> the world and what the header records
WorldFactory = Callable[[LoadedTask, str, int | None, dict[str, object]], tuple[World, TraceSource]]
#: parameters that only show the run (a window, picture files): left out of a check
DISPLAY_ONLY = ("gui", "snapshots")


class TraceCheckError(EthobtError, ValueError):
    """The trace cannot be checked (no task file, or the file changed); says why."""


def verified_task(recorded: Trace, task: Path | None) -> Path:
    """The task file to run again: ``task``, else the header's; its sha256 is checked against
    the header's before it is parsed (a bounded read of a regular file, nothing quoted)."""
    h = recorded.header
    named = task if task is not None else h.get("task_file")
    if not named:
        raise TraceCheckError(
            f"{recorded.path}: the trace does not name its task file; give it with --task FILE"
        )
    path = Path(named)
    try:
        digest = hashlib.sha256(read_bytes(path, MAX_BYTES, "task file")).hexdigest()
    except PathError as err:
        why = f"{recorded.path}: cannot check against {path}: {err.message}"
        raise TraceCheckError(why) from None
    if digest != h["task_sha256"]:
        raise TraceCheckError(
            f"{recorded.path}: {path} is not the task file the trace was recorded from (its "
            "sha256 differs: the file changed, or the trace names another file)"
        )
    return path


def rerun(recorded: Trace, build: WorldFactory, task: Path | None = None) -> Trace:
    """The trace of a fresh run of the recorded task (``task``, else the header's, verified by
    its sha256 first), world, seed and start."""
    h = recorded.header
    w = h["world"]
    loaded = load_task(verified_task(recorded, task), w["backend"])  # the run's world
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
