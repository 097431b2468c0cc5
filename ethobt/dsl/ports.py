"""Ports of a kind's model, as BT.CPP's ``providedPorts()``: what each field of the YAML holds.

A field annotated with a :class:`Port` (``Annotated[Name, Port("primitive")]``, or the aliases
of :mod:`ethobt.dsl.spec`: ``PrimitiveName``, ``EncoderName``, ``Expr``...) is a name of one of
the task's tables or an expression over percepts. Numbers declare their range with pydantic's
``Field(ge=..., le=...)``. From these one declaration gives what the checks need
(:func:`references`, :func:`expressions`), while pydantic gives the schema and
:mod:`ethobt.dsl.docgen` the reference text.
"""

from __future__ import annotations

import types
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel

#: A path inside a task file: keys and list indices.
Loc = tuple[str | int, ...]

#: The tables of a task a reference port may name (what :func:`ethobt.dsl.checks` looks up).
TABLES = ("primitive", "perception filter", "state encoder", "internal state", "action pattern")


@dataclass(frozen=True)
class Port:
    """What a field holds: a name of the task's ``what`` table (:data:`TABLES`), or
    ``"expression"`` (checked against the world's percepts)."""

    what: str

    def __post_init__(self) -> None:
        if self.what not in (*TABLES, "expression"):
            raise ValueError(f"unknown port '{self.what}' (known: {', '.join(TABLES)}, expression)")


EXPRESSION = Port("expression")


@dataclass(frozen=True)
class Reference:
    """A name an action pattern uses: where (relative to the pattern), the name, and what it
    must be: one of :data:`TABLES`."""

    loc: Loc
    name: str
    what: str


def _port(metadata: Iterable[object]) -> Port | None:
    return next((m for m in metadata if isinstance(m, Port)), None)


def ports(model: BaseModel, loc: Loc = ()) -> Iterator[tuple[Port, Loc, Any]]:
    """Every port value of a validated model, nested models, lists and mappings included,
    with its location (aliases as keys: the YAML's own spelling)."""
    for name, field in type(model).model_fields.items():
        value = getattr(model, name)
        here = (*loc, field.alias or name)
        port = _port(field.metadata)
        if port is not None:
            if value is not None:
                yield port, here, value
        else:
            yield from _walk(field.annotation, value, here)


def _walk(annotation: object, value: Any, loc: Loc) -> Iterator[tuple[Port, Loc, Any]]:
    if value is None:
        return
    if isinstance(value, BaseModel):
        yield from ports(value, loc)
        return
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        port = _port(args[1:])
        yield from [(port, loc, value)] if port is not None else _walk(args[0], value, loc)
    elif origin in (Union, types.UnionType):
        for arg in (a for a in args if a is not type(None)):
            found = list(_walk(arg, value, loc))
            if found:
                yield from found
                return
    elif origin is list:
        for j, item in enumerate(value):
            yield from _walk(args[0], item, (*loc, j))
    elif origin is dict:
        for key, item in value.items():
            yield from _walk(args[1], item, (*loc, key))


def references(model: BaseModel) -> Iterator[Reference]:
    """The names a pattern uses, from its reference ports."""
    for port, loc, value in ports(model):
        if port.what != "expression":
            yield Reference(loc, value, port.what)


def expressions(model: BaseModel) -> Iterator[tuple[Loc, str | float | bool]]:
    """``(loc, source)`` of every expression a pattern holds, from its expression ports."""
    for port, loc, value in ports(model):
        if port.what == "expression":
            yield loc, value
