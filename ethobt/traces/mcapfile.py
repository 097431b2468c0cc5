"""A trace as MCAP with ROS 2 message encoding (``run --trace t.mcap``), for Foxglove and
rosbag tools: the same lines as a ``.jsonl`` trace (docs/trace-format.md), each one a
``std_msgs/msg/String`` message (its ``data`` the JSON line) on ``/ethobt/trace`` (the
header and the result line) or ``/ethobt/tick`` (one per tick), in file order.

The ``mcap`` and ``mcap-ros2-support`` libraries (the ``[ros2]`` extra) are imported only
when a ``.mcap`` path is written or read.
"""

from __future__ import annotations

import io
import os
import struct
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from ethobt.base.errors import EthobtError
from ethobt.traces.records import TraceFormatError

SUFFIX = ".mcap"
TICK_TOPIC = "/ethobt/tick"
TRACE_TOPIC = "/ethobt/trace"
STRING = "std_msgs/msg/String"


class McapMissing(EthobtError):
    """A ``.mcap`` trace without the ``[ros2]`` extra installed."""


def _libraries() -> tuple[Any, Any, Any]:
    try:
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory
        from mcap_ros2.writer import Writer
    except ImportError as err:
        raise McapMissing(
            f"a .mcap trace needs the [ros2] extra (pip install 'ethobt[ros2]'): {err}"
        ) from None
    return make_reader, DecoderFactory, Writer


class McapLines(io.TextIOBase):
    """A text stream whose every ``write`` (one whole trace line, as TraceWriter's are) is
    one message of an MCAP file written to ``raw``; :meth:`finish` writes its summary."""

    def __init__(self, raw: IO[bytes]) -> None:
        super().__init__()
        _, _, writer = _libraries()
        self._writer = writer(raw)
        self._schema = self._writer.register_msgdef(STRING, "string data")
        fixed = os.environ.get("SOURCE_DATE_EPOCH")  # the same run gives the same bytes
        self._fixed_ns = int(fixed) * 1_000_000_000 if fixed and fixed.isdigit() else None
        self._count = 0

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        for line in text.splitlines():
            if line.strip():
                self._message(line)
        return len(text)

    def _message(self, line: str) -> None:
        topic = TICK_TOPIC if line.startswith('{"tick"') else TRACE_TOPIC
        if self._fixed_ns is not None:
            at = self._fixed_ns + self._count * 1_000_000  # a millisecond a line
        else:
            at = time.time_ns()
        self._writer.write_message(
            topic, self._schema, {"data": line}, log_time=at, publish_time=at, sequence=self._count
        )
        self._count += 1

    def finish(self) -> None:
        self._writer.finish()


def lines(path: Path) -> Iterator[str]:
    """The JSON lines of an MCAP trace, in file order, decoded with the ROS 2 decoder."""
    make_reader, decoder_factory, _ = _libraries()
    from mcap.exceptions import McapError

    with path.open("rb") as handle:
        reader = make_reader(handle, decoder_factories=[decoder_factory()])
        try:
            for _, channel, _, decoded in reader.iter_decoded_messages(log_time_order=False):
                if channel.topic in (TICK_TOPIC, TRACE_TOPIC):
                    yield str(decoded.data) + "\n"
        except (McapError, ValueError, EOFError, KeyError, struct.error) as err:
            raise TraceFormatError(f"{path}:1:1: not a readable MCAP trace: {err}") from None
