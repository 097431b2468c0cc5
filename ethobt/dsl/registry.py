"""One registry of world backends, action-pattern kinds and learning methods, in the manner of
BT.CPP's factory.

Each kind is declared once, so that nothing else lists the kinds: the validator
(:mod:`ethobt.dsl.checks`), the JSON Schema (:func:`ethobt.dsl.schema.json_schema`), the CLI's
``--world`` and ``--method`` choices, the DSL reference (:mod:`ethobt.dsl.docgen`) and the
action-pattern builder all read it.

- A :class:`WorldKind` declares its builder, its percepts (with units), its named starts, its
  parameters (a pydantic model of the builder's keyword arguments, ranges included), its
  joints, the percepts that end an episode (:class:`ethobt.dsl.world.Terminal`), how to
  describe its scene for drawing, and the primitives it is driven by (and whether they move
  it). The core reads only this declaration.
- A :class:`PatternKind` declares its spec model (the YAML mapping under the kind's key, whose
  fields declare their ports: :mod:`ethobt.dsl.ports`), its builder, the joints it needs, and
  an example and notes for the reference.
- A :class:`LearnerKind` declares a learning method (``learning.method``).
- An :class:`ObserverKind` declares an observer of the tick loop that ``ethobt run`` attaches
  (``--observe NAME[=ARG]``, or the option it declares, e.g. ``--trace``).

Where kinds come from: the entry point groups ``ethobt.worlds``, ``ethobt.patterns``,
``ethobt.learners`` and ``ethobt.observers`` (each entry point names a kind object), for the
built-in kinds (one file each, e.g. :mod:`ethobt.engine.kinds.repeat`) exactly as for a user's
plug-in, or :func:`register_world` / :func:`register_pattern` / :func:`register_learner` /
:func:`register_observer`. Names are known
without loading anything; a kind loads when it is first asked for (:class:`Kinds`).
``ethobt`` itself never imports a simulator: the ``sims`` package registers its worlds.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

from pydantic import BaseModel, ConfigDict

from ethobt.dsl import ports
from ethobt.dsl.kind_table import Kinds, RegistryError, nearest, unknown
from ethobt.dsl.ports import Loc, Reference
from ethobt.dsl.world import Percepts, Primitive, Terminal, World

#: With the kinds below: what a plug-in imports from here.
__all__ = ["Kinds", "Loc", "Reference", "RegistryError", "nearest", "unknown"]

WORLD_GROUP = "ethobt.worlds"
PATTERN_GROUP = "ethobt.patterns"
LEARNER_GROUP = "ethobt.learners"
OBSERVER_GROUP = "ethobt.observers"

S = TypeVar("S", bound=BaseModel)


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
    #: ``build(primitives, seed=..., start=..., params=<validated params model>, **extra)``
    #: ``-> World``; ``extra`` holds what only shows a run (a window, snapshot files)
    build: Callable[..., World]
    percepts: tuple[Percept, ...]
    #: named start configurations -> what they are; ``reset(start=None)`` uses ``default_start``
    starts: Mapping[str, str] = field(default_factory=dict)
    default_start: str | None = None
    #: the keyword arguments a task's ``world.params`` may pass (fields, types, defaults and
    #: ranges, as ``Field(ge=..., gt=...)``): their one definition, validated once per run
    params: type[BaseModel] = NoParams
    #: joints commanded by ``act_joints`` (0: the world takes primitives only)
    joints: int = 0
    #: the primitives it is driven by, for the reference (a task's ``primitives`` still
    #: default to Table 2 of the ASM paper, whatever its world: docs/worlds.md)
    primitives: Mapping[str, Primitive] = field(default_factory=dict)
    #: whether a primitive moves it by its ``forward`` and ``turn`` (a mobile base); False: a
    #: primitive only holds still, so ``validate`` refuses one that would move
    moves: bool = True
    #: facts for the DSL reference (e.g. arena geometry): quantity -> value with unit
    geometry: Mapping[str, str] = field(default_factory=dict)
    #: flag percepts that end an episode when true (gymnasium's ``terminated``)
    terminals: tuple[Terminal, ...] = ()
    #: ``scene(world)``: the static geometry to draw, as plain JSON data (trace header ``scene``)
    scene: Callable[[World], Mapping[str, object] | None] | None = None

    def percept_names(self) -> frozenset[str]:
        return _names(self.percepts)


@functools.lru_cache(maxsize=64)
def _names(percepts: tuple[Percept, ...]) -> frozenset[str]:
    return frozenset(p.name for p in percepts)


@dataclass(frozen=True)
class BuildContext:
    """What a pattern builder may use: the task's primitives and state encoders, and the
    directory that relative file names in the task are relative to."""

    primitives: Mapping[str, Primitive]
    encoders: Mapping[str, Encoder]
    base_dir: Path


def _no_joints(spec: object, base_dir: Path) -> int | None:
    return None


@dataclass(frozen=True)
class PatternKind(Generic[S]):
    """An action-pattern kind: the YAML key ``name`` holds a mapping validated by ``model``.

    ``model`` subclasses :class:`ethobt.dsl.spec.PatternSpec` (which adds ``reduces``) and has a
    field called ``name``; its fields declare their ports (:mod:`ethobt.dsl.ports`), from which
    ``references`` and ``expressions`` come unless a kind gives its own.
    ``build(ap_name, spec, context)`` returns an :class:`ActionPattern`.
    """

    name: str
    summary: str
    model: type[S]
    build: Callable[[str, S, BuildContext], ActionPattern]
    #: names it uses (checked against the task's tables)
    references: Callable[[S], Iterable[Reference]] = ports.references
    #: ``(loc, source)`` of every expression it holds (checked against the world's percepts)
    expressions: Callable[[S], Iterable[tuple[Loc, str | float | bool]]] = ports.expressions
    #: ``joints(spec, base_dir)``: how many joints it commands, None if it yields primitives
    joints: Callable[[S, Path], int | None] = _no_joints
    #: for the DSL reference: a YAML example per model it uses (its own and nested ones)
    examples: Mapping[type[BaseModel], str] = field(default_factory=dict)
    #: for the DSL reference: meanings of fields without a description, ``"Model.key"``
    notes: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class LearnerKind:
    """A learning method (``learning.method``): ``make(actions, spec, seed)`` returns a
    :class:`ethobt.learning.tabular.Learner` over those actions with the task's
    :class:`ethobt.dsl.spec.LearningSpec`."""

    name: str
    #: what it is, for the reference: a citation or the baseline's name
    summary: str
    make: Callable[[Sequence[str], Any, int], object]


def _any_arg(arg: str | None) -> None:
    pass


@dataclass(frozen=True)
class ObserverKind:
    """An observer of the tick loop (:class:`ethobt.engine.observers.Observer`) that ``ethobt
    run`` attaches when ``--observe NAME[=ARG]`` (or the kind's own ``option``) is given.

    ``open(context, arg)`` is a context manager: it yields the observer before the run and
    finishes its output (closes a file, draws a figure) after the run's summary; ``context`` is
    an :class:`ethobt.traces.observing.ObserverContext`, ``arg`` the text after ``=`` (None if
    absent)."""

    name: str
    summary: str
    open: Callable[[Any, str | None], AbstractContextManager[object]]
    #: what ``ARG`` is (for ``--help`` and the reference); "" when it takes none
    arg: str = ""
    #: the run's own option that gives ``ARG`` too (``--trace PATH``), None: ``--observe`` only
    option: str | None = None
    #: refuses a bad ``ARG`` with an :class:`ethobt.base.errors.EthobtError` before the run
    check: Callable[[str | None], None] = _any_arg


def _world(kind: object) -> WorldKind:
    if not isinstance(kind, WorldKind):
        raise RegistryError(f"not a WorldKind: {kind!r}")
    undeclared = [t.percept for t in kind.terminals if t.percept not in kind.percept_names()]
    if undeclared:
        raise RegistryError(
            f"world backend '{kind.name}': terminal percept '{undeclared[0]}' is not declared"
        )
    return kind


def _pattern(kind: object) -> PatternKind[Any]:
    if not isinstance(kind, PatternKind):
        raise RegistryError(f"not a PatternKind: {kind!r}")
    if kind.name not in kind.model.model_fields:
        raise RegistryError(f"pattern kind '{kind.name}': its model has no field '{kind.name}'")
    return kind


def _learner(kind: object) -> LearnerKind:
    if not isinstance(kind, LearnerKind):
        raise RegistryError(f"not a LearnerKind: {kind!r}")
    return kind


def _observer(kind: Any) -> ObserverKind:
    if not isinstance(kind, ObserverKind):
        raise RegistryError(f"not an ObserverKind: {kind!r}")
    return kind


WORLDS = Kinds(WORLD_GROUP, "world backend", _world)
PATTERNS = Kinds(PATTERN_GROUP, "action-pattern kind", _pattern)
LEARNERS = Kinds(LEARNER_GROUP, "learning method", _learner)
OBSERVERS = Kinds(OBSERVER_GROUP, "observer", _observer)


def register_world(kind: WorldKind) -> WorldKind:
    """Add a world backend (registering the same object again is harmless)."""
    return WORLDS.add(kind)


def register_pattern(kind: PatternKind[S]) -> PatternKind[S]:
    """Add an action-pattern kind (registering the same object again is harmless)."""
    PATTERNS.add(kind)
    return kind


def register_learner(kind: LearnerKind) -> LearnerKind:
    """Add a learning method (registering the same object again is harmless)."""
    return LEARNERS.add(kind)


def register_observer(kind: ObserverKind) -> ObserverKind:
    """Add an observer kind (registering the same object again is harmless)."""
    return OBSERVERS.add(kind)


def worlds(plugins: bool = True) -> Mapping[str, WorldKind]:
    """Every world backend, by name, loaded (``plugins=False``: the built-in ones)."""
    return WORLDS.all(plugins)


def world(name: str) -> WorldKind:
    """The world backend called ``name``; :class:`RegistryError` names the known ones."""
    return WORLDS[name]


def patterns(plugins: bool = True) -> Mapping[str, PatternKind[Any]]:
    """Every action-pattern kind, by YAML key, loaded (built-ins first)."""
    return PATTERNS.all(plugins)


def pattern(name: str) -> PatternKind[Any]:
    """The action-pattern kind of YAML key ``name``, loaded now if need be."""
    return PATTERNS[name]


def pattern_names() -> list[str]:
    """The YAML keys of every action-pattern kind, without loading any."""
    return PATTERNS.names()


def pattern_of(model: type[BaseModel]) -> PatternKind[Any]:
    """The kind whose model is ``model`` (one made outside the registry loads them all)."""
    for every in (False, True):
        kinds = patterns() if every else PATTERNS.loaded()
        found = next((k for k in kinds.values() if k.model is model), None)
        if found is not None:
            return found
    raise RegistryError(f"no action-pattern kind has the model {model.__name__}")


def learners(plugins: bool = True) -> Mapping[str, LearnerKind]:
    """Every learning method, by name, loaded (``plugins=False``: the built-in ones)."""
    return LEARNERS.all(plugins)


def learner(name: str) -> LearnerKind:
    """The learning method called ``name``, loaded now if need be."""
    return LEARNERS[name]


def learner_names(plugins: bool = True) -> list[str]:
    """The names of the learning methods, without loading any."""
    return LEARNERS.names(plugins)


def observers(plugins: bool = True) -> Mapping[str, ObserverKind]:
    """Every observer kind, by name, loaded (``plugins=False``: the built-in ones)."""
    return OBSERVERS.all(plugins)
