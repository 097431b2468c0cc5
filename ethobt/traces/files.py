"""Where a trace goes on disk: atomically (a file appears, complete, when it is finished;
:mod:`ethobt.base.fileio`), gzip-compressed for a name ending in ``.gz``, and rotated into
complete parts for a robot that runs for days. The format itself is :mod:`ethobt.traces.records`."""

from __future__ import annotations

import gzip
import io
import json
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import IO, cast

from ethobt.base.fileio import open_atomic


@contextmanager
def trace_output(
    path: Path, part_bytes: int | None = None, keep: int | None = None
) -> Iterator[IO[str]]:
    """The text stream a trace is written to: atomic (a file appears, complete, when it is
    finished; :mod:`ethobt.base.fileio`) and gzip-compressed when the name ends in ``.gz``.

    With ``part_bytes`` the trace is rotated (:class:`RotatingTrace`): cut into numbered parts
    of about that many (uncompressed) bytes, each a complete trace, the newest ``keep`` kept.
    """
    if part_bytes is None:
        with _one_file(path) as text:
            yield text
        return
    rotating = RotatingTrace(path, part_bytes, keep)
    try:
        yield cast(IO[str], rotating)  # a text stream: write and flush are all TraceWriter uses
    except BaseException as err:
        rotating.abort(err)
        raise
    rotating.finish()


@contextmanager
def _one_file(path: Path) -> Iterator[IO[str]]:
    if path.suffix == ".mcap":  # ROS 2 message encoding (ethobt/traces/mcapfile.py)
        from ethobt.traces.mcapfile import McapLines

        with open_atomic(path) as raw:
            lines = McapLines(raw)
            yield cast(IO[str], lines)
            lines.finish()
        return
    with open_atomic(path) as raw:
        packed = gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) if path.suffix == ".gz" else None
        text = io.TextIOWrapper(packed or raw, encoding="utf-8", newline="\n")
        yield text
        text.flush()
        text.detach()
        if packed is not None:
            packed.close()  # writes the gzip trailer; leaves ``raw`` open


def part_path(path: Path, number: int) -> Path:
    """Where part ``number`` of a rotated trace goes: ``run.jsonl.gz`` -> ``run.0003.jsonl.gz``."""
    stem, dot, rest = path.name.partition(".")
    return path.with_name(f"{stem}.{number:04d}.{rest}" if dot else f"{stem}.{number:04d}")


def _part_header(header: str, first: str) -> str:
    """The header line of a part after the first: the trace's, with ``first_tick`` the number
    of the part's first tick line (``first``), so that the part reads alone."""
    data = json.loads(header)
    tick = json.loads(first).get("tick") if first.startswith('{"tick"') else None
    return json.dumps({**data, "first_tick": tick if isinstance(tick, int) else 0}) + "\n"


class RotatingTrace(io.TextIOBase):
    """A trace cut into parts, so that a robot that runs for days uses bounded disk: a new part
    starts (with the header line again, and its first tick's number, so that every part reads
    alone: docs/trace-format.md) once the current one
    holds ``part_bytes`` characters; each part is finished atomically, and with ``keep`` only
    the newest ``keep`` parts stay. Every ``write`` is one whole line (as TraceWriter's are)."""

    def __init__(self, path: Path, part_bytes: int, keep: int | None) -> None:
        super().__init__()
        self.path, self.part_bytes, self.keep = path, max(1, part_bytes), keep
        self.header: str | None = None
        self.parts = 0
        self._part: ExitStack | None = None
        self._out: IO[str] | None = None
        self._size = 0

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        if self.header is None:
            self.header = text
        elif self._size >= self.part_bytes:
            self._finish_part()
        if self._out is None:
            self._start_part(None if text is self.header else text)
        assert self._out is not None
        self._size += len(text)
        return self._out.write(text)

    def flush(self) -> None:
        if self._out is not None:
            self._out.flush()

    def _start_part(self, first: str | None) -> None:
        self.parts += 1
        self._part = ExitStack()
        self._out = self._part.enter_context(_one_file(part_path(self.path, self.parts)))
        self._size = 0
        if first is not None and self.header is not None:
            header = _part_header(self.header, first)
            self._size += len(header)
            self._out.write(header)

    def _finish_part(self) -> None:
        if self._part is not None:
            self._part.close()
        self._part = self._out = None
        if self.keep is not None and self.parts > self.keep:
            part_path(self.path, self.parts - self.keep).unlink(missing_ok=True)

    def finish(self) -> None:
        """The last part is complete: finish it."""
        self._finish_part()

    def abort(self, err: BaseException) -> None:
        """The run failed: drop the unfinished part (the finished ones stay)."""
        if self._part is not None:
            self._part.__exit__(type(err), err, err.__traceback__)
        self._part = self._out = None
