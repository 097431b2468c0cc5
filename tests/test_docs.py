"""The generated DSL reference matches the code, its examples are valid, the tutorial runs."""

from __future__ import annotations

import re

import pytest
from typer.testing import CliRunner

from cli import app
from ethobt.dsl import docgen, registry
from tests.conftest import ROOT, TASKS

TUTORIAL = ROOT / "docs" / "tutorial.md"
MODELS = [*docgen.examples(), *(k.model for k in registry.patterns().values())]


def test_the_committed_reference_is_generated_from_the_code() -> None:
    out = ROOT / "docs" / "dsl-reference.md"
    result = CliRunner().invoke(app, ["reference", "--check", "--out", str(out)])
    assert result.exit_code == 0, result.output


def test_the_reference_lists_every_percept_start_and_function() -> None:
    text = docgen.reference()
    for kind in registry.worlds().values():
        assert all(f"| `{p.name}` | {p.unit} |" in text for p in kind.percepts)
        assert all(f"`{s}`" in text for s in kind.starts)
    assert all(f"| `{f}` |" in text for f in ("sqrt", "hypot", "atan2", "clip"))


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
def test_every_field_has_a_meaning(model: type) -> None:
    for name, field in model.model_fields.items():
        assert docgen.meaning(model, field.alias or name), f"{model.__name__}.{name}"


@pytest.mark.parametrize("model", list(docgen.examples()), ids=lambda m: m.__name__)
def test_every_example_is_valid(model: type) -> None:
    model.model_validate(docgen.example_value(model))


def test_the_tutorial_shows_its_task_file_and_that_file_runs() -> None:
    shown = re.search(r"```yaml\n(.*?)```", TUTORIAL.read_text(), re.S)
    assert shown is not None and shown.group(1) == (TASKS / "first_task.yaml").read_text()
    runs = re.findall(r"\$ ethobt run tasks/first_task.yaml (.*)\n(.*)\n", TUTORIAL.read_text())
    assert len(runs) == 3
    for args, printed in runs:
        result = CliRunner().invoke(app, ["run", str(TASKS / "first_task.yaml"), *args.split()])
        assert result.exit_code == 0 and result.output.strip() == printed
