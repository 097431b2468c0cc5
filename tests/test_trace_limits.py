"""Compressed traces and the documented limits: a truncated or corrupt gzip, a gzip bomb, a
percept file over 1 MB, a step limit over the DSL's 1,000,000 each end in one line with the
documented status (docs/errors.md, docs/trace-format.md), within the limits and in well under a
second each; every rotated part reads alone."""

from __future__ import annotations

import gzip
import io
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli import app
from ethobt.base import bounded
from ethobt.base.errors import LimitExceeded
from ethobt.traces.reader import read_trace
from tests.conftest import TASKS, terminated

PBIG = str(TASKS / "pbig.yaml")


def invoke(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.output.strip()


@pytest.fixture(scope="module")
def packed(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """A whole pbig run's trace, gzip-compressed."""
    trace = tmp_path_factory.mktemp("packed") / "t.jsonl.gz"
    code, _ = invoke("run", PBIG, "--start", "right", "--trace", str(trace), "--quiet")
    assert code == 0
    return trace.read_bytes()


def _one_line(code: int, out: str, status: int = 2) -> None:
    assert code == status, out
    assert "\n" not in out and "Traceback" not in out and "Aborted" not in out, out


def _members(data: bytes, times: int) -> bytes:
    """``times`` copies of ``data`` as one gzip file of concatenated members: a bomb of
    ``times * len(data)`` bytes built from one cheap compression."""
    return gzip.compress(data, compresslevel=1, mtime=0) * times


def test_the_compressed_trace_reads(packed: bytes, tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl.gz"
    path.write_bytes(packed)
    assert len(read_trace(path).ticks) == 70


CUTS = [0.0005, 0.001, 0.002, 0.01, 0.1, 0.25, 0.5, 0.75, 0.99, 0.999]


@pytest.mark.parametrize("fraction", CUTS)
def test_a_truncated_gzip_trace_is_one_line_exit_2(
    packed: bytes, tmp_path: Path, fraction: float
) -> None:
    path = tmp_path / "cut.jsonl.gz"
    path.write_bytes(packed[: max(1, int(len(packed) * fraction))])
    plot = ["plot", str(path), "--out", str(tmp_path)]
    for command in (plot, ["replay", str(path), "--no-serve"]):
        code, out = invoke(*command)
        _one_line(code, out)
        assert str(path) in out


def test_bad_deflate_data_is_one_line_exit_2(packed: bytes, tmp_path: Path) -> None:
    path = tmp_path / "bad.jsonl.gz"
    middle = len(packed) // 2
    path.write_bytes(packed[:middle] + bytes(b ^ 0x5A for b in packed[middle : middle + 64])
                     + packed[middle + 64 :])  # fmt: skip
    code, out = invoke("replay", str(path), "--no-serve")
    _one_line(code, out)
    assert "compressed data" in out or "CRC" in out or "not JSON" in out or "UTF-8" in out


def test_not_gzip_at_all_is_one_line_exit_2(tmp_path: Path) -> None:
    path = tmp_path / "plain.jsonl.gz"
    path.write_text('{"ethobt_trace": 2}\n')
    code, out = invoke("plot", str(path), "--out", str(tmp_path))
    _one_line(code, out)
    assert "not a valid gzip file" in out


@pytest.fixture(scope="module")
def bomb(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """1.5 GiB of one line, in 1.5 MB of gzip."""
    path = tmp_path_factory.mktemp("bomb") / "bomb.jsonl.gz"
    path.write_bytes(_members(b"0" * (16 << 20), 96))
    return path


@pytest.mark.parametrize("command", ["plot", "replay --check", "show-tree --at"])
def test_a_one_line_gzip_bomb_of_1_5_gb_stops_at_the_default_line_limit(
    bomb: Path, tmp_path: Path, command: str
) -> None:
    args = {
        "plot": ["plot", str(bomb), "--out", str(tmp_path)],
        "replay --check": ["replay", str(bomb), "--check"],
        "show-tree --at": ["show-tree", PBIG, "--at", str(bomb)],
    }[command]
    code, out = invoke(*args)
    _one_line(code, out)
    assert f"{bomb}:1:1: a line over {bounded.MAX_LINE_BYTES} bytes (the limit)" in out


def test_600_mb_of_blank_lines_stop_at_the_blank_limit(tmp_path: Path) -> None:
    bomb = tmp_path / "blank.jsonl.gz"
    bomb.write_bytes(_members(b"\n" * (16 << 20), 38))
    code, out = invoke("plot", str(bomb), "--out", str(tmp_path))
    _one_line(code, out)
    assert f"more than {bounded.MAX_BLANK_BYTES} bytes of blank lines in a row" in out


class _Endless(io.RawIOBase):
    """A stream of 1 MiB lines without end (a bomb that compresses to nothing)."""

    line = b"x" * ((1 << 20) - 1) + b"\n"

    def readable(self) -> bool:
        return True

    def read(self, size: int = -1) -> bytes:
        return self.line


def test_the_default_total_limit_ends_an_endless_stream() -> None:
    with pytest.raises(LimitExceeded, match=f"f:2049:1: more than {bounded.MAX_LINES_BYTES} bytes"):
        for _ in bounded.bounded_lines(_Endless(), "f"):
            pass


def test_the_limits_can_be_lowered_and_count_lines_across_chunks() -> None:
    text = b"a\n\n\n" + b"b" * 3_000_000 + b"\n  \n" + b"c\r\n"
    assert [(n, len(x)) for n, x in bounded.bounded_lines(io.BytesIO(text), "f")] == [
        (1, 1), (4, 3_000_000), (6, 2),
    ]  # fmt: skip
    with pytest.raises(LimitExceeded, match="f:4:1: a line over 100 bytes"):
        list(bounded.bounded_lines(io.BytesIO(text), "f", max_line=100))
    with pytest.raises(LimitExceeded, match="more than 1000 bytes"):
        list(bounded.bounded_lines(io.BytesIO(text), "f", max_total=1000))


def test_a_percept_file_over_1_mb_is_refused(packed: bytes, tmp_path: Path) -> None:
    percepts = tmp_path / "big.json"
    percepts.write_text(json.dumps({"box.seen": True, "pad": "x" * 2_000_000}))
    code, out = invoke("show-tree", PBIG, "--at", str(percepts))
    _one_line(code, out)
    assert f"larger than the {bounded.MAX_PERCEPT_BYTES}-byte limit" in out
    small = tmp_path / "small.json"
    line = json.loads(gzip.decompress(packed).splitlines()[5])
    small.write_text(json.dumps(line, indent=1))  # one trace line, on many lines
    code, out = invoke("show-tree", PBIG, "--at", str(small))
    assert code == 0, out


@pytest.mark.parametrize("steps", ["1000001", "1000000000000"])
def test_run_max_steps_over_the_dsl_cap_is_refused(steps: str) -> None:
    code, out = invoke("run", PBIG, "--max-steps", steps)
    _one_line(code, out)
    assert "--max-steps must be between 1 and 1,000,000" in out


def test_every_rotated_part_reads_alone(tmp_path: Path) -> None:
    trace = tmp_path / "run.jsonl.gz"
    code, _ = invoke("run", PBIG, "--start", "right", "--trace", str(trace), "--quiet",
                     "--trace-part-mb", "0.02")  # fmt: skip
    assert code == 0
    parts = sorted(tmp_path.glob("run.*.jsonl.gz"))
    assert len(parts) >= 3
    first = 0
    for part in parts:
        read = read_trace(part)
        assert read.first == first and read.ticks[0]["tick"] == first
        assert read.tick(first)["tick"] == first
        first += len(read.ticks)
        code, out = invoke("plot", str(part), "--out", str(tmp_path / f"plots-{part.name}"))
        assert code == 0, out
    assert first == 70 and read.result is not None
    headers = [json.loads(gzip.decompress(p.read_bytes()).split(b"\n", 1)[0]) for p in parts]
    assert "first_tick" not in headers[0]  # the first part (and an unrotated trace): as before
    assert [h["first_tick"] for h in headers[1:]] == [read_trace(p).first for p in parts[1:]]


def test_show_tree_svg_of_a_task_over_the_figure_limit_is_refused_at_once(tmp_path: Path) -> None:
    from benchmarks.synthetic import SYNTHETIC_WORLD, generate
    from ethobt.dsl import registry
    from ethobt.views.treeview import MAX_FIGURE_DBMS

    # registered on import, but another test may have put the registry back since
    registry.register_world(SYNTHETIC_WORLD)
    task = generate(1, MAX_FIGURE_DBMS + 1, "chain").write(tmp_path)
    for fmt in ("svg", "png"):
        code, out = invoke("show-tree", str(task), "--format", fmt, "--out", str(tmp_path / "t"))
        _one_line(code, out)
        assert f"the task has 1,001 DBMs, more than the {MAX_FIGURE_DBMS:,}" in out
    assert not (tmp_path / "t").exists()
    code, out = invoke("show-tree", str(task), "--format", "mermaid")
    assert code == 0 and out.count("-->") == MAX_FIGURE_DBMS


def _with_task_file(packed: bytes, tmp_path: Path, task_file: str) -> Path:
    lines = gzip.decompress(packed).decode().splitlines()
    header = json.loads(lines[0])
    header["task_file"] = task_file
    path = tmp_path / "planted.jsonl"
    path.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    return path


def test_replay_check_never_parses_or_quotes_a_file_the_trace_names(
    packed: bytes, tmp_path: Path
) -> None:
    secret = tmp_path / "secret.yaml"
    secret.write_text("password: hunter2\nsbms: [1\n")
    trace = _with_task_file(packed, tmp_path, str(secret))
    code, out = invoke("replay", str(trace), "--check")
    _one_line(code, out, status=1)
    assert "hunter2" not in out and "password" not in out and "sha256 differs" in out
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    code, out = invoke("replay", str(_with_task_file(packed, tmp_path, str(fifo))), "--check")
    _one_line(code, out, status=1)
    assert "not a regular file" in out


def test_replay_check_runs_the_task_file_the_user_names(packed: bytes, tmp_path: Path) -> None:
    trace = _with_task_file(packed, tmp_path, str(tmp_path / "gone.yaml"))
    code, out = invoke("replay", str(trace), "--check", "--task", PBIG)
    assert code == 0 and "same 70 ticks" in out, out
    other = str(TASKS / "pbig_charging.yaml")
    code, out = invoke("replay", str(trace), "--check", "--task", other)
    _one_line(code, out, status=1)
    assert f"{other} is not the task file the trace was recorded from" in out


SPIN = """ethobt: 1
name: spin
world: {name: pbig, backend: kinematic, seed: 0, max_steps: 1000000}
perception: {always: "1"}
action_patterns: {spin: {repeat: [TURN_L]}}
sbms: {s: {dbms: [{name: spin, pf: always, ap: spin}]}}
"""


@pytest.mark.parametrize("trace", ["t.jsonl", "t.jsonl.gz"])
def test_sigterm_during_run_trace_leaves_no_temporary_and_exits_143(
    tmp_path: Path, trace: str
) -> None:
    task = tmp_path / "spin.yaml"
    task.write_text(SPIN)
    command = [sys.executable, "-m", "ethobt", "run", str(task), "--trace", str(tmp_path / trace)]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while not any(".tmp" in p.name for p in tmp_path.iterdir()):  # the run is writing
            assert child.poll() is None and time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        err = terminated(child, timeout=30)
    assert child.returncode == 143 and err.strip() == "terminated", err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spin.yaml"]


@pytest.mark.parametrize("trace", ["t.jsonl", "t.jsonl.gz"])
def test_run_trace_on_a_full_disk_exits_3_and_leaves_nothing(tmp_path: Path, trace: str) -> None:
    def small_files() -> None:  # the OS refuses a file over 3 kB, as a full disk does
        resource.setrlimit(resource.RLIMIT_FSIZE, (3_000, 3_000))

    out = tmp_path / trace
    done = subprocess.run([sys.executable, "-m", "ethobt", "run", PBIG, "--trace", str(out),
                           "--quiet", "--start", "right"], capture_output=True, text=True,
                          preexec_fn=small_files, timeout=60, check=False)  # fmt: skip
    assert done.returncode == 3, done.stderr
    assert done.stderr.strip() == f"{out}: cannot write: File too large"
    assert list(tmp_path.iterdir()) == []
