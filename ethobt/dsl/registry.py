"""One registry of world backends and action-pattern kinds, in the manner of BT.CPP's factory.

Each kind declares what the rest of ethobt needs to know about it, so that nothing else lists
the kinds: the validator (:mod:`ethobt.dsl.checks`), the JSON Schema
(:func:`ethobt.dsl.spec.json_schema`),
the CLI's ``--world`` help, the DSL reference (:mod:`ethobt.dsl.docgen`) and the action-pattern
builder all read it.

- A :class:`WorldKind` declares its builder, its percepts (with units), its named starts, its
  parameters (a pydantic model of the builder's keyword arguments) and its joints.
- A :class:`PatternKind` declares its spec model (the YAML mapping under the kind's key), its
  builder, the names it references, the expressions it holds and the percepts and joints
  it needs.

Where kinds come from: the four built-in action-pattern kinds live in :mod:`ethobt.engine.patterns`;
world backends (the built-in ones of ``sims`` too) and a user's own kinds come through the entry
point groups ``ethobt.worlds`` and ``ethobt.patterns`` (each entry point names a kind object),
or through :func:`register_world` / :func:`register_pattern`. ``ethobt`` itself never imports
a simulator: the ``sims`` package registers its worlds, one way.
"""

from __future__ import annotations

import difflib
import functools
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Protocol

from pydantic import BaseModel, ConfigDict

from ethobt.dsl.world import Percepts, Primitive, World

#: A path inside a task file: keys and list indices.
Loc = tuple[str | int, ...]

WORLD_GROUP = "ethobt.worlds"
PATTERN_GROUP = "ethobt.patterns"


#: What an AP asks the world to do: a primitive's name, joint targets (rnnpb), or
#: ``None`` when it has no answer for this state (a policy's unknown state: explore).
Action = str | Sequence[float] | None


class ActionPattern(Protocol):
    """What a pattern kind's builder returns: one action per tick (``step``)."""

    name: str
    reduces: Mapping[str, float]

    def reset(self) -> None: ...

    def step(self, percepts: Percepts) -> Action: ...


class Encoder(Protocol):
    """A task's named discretiser of percepts (``state_encoders``; Fig. 11 of the ASM paper)."""

    name: str

    @property
    def shape(self) -> tuple[int, ...]: ...

    def indices(self, percepts: Percepts) -> tuple[int, ...]: ...

    def encode(self, percepts: Percepts) -> str: ...


class RegistryError(ValueError):
    """A kind is declared badly, twice, or not at all."""


@dataclass(frozen=True)
class Percept:
    """One percept a world reports: its dotted name, unit and meaning."""

    name: str
    unit: str
    meaning: str


class NoParams(BaseModel):
    """A world without parameters."""

    model_config = ConfigDict(extra="forbid")


@dataclass(frozen=True)
class WorldKind:
    """A world backend: how to build it and what a task may read from it."""

    name: str
    summary: str
    #: ``build(primitives=..., seed=..., start=..., **params) -> World``
    build: Callable[..., World]
    percepts: tuple[Percept, ...]
    #: named start configurations -> what they are; ``reset(start=None)`` uses ``default_start``
    starts: Mapping[str, str] = field(default_factory=dict)
    default_start: str | None = None
    #: the keyword arguments a task's ``world.params`` may pass (fields, types, defaults)
    params: type[BaseModel] = NoParams
    #: joints commanded by ``act_joints`` (0: the world takes primitives only)
    joints: int = 0
    #: facts for the DSL reference (e.g. arena geometry): quantity -> value with unit
    geometry: Mapping[str, str] = field(default_factory=dict)

    def percept_names(self) -> frozenset[str]:
        return _names(self.percepts)


@functools.lru_cache(maxsize=64)
def _names(percepts: tuple[Percept, ...]) -> frozenset[str]:
    return frozenset(p.name for p in percepts)


@dataclass(frozen=True)
class Reference:
    """A name an action pattern uses: where (relative to the pattern), the name, and what it
    must be: ``primitive``, ``state encoder``, ``internal state`` or ``action pattern``."""

    loc: Loc
    name: str
    what: str


@dataclass(frozen=True)
class BuildContext:
    """What a pattern builder may use: the task's primitives and state encoders, and the
    directory that relative file names in the task are relative to."""

    primitives: Mapping[str, Primitive]
    encoders: Mapping[str, Encoder]
    base_dir: Path


def _none(spec: Any) -> Iterable[Any]:
    return ()


def _no_joints(spec: Any, base_dir: Path) -> int | None:
    return None


@dataclass(frozen=True)
class PatternKind:
    """An action-pattern kind: the YAML key ``name`` holds a mapping validated by ``model``.

    ``model`` subclasses :class:`ethobt.dsl.spec.PatternSpec` (which adds ``reduces``) and has a
    field called ``name``. ``build(ap_name, spec, context)`` returns an object with ``name``,
    ``reduces``, ``reset()`` and ``step(percepts)`` (:class:`ethobt.dsl.registry.ActionPattern`).
    """

    name: str
    summary: str
    model: type[BaseModel]
    build: Callable[[str, Any, BuildContext], ActionPattern]
    #: names it uses (checked against the task's tables)
    references: Callable[[Any], Iterable[Reference]] = _none
    #: ``(loc, source)`` of every expression it holds (checked against the world's percepts)
    expressions: Callable[[Any], Iterable[tuple[Loc, str | float | bool]]] = _none
    #: ``joints(spec, base_dir)``: how many joints it commands, None if it yields primitives
    joints: Callable[[Any, Path], int | None] = _no_joints


_worlds: dict[str, WorldKind] = {}
_patterns: dict[str, PatternKind] = {}
_loaded: set[str] = set()


def _add(table: dict[str, Any], kind: Any, what: str) -> None:
    old = table.get(kind.name)
    if old is not None and old is not kind:
        raise RegistryError(f"{what} '{kind.name}' is registered twice")
    table[kind.name] = kind


def register_world(kind: WorldKind) -> WorldKind:
    """Add a world backend (registering the same object again is harmless)."""
    if not isinstance(kind, WorldKind):
        raise RegistryError(f"not a WorldKind: {kind!r}")
    _add(_worlds, kind, "world backend")
    return kind


def register_pattern(kind: PatternKind) -> PatternKind:
    """Add an action-pattern kind (registering the same object again is harmless)."""
    if not isinstance(kind, PatternKind):
        raise RegistryError(f"not a PatternKind: {kind!r}")
    if kind.name not in kind.model.model_fields:
        raise RegistryError(f"pattern kind '{kind.name}': its model has no field '{kind.name}'")
    _add(_patterns, kind, "action-pattern kind")
    return kind


def _load(group: str, register: Callable[[Any], Any]) -> None:
    if group in _loaded:
        return
    _loaded.add(group)
    for entry in metadata.entry_points(group=group):
        try:
            register(entry.load())
        except (ImportError, AttributeError, RegistryError) as err:
            _loaded.discard(group)
            raise RegistryError(
                f"entry point '{entry.name}' of {group} ({entry.value}): {err}"
            ) from None


def worlds() -> Mapping[str, WorldKind]:
    """Every registered world backend, by name (entry points loaded on first use)."""
    _load(WORLD_GROUP, register_world)
    return _worlds


def patterns() -> Mapping[str, PatternKind]:
    """Every registered action-pattern kind, by YAML key (built-ins first)."""
    _load(PATTERN_GROUP, register_pattern)
    return _patterns


def nearest(name: str, known: Iterable[str]) -> str | None:
    """The closest known name to a misspelt one, if any is close."""
    found = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return found[0] if found else None


def unknown(what: str, name: str, known: Iterable[str], where: str = "") -> str:
    """``unknown <what> 'x'<where> (known: a, b; did you mean 'a'?)``."""
    names = sorted(known)
    close = nearest(name, names)
    hint = f"; did you mean '{close}'?" if close else ""
    return f"unknown {what} '{name}'{where} (known: {', '.join(names) or 'none'}{hint})"


def world(name: str) -> WorldKind:
    """The world backend called ``name``; :class:`RegistryError` names the known ones."""
    found = worlds().get(name)
    if found is None:
        raise RegistryError(unknown("world backend", name, worlds()))
    return found
