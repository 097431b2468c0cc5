"""A run's settings, resolved once from the task and the caller's choices.

The command line (``ethobt run``, ``learn``, ``replay --check``), the Python API
(:func:`ethobt.run`) and the live monitor (:func:`ethobt.monitor.session.serve_run`) all take
one :class:`RunSettings`, so a choice such as the world seed is made in one place.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

from annotated_types import Le
from pydantic import BaseModel

from ethobt.base.errors import InvalidInput
from ethobt.dsl import registry
from ethobt.dsl.registry import ActionPattern
from ethobt.dsl.spec import Task, WorldSpec
from ethobt.dsl.world import World
from ethobt.engine.interpreter import Explorer, Interpreter
from ethobt.engine.observers import Observer, RunResult

#: the most steps of one run: the DSL's cap on ``world.max_steps``, for ``--max-steps`` and a
#: trace header's ``max_steps`` too
MAX_STEPS: int = next(
    int(cast(int, m.le)) for m in WorldSpec.model_fields["max_steps"].metadata if isinstance(m, Le)
)


@dataclass(frozen=True)
class TraceOptions:
    """Where a run's trace goes: a file (``*.gz``: compressed), rotated in parts if asked."""

    path: Path
    part_bytes: int | None = None
    keep: int | None = None


#: The live monitor's speed bounds in ticks per second (0: no limit); a slower speed would
#: hold a tick for minutes, a faster one is no limit at all (docs/monitor.md).
SPEED_MIN = 0.1
SPEED_MAX = 1000.0


def check_speed(speed: float, name: str = "speed") -> float:
    """``speed`` if it is 0 (no limit) or a finite number from SPEED_MIN to SPEED_MAX, else
    :class:`InvalidInput` naming ``name`` (NaN, infinities, negatives and 1e-300 all refused)."""
    if speed == 0.0 or SPEED_MIN <= speed <= SPEED_MAX:  # False for NaN
        return float(speed)
    raise InvalidInput(
        f"{name} must be 0 (no limit) or from {SPEED_MIN:g} to {SPEED_MAX:g} ticks per second,"
        f" got {speed!r}"
    )


@dataclass(frozen=True)
class ServeOptions:
    """The live monitor: its port on 127.0.0.1 (0: any free), ticks per second, paused, and
    whether serving ends with the run (``--exit-when-done``) instead of at Ctrl-C."""

    port: int = 8765
    speed: float = 20.0
    paused: bool = False
    exit_when_done: bool = False

    def __post_init__(self) -> None:
        check_speed(self.speed)


@dataclass(frozen=True)
class RunSettings:
    """Everything one run is built from beyond the task: the world backend with its
    parameters (the task's ``world.params`` as the backend declares them, so ``lag: 2`` is an
    int, with the caller's on top) and seed, and the episode's seed, start and step limit."""

    backend: str
    #: what the trace header records: the task's ``world.params`` as given, the caller's on top
    params: Mapping[str, object] = field(default_factory=dict)
    #: the backend's parameter model, validated once (by load, or by :meth:`resolve`)
    world_params: BaseModel | None = None
    #: the caller's parameters (e.g. bullet's window), validated by the world's builder
    extra: Mapping[str, object] = field(default_factory=dict)
    #: the seed the world is built with (the caller's, else the task's ``world.seed``)
    world_seed: int = 0
    #: the start the world is built with (the task's ``world.start``)
    world_start: str | None = None
    #: ``reset`` of the episode: None keeps the world's own seed and start
    seed: int | None = None
    start: str | None = None
    max_steps: int | None = None
    trace: TraceOptions | None = None
    serve: ServeOptions | None = None

    @classmethod
    def resolve(
        cls,
        task: Task,
        *,
        backend: str | None = None,
        seed: int | None = None,
        start: str | None = None,
        max_steps: int | None = None,
        params: Mapping[str, object] | None = None,
        validated: BaseModel | None = None,
        trace: TraceOptions | None = None,
        serve: ServeOptions | None = None,
    ) -> RunSettings:
        """The settings of a run of ``task``; ``None`` means the task's own choice. ``validated``
        is the task's ``world.params`` as a load validated them (so they are not validated
        again); an unknown backend raises :class:`ethobt.dsl.registry.RegistryError`."""
        if max_steps is not None and not 1 <= max_steps <= MAX_STEPS:
            raise InvalidInput(
                f"--max-steps must be between 1 and {MAX_STEPS:,} (the DSL's cap), got {max_steps}"
            )
        spec = task.world
        name = backend or spec.backend
        model = registry.world(name).params
        if isinstance(validated, model):
            declared: BaseModel = validated
        else:
            declared = model.model_validate(spec.params)
        given = {k: v for k, v in (params or {}).items() if v is not None}
        return cls(
            backend=name,
            params={**declared.model_dump(exclude_unset=True), **given},
            world_params=declared,
            extra=given,
            world_seed=spec.seed if seed is None else seed,
            world_start=spec.start,
            seed=seed,
            start=start,
            max_steps=max_steps,
            trace=trace,
            serve=serve,
        )

    def run(
        self,
        interp: Interpreter,
        world: World,
        observers: Sequence[Observer] = (),
        *,
        explorer: Explorer | None = None,
        patterns: Mapping[str, ActionPattern] | None = None,
        until: Sequence[str] | None = None,
    ) -> RunResult:
        """One episode of ``interp`` on ``world`` with these settings (a learner's hooks as
        :meth:`Interpreter.run` takes them)."""
        return interp.run(
            world,
            seed=self.seed,
            start=self.start,
            max_steps=self.max_steps,
            explorer=explorer,
            patterns=patterns,
            until=until,
            observers=observers,
        )
