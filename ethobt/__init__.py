"""ethobt: a declarative behaviour-tree DSL and interpreter for motivation-based action selection.

The Python API mirrors the CLI::

    ethobt.validate("tasks/pbig.yaml")            # [] or the positioned errors of `validate`
    loaded = ethobt.load_task("tasks/pbig.yaml")
    ev = ethobt.evaluate(loaded.task, percepts)   # eqs. (1)-(5) and the selection
    ev.sbms["pbig"].dbms["push"].value, ev.selected.dbm
    ethobt.run("tasks/charging.yaml")             # as `ethobt run`: the world of its world block
    ethobt.run("tasks/pbig.yaml", start="left", seed=3, world="kinematic")
    ethobt.run(loaded.task, world)                # one episode on a World you built
    print(ethobt.render(loaded, "mermaid"))       # show-tree
    ethobt.learn("tasks/pbig_learn.yaml", ap="move_to_box")   # `ethobt learn`, and write it back
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ethobt.base.errors import InvalidInput, TaskFileError
from ethobt.base.version import __version__

if TYPE_CHECKING:
    from ethobt.dsl.loading import LoadedTask, TaskValidationError, load_task
    from ethobt.dsl.registry import ActionPattern
    from ethobt.dsl.spec import Task
    from ethobt.dsl.world import Percepts, World
    from ethobt.engine.interpreter import Explorer, Interpreter
    from ethobt.engine.observers import Observer, RunResult
    from ethobt.engine.settings import RunSettings
    from ethobt.engine.values import Evaluation
    from ethobt.learning import LearnRun

__all__ = [
    "__version__",
    "Evaluation",
    "Interpreter",
    "LoadedTask",
    "RunResult",
    "RunSettings",
    "Task",
    "TaskFileError",
    "TaskValidationError",
    "evaluate",
    "learn",
    "learning_world",
    "load_task",
    "make_world",
    "render",
    "run",
    "validate",
]

#: The API's names, imported on first use (PEP 562), so that ``import ethobt.base`` (and every
#: ``ethobt`` command) loads only what it uses.
_LAZY = {
    "Evaluation": "ethobt.engine.values",
    "Interpreter": "ethobt.engine.interpreter",
    "LoadedTask": "ethobt.dsl.loading",
    "RunResult": "ethobt.engine.observers",
    "RunSettings": "ethobt.engine.settings",
    "Task": "ethobt.dsl.spec",
    "TaskValidationError": "ethobt.dsl.loading",
    "load_task": "ethobt.dsl.loading",
}


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'ethobt' has no attribute '{name}'")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


_compiled: dict[int, tuple[Task, Interpreter]] = {}


def validate(path: str | Path, backend: str | None = None) -> list[TaskFileError]:
    """What ``ethobt validate`` reports for one file: no errors (ok) or the positioned ones.

    ``backend`` checks the task against another world backend than its own; a backend that
    is not registered raises :class:`ethobt.dsl.registry.RegistryError`.
    """
    from ethobt.dsl.loading import TaskValidationError, load_task

    try:
        load_task(path, backend)
    except TaskValidationError as err:
        return list(err.errors)
    return []


def evaluate(task: Task, percepts: Percepts, drives: dict[str, float] | None = None) -> Evaluation:
    """Values of eqs. (1)-(5) for one set of percepts, and the selected SBM and DBM.

    The compiled interpreter of the last few tasks is kept, so that calling this per tick
    costs what :meth:`Interpreter.evaluate` costs.
    """
    from ethobt.engine.interpreter import Interpreter

    hit = _compiled.get(id(task))
    if hit is None or hit[0] is not task:
        if len(_compiled) >= 8:
            _compiled.pop(next(iter(_compiled)))
        hit = _compiled[id(task)] = (task, Interpreter(task))
    return hit[1].evaluate(percepts, drives)


def make_world(task: Task, settings: RunSettings) -> World:
    """The world ``ethobt run`` builds for ``task``: the backend, seed, start and parameters
    that ``settings`` resolved from the task's ``world:`` block and the caller's choices."""
    import ethobt.sims

    return ethobt.sims.make_world(
        settings.backend,
        primitives=task.primitive_table(),
        seed=settings.world_seed,
        start=settings.world_start,
        params=settings.world_params,
        **settings.extra,
    )


def run(
    task: str | Path | LoadedTask | Task,
    world: World | str | None = None,
    base_dir: Path | None = None,
    *,
    seed: int | None = None,
    start: str | None = None,
    max_steps: int | None = None,
    params: Mapping[str, object] | None = None,
    settings: RunSettings | None = None,
    observers: Sequence[Observer] = (),
    explorer: Explorer | None = None,
    patterns: Mapping[str, ActionPattern] | None = None,
    until: Sequence[str] | None = None,
) -> RunResult:
    """What ``ethobt run`` does: one episode of ``task`` (a file, a loaded task or a task).

    ``world`` None or a backend name: the world is built from the task's ``world:`` block
    (seed, start, parameters) as the command line builds it, through one
    :meth:`RunSettings.resolve` with ``seed``, ``start``, ``max_steps`` and ``params`` on top,
    and closed after the episode. ``world`` a :class:`ethobt.dsl.world.World`: that world,
    with ``settings`` if given, else ``seed``, ``start`` and ``max_steps`` (None: the world's
    own seed and start). ``explorer``, ``patterns`` and ``until`` are a learner's hooks
    (:meth:`Interpreter.run`)."""
    from ethobt.dsl.loading import LoadedTask, load_task
    from ethobt.engine.interpreter import Interpreter
    from ethobt.engine.settings import RunSettings

    backend = world if isinstance(world, str) else None
    loaded = load_task(task, backend) if isinstance(task, str | Path) else task
    validated = None
    if isinstance(loaded, LoadedTask):
        spec, base_dir, validated = loaded.task, loaded.path.parent, loaded.world_params
    else:
        spec = loaded
    interp = Interpreter(spec, base_dir)
    if world is not None and not isinstance(world, str):
        if settings is None:
            settings = RunSettings(spec.world.backend, seed=seed, start=start, max_steps=max_steps)
        return settings.run(
            interp, world, observers, explorer=explorer, patterns=patterns, until=until
        )
    if settings is None:
        settings = RunSettings.resolve(
            spec,
            backend=backend,
            seed=seed,
            start=start,
            max_steps=max_steps,
            params=params,
            validated=validated,
        )
    built = make_world(spec, settings)
    try:
        return settings.run(
            interp, built, observers, explorer=explorer, patterns=patterns, until=until
        )
    finally:
        built.close()


def render(
    task: Task | LoadedTask,
    format: str = "text",
    percepts: Mapping[str, float] | None = None,
    drives: dict[str, float] | None = None,
    width: int = 100,
) -> str:
    """What ``ethobt show-tree`` prints: ``text``, ``json``, ``dot`` or ``mermaid``, with the
    values of eqs. (1)-(5) and the selection when ``percepts`` (and ``drives``) are given."""
    import io

    from rich.console import Console

    from ethobt.dsl.loading import LoadedTask
    from ethobt.engine.interpreter import Interpreter
    from ethobt.views.render import FORMATS, render_dot, render_json, render_mermaid, render_text

    if format not in FORMATS:
        raise InvalidInput(f"unknown format '{format}' (known: {', '.join(FORMATS)})")
    if isinstance(task, LoadedTask):
        interp = Interpreter(task.task, task.path.parent)
    else:
        interp = Interpreter(task)
    ev = None if percepts is None else interp.evaluate(percepts, drives)
    if format != "text":
        draw = {"json": render_json, "dot": render_dot, "mermaid": render_mermaid}
        return draw[format](interp, ev)
    out = io.StringIO()
    Console(file=out, width=width, color_system=None).print(render_text(interp, ev))
    return out.getvalue()


def learning_world(
    loaded: LoadedTask, backend: str | None = None, *, seed: int = 0, start: str | None = None
) -> World:
    """The world ``ethobt learn --seed`` learns in: the task's ``world:`` block with ``seed``
    and ``start``, on ``backend`` if given (``--world``) else the block's own backend."""
    from ethobt.engine.settings import RunSettings

    settings = RunSettings.resolve(
        loaded.task, backend=backend, seed=seed, start=start, validated=loaded.world_params
    )
    return make_world(loaded.task, settings)


def learn(
    path: str | Path | LoadedTask,
    world: World | str | None = None,
    *,
    ap: str | None = None,
    sbm: str | Sequence[str] | None = None,
    seed: int = 0,
    start: str | None = None,
    compete: bool = False,
    write: bool = True,
    force: bool = False,
    **options: Any,
) -> LearnRun:
    """What ``ethobt learn`` does: learn action pattern ``ap`` (Sec. 5.4) or the DBMs of
    ``sbm`` (Sec. 5.5; several names: learned at once, every SBM competing; one name: alone,
    or with ``compete`` the other SBMs competing) on ``world`` up to the stopping rule and,
    with ``write``, write them into the task file if the whole task
    then reaches its goal from more checks than the file, or from all (``force`` writes
    anyway; ``run.written`` says which happened).

    ``path`` a file, or a task loaded for ``world``'s backend. ``world`` None or a backend
    name: the world is built by :func:`learning_world`, as ``ethobt learn --seed --world``
    builds it, and closed after. ``options`` are those of :func:`ethobt.learning.learn_ap` /
    ``learn_sbm`` (method, episodes, resume, on_episode). Returns the learning run
    (episodes, the check, curve, learner).
    """
    from ethobt import learning
    from ethobt.dsl.loading import load_task

    sbms = [sbm] if isinstance(sbm, str) else list(dict.fromkeys(sbm or []))
    if (ap is None) == (not sbms):
        raise InvalidInput("give exactly one of ap and sbm")
    if compete and ap is not None:
        raise InvalidInput("compete is for sbm (an AP is always learned inside the whole task)")
    backend = world if isinstance(world, str) else None
    loaded = load_task(path, backend) if isinstance(path, str | Path) else path
    built = None
    if world is None or isinstance(world, str):
        world = built = learning_world(loaded, backend, seed=seed, start=start)
    try:
        if ap is not None:
            result = learning.learn_ap(loaded, world, ap, seed=seed, start=start, **options)
        elif len(sbms) > 1:  # at once, every SBM competing (Sec. 5.5)
            result = learning.learn_sbms(loaded, world, sbms, seed=seed, start=start, **options)
        else:
            one = sbms[0]
            result = learning.learn_sbm(
                loaded, world, one, seed=seed, start=start, compete=compete, **options
            )
        if write and result.edits and (force or learning.compare(loaded, result, world).helps):
            learning.save(loaded, result)
            result.written = True
    finally:
        if built is not None:
            built.close()
    return result
