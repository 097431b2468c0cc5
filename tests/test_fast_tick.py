"""The fast paths of a tick: percept vectors, the unrolled small task, the preorder pass.

Each must give exactly what the general path gives (tests/test_reference_semantics.py
checks the values against the definitions for dicts and vectors alike); these tests pin
the parts around it: the mapping a vector also is, binding and its errors, what the
generated code may contain, and the built-in worlds on the fast path.
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import pytest

from ethobt import Interpreter
from ethobt.dsl.expr.compiler import ExpressionRuntimeError, MissingPerceptError, compile_expression
from ethobt.dsl.spec import Task
from ethobt.dsl.world import PerceptLayout, PerceptVector
from ethobt.engine.motivation import (
    DbmGraph,
    _forest_values,
    _sums_exact,
    dbm_values,
    dbm_values_array,
)


def _task(filters: dict[str, str], dbms: int, **sbm: Any) -> Task:
    """One SBM of ``dbms`` DBMs in a chain, cycling through the perception filters."""
    pfs = list(filters)
    return Task.model_validate({
        "ethobt": 1,
        "name": "t",
        "world": {"name": "w", "backend": "kinematic", "seed": 0},
        "perception": filters,
        "action_patterns": {"apq": {"repeat": ["TURN_L"]}},
        "sbms": {"sq": {"dbms": [{"name": f"dbmq{i}", "pf": pfs[i % len(pfs)], "ap": "apq"}
                                 for i in range(dbms)], **sbm}},
    })  # fmt: skip


def test_a_percept_vector_reads_as_the_mapping_of_its_layout() -> None:
    layout = PerceptLayout(["box.seen", "box.dist"])
    vector = PerceptVector(layout, [True, 0.25])
    assert dict(vector) == {"box.seen": True, "box.dist": 0.25}
    assert vector["box.seen"] is True and vector.get("x", 3.0) == 3.0 and "box.dist" in vector
    assert list(vector.values()) == [True, 0.25] and len(vector) == 2
    arrayed = PerceptVector(layout, np.array([1.0, 0.5]))
    assert arrayed["box.dist"] == 0.5 and type(arrayed["box.dist"]) is float
    assert arrayed.as_array() is arrayed.as_array()  # made once


def test_a_layout_or_vector_that_does_not_fit_is_refused() -> None:
    with pytest.raises(ValueError, match="once"):
        PerceptLayout(["a", "a"])
    with pytest.raises(ValueError, match="1 percept values for a layout of 2"):
        PerceptVector(PerceptLayout(["a", "b"]), [1.0])
    with pytest.raises(KeyError):
        PerceptVector(PerceptLayout(["a"]), [1.0])["b"]


@pytest.mark.parametrize("dbms", [4, 40, 400])
def test_vector_and_dict_give_the_same_evaluation(dbms: int) -> None:
    perception = {
        "near": "x.dist <= 0.3",
        "both": "x.seen and y > 0.5",
        "graded": "clip(1 - x.dist, 0, 1)",
        "bare": "y",
    }
    interp = Interpreter(_task(perception, dbms, drives=[], perception=["near"]))
    rng = random.Random(dbms)
    layout = PerceptLayout(["y", "unused", "x.seen", "x.dist"])
    for _ in range(30):
        p = {"x.dist": rng.random(), "x.seen": rng.random() < 0.5, "y": rng.random(), "unused": 1.0}
        vector = PerceptVector(layout, [p[n] for n in layout.names])
        assert interp.evaluate(vector) == interp.evaluate(p)


@pytest.mark.parametrize("dbms", [4, 400])
def test_a_percept_the_layout_lacks_names_the_expression_that_reads_it(dbms: int) -> None:
    interp = Interpreter(_task({"far": "x.dist > 0.3 and z > 1"}, dbms))
    vector = PerceptVector(PerceptLayout(["x.dist"]), [0.5])
    with pytest.raises(MissingPerceptError, match="'x.dist > 0.3 and z > 1' needs percept 'z'"):
        interp.evaluate(vector)


@pytest.mark.parametrize("as_vector", [False, True])
def test_an_unrolled_tick_that_fails_raises_the_expressions_own_error(as_vector: bool) -> None:
    interp = Interpreter(_task({"ratio": "1 / x", "x_on": "x > 0"}, 4))
    assert interp.evaluator._unrolled is not None
    p: Any = {"x": 0.0}
    if as_vector:
        p = PerceptVector(PerceptLayout(["x"]), [0.0])
    with pytest.raises(ExpressionRuntimeError, match="'1 / x' failed"):
        interp.evaluate(p)
    with pytest.raises(MissingPerceptError, match="needs percept 'x'"):
        interp.evaluate({"y": 1.0})


def test_the_generated_code_holds_no_user_text() -> None:
    filters = {"pfq_import": "osq.systemq > 1e-3", "pfq_evil": "abs(execq.x - 2) > -1"}
    interp = Interpreter(_task(filters, 6))
    fn = interp.evaluator._unrolled
    assert fn is not None
    source = fn.source  # type: ignore[attr-defined]
    for text in ("q", "abs", "import", "exec"):  # every name in this task has a q
        assert text not in source
    assert "0.001" in source  # numbers are written by repr of the float


def test_expression_bind_reads_slots_as_the_named_closure_reads_names() -> None:
    e = compile_expression("box.dist <= 0.3 and abs(wrap(box.bearing - goal.bearing)) > 10")
    slots = {"goal.bearing": 0, "box.dist": 1, "box.bearing": 2}
    for values in ([5.0, 0.2, 30.0], [5.0, 0.4, 30.0], [5.0, 0.2, 9.0]):
        named = {name: values[i] for name, i in slots.items()}
        assert e.bind(slots)(values) == e._fn(named)


def _random_children(rng: random.Random, n: int) -> list[int | None]:
    return [None if i == n - 1 or rng.random() < 0.05 else rng.randint(i + 1, n - 1)
            for i in range(n)]  # fmt: skip


def test_the_preorder_pass_equals_the_loop_on_whole_number_pfs() -> None:
    rng = random.Random(3)
    for _ in range(300):
        n = rng.randint(1, 120)
        graph = DbmGraph.from_children(_random_children(rng, n))
        pf = [float(rng.choice([0, 0, 1, 2, 7])) for _ in range(n)]
        releaser = [rng.choice([0.0, 0.5, 1.0, 0.0]) for _ in range(n)]
        v, vh = dbm_values(graph, pf, releaser)
        va, vha = _forest_values(graph.preorder, np.array(pf), np.array(releaser))
        assert (va.tolist(), vha.tolist()) == (v, vh)
        crisp = np.array([float(x > 0) for x in pf])
        va, vha = _forest_values(graph.preorder, crisp, crisp, crisp=True)
        assert (va.tolist(), vha.tolist()) == dbm_values(graph, crisp.tolist(), crisp.tolist())


def test_graded_pfs_leave_the_preorder_pass_for_the_exact_loops() -> None:
    assert not _sums_exact(np.array([0.5, 1.0]), np.array([1.0, 1.0]))
    assert not _sums_exact(np.array([1.0, 1.0]), np.array([-1.0, 1.0]))
    assert not _sums_exact(np.array([2.0**52, 1.0]), np.array([1.0, 1.0]))  # sums would round
    assert not _sums_exact(np.array([np.nan, 1.0]), np.array([1.0, 1.0]))
    rng = random.Random(4)
    graph = DbmGraph.from_children(_random_children(rng, 200))
    pf = [rng.random() for _ in range(200)]
    va, vha = dbm_values_array(graph, np.array(pf), np.array(pf))
    assert (va.tolist(), vha.tolist()) == dbm_values(graph, pf, pf)


def test_the_kinematic_world_hands_over_a_vector_with_every_common_percept() -> None:
    from ethobt.sims.arena import ARENA_PERCEPTS
    from ethobt.sims.kinematic import LAYOUT, KinematicWorld

    percepts = KinematicWorld().reset(start="right")
    assert isinstance(percepts, PerceptVector) and percepts.layout is LAYOUT
    assert {p.name for p in ARENA_PERCEPTS} <= set(percepts)
    assert isinstance(percepts["box.seen"], bool) and isinstance(percepts["robot.x"], float)
