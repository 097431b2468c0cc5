"""The commands that read traces: plot, replay --check, show-tree --at a trace, svg/png."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from cli import app
from tests.conftest import TASKS

PBIG = str(TASKS / "pbig.yaml")


def invoke(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.output


def _trace(tmp_path: Path) -> Path:
    trace = tmp_path / "t.jsonl"
    code, _ = invoke("run", PBIG, "--start", "right", "--trace", str(trace), "--quiet")
    assert code == 0
    return trace


def test_plot_writes_values_and_arena_pngs(tmp_path: Path) -> None:
    code, out = invoke("plot", str(_trace(tmp_path)), "--out", str(tmp_path / "plots"))
    assert code == 0
    for name in ("values.png", "arena.png"):
        assert (tmp_path / "plots" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_replay_check_reruns_the_header_and_finds_a_difference(tmp_path: Path) -> None:
    trace = _trace(tmp_path)
    code, out = invoke("replay", str(trace), "--check")
    assert code == 0 and "same 70 ticks" in out
    lines = trace.read_text().splitlines()
    tick = json.loads(lines[5])
    tick["dbms"]["pbig"]["V"][1] = 9.0
    lines[5] = json.dumps(tick)
    trace.write_text("\n".join(lines) + "\n")
    code, out = invoke("replay", str(trace), "--check")
    assert code == 1 and "differs at tick 4, 'dbms'" in out


def test_show_tree_at_a_trace_tick_or_line_highlights_the_selection(tmp_path: Path) -> None:
    trace = _trace(tmp_path)
    code, out = invoke("show-tree", PBIG, "--at", str(trace), "--tick", "20", "--format", "json")
    assert code == 0
    data = json.loads(out)
    recorded = json.loads(trace.read_text().splitlines()[21])
    assert data["selected"]["dbm"] == recorded["selected"]["dbm"] == "turn"
    assert data["sbms"]["pbig"]["dbms"]["turn"]["value"] == recorded["dbms"]["pbig"]["V"][2]
    code, out = invoke("show-tree", PBIG, "--at", trace.read_text().splitlines()[21])
    assert code == 0 and "◀" in out
    code, svg = invoke("show-tree", PBIG, "--at", str(trace), "--tick", "20", "--format", "svg")
    assert code == 0 and svg.lstrip().startswith("<?xml") and "<svg" in svg
    png = tmp_path / "tree.png"
    code, _ = invoke("show-tree", PBIG, "--format", "png", "--out", str(png))
    assert code == 0 and png.read_bytes()[:4] == b"\x89PNG"


def test_trace_commands_reject_bad_input_with_one_line(tmp_path: Path) -> None:
    trace = _trace(tmp_path)
    code, out = invoke("show-tree", PBIG, "--at", str(trace), "--tick", "999")
    assert code == 2 and "no tick 999" in out
    code, out = invoke("show-tree", PBIG, "--format", "png")
    assert code == 2 and "needs --out" in out
    old = tmp_path / "old.jsonl"
    old.write_text('{"ethobt_trace": 1, "task": "pbig"}\n')
    for command in (["plot", str(old)], ["replay", str(old)]):
        code, out = invoke(*command)
        assert code == 2 and out.strip().endswith("--trace FILE'") and "Traceback" not in out
