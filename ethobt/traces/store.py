"""The ticks of a trace held compressed in memory, so that a 100 MB part costs some 10 MB.

The reader validates each line once (:mod:`ethobt.traces.models`) and keeps it as zlib-compressed
bytes; a tick is decompressed and parsed again when it is asked for. A plot or a replay reads a
long trace in time proportional to it with memory bounded by a fraction of it.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Iterator, Sequence
from typing import cast, overload

from ethobt.traces.records import TickLine


class Ticks(Sequence[TickLine]):
    """The tick lines of one trace, in order, each kept as its compressed JSON text."""

    def __init__(self) -> None:
        self._lines: list[bytes] = []

    def append(self, line: bytes) -> None:
        """Keep one validated tick line (its UTF-8 JSON text)."""
        self._lines.append(zlib.compress(line, 1))

    def __len__(self) -> int:
        return len(self._lines)

    @overload
    def __getitem__(self, index: int) -> TickLine: ...

    @overload
    def __getitem__(self, index: slice) -> Sequence[TickLine]: ...

    def __getitem__(self, index: int | slice) -> TickLine | Sequence[TickLine]:
        if isinstance(index, slice):
            return [self._line(i) for i in range(*index.indices(len(self)))]
        return self._line(index)

    def __iter__(self) -> Iterator[TickLine]:
        for packed in self._lines:
            yield cast(TickLine, json.loads(zlib.decompress(packed)))

    def _line(self, index: int) -> TickLine:
        return cast(TickLine, json.loads(zlib.decompress(self._lines[index])))

    def compressed_bytes(self) -> int:
        """What the ticks take in memory (their compressed text)."""
        return sum(len(p) for p in self._lines)
