"""Command-line conventions: --version, -h, shell completion, --out for every format, no
silently ignored option, explicit replay modes, and every option's help in one style."""

from __future__ import annotations

import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest
import typer.main
from typer._click.core import Command, Context
from typer.core import TyperGroup, TyperOption
from typer.testing import CliRunner, Result

from cli import app
from ethobt.cli import SCHEMA_PATH
from tests.conftest import ROOT, TASKS

PBIG = str(TASKS / "pbig.yaml")
ETHOBT = Path(sys.executable).with_name("ethobt")
#: typer's own options, whose help is typer's
TYPERS = {"help", "install_completion", "show_completion"}


def invoke(*args: str) -> Result:
    return CliRunner().invoke(app, list(args))


def test_version_names_ethobt_numpy_pybullet_and_pydantic() -> None:
    result = invoke("--version")
    assert result.exit_code == 0
    line = result.output.strip()
    assert line.startswith(f"ethobt {metadata.version('ethobt')} (")
    for name in ("numpy", "pybullet", "pydantic"):
        assert f"{name} {metadata.version(name)}" in line


@pytest.mark.parametrize("args", [["-h"], ["run", "-h"], ["imitate", "train", "-h"]])
def test_dash_h_is_help(args: list[str]) -> None:
    result = invoke(*args)
    assert result.exit_code == 0 and "Usage:" in result.output


def test_shell_completion_completes_commands_and_options() -> None:
    env = {**os.environ, "_ETHOBT_COMPLETE": "complete_bash", "COMP_CWORD": "1"}
    words = subprocess.run(
        [str(ETHOBT)], env={**env, "COMP_WORDS": "ethobt va"}, capture_output=True, text=True
    )
    assert words.stdout.split() == ["validate"]
    env |= {"COMP_WORDS": "ethobt run --se", "COMP_CWORD": "2"}
    options = subprocess.run([str(ETHOBT)], env=env, capture_output=True, text=True)
    assert options.stdout.split() == ["--seed", "--serve"]
    assert "--install-completion" in invoke("--help").output


@pytest.mark.parametrize("format", ["text", "json", "dot", "mermaid", "svg"])
def test_show_tree_out_writes_what_stdout_would_show(format: str, tmp_path: Path) -> None:
    out = tmp_path / f"tree.{format}"
    shown = invoke("show-tree", PBIG, "--format", format)
    written = invoke("show-tree", PBIG, "--format", format, "--out", str(out))
    assert shown.exit_code == written.exit_code == 0
    assert written.output == "" and out.read_text() == shown.output


def test_show_tree_png_goes_to_its_out_file(tmp_path: Path) -> None:
    out = tmp_path / "tree.png"
    assert invoke("show-tree", PBIG, "--format", "png", "--out", str(out)).exit_code == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_schema_out_writes_the_schema_and_no_out_never_touches_the_package(
    tmp_path: Path,
) -> None:
    before = SCHEMA_PATH.stat().st_mtime_ns
    printed = invoke("schema")
    assert printed.exit_code == 0 and printed.output.startswith("{")
    assert invoke("schema", "--out", str(tmp_path / "s.json")).exit_code == 0
    assert (tmp_path / "s.json").read_text() == printed.output
    assert SCHEMA_PATH.stat().st_mtime_ns == before


def test_plot_out_is_the_folder_of_its_pngs(tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    assert invoke("run", PBIG, "--quiet", "--trace", str(trace)).exit_code == 0
    assert invoke("plot", str(trace), "--out", str(tmp_path / "plots")).exit_code == 0
    assert sorted(p.suffix for p in (tmp_path / "plots").iterdir()) == [".png"] * len(
        list((tmp_path / "plots").iterdir())
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", PBIG, "--port", "9000"], "--port needs --serve"),
        (["run", PBIG, "--paused"], "--paused needs --serve"),
        (["run", PBIG, "--trace-keep", "2"], "--trace-keep needs --trace FILE"),
        (["run", PBIG, "--snapshot-every", "3"], "--snapshot-every needs --snapshots DIR"),
        (["show-tree", PBIG, "--tick", "3"], "--tick needs --at TRACE"),
    ],
)
def test_an_option_that_does_not_apply_is_an_error(args: list[str], message: str) -> None:
    result = invoke(*args)
    assert result.exit_code == 2
    assert result.stderr.count("\n") == 1 and message in result.stderr


def test_replay_modes_are_explicit(tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    assert invoke("run", PBIG, "--quiet", "--trace", str(trace)).exit_code == 0
    nothing = invoke("replay", str(trace), "--no-serve")
    assert nothing.exit_code == 2 and "give --check" in nothing.stderr
    port = invoke("replay", str(trace), "--check", "--port", "9000")
    assert port.exit_code == 2 and "--port" in port.stderr
    checked = invoke("replay", str(trace), "--check", "--no-serve")
    assert checked.exit_code == 0 and "same 70 ticks" in checked.output


def test_reference_check_outside_the_checkout_says_missing_not_stale(tmp_path: Path) -> None:
    result = subprocess.run(
        [str(ETHOBT), "reference", "--check"], cwd=tmp_path, capture_output=True, text=True
    )
    assert result.returncode == 1
    assert "docs/dsl-reference.md is missing" in result.stderr and "stale" not in result.stderr
    assert (ROOT / "docs" / "dsl-reference.md").is_file()


def _commands(group: TyperGroup, ctx: Context) -> list[tuple[str, Command]]:
    found = []
    for name in group.list_commands(ctx):
        command = group.get_command(ctx, name)
        assert command is not None
        if isinstance(command, TyperGroup):
            found += [(f"{name} {n}", c) for n, c in _commands(command, ctx)]
        else:
            found.append((name, command))
    return found


def test_every_option_has_help_in_one_style() -> None:
    top = typer.main.get_command(app)
    assert isinstance(top, TyperGroup)
    bad = []
    for name, command in _commands(top, Context(top)):
        for param in command.params:
            text = getattr(param, "help", None)
            if param.name in TYPERS or not isinstance(param, TyperOption):
                continue
            ok = bool(text) and not text.startswith(("...", "…")) and not text.endswith(".")
            ok = ok and not (text[0].isupper() and text[1:2].islower())
            if not ok:
                bad.append(f"{name} {param.opts[0]}: {text!r}")
        paragraphs = (command.help or "").split("\n\n")
        if any("\n" in p for p in paragraphs):
            bad.append(f"{name}: its description breaks lines mid-paragraph")
    assert bad == []
