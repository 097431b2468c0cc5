"""Every shipped task file validates against the pydantic model and the JSON Schema."""

from __future__ import annotations

import json

import jsonschema
import pytest
from typer.testing import CliRunner

from cli import SCHEMA_PATH, app
from ethobt import load_task
from ethobt.dsl.schema import json_schema
from tests.conftest import TASKS

TASK_FILES = sorted(TASKS.glob("*.yaml"))


def test_committed_schema_is_up_to_date() -> None:
    result = CliRunner().invoke(app, ["schema", "--check"])
    assert result.exit_code == 0, result.output
    assert json.loads(SCHEMA_PATH.read_text()) == json_schema()


def test_the_checkouts_schema_for_editors_is_the_packages_schema() -> None:
    editors = TASKS.parent / "schemas" / "ethobt.schema.json"
    assert not editors.is_symlink() and not SCHEMA_PATH.is_symlink()
    assert editors.read_bytes() == SCHEMA_PATH.read_bytes()


@pytest.mark.parametrize("path", TASK_FILES, ids=lambda p: p.name)
def test_task_file_validates_against_model_and_json_schema(path) -> None:  # type: ignore[no-untyped-def]
    loaded = load_task(path)
    jsonschema.validate(loaded.document.plain(), json_schema())
    assert loaded.task.name
    first_line = path.read_text().splitlines()[0]
    assert first_line == "# yaml-language-server: $schema=../schemas/ethobt.schema.json"


def test_json_schema_rejects_what_the_model_rejects() -> None:
    plain = load_task(TASKS / "pbig.yaml").document.plain()
    plain["sbms"]["pbig"]["colour"] = "red"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(plain, json_schema())
