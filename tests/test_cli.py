"""The command line: run summary, show-tree formats and the --at JSON contract."""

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


def test_run_prints_verdict_and_timeline(tmp_path: Path) -> None:
    trace, plot = tmp_path / "t.jsonl", tmp_path / "p.png"
    code, out = invoke("run", PBIG, "--start", "right", "--trace", str(trace), "--plot", str(plot))
    assert code == 0
    assert "success" in out and "move_to_box" in out and "push" in out
    assert len(trace.read_text().splitlines()) == 1 + 70 + 1  # header, a line per primitive, result
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_failure_exits_1() -> None:
    code, out = invoke("run", PBIG, "--max-steps", "5", "--quiet")
    assert code == 1 and out.startswith("failure")


def _percepts(tmp_path: Path, **values: float | bool) -> str:
    base: dict[str, float | bool] = {
        "box.seen": True,
        "box.bearing": 0.0,
        "box.dist": 1.0,
        "goal.seen": True,
        "goal.bearing": 0.0,
        "goal.dist": 1.5,
        "box_in_goal": False,
    }
    path = tmp_path / "p.json"
    path.write_text(json.dumps({**base, **values}))
    return str(path)


def test_show_tree_json_at_percepts_is_the_documented_contract(tmp_path: Path) -> None:
    code, out = invoke("show-tree", PBIG, "--format", "json", "--at", _percepts(tmp_path))
    assert code == 0
    data = json.loads(out)
    dbms = data["sbms"]["pbig"]["dbms"]
    assert dbms["move_to_box"]["value"] == 1.0 and dbms["move_to_box"]["passed"] == 0.0
    assert dbms["search"]["value"] == 0.0
    assert data["sbms"]["pbig"]["value"] == 0.3 + 0.1 * 1.0
    assert data["selected"] == {"sbm": "pbig", "dbm": "move_to_box", "ap": "move_to_box"}
    assert dbms["turn"]["next"] == "push" and dbms["push"]["next"] is None


def test_show_tree_lined_up_selects_push(tmp_path: Path) -> None:
    at = _percepts(tmp_path, **{"box.dist": 0.2, "box.bearing": 2.0, "goal.bearing": 1.0})
    code, out = invoke("show-tree", PBIG, "--format", "json", "--at", at)
    assert json.loads(out)["selected"]["dbm"] == "push"


def test_show_tree_text_dot_and_mermaid() -> None:
    code, text = invoke("show-tree", PBIG)
    assert code == 0 and "SBM pbig" in text and "move_to_box" in text
    _, dot = invoke("show-tree", PBIG, "--format", "dot")
    assert dot.startswith('digraph "pbig"') and "s0_d2 -> s0_d3;" in dot
    _, mermaid = invoke("show-tree", PBIG, "--format", "mermaid")
    assert mermaid.startswith("flowchart LR") and "s0_d2 --> s0_d3" in mermaid


def test_show_tree_bad_format_and_bad_percepts(tmp_path: Path) -> None:
    code, _ = invoke("show-tree", PBIG, "--format", "pdf")
    assert code == 2
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2")
    code, _ = invoke("show-tree", PBIG, "--at", str(bad))
    assert code == 2


def test_validate_all_shipped_tasks() -> None:
    code, out = invoke("validate", *map(str, sorted(TASKS.glob("*.yaml"))))
    assert code == 0 and out.count(": ok") == len(list(TASKS.glob("*.yaml")))
