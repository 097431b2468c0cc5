"""Bounded readers: regular files only, with limits on size, nesting depth and integer length.

A FIFO, a device (``/dev/zero``) or a directory is refused at once, before a byte is read (it
is opened non-blocking and checked with ``fstat``); a file larger than the limit is refused
before it is read. JSON is parsed with the same limits as task YAML, and refuses ``NaN``,
``Infinity`` (not JSON) and numbers too large for a float (``1e400``).
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from ethobt.base.errors import EXIT_OS, LimitExceeded, PathError

MAX_JSON_BYTES = 10_000_000
MAX_PERCEPT_BYTES = 1_000_000
MAX_DEPTH = 100
MAX_INT_DIGITS = 64
#: JSON Lines (traces): the longest line, the most (decompressed) bytes of one file, and the most
#: whitespace between two lines; a gzip bomb ends at the first limit it passes
MAX_LINE_BYTES = 64 << 20
MAX_LINES_BYTES = 2 << 30
MAX_BLANK_BYTES = 1 << 20
_CHUNK = 1 << 20
#: a run of empty lines, skipped in one step
_LINE_ENDS = re.compile(rb"[\r\n]*")


def regular_file(path: Path | str, what: str = "file") -> None:
    """PathError unless ``path`` is a regular file (not a FIFO, device or directory)."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise PathError(path, "file not found") from None
    except OSError as err:
        raise PathError(path, f"cannot read file: {err.strerror or err}", EXIT_OS) from None
    if stat.S_ISDIR(info.st_mode):
        raise PathError(path, f"is a directory, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise PathError(path, f"is not a regular file (a FIFO or a device); not read as {what}")


def read_bytes(path: Path | str, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``; PathError if it is anything else or too big."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise PathError(path, "file not found") from None
    except OSError as err:
        raise PathError(path, f"cannot read file: {err.strerror or err}", EXIT_OS) from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise PathError(path, f"is a directory, not a {what}")
        if not stat.S_ISREG(info.st_mode):
            raise PathError(path, f"is not a regular file (a FIFO or a device); not read as {what}")
        if info.st_size > max_bytes:
            raise PathError(
                path, f"file is {info.st_size} bytes, larger than the {max_bytes}-byte limit"
            )
        chunks, total = [], 0
        while total <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as err:
        raise PathError(path, f"cannot read file: {err.strerror or err}", EXIT_OS) from None
    finally:
        os.close(fd)
    if total > max_bytes:
        raise PathError(
            path, f"file is over {max_bytes} bytes, larger than the {max_bytes}-byte limit"
        )
    return b"".join(chunks)


def bounded_lines(
    raw: IO[bytes],
    where: str,
    max_line: int = MAX_LINE_BYTES,
    max_total: int = MAX_LINES_BYTES,
    max_blank: int = MAX_BLANK_BYTES,
) -> Iterator[tuple[int, bytes]]:
    """The non-blank lines of a binary stream (line end removed) with their 1-based numbers,
    read in chunks so that no limit is passed by more than a chunk: a line longer than
    ``max_line``, more than ``max_total`` bytes in all, or more than ``max_blank`` bytes of blank
    lines in a row is a LimitExceeded ``WHERE:LINE:1: why``. Blank lines are skipped a run at a
    time, so that a file of blank lines costs what reading it costs."""
    buf, number, total, blank, scanned = bytearray(), 1, 0, 0, 0
    while chunk := raw.read(_CHUNK):
        total += len(chunk)
        if total > max_total:
            raise LimitExceeded(f"{where}:{number}:1: more than {max_total} bytes (the limit)")
        buf += chunk
        start = 0
        while True:
            skip = _LINE_ENDS.match(buf, start)
            assert skip is not None  # the pattern matches the empty string
            number += buf.count(b"\n", start, skip.end())
            blank += skip.end() - start
            start = skip.end()
            if blank > max_blank:
                raise LimitExceeded(f"{where}:{number}:1: more than {max_blank} bytes of "
                                    "blank lines in a row (the limit)")  # fmt: skip
            end = buf.find(b"\n", max(start, scanned))
            if end < 0:
                break
            if end - start > max_line:
                raise LimitExceeded(f"{where}:{number}:1: a line over {max_line} bytes (the limit)")
            line = bytes(memoryview(buf)[start:end])
            if not line.isspace():
                yield number, line
                blank = 0
            else:  # spaces only: counted as blank
                blank += end - start
            number, start, scanned = number + 1, end + 1, 0
        if start:
            del buf[:start]
        scanned = len(buf)
        if scanned > max_line:
            raise LimitExceeded(f"{where}:{number}:1: a line over {max_line} bytes (the limit)")
    if buf and not buf.isspace():
        yield number, bytes(buf)


def _int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise ValueError(f"an integer of {len(text)} digits (the limit is {MAX_INT_DIGITS})")
    return int(text)


def _float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{text} is not a finite number")
    return value


def _constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def _depth(value: object, limit: int) -> int:
    """Nesting depth of parsed JSON, stopping as soon as it passes ``limit``."""
    stack: list[tuple[object, int]] = [(value, 1)]
    deepest = 0
    while stack:
        item, depth = stack.pop()
        if depth > limit:
            return depth
        deepest = max(deepest, depth)
        children = (
            item.values() if isinstance(item, dict) else item if isinstance(item, list) else ()
        )
        stack.extend((child, depth + 1) for child in children)
    return deepest


def loads(text: str, max_depth: int = MAX_DEPTH) -> object:
    """``json.loads`` with the limits; raises what json does (JSONDecodeError with its
    position), ValueError (a limit) or RecursionError."""
    value: object = json.loads(
        text, parse_int=_int, parse_float=_float, parse_constant=_constant
    )
    if _depth(value, max_depth) > max_depth:
        raise ValueError(f"JSON nested deeper than {max_depth} levels")
    return value


def loads_shaped(text: str) -> object:
    """``json.loads`` of text whose shape a strict model validates next (a trace's tick line):
    the integer limit and no ``NaN``/``Infinity`` tokens here; nesting and non-finite floats
    (``1e400``) are left to the model, which refuses both, so that a long trace parses at
    ``json``'s speed."""
    return json.loads(text, parse_int=_int, parse_constant=_constant)


def parse_json(text: str, where: Path | str, max_depth: int = MAX_DEPTH) -> object:
    """``json.loads`` with the limits; every problem is a PathError naming ``where``."""
    try:
        value: object = json.loads(
            text, parse_int=_int, parse_float=_float, parse_constant=_constant
        )
    except json.JSONDecodeError as err:
        raise PathError(where, f"line {err.lineno} column {err.colno}: {err.msg}") from None
    except ValueError as err:
        raise PathError(where, f"not valid JSON: {err}") from None
    except RecursionError:
        raise PathError(where, f"JSON nested deeper than {max_depth} levels") from None
    if _depth(value, max_depth) > max_depth:
        raise PathError(where, f"JSON nested deeper than {max_depth} levels")
    return value


def load_json(
    path: Path | str, max_bytes: int = MAX_JSON_BYTES, what: str = "JSON file"
) -> object:
    """Read and parse a JSON file within the limits (UTF-8 only); the caller checks its shape."""
    raw = read_bytes(path, max_bytes, what)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise PathError(path, f"is not valid UTF-8 (byte {err.start}: {err.reason})") from None
    return parse_json(text, path)


def finite_json(value: object) -> object:
    """``value`` with every non-finite float replaced by None, so that ``json.dumps`` gives
    valid JSON (JSON has no NaN or Infinity)."""
    if isinstance(value, float):
        return value if value == value and value not in (float("inf"), float("-inf")) else None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_json(v) for v in value]
    return value


def memory_limit() -> int:
    """Bytes one piece of work may allocate: half the memory the system has available now."""
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        available = 8 << 30
    return max(available // 2, 64 << 20)


def ensure_fits(nbytes: float, what: str) -> None:
    """Refuse work whose arrays would not fit in memory, before it starts (LimitExceeded)."""
    limit = memory_limit()
    if nbytes > limit:
        raise LimitExceeded(
            f"{what} needs about {nbytes / 2**20:,.0f} MiB, more than the {limit / 2**20:,.0f} MiB "
            "this machine can give it; choose smaller sizes"
        )
