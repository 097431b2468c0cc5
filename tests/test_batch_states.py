"""A lane tick's encoded states (ethobt/learning/batch_states.py) equal each agent's own
``StateEncoder.encode``, bit for bit, and an encoder that cannot be batched is left to it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ethobt.dsl.loading import load_task
from ethobt.dsl.world import PerceptVector
from ethobt.engine.batch_run import BATCH_WORLDS
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.patterns import KnownStates, StateEncoder
from ethobt.engine.settings import RunSettings
from ethobt.learning.batch_states import BatchStates
from ethobt.learning.verify import world_starts

TASKS = Path(__file__).resolve().parent.parent / "tasks"


def _setup(name: str, agents: int) -> tuple[Any, np.ndarray, dict[str, StateEncoder]]:
    loaded = load_task(TASKS / name)
    settings = RunSettings.resolve(loaded.task)
    kind = BATCH_WORLDS.get(settings.backend)
    assert kind is not None
    world = kind.build(loaded.task.primitive_table(), settings.world_params)
    starts = world_starts(loaded.task)
    columns = world.reset(list(range(agents)), [starts[k % len(starts)] for k in range(agents)])
    encoders = Interpreter(loaded.task).encoders
    return world, columns, encoders


def test_every_agents_batched_state_equals_its_own_encoding_along_noisy_runs() -> None:
    world, columns, encoders = _setup("pbig_learn.yaml", 64)
    states = BatchStates(encoders, world.layout)
    draw = np.random.default_rng(7)
    seen: set[str] = set()
    for _ in range(80):
        got = states(columns, world.row)
        for encoder in encoders.values():
            want = [encoder.encode(world.row(k)) for k in range(64)]
            assert got[encoder.key] == want
            seen.update(want)
        prims = draw.integers(0, len(world.primitive_names), size=64)
        columns = world.act(prims, np.ones(64, dtype=bool))
    assert len(seen) > 20  # the runs visit many Fig. 11 states, not one


def test_values_on_the_bin_edges_and_nan_bin_as_the_single_encoder_does() -> None:
    world, columns, encoders = _setup("pbig_learn.yaml", 1)
    encoder = encoders["fig11"]
    index = world.layout.index
    edges = sorted({e for _, bins in encoder.features for e in bins})
    odd = [*edges, *(math.nextafter(e, -math.inf) for e in edges), math.nan, -0.0, 0.0]
    cols = np.repeat(columns[:, :1], len(odd) ** 2, axis=1)
    cols[index["box.bearing"]] = np.repeat(odd, len(odd))
    cols[index["box.dist"]] = np.tile(odd, len(odd))
    cols[index["goal.bearing"]] = np.tile(odd[::-1], len(odd))

    def row(k: int) -> PerceptVector:
        return PerceptVector(world.layout, cols[:, k].tolist())

    got = BatchStates(encoders, world.layout)(cols, row)
    assert got[encoder.key] == [encoder.encode(row(k)) for k in range(cols.shape[1])]


def test_an_encoder_whose_features_raise_is_left_to_each_agent() -> None:
    world, columns, encoders = _setup("pbig_learn.yaml", 2)
    cols = columns.copy()
    cols[world.layout.index["box.bearing"], 1] = math.inf  # wrap() of an infinity raises

    def row(k: int) -> PerceptVector:
        return PerceptVector(world.layout, cols[:, k].tolist())

    with pytest.raises(ValueError):
        encoders["fig11"].encode(row(1))  # as the agent's own hook will raise it
    got = BatchStates(encoders, world.layout)(cols, row)
    assert encoders["fig11"].key not in got


def test_known_states_are_read_and_an_unknown_encoder_encodes_itself() -> None:
    world, columns, encoders = _setup("pbig_learn.yaml", 3)
    encoder = encoders["fig11"]
    row = world.row(2)
    known = KnownStates(world.layout, row.as_list(), {encoder.key: ["a", "b", "c"]}, 2)
    assert encoder.encode(known) == "c"
    assert dict(known) == dict(row)
    other = KnownStates(world.layout, row.as_list(), {}, 2)
    assert encoder.encode(other) == encoder.encode(row)


@pytest.mark.parametrize("name", ["pbig_learn.yaml", "pbig_charging_learn.yaml"])
def test_encoders_built_from_the_same_task_share_their_key(name: str) -> None:
    loaded = load_task(TASKS / name)
    one, two = Interpreter(loaded.task).encoders, Interpreter(loaded.task).encoders
    assert {n: e.key for n, e in one.items()} == {n: e.key for n, e in two.items()}
