"""The closed choices of the command line, as enums, so that ``--help`` lists them and a typo
gets one line naming the option, the known values and the nearest one.

The values mirror constants of modules that the commands import only when they run (the RNNPB
kernels, optimisers, protocols, shard backends); ``tests/test_cli.py`` pins that they agree.
World backends, learning methods and observers are open: their names come from the
``ethobt.worlds``, ``ethobt.learners`` and ``ethobt.observers`` entry points (a plug-in's too),
read without importing any of them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from enum import StrEnum
from typing import TypeVar

from ethobt.base.errors import EthobtError
from ethobt.dsl import registry
from ethobt.dsl.registry import unknown

E = TypeVar("E", bound=StrEnum)


class Format(StrEnum):
    """What ``show-tree`` draws (:data:`ethobt.views.render.FORMATS`, and two pictures)."""

    text = "text"
    json = "json"
    dot = "dot"
    mermaid = "mermaid"
    svg = "svg"
    png = "png"


class Robot(StrEnum):
    """The arms of the RNNPB experiments: two joints, or the NAO-like three."""

    arm2 = "arm2"
    arm3 = "arm3"


class Optimizer(StrEnum):
    sgd = "sgd"
    adam = "adam"


class Kernel(StrEnum):
    """The RNNPB step loops: numpy (the reference) or compiled C."""

    numpy = "numpy"
    compiled = "compiled"


class Protocol(StrEnum):
    ours = "ours"
    paper = "paper"


class Backend(StrEnum):
    """Where the shards of an experiment run (:data:`ethobt.scale.shards.BACKENDS`)."""

    local = "local"
    ray = "ray"
    inline = "inline"


class UnknownChoice(EthobtError):
    """A value that is not one of an option's choices. Not a ``ValueError``: typer would
    wrap that in its usage panel, and this is one line naming the option."""

    def __init__(self, option: str, what: str, value: str, known: Iterable[str]) -> None:
        super().__init__(f"{option}: {unknown(what, value, known)}")


def parse(enum: type[E], option: str, what: str) -> Callable[[str], E]:
    """The parser of an option whose values are ``enum``'s."""

    def convert(value: str) -> E:
        if isinstance(value, enum):
            return value
        try:
            return enum(value)
        except ValueError:
            raise UnknownChoice(option, what, value, [m.value for m in enum]) from None

    return convert


def world_names() -> tuple[str, ...]:
    """The world backends installed (entry point names; no world module is imported)."""
    return tuple(registry.WORLDS.names())


def parse_name(option: str, what: str, names: Callable[[], Sequence[str]]) -> Callable[[str], str]:
    """The parser of an open choice: one of ``names()``, read when the option is parsed."""

    def convert(value: str) -> str:
        known = names()
        if value not in known:
            raise UnknownChoice(option, what, value, known)
        return value

    return convert


def parse_world(option: str = "--world") -> Callable[[str], str]:
    """The parser of ``--world``: one of the installed world backends."""
    return parse_name(option, "world backend", world_names)


def parse_method(option: str = "--method") -> Callable[[str], str]:
    """The parser of ``--method``: one of the installed learning methods (``ethobt.learners``)."""
    return parse_name(option, "method", registry.learner_names)


def observer_names() -> tuple[str, ...]:
    """The observer kinds installed (``ethobt.observers`` entry points; none is imported)."""
    return tuple(registry.OBSERVERS.names())


def parse_observer(option: str = "--observe") -> Callable[[str], str]:
    """The parser of ``--observe NAME[=ARG]``: ``NAME`` is one of the installed observers."""

    def convert(value: str) -> str:
        name, known = value.partition("=")[0], observer_names()
        if name not in known:
            raise UnknownChoice(option, "observer", name, known)
        return value

    return convert
