"""The observers ``ethobt run`` attaches, chosen through the registry's observer kinds.

A kind is enabled by ``--observe NAME[=ARG]`` or by the option it declares (``--trace PATH``,
``--plot PATH``); ``run`` asks :func:`chosen` for the kinds its options name and opens them
with :func:`opened`. Nothing here lists the kinds: they come from the ``ethobt.observers``
entry points (a plug-in's too).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, cast

from ethobt.cli.boundary import fail
from ethobt.dsl import registry
from ethobt.dsl.registry import ObserverKind

if TYPE_CHECKING:
    from ethobt.engine.observers import Observer
    from ethobt.traces.observing import ObserverContext

Chosen = list[tuple[ObserverKind, str | None]]


def chosen(options: Mapping[str, Path | None], observe: Sequence[str]) -> Chosen:
    """The kinds that ``options`` (a kind's own option -> its value) and the ``--observe``
    values name, with their ``ARG``, each checked before the run; built-ins first."""
    picked: dict[str, tuple[ObserverKind, str | None]] = {}
    for kind in registry.OBSERVERS.all(plugins=False).values():
        path = None if kind.option is None else options.get(kind.option)
        if path is not None:
            picked[kind.name] = (kind, str(path))
    for given in observe:
        name, eq, arg = given.partition("=")
        kind = registry.OBSERVERS[name]
        where = f"--observe {name}"
        if name in picked:
            fail(f"{where}: given twice" + (f" (also as {kind.option})" if kind.option else ""))
        if kind.arg and not eq:
            fail(f"{where}: give its {kind.arg}, as {name}={kind.arg}")
        if not kind.arg and eq:
            fail(f"{where}: takes no argument, got '{arg}'")
        picked[name] = (kind, arg if eq else None)
    for kind, arg_of in picked.values():
        kind.check(arg_of)
    return list(picked.values())


def opened(stack: ExitStack, kinds: Chosen, context: ObserverContext) -> list[Observer]:
    """The chosen observers, open until ``stack`` closes (which finishes their output)."""
    return [cast("Observer", stack.enter_context(kind.open(context, arg))) for kind, arg in kinds]
