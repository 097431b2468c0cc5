"""Every shipped task succeeds from every start its world declares, within its step bound.

The kinematic world for every arena task, the physics world for the PBIG tasks, and the arm
world for the arm task. ``pbig_charging_learn.yaml`` has no DBMs until it is learned, so it is
learned first (both SBMs, as the README shows), then run.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import ethobt.sims
from ethobt.dsl import registry
from ethobt.dsl.loading import LoadedTask, load_task
from ethobt.dsl.world import World
from ethobt.engine.interpreter import Interpreter
from ethobt.learning import learn_sbm, save
from tests.conftest import TASKS

ARENA_TASKS = ["pbig.yaml", "charging.yaml", "pbig_charging.yaml", "pbig_learn.yaml"]
PHYSICS_TASKS = ["pbig.yaml", "pbig_charging.yaml"]


def world_of(loaded: LoadedTask, backend: str | None = None) -> World:
    spec = loaded.task.world
    return ethobt.sims.make_world(
        backend or spec.backend,
        primitives=loaded.task.primitive_table(),
        seed=spec.seed,
        **spec.params,
    )


def run_from_every_start(loaded: LoadedTask, backend: str | None = None) -> dict[str, str]:
    """start -> "success" or why not; every start the world's kind declares."""
    world = world_of(loaded, backend)
    try:
        starts = list(registry.world(backend or loaded.task.world.backend).starts)
        assert starts, "the world declares no starts"
        interp = Interpreter(loaded.task, loaded.path.parent)
        out = {}
        for start in starts:
            result = interp.run(world, start=start)
            assert result.steps <= loaded.task.world.max_steps
            out[start] = "success" if result.success else f"{result.reason}: {result.message}"
        return out
    finally:
        world.close()


@pytest.mark.parametrize("name", ARENA_TASKS)
def test_arena_task_succeeds_from_every_start_in_the_kinematic_world(name: str) -> None:
    outcome = run_from_every_start(load_task(TASKS / name))
    assert set(outcome) == {"left", "right", "low_battery", "docked"}
    assert all(v == "success" for v in outcome.values()), outcome


@pytest.mark.parametrize("name", PHYSICS_TASKS)
def test_pbig_task_succeeds_from_every_start_in_the_physics_world(name: str) -> None:
    outcome = run_from_every_start(load_task(TASKS / name), "bullet")
    assert all(v == "success" for v in outcome.values()), outcome


def test_arm_task_succeeds_from_every_start() -> None:
    outcome = run_from_every_start(load_task(TASKS / "arm_reach.yaml"))
    assert set(outcome) == {"A", "B"}
    assert all(v == "success" for v in outcome.values()), outcome


def test_learned_pbig_charging_succeeds_from_every_start(tmp_path: Path) -> None:
    path = tmp_path / "pbig_charging_learn.yaml"
    shutil.copy(TASKS / "pbig_charging_learn.yaml", path)
    for sbm in ("pbig", "charging"):
        loaded = load_task(path)
        run = learn_sbm(loaded, world_of(loaded), sbm, seed=0)
        assert run.verified, run.why_not
        save(loaded, run)
    outcome = run_from_every_start(load_task(path))
    assert all(v == "success" for v in outcome.values()), outcome
