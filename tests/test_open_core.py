"""The core knows no arena: only the world plug-ins name its percepts, starts and parameters.

The rule, over every ``.py`` file under ``ethobt/`` except the built-in world plug-ins
``ethobt/sims`` (the top-level ``sims/``) and ``ethobt/ros2``, ``ethobt/rnnpb`` included: the
whole text, comments and docstrings too, names none of ``out_of_arena``, ``box.``, ``dock``
or ``battery`` (any case); and no string literal is exactly ``left`` or ``right`` (the
arena's starts; the words themselves are fine in prose, "positive to the left"). An example
in a docstring uses a neutral percept (``target.bearing``) instead. What the core needs of a
world it reads from the world kind's declaration (:class:`ethobt.dsl.registry.WorldKind`).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from pydantic import BaseModel
from typer.testing import CliRunner

from cli import app
from ethobt.dsl import registry
from ethobt.dsl.loading import TaskValidationError, load_task
from ethobt.dsl.world import JointWorld, Percepts, Primitive, Terminal
from ethobt.engine.interpreter import Interpreter
from ethobt.sims import make_world
from ethobt.sims.params import ArenaParams
from tests.conftest import ROOT, TASKS, make_task

CORE = ROOT / "ethobt"
ARENA_WORDS = re.compile(r"out_of_arena|\bbox\.|dock|battery", re.IGNORECASE)
ARENA_STARTS = {"left", "right"}


def core_files() -> list[Path]:
    plugins = (CORE / "sims", CORE / "ros2")  # the ros2 world speaks the arena's topic contract
    return sorted(p for p in CORE.rglob("*.py") if not any(x in p.parents for x in plugins))


def arena_names(text: str, where: str) -> list[str]:
    """``where:line: what`` for each arena name in one file's text."""
    hits = [
        f"{where}:{text.count(chr(10), 0, m.start()) + 1}: {m.group()!r}"
        for m in ARENA_WORDS.finditer(text)
    ]
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Constant) and node.value in ARENA_STARTS:
            hits.append(f"{where}:{node.lineno}: the start {node.value!r}")
    return hits


def test_the_core_is_a_real_set_of_files() -> None:
    files = core_files()
    names = {p.relative_to(CORE).parts[0] for p in files}
    assert {"engine", "learning", "dsl", "monitor", "rnnpb"} <= names
    assert not any("sims" in p.relative_to(CORE).parts for p in files)


def test_no_core_module_names_an_arena_percept_start_or_parameter() -> None:
    hits = [
        hit
        for path in core_files()
        for hit in arena_names(path.read_text(encoding="utf-8"), str(path.relative_to(ROOT)))
    ]
    assert hits == [], "\n".join(hits)


def test_the_grep_finds_arena_names_and_passes_prose() -> None:
    text = '"""Bearing, positive to the left."""\nSTART = "left"\nSEEN = "Box.seen"  # a dock\n'
    assert arena_names(text, "probe.py") == [
        "probe.py:3: 'Box.'",
        "probe.py:3: 'dock'",
        "probe.py:2: the start 'left'",
    ]


class _Pit:
    """A world whose percept ``fell`` turns true on the third primitive."""

    primitives: dict[str, object] = {}

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        self.t = 0
        return {"fell": False, "x": 0.0}

    def act(self, primitive: str) -> Percepts:
        self.t += 1
        return {"fell": self.t >= 3, "x": float(self.t)}

    def close(self) -> None:
        pass


def _walk() -> Interpreter:
    task = make_task(
        {"go": {"goal": "never", "dbms": [{"name": "go", "pf": "always", "ap": "noop"}]}},
        {"always": "1", "never": "0"},
    )
    return Interpreter(task)


def test_a_declared_terminal_percept_ends_the_run_as_declared() -> None:
    fell = Terminal("fell", False, "fell", "the robot fell into the pit")
    result = _walk().run(_Pit(), terminals=[fell])  # type: ignore[arg-type]
    assert (result.success, result.reason, result.steps) == (False, "fell", 3)
    assert result.terminated and result.message == "the robot fell into the pit"


def test_without_a_terminal_percept_the_step_limit_truncates_the_run() -> None:
    result = _walk().run(_Pit(), terminals=[], max_steps=5)  # type: ignore[arg-type]
    assert (result.reason, result.steps, result.terminated) == ("max_steps", 5, False)


def test_the_tick_loop_takes_the_terminals_of_the_tasks_world_kind() -> None:
    kind = registry.world(_walk().task.world.backend)
    assert kind.terminals and all(t.percept in kind.percept_names() for t in kind.terminals)


def test_a_terminal_percept_the_kind_does_not_declare_is_refused() -> None:
    kind = registry.world("kinematic")
    bad = Terminal("no_such_percept", False, "x", "x")
    odd = registry.WorldKind("odd", "a world", kind.build, kind.percepts, terminals=(bad,))
    with pytest.raises(registry.RegistryError, match="terminal percept 'no_such_percept'"):
        registry.register_world(odd)
    assert "odd" not in registry.worlds()


@pytest.mark.parametrize("name", ["kinematic", "bullet", "arm", "arm3"])
def test_the_same_seed_and_start_give_the_same_percepts(name: str) -> None:
    kind = registry.world(name)
    world = make_world(name, primitives={"MOVE_F": Primitive(40, 0)}, seed=3)
    try:
        start = next(iter(kind.starts))

        def episode() -> list[list[object]]:
            out = [list(world.reset(seed=11, start=start).items())]
            step = (
                (lambda: world.act_joints([0.6] * kind.joints))
                if isinstance(world, JointWorld)
                else (lambda: world.act("MOVE_F"))
            )
            out += [list(step().items()) for _ in range(3)]
            return out

        assert repr(episode()) == repr(episode())
    finally:
        world.close()


def test_a_parameter_range_is_the_models_field(tmp_path: Path) -> None:
    assert ArenaParams.model_fields["charge_rate"].metadata[0].gt == 0.0
    path = tmp_path / "t.yaml"
    text = (TASKS / "pbig.yaml").read_text()
    text = text.replace("seed: 0,", "seed: 0, params: {charge_rate: 0},", 1)
    path.write_text(text)
    with pytest.raises(TaskValidationError, match="'charge_rate' must be > 0, got 0"):
        load_task(path)


def test_a_run_validates_its_world_parameters_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[object] = []
    validate = ArenaParams.model_validate.__func__  # type: ignore[attr-defined]

    def counted(cls: type[BaseModel], data: object, **kw: object) -> BaseModel:
        calls.append(data)
        return validate(cls, data, **kw)  # type: ignore[no-any-return]

    monkeypatch.setattr(ArenaParams, "model_validate", classmethod(counted))
    result = CliRunner().invoke(
        app, ["run", str(TASKS / "pbig_learn.yaml"), "--start", "right", "--max-steps", "3"]
    )
    assert result.exit_code in (0, 1), result.output
    assert calls == [{"motion_noise": 0.05, "sensor_noise": 0.02}]
