"""The CLI's one error boundary, unique node ids in the renderers, bounded run summaries, the
cached ``ethobt.evaluate`` and the write-back of symlinked, BOM and CRLF task files."""

from __future__ import annotations

import gzip
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ethobt
from benchmarks.soak import endless_task_text
from cli import app
from ethobt.base.errors import EXIT_BAD_INPUT, EXIT_BUG, EXIT_INTERRUPTED
from ethobt.dsl.loading import load_task
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.observers import TIMELINE_LIMIT
from ethobt.traces.records import TRACE_VERSION
from ethobt.views.render import render_dot, render_mermaid
from tests.conftest import ROOT, TASKS, make_task


def _wait_until(ready: Callable[[], bool], child: subprocess.Popen[bytes]) -> None:
    """Poll ``ready`` (a readiness signal, not a guess of how long start-up takes)."""
    deadline = time.monotonic() + 60
    while not ready():
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < deadline, "no readiness signal in 60 s"
        time.sleep(0.01)


def _loaded(pid: int, library: str) -> bool:
    """Whether process ``pid`` has mapped a shared library (an import has got that far)."""
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _written(folder: Path, besides: set[str]) -> bool:
    """Whether a file other than ``besides`` in ``folder`` has bytes in it."""
    return any(p.stat().st_size > 0 for p in folder.iterdir() if p.name not in besides)


@pytest.mark.parametrize("moment", ["while importing", "while running"])
def test_ctrl_c_at_any_moment_exits_130_without_a_traceback(tmp_path: Path, moment: str) -> None:
    """During the imports (once numpy's core has been mapped: ethobt's handler is in place and
    the command's modules are loading) and during an endless run (once ticks of its trace have
    reached the disk, in the file being written)."""
    endless = tmp_path / "endless.yaml"
    endless.write_text(endless_task_text())  # runs 10^6 ticks (benchmarks/soak.py)
    cmd = [sys.executable, str(ROOT / "cli.py"), "run", str(endless), "--max-steps", "1000000"]
    cmd += ["--trace", str(tmp_path / "t.jsonl")]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        if moment == "while importing":
            _wait_until(lambda: _loaded(child.pid, "_multiarray_umath"), child)
        else:
            _wait_until(lambda: _written(tmp_path, {"endless.yaml"}), child)
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=60)
    finally:  # an endless run must not outlive a failed test
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == EXIT_INTERRUPTED, err
    assert b"Traceback" not in err and b"KeyboardInterrupt" not in err, err
    assert err.strip() == b"interrupted"


BUGGY = Path(__file__).resolve().parent / "buggy"


def _with_buggy_world(tmp_path: Path) -> dict[str, str]:
    """An environment where the ``buggy`` world (tests/buggy) is installed: the module and its
    ``ethobt.worlds`` entry point on PYTHONPATH, as pip would leave them."""
    site = tmp_path / "site"
    info = site / "ethobt_buggy-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ethobt-buggy\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[ethobt.worlds]\nbuggy = ethobt_buggy:BUGGY\n")
    shutil.copy(BUGGY / "ethobt_buggy.py", site)
    return {**os.environ, "PYTHONPATH": os.pathsep.join((str(site), str(ROOT)))}


def test_a_plain_value_error_inside_a_run_is_reported_as_a_bug(tmp_path: Path) -> None:
    env = _with_buggy_world(tmp_path)
    cmd = [sys.executable, "-m", "ethobt", "run", str(BUGGY / "buggy.yaml"), "--quiet"]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert done.returncode == EXIT_BUG != EXIT_BAD_INPUT, done.stderr
    first, *rest = done.stderr.splitlines()
    assert first.startswith("ethobt: internal error (a bug in ethobt or a plug-in")
    assert first.endswith("ValueError: a bug inside act")
    assert rest[0] == "Traceback (most recent call last):" and "ethobt_buggy.py" in done.stderr


def test_a_user_mistake_in_the_same_run_is_positioned_lines_and_exit_2(tmp_path: Path) -> None:
    env = _with_buggy_world(tmp_path)
    task = BUGGY / "buggy.yaml"
    cmd = [sys.executable, "-m", "ethobt", "run", str(task), "--world", "kinematic"]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert done.returncode == EXIT_BAD_INPUT, done.stderr
    lines = done.stderr.splitlines()
    assert lines and all(line.startswith(f"{task}:") for line in lines), lines
    assert "unknown percept 'buggy.done'" in done.stderr and "Traceback" not in done.stderr


def test_an_os_error_is_one_line_with_the_path() -> None:
    result = CliRunner().invoke(app, ["schema", "--out", "/proc/no/such/dir/schema.json"])
    assert result.exit_code == 3
    assert result.stderr.strip().startswith("/proc/no/such/dir/schema.json: cannot write")


def test_dot_and_mermaid_ids_never_merge_two_dbms() -> None:
    task = make_task(
        {
            "a": {"dbms": [{"name": "b_c", "pf": "p", "ap": "noop"}]},
            "a_b": {"dbms": [{"name": "c", "pf": "p", "ap": "noop"}]},
        },
        {"p": "x"},
    )
    interp = Interpreter(task)
    for text in (render_dot(interp), render_mermaid(interp)):
        assert "s0_d0" in text and "s1_d0" in text
        assert "a_b_c" not in text


def test_a_long_run_keeps_a_bounded_timeline_but_exact_counts() -> None:
    task = make_task(
        {
            "s": {
                "dbms": [
                    {"name": "a", "pf": "pa", "ap": "noop", "next": None},
                    {"name": "b", "pf": "pb", "ap": "other", "next": None},
                ]
            }
        },
        {"pa": "t.odd", "pb": "1 - t.odd"},
        action_patterns={"noop": {"repeat": ["TURN_L"]}, "other": {"repeat": ["TURN_R"]}},
    )

    class Flip:
        primitives: dict[str, object] = {}

        def __init__(self) -> None:
            self.t = 0

        def reset(self, seed: int | None = None, start: str | None = None) -> dict:
            self.t = 0
            return {"t.odd": 0.0}

        def act(self, primitive: str) -> dict:
            self.t += 1
            return {"t.odd": float(self.t % 2)}

        def close(self) -> None:
            pass

    steps = 3 * TIMELINE_LIMIT
    result = Interpreter(task).run(Flip(), max_steps=steps)  # type: ignore[arg-type]
    assert len(result.timeline) == TIMELINE_LIMIT
    assert result.switches == steps - 1
    assert result.primitives_per_ap() == {"noop": steps // 2, "other": steps // 2}
    assert result.timeline[-1].end == steps


def test_ethobt_evaluate_reuses_the_compiled_interpreter(monkeypatch: pytest.MonkeyPatch) -> None:
    task = load_task(TASKS / "pbig.yaml").task
    percepts = {
        "box.seen": True,
        "box.dist": 0.1,
        "box.bearing": 0.0,
        "box_in_goal": False,
        "goal.seen": True,
        "goal.dist": 0.5,
        "goal.bearing": 0.0,
    }
    first = ethobt.evaluate(task, percepts)
    built: list[object] = []
    monkeypatch.setattr(ethobt, "Interpreter", lambda *a: built.append(a) or Interpreter(*a))
    assert ethobt.evaluate(task, percepts) == first
    assert built == []


def _learn(path: Path) -> CliRunner:
    result = CliRunner().invoke(
        app, ["learn", str(path), "--ap", "move_to_box", "--episodes", "2", "--seed", "2"]
    )
    assert result.exit_code == 0, result.stderr
    return result


def test_learning_into_a_symlink_writes_through_and_keeps_the_mode(tmp_path: Path) -> None:
    real = tmp_path / "real"
    real.mkdir()
    shutil.copy(TASKS / "pbig_learn.yaml", real / "t.yaml")
    (real / "t.yaml").chmod(0o640)
    link = tmp_path / "t.yaml"
    link.symlink_to(real / "t.yaml")
    _learn(link)
    assert link.is_symlink()
    assert "policy:" in (real / "t.yaml").read_text()
    assert (real / "t.yaml").stat().st_mode & 0o777 == 0o640


def test_learning_keeps_the_bom_and_crlf_line_endings(tmp_path: Path) -> None:
    text = (TASKS / "pbig_learn.yaml").read_text().replace("\n", "\r\n")
    path = tmp_path / "t.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    _learn(path)
    data = path.read_bytes()
    assert data.startswith(b"\xef\xbb\xbf") and b"policy:" in data
    assert data.count(b"\n") == data.count(b"\r\n")
    assert (tmp_path / "t.yaml.bak").read_bytes() == b"\xef\xbb\xbf" + text.encode()


def test_a_gzip_trace_holds_the_header_and_every_tick(tmp_path: Path) -> None:
    out = tmp_path / "run.jsonl.gz"
    args = ["run", str(TASKS / "pbig.yaml"), "--quiet", "--max-steps", "30", "--trace", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code in (0, 1), result.stderr
    header, *lines = map(json.loads, gzip.decompress(out.read_bytes()).decode().splitlines())
    assert header["ethobt_trace"] == TRACE_VERSION
    ticks = [line["tick"] for line in lines if "tick" in line]  # the last line: the result
    assert ticks == list(range(len(lines) - 1)) and "result" in lines[-1]


def test_a_rotated_trace_is_complete_parts_each_with_the_header(tmp_path: Path) -> None:
    out = tmp_path / "run.jsonl"
    args = [
        "run",
        str(TASKS / "pbig.yaml"),
        "--quiet",
        "--trace",
        str(out),
        "--trace-part-mb",
        "0.02",
        "--trace-keep",
        "2",
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.stderr
    parts = sorted(tmp_path.iterdir())
    assert [p.name for p in parts][-1].startswith("run.") and len(parts) == 2  # older dropped
    first_ticks = []
    for part in parts:
        lines = [json.loads(line) for line in part.read_text().splitlines()]
        assert lines[0]["ethobt_trace"] == TRACE_VERSION
        ticks = [line["tick"] for line in lines[1:] if "tick" in line]
        assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))
        first_ticks.append(ticks[0])
    assert first_ticks[0] > 0 and sorted(first_ticks) == first_ticks
