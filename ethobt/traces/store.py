"""The ticks of a trace held compressed in memory, so that a 100 MB part costs some 10 MB.

The reader validates each line once (:mod:`ethobt.traces.models`) and keeps its text, zlib-
compressed in blocks of :data:`BLOCK` lines; a tick is decompressed (its block, kept for the
next tick) and parsed again when it is asked for. A plot or a replay reads a long trace in time
proportional to it, with memory a fraction of it.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Iterator, Sequence
from typing import cast, overload

from ethobt.traces.records import TickLine

#: lines compressed together: enough for zlib to find the repeats between ticks
BLOCK = 64


class Ticks(Sequence[TickLine]):
    """The tick lines of one trace, in order, kept as compressed blocks of their JSON text."""

    def __init__(self) -> None:
        self._blocks: list[bytes] = []
        self._open: list[bytes] = []
        self._cached: tuple[int, list[bytes]] = (-1, [])

    def append(self, line: bytes) -> None:
        """Keep one validated tick line (its UTF-8 JSON text, without the line end)."""
        self._open.append(line)
        if len(self._open) == BLOCK:
            self._blocks.append(zlib.compress(b"\n".join(self._open), 1))
            self._open = []

    def __len__(self) -> int:
        return len(self._blocks) * BLOCK + len(self._open)

    @overload
    def __getitem__(self, index: int) -> TickLine: ...

    @overload
    def __getitem__(self, index: slice) -> Sequence[TickLine]: ...

    def __getitem__(self, index: int | slice) -> TickLine | Sequence[TickLine]:
        if isinstance(index, slice):
            return [self._line(i) for i in range(*index.indices(len(self)))]
        if index < 0:
            index += len(self)
        if not 0 <= index < len(self):
            raise IndexError(f"tick index {index} out of range")
        return self._line(index)

    def __iter__(self) -> Iterator[TickLine]:
        return (self._line(i) for i in range(len(self)))

    def _line(self, index: int) -> TickLine:
        block, k = divmod(index, BLOCK)
        if block == len(self._blocks):
            text = self._open[k]
        else:
            if self._cached[0] != block:
                self._cached = (block, zlib.decompress(self._blocks[block]).split(b"\n"))
            text = self._cached[1][k]
        return cast(TickLine, json.loads(text))

    def compressed_bytes(self) -> int:
        """What the ticks take in memory (compressed blocks and the open one)."""
        return sum(map(len, self._blocks)) + sum(map(len, self._open))
