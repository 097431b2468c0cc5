"""The command line: run summary, show-tree formats and the --at JSON contract."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer.main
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


def test_the_choices_are_the_librarys() -> None:
    """The enums mirror constants of modules the commands load only when they run."""
    from ethobt.cli import choices
    from ethobt.rnnpb.kernel import KERNELS
    from ethobt.rnnpb.plant import NaoLike
    from ethobt.rnnpb.protocol import PROTOCOLS
    from ethobt.rnnpb.references import ROBOTS
    from ethobt.rnnpb.training import OPTIMIZERS
    from ethobt.scale.shards import BACKENDS
    from ethobt.views.render import FORMATS

    def values(enum: type[choices.StrEnum]) -> list[str]:
        return [m.value for m in enum]

    assert values(choices.Format) == [*FORMATS, "svg", "png"]
    assert values(choices.Kernel) == list(KERNELS)
    assert values(choices.Optimizer) == list(OPTIMIZERS)
    assert values(choices.Protocol) == list(PROTOCOLS)
    assert values(choices.Backend) == list(BACKENDS)
    assert sorted(values(choices.Robot)) == sorted(ROBOTS)
    nao = {p.name: p.default for p in _options("imitate", "experiment") if p.name.startswith("nao")}
    assert nao == {"nao_lag": NaoLike.lag, "nao_gain": NaoLike.gain, "nao_noise": NaoLike.noise}


def _options(*command: str) -> list[Any]:
    """The parameters of a (sub)command, as typer built them."""
    found: Any = typer.main.get_command(app)
    for name in command:
        found = found.commands[name]
    return list(found.params)


def test_help_lists_the_choices_and_a_typo_gets_the_nearest() -> None:
    code, out = invoke("learn", "--help")
    assert code == 0 and "dyna | q | sprl" in " ".join(out.replace("│", " ").split())
    code, out = invoke("learn", PBIG, "--ap", "x", "--method", "spr")
    assert code == 2 and "--method: unknown method 'spr'" in out and "did you mean 'sprl'?" in out
    code, out = invoke("show-tree", PBIG, "--format", "mermiad")
    assert code == 2
    assert out.strip() == (
        "--format: unknown format 'mermiad' (known: dot, json, mermaid, png, svg, text; "
        "did you mean 'mermaid'?)"
    )


def test_world_choices_are_the_installed_entry_points() -> None:
    from importlib import metadata

    from ethobt.cli.choices import world_names

    installed = {e.name for e in metadata.entry_points(group="ethobt.worlds")}
    assert set(world_names()) == installed >= {"kinematic", "bullet", "arm", "arm3"}
    code, out = invoke("validate", PBIG, "--world", "bulet")
    assert code == 2 and "--world: unknown world backend 'bulet'" in out
    assert "did you mean 'bullet'?" in out
