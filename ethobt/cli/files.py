"""``ethobt validate``, ``schema`` and ``reference``: the task files, and the files generated
from the DSL's declarations."""

from __future__ import annotations

import json
import sys
from importlib import resources
from pathlib import Path
from typing import Annotated

import typer

from ethobt.base.errors import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from ethobt.base.fileio import write_atomic
from ethobt.cli.boundary import fail, say
from ethobt.cli.choices import parse_world
from ethobt.cli.common import WORLD_HELP, console
from ethobt.dsl import registry

#: The schema ships inside the package; a checkout also has the same file, written by
#: ``ethobt schema --out``, at ``schemas/ethobt.schema.json``, where the tasks' ``$schema``
#: lines point. Both are plain files (a link reads as its text to a reader that does not
#: follow it), and tests/test_tasks.py checks both.
SCHEMA_PATH = Path(str(resources.files("ethobt").joinpath("ethobt.schema.json")))


def validate(
    tasks: Annotated[list[Path], typer.Argument(help="task YAML files")],
    world: Annotated[
        str | None,
        typer.Option(
            help=f"check against this {WORLD_HELP} (default: the file's)",
            parser=parse_world(),
        ),
    ] = None,
) -> None:
    """Check task files, and each against its world; print 'ok' or positioned errors (exit 2)."""
    import ethobt

    bad = False
    for path in tasks:
        found: list[object]
        try:
            found = list(ethobt.validate(path, world))
        except registry.RegistryError as err:
            found = [f"{path}: {err}"]
        for error in found:
            say(str(error))
        bad = bad or bool(found)
        if not found:
            sys.stdout.write(f"{path}: ok\n")
    raise typer.Exit(EXIT_BAD_INPUT if bad else EXIT_OK)


#: ``--with-plugins``: the committed files hold ethobt's own kinds only.
PLUGINS_HELP = "include the installed plug-ins' kinds (the committed file has ethobt's only)"


def schema(
    check: Annotated[
        bool, typer.Option(help="exit 1 if the schema (the installed one, or --out) is stale")
    ] = False,
    out: Annotated[
        Path | None, typer.Option(help="write the JSON Schema here (default: standard output)")
    ] = None,
    with_plugins: Annotated[bool, typer.Option(help=PLUGINS_HELP)] = False,
) -> None:
    """Print (or write, or check) the JSON Schema of the DSL, generated from its declarations."""
    from ethobt.dsl.schema import json_schema

    text = json.dumps(json_schema(with_plugins), indent=2) + "\n"
    if out is None and not check:
        sys.stdout.write(text)
        return
    _write_or_check(out or SCHEMA_PATH, text, check, "schema --out PATH")


def reference(
    check: Annotated[bool, typer.Option(help="exit 1 if the committed reference is stale")] = False,
    out: Annotated[Path, typer.Option(help="where to write it")] = Path("docs/dsl-reference.md"),
    with_plugins: Annotated[bool, typer.Option(help=PLUGINS_HELP)] = False,
) -> None:
    """Write the DSL reference (fields, percepts, starts, functions) from the code."""
    from ethobt.dsl.docgen import reference as generate

    text = generate(with_plugins)
    _write_or_check(out, text, check, "reference")


def _write_or_check(out: Path, text: str, check: bool, command: str) -> None:
    """Write a generated file, or (``check``) exit 1 if the committed one differs."""
    if check:
        if not out.is_file():
            fail(
                f"{out} is missing: run this in a checkout, give --out PATH, or run "
                f"'ethobt {command}' to write it",
                EXIT_FAILED,
            )
        if out.read_text(encoding="utf-8") != text:
            fail(f"{out} is stale: run 'ethobt {command}' to regenerate it", EXIT_FAILED)
        console().print(f"{out}: up to date", highlight=False)
        return
    write_atomic(out, text)
    console().print(f"wrote {out}", highlight=False)
