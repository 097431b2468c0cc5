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
    out: Annotated[
        Path | None, typer.Option(help="write here instead of standard output (png: required)")
    ] = None,
) -> None:
    """Show the SBM/DBM structure, and with --at the values and the selection."""
    import ethobt
    from ethobt.traces.reader import state_at

    if format is Format.png and out is None:
        fail("--format png needs --out FILE")
    if tick is not None and at is None:
        fail("--tick needs --at TRACE (the tick of a trace file)")
    loaded = load(task)
    percepts, drives = (None, None) if at is None else state_at(at, tick)
    place = task if at is None or at.lstrip().startswith("{") else Path(at)
    if format in (Format.svg, Format.png):
        from ethobt.views.treeview import render_figure

        interp = interpreter(loaded)
        with about(place):
            ev = None if percepts is None else interp.evaluate(percepts, drives)
        picture = render_figure(interp, ev, format.value)
    else:
        with about(place):
            text = ethobt.render(loaded, format.value, percepts, drives, width=console().width)
        picture = (text + ("\n" if format is Format.json else "")).encode("utf-8")
    if out is None:
        sys.stdout.write(picture.decode("utf-8"))
    else:
        from ethobt.base.fileio import write_atomic

        write_atomic(out, picture)
