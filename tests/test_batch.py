"""The batched interpreter: agent k of a batch is bitwise agent k's single run (issue 26)."""

from __future__ import annotations

import math
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ethobt.sims
from ethobt.dsl import registry
from ethobt.dsl.expr.compiler import ExpressionRuntimeError, compile_expression
from ethobt.dsl.loading import LoadedTask, load_task
from ethobt.dsl.world import PerceptLayout, PerceptVector
from ethobt.engine.batch import BatchEvaluator
from ethobt.engine.batch_expr import BatchExpression
from ethobt.engine.batch_run import BatchRunner
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.observers import RunResult, TickRecord
from ethobt.engine.settings import RunSettings
from ethobt.engine.values import Evaluation
from ethobt.sims.kinematic_batch import BatchKinematicWorld

# The ros2 tasks are pbig and pbig_charging with only their world block changed
# (tests/test_ros2_contract.py checks that); they need a robot, so their twins stand for them.
TASKS = [
    t
    for t in sorted(Path(__file__).resolve().parent.parent.joinpath("tasks").glob("*.yaml"))
    if load_task(t).task.world.backend != "ros2"
]
KINEMATIC = [t for t in TASKS if load_task(t).task.world.backend == "kinematic"]
AGENTS = 64


def _bits(x: Any) -> Any:
    """Floats as their bit patterns (so 0.0 and -0.0 differ and NaN equals NaN)."""
    if isinstance(x, float):
        return struct.pack("<d", x)
    if isinstance(x, list | tuple):
        return [_bits(v) for v in x]
    return x


def _fields(ev: Evaluation) -> list[Any]:
    return _bits([ev.signals, ev.sbm_values, ev.dbm_values, ev.dbm_passed, ev.sbm, ev.dbm])


class _Recorder:
    """Every tick's percepts, drive levels and evaluation of a single run."""

    def __init__(self) -> None:
        self.ticks: list[TickRecord] = []

    def start(self, info: object) -> None:
        pass

    def tick(self, record: TickRecord) -> None:
        self.ticks.append(record)

    def end(self, result: RunResult) -> None:
        pass


def _starts_and_seeds(backend: str) -> tuple[list[str | None], list[int]]:
    starts: list[str | None] = [None, *registry.world(backend).starts]
    return [starts[k % len(starts)] for k in range(AGENTS)], [3 * k + 1 for k in range(AGENTS)]


def _single_runs(loaded: LoadedTask, n: int, **params: object) -> tuple[list, list, list]:
    task = loaded.task
    settings = RunSettings.resolve(task, params=params, validated=loaded.world_params)
    starts, seeds = _starts_and_seeds(settings.backend)
    starts, seeds = starts[:n], seeds[:n]
    interp = Interpreter(task, loaded.path.parent)
    records, results = [], []
    for seed, start in zip(seeds, starts, strict=True):
        world = ethobt.sims.make_world(
            settings.backend, primitives=task.primitive_table(), seed=seed, start=start,
            params=settings.world_params,
        )  # fmt: skip
        rec = _Recorder()
        results.append(interp.run(world, seed=seed, start=start, observers=[rec]))
        world.close()
        records.append(rec.ticks)
    return records, results, [seeds, starts, settings]


@pytest.mark.parametrize("path", TASKS, ids=lambda p: p.stem)
def test_every_tick_of_64_agents_is_bitwise_the_single_interpreters(path: Path) -> None:
    loaded = load_task(path)
    interp = Interpreter(loaded.task, loaded.path.parent)
    n = AGENTS
    records, _, _ = _single_runs(loaded, n)
    first = next(r[0].percepts for r in records if r)
    layout = first.layout if isinstance(first, PerceptVector) else PerceptLayout(first)
    batch = BatchEvaluator(interp.evaluator, layout)
    checked = 0
    for tick in range(max(len(r) for r in records)):
        live = [r[tick] for r in records if len(r) > tick]
        rows = [PerceptVector(layout, [r.percepts[name] for name in layout.names]) for r in live]
        columns = np.array([row.as_array() for row in rows]).T.copy()
        levels = {name: np.array([r.drives[name] for r in live]) for name in live[0].drives}
        ev = batch.evaluate(columns, levels, rows.__getitem__, keep=True)
        for k, rec in enumerate(live):
            assert _fields(batch.agent(ev, k)) == _fields(rec.evaluation), (path.stem, tick, k)
            checked += 1
    assert checked >= n


@pytest.mark.parametrize("noise", [{}, {"motion_noise": 0.05, "sensor_noise": 0.02}])
@pytest.mark.parametrize("path", KINEMATIC, ids=lambda p: p.stem)
def test_a_batch_of_64_kinematic_runs_gives_each_agents_single_run(
    path: Path, noise: dict[str, float]
) -> None:
    loaded = load_task(path)
    _, results, (seeds, starts, settings) = _single_runs(loaded, AGENTS, **noise)
    world = BatchKinematicWorld(loaded.task.primitive_table(), settings.world_params)
    runner = BatchRunner(Interpreter(loaded.task, loaded.path.parent), world, loaded.path.parent)
    batched = runner.run(seeds, starts)
    assert [repr(r) for r in batched] == [repr(r) for r in results]
    assert len({repr(r) for r in results}) > 1  # mixed episodes, not 64 copies of one


EXPRESSIONS = [
    "a > 0.5", "a", "not a and b <= 0.2", "a or b or c", "-a + b * c - a / 3",
    "abs(wrap(a * 400 - b * 300)) > 10 or abs(c) >= 0.2", "ramp(a, 0.6, 0.3)",
    "ramp(b, 0.2, 0.2)", "clip(a - b, -0.1, 0.1)", "min(a, b, c) + max(c, b)",
    "step(a - 0.5) + sign(b - 0.5)", "sqrt(a) + hypot(a, b)", "atan2(b - 0.5, a - 0.5)",
    "sin(a * 360) + cos(b * 360)", "bell(a, 0.5, 0.2)", "1 if a > b else c",
    "0.1 < a <= b < 0.9", "a == b", "a != 0.25", "2 * 3 + a",
]  # fmt: skip


@pytest.mark.parametrize("source", EXPRESSIONS)
def test_a_batched_expression_is_bitwise_its_closure_for_every_agent(source: str) -> None:
    layout = PerceptLayout(["a", "b", "c"])
    rng = np.random.default_rng(7)
    values = rng.uniform(0.0, 1.0, (500, 3))
    values[::7, 1] = values[::7, 0]  # ties, for the comparisons and min/max
    values[::11, 2] = np.nan
    values[::13, 0] = 0.25
    rows = [PerceptVector(layout, v.tolist()) for v in values]
    expr = compile_expression(source)
    got = BatchExpression(expr, layout)(values.T.copy(), rows.__getitem__)
    want = [expr(row) for row in rows]
    assert _bits(got.tolist()) == _bits(want)


def test_a_batched_expression_that_would_fail_raises_the_closures_error() -> None:
    layout = PerceptLayout(["a", "b"])
    values = np.array([[1.0, 2.0], [1.0, 0.0]])
    rows = [PerceptVector(layout, v.tolist()) for v in values]
    expr = BatchExpression(compile_expression("a / b"), layout)
    with pytest.raises(ExpressionRuntimeError, match="a / b"):
        expr(values.T.copy(), rows.__getitem__)
    ok = BatchExpression(compile_expression("a / b"), layout)(values[:1].T.copy(), rows.__getitem__)
    assert ok.tolist() == [0.5] and not math.isnan(ok[0])


def test_a_batch_run_in_chunks_of_agents_gives_each_agents_single_run(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import ethobt.engine.batch as batch

    monkeypatch.setattr(batch, "CHUNK_AGENTS", 8)  # 8 agents a chunk: 8 chunks of 64
    monkeypatch.setattr(batch, "CHUNK_ELEMENTS", 1)
    loaded = load_task(Path(__file__).resolve().parent.parent / "tasks" / "pbig_charging.yaml")
    _, results, (seeds, starts, settings) = _single_runs(loaded, AGENTS)
    world = BatchKinematicWorld(loaded.task.primitive_table(), settings.world_params)
    runner = BatchRunner(Interpreter(loaded.task, loaded.path.parent), world, loaded.path.parent)
    assert [repr(r) for r in runner.run(seeds, starts)] == [repr(r) for r in results]


def test_a_chain_of_64_dbms_turns_a_pf_of_minus_zero_into_zero_as_the_reference_loop() -> None:
    from ethobt.engine.batch_values import BatchValues
    from ethobt.engine.motivation import DbmGraph, dbm_values, dbm_values_array

    graph = DbmGraph.from_children([*range(1, 64), None])
    pf = np.full(64, 0.5)
    pf[:3] = -0.0
    releaser = np.ones(64)
    want = dbm_values(graph, pf.tolist(), releaser.tolist())
    array = dbm_values_array(graph, pf, releaser)
    batched = BatchValues(graph)(pf[:, None].copy(), releaser[:, None].copy())
    assert _bits(want[1][:3]) == _bits([0.0, 0.0, 0.0])
    for got in (array, batched):
        assert _bits(np.ravel(got[0]).tolist()) == _bits(want[0])
        assert _bits(np.ravel(got[1]).tolist()) == _bits(want[1])


def test_the_arenas_hypot_and_atan2_give_the_same_bits_on_floats_and_on_arrays() -> None:
    from ethobt.sims.kinematic_math import atan2, hypot

    rng = np.random.default_rng(3)
    x = rng.uniform(-1.0, 1.0, 20_000) * 10.0 ** rng.uniform(-4.0, 1.0, 20_000)
    y = rng.uniform(-1.0, 1.0, 20_000) * 10.0 ** rng.uniform(-4.0, 1.0, 20_000)
    x[:4], y[:4] = [0.0, -0.0, 1.0, -1.0], [0.0, 0.0, -0.0, -0.0]  # the exact special values
    x[4:8], y[4:8] = [np.inf, 1.0, np.nan, 5e-324], [1.0, -np.inf, 1.0, 5e-324]
    pairs = list(zip(x.tolist(), y.tolist(), strict=True))
    lengths = hypot(x, y)
    assert _bits(lengths.tolist()) == _bits([hypot(a, b) for a, b in pairs])
    exact = np.array([math.hypot(a, b) for a, b in pairs])
    assert np.abs(lengths.view(np.int64) - exact.view(np.int64))[8:].max() <= 1  # math.hypot's
    angles = atan2(y, x)
    assert _bits(angles.tolist()) == _bits([atan2(b, a) for a, b in pairs])
    want = np.array([math.atan2(b, a) for a, b in pairs])
    assert _bits(angles[:8].tolist()) == _bits(want[:8].tolist())
    ulps = np.abs(angles.view(np.int64) - want.view(np.int64))
    assert ulps[8:].max() <= 2  # math.atan2 (the C library's) within 2 ulp


def test_the_batched_wrap_is_bitwise_wrap_degrees_at_and_around_every_boundary() -> None:
    from ethobt.dsl.world import wrap_degrees
    from ethobt.engine.batch_expr import wrap_degrees as batched_wrap

    edges = [k * 180.0 + d for k in range(-5, 6) for d in (-1e-13, -0.0, 0.0, 1e-13)]
    rng = np.random.default_rng(5)
    for values in (edges, rng.uniform(-900.0, 900.0, 5000).tolist(), [*edges, 1e300, np.nan]):
        got = batched_wrap(np.array(values))
        assert _bits(got.tolist()) == _bits([wrap_degrees(v) for v in values])


def test_expressions_sharing_subexpressions_on_one_batch_give_each_ones_own_bits() -> None:
    layout = PerceptLayout(["a", "b"])
    values = np.random.default_rng(9).uniform(-400.0, 400.0, (300, 2))
    rows = [PerceptVector(layout, v.tolist()) for v in values]
    sources = ["abs(wrap(a - b)) <= 8 and a > 0", "abs(wrap(a - b)) <= 8", "wrap(a - b) < 0",
               "a + wrap(a - b) > 3", "not (wrap(a - b) < 0)"]  # fmt: skip
    memo: dict[str, np.ndarray] = {}
    for source in sources:
        expr = compile_expression(source)
        got = BatchExpression(expr, layout)(values.T.copy(), rows.__getitem__, memo)
        assert _bits(got.tolist()) == _bits([expr(row) for row in rows]), source
    assert len(memo) > len(sources)  # the shared subtrees were kept, once each


def test_a_long_chain_of_wide_ranging_pfs_gives_each_agent_the_reference_loops_bits() -> None:
    from ethobt.engine.batch_values import BatchValues
    from ethobt.engine.motivation import DbmGraph, dbm_values

    rng = np.random.default_rng(4)
    n = 300
    graph = DbmGraph.from_children([*range(1, n), None])
    pf = rng.uniform(0.0, 1.0, (n, 40)) * 10.0 ** rng.uniform(-9.0, 9.0, (n, 40))
    releaser = np.where(rng.uniform(size=(n, 40)) < 0.9, pf, 0.0)
    value, passed = BatchValues(graph)(pf, releaser)
    for k in range(40):
        want = dbm_values(graph, pf[:, k].tolist(), releaser[:, k].tolist())
        assert _bits(value[:, k].tolist()) == _bits(want[0])
        assert _bits(passed[:, k].tolist()) == _bits(want[1])


def test_a_batch_runs_results_are_made_once_when_read_and_its_arrays_agree_with_them() -> None:
    loaded = load_task(Path(__file__).resolve().parent.parent / "tasks" / "pbig_charging.yaml")
    _, results, (seeds, starts, settings) = _single_runs(loaded, 16)
    world = BatchKinematicWorld(loaded.task.primitive_table(), settings.world_params)
    runner = BatchRunner(Interpreter(loaded.task, loaded.path.parent), world, loaded.path.parent)
    batched = runner.run(seeds, starts)
    short = runner.run(seeds, starts, max_steps=100)  # the world goes on: each kept its ends
    assert batched.steps.tolist() == [r.steps for r in results]
    assert len(batched) == 16 and repr(batched[-1]) == repr(results[-1])
    assert [repr(r) for r in batched[2:5]] == [repr(r) for r in results[2:5]]
    assert [repr(r) for r in batched] == [repr(r) for r in results]
    assert batched[3] is list(batched)[3]  # made once
    assert short.success.tolist() == [r.success for r in short]
    assert short.steps.tolist() == [r.steps for r in short]
    assert {r.reason for r in short} == {"goal", "max_steps"}  # both kinds of ending
