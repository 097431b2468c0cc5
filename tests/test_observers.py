"""Observers as kinds: ``run`` attaches them through the registry (``--observe NAME[=ARG]`` or
a kind's own option), and the reference lists them."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli import app
from ethobt.dsl import registry
from ethobt.dsl.docgen import reference
from tests.conftest import TASKS

PBIG = str(TASKS / "pbig.yaml")


def invoke(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.output


def test_the_built_in_observers_are_kinds_that_declare_their_own_option() -> None:
    kinds = registry.observers(plugins=False)
    assert {name: kind.option for name, kind in kinds.items()} == {
        "plot": "--plot",
        "trace": "--trace",
        "ros2": None,  # the tick topic: --observe ros2 only (docs/ros2.md)
    }
    assert registry.OBSERVERS.names(plugins=False) == list(kinds)


def test_observe_trace_writes_the_bytes_that_trace_writes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "0")
    by_option, by_name = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    assert invoke("run", PBIG, "--quiet", "--trace", str(by_option))[0] == 0
    assert invoke("run", PBIG, "--quiet", "--observe", f"trace={by_name}")[0] == 0
    assert by_name.read_bytes() == by_option.read_bytes()


def test_observe_plot_draws_after_the_verdict_as_plot_does(tmp_path: Path) -> None:
    out = tmp_path / "path.png"
    code, text = invoke("run", PBIG, "--quiet", "--observe", f"plot={out}")
    assert code == 0
    assert text.index("success:") < text.index("trajectory plot: ")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("given", "said"),
    [
        (["--observe", "trac=x"], "--observe: unknown observer 'trac' (known: plot, ros2, trace"),
        (["--observe", "trace"], "--observe trace: give its PATH, as trace=PATH"),
        (
            ["--observe", "trace=a", "--trace", "b"],
            "--observe trace: given twice (also as --trace)",
        ),
        (["--observe", "plot=x.nope"], "unknown image format '.nope'"),
    ],
)
def test_a_bad_observe_is_one_line_with_exit_status_2(given: list[str], said: str) -> None:
    code, text = invoke("run", PBIG, "--quiet", *given)
    assert code == 2
    assert said in text and "Traceback" not in text and "success" not in text


def test_run_help_and_the_reference_list_the_observer_kinds() -> None:
    code, text = invoke("run", "--help")
    assert code == 0 and "--observe" in text and "plot | ros2 | trace" in text
    assert "| `trace` | `--trace` | PATH | a per-tick JSON Lines trace" in reference()


def test_loading_the_built_in_observer_kinds_does_not_import_matplotlib() -> None:
    code = (
        "import sys; from ethobt.dsl import registry; registry.observers(plugins=False); "
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported'"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
