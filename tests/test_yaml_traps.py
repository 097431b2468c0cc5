"""YAML traps an expression falls into give one error that says how to quote it, and the
quoted form it shows validates (docs/common-mistakes.md)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ethobt
from cli import app
from tests.conftest import ROOT, TASKS

CHARGING = (TASKS / "charging.yaml").read_text()
PBIG = (TASKS / "pbig.yaml").read_text()
SEARCH = '      - {if: "box.dist >= 10",    do: TURN_L}'

#: name -> (the task text with the trap, the fragment the one error must hold)
TRAPS = {
    "comma inside {...}": (
        CHARGING.replace(
            'energy_need: {value: "1 - battery.level"}',
            "energy_need: {value: ramp(0.6 - battery.level, 0, 0.3)}",
        ),
        'quote the expression: value: "ramp(0.6 - battery.level, 0, 0.3)"',
    ),
    "comma inside a rule's {if: ...}": (
        PBIG.replace(SEARCH, "      - {if: max(box.dist, 1) >= 10, do: TURN_L}"),
        'quote the expression: if: "max(box.dist, 1) >= 10"',
    ),
    "braces around an expression": (
        CHARGING.replace(
            "charged:      battery.level >= 0.98", "charged:      {battery.level >= 0.98}"
        ),
        'leave the braces out, and quote the expression: charged: "battery.level >= 0.98"',
    ),
}


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "task.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", TRAPS)
def test_a_yaml_trap_is_one_line_that_shows_the_quoted_form(name: str, tmp_path: Path) -> None:
    text, fragment = TRAPS[name]
    path = write(tmp_path, text)
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 2
    (line,) = result.stderr.splitlines()
    assert re.match(rf"{re.escape(str(path))}:\d+:\d+: ", line) and fragment in line


@pytest.mark.parametrize("name", TRAPS)
def test_the_quoted_form_the_hint_shows_validates(name: str, tmp_path: Path) -> None:
    text, _ = TRAPS[name]
    (error,) = ethobt.validate(write(tmp_path, text))
    quoted = error.message.rsplit("quote the expression: ", 1)[1]
    lines = text.splitlines()
    key = quoted.split(":", 1)[0]
    row = lines[error.line - 1]
    if row.lstrip().startswith(f"{key}:"):  # a whole block value: the line becomes it
        lines[error.line - 1] = row[: len(row) - len(row.lstrip())] + quoted
    else:  # inside {...}: the cut value becomes the quoted one
        head, _, _ = row.partition(f"{key}: ")
        expression = quoted.split(": ", 1)[1]
        rest = row[len(head) + len(key) + 2 + len(expression) - 2 :]
        lines[error.line - 1] = f"{head}{key}: {expression}{rest}"
    assert ethobt.validate(write(tmp_path, "\n".join(lines) + "\n")) == []


@pytest.mark.parametrize(
    ("line", "hint"),
    [
        ("      - {if: :box.dist >= 10, do: TURN_L}", "cannot start with ':'"),
        ("      - {if: box.dist >= 10 # far, do: TURN_L}\n", "'#' starts a comment"),
    ],
)
def test_a_yaml_syntax_trap_in_a_flow_mapping_has_a_hint(
    line: str, hint: str, tmp_path: Path
) -> None:
    (error,) = ethobt.validate(write(tmp_path, PBIG.replace(SEARCH, line)))
    assert "; hint: " in error.message and hint in error.message


@pytest.mark.parametrize("name", ["comma inside {...}", "braces around an expression"])
def test_common_mistakes_shows_the_message_the_trap_gives(name: str, tmp_path: Path) -> None:
    (error,) = ethobt.validate(write(tmp_path, TRAPS[name][0]))
    shown = (ROOT / "docs" / "common-mistakes.md").read_text()
    assert f":{error.line}:{error.col}: {error.message}\n" in shown
