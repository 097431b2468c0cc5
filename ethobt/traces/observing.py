"""What an observer kind is opened with, and the trace writer as a kind (``run --trace``).

``ethobt run`` opens each observer kind that its options name (``--observe NAME[=ARG]``, or a
kind's own option such as ``--trace``) with one :class:`ObserverContext`; a kind's ``open``
yields its observer (:class:`ethobt.engine.observers.Observer`) and finishes its output after
the run (:class:`ethobt.dsl.registry.ObserverKind`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ethobt.dsl.registry import ObserverKind
from ethobt.dsl.spec import Task
from ethobt.engine.settings import RunSettings
from ethobt.traces.writer import TraceSource, TraceWriter


@dataclass(frozen=True)
class ObserverContext:
    """The run an observer watches: its task, settings and trace header's source, and where
    a kind reports a line for the user (the command's console)."""

    task: Task
    settings: RunSettings
    source: TraceSource
    report: Callable[[str], None] = print


@contextmanager
def _trace(context: ObserverContext, arg: str | None) -> Iterator[TraceWriter]:
    """The trace file ``arg``, rotated as ``--trace-part-mb`` / ``--trace-keep`` ask."""
    from ethobt.traces.files import trace_output

    assert arg is not None, "a kind with an ARG is opened with one"
    options = context.settings.trace
    part, keep = (None, None) if options is None else (options.part_bytes, options.keep)
    with trace_output(Path(arg), part, keep) as out:
        yield TraceWriter(out, context.source)


TRACE = ObserverKind(
    "trace",
    "a per-tick JSON Lines trace (docs/trace-format.md; *.gz: compressed)",
    _trace,
    arg="PATH",
    option="--trace",
)
