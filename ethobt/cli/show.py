"""``ethobt show-tree``: the SBM/DBM structure, and with ``--at`` the values and selection."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from ethobt.cli.boundary import about, fail
from ethobt.cli.choices import Format, parse
from ethobt.cli.common import console, interpreter, load


def show_tree(
    task: Annotated[Path, typer.Argument(help="task YAML file")],
    format: Annotated[
        Format,
        typer.Option("--format", help="what to draw", parser=parse(Format, "--format", "format")),
    ] = Format.text,
    at: Annotated[
        str | None,
        typer.Option(help="percepts (JSON file or inline), a trace line, or a trace file"),
    ] = None,
    tick: Annotated[int | None, typer.Option(help="with a trace file: this tick")] = None,
    out: Annotated[Path | None, typer.Option(help="write here (svg/png) instead of stdout")] = None,
) -> None:
    """Show the SBM/DBM structure, and with --at the values and the selection."""
    from ethobt.traces.reader import state_at
    from ethobt.views.render import render_dot, render_json, render_mermaid, render_text

    if format is Format.png and out is None:
        fail("--format png needs --out FILE")
    loaded = load(task)
    interp = interpreter(loaded)
    ev = None
    if at is not None:
        percepts, drives = state_at(at, tick)
        with about(Path(at) if not at.lstrip().startswith("{") else task):
            ev = interp.evaluate(percepts, drives)
    if format in (Format.svg, Format.png):
        from ethobt.base.fileio import write_atomic
        from ethobt.views.treeview import render_figure

        picture = render_figure(interp, ev, format.value)
        if out is None:
            sys.stdout.write(picture.decode("utf-8"))
        else:
            write_atomic(out, picture)
    elif format is Format.text:
        console().print(render_text(interp, ev))
    else:
        render = {Format.json: render_json, Format.dot: render_dot, Format.mermaid: render_mermaid}
        sys.stdout.write(render[format](interp, ev) + ("\n" if format is Format.json else ""))
