"""Eqs. (1)-(5) of the ASM paper, pinned on the worked example of Sec. 2.3 (docs/dsl.md)."""

from __future__ import annotations

import pytest

from ethobt import evaluate
from ethobt.dsl.spec import Task
from ethobt.engine.motivation import DbmGraph, dbm_values, sbm_value, select_dbm, select_sbm, step
from tests.conftest import make_task

CHAIN = ["search", "move_to_box", "turn", "push"]


def percepts(*active: str) -> dict[str, float]:
    return {f"p.{n}": 1.0 if n in active else 0.0 for n in CHAIN}


def values_by_name(task: Task, p: dict[str, float]) -> tuple[dict[str, float], dict[str, float]]:
    ev = evaluate(task, p)
    names = [d.name for d in task.sbms["pbig"].dbms]
    return dict(zip(names, ev.dbm_values[0], strict=True)), dict(
        zip(names, ev.dbm_passed[0], strict=True)
    )


def test_step_is_one_only_for_positive_input() -> None:
    assert (step(0.0), step(1e-9), step(-1.0), step(3.0)) == (0.0, 1.0, 0.0, 1.0)


def test_only_not_found_active_selects_search(chain_task: Task) -> None:
    v, passed = values_by_name(chain_task, percepts("search"))
    assert v == {"search": 1.0, "move_to_box": 0.0, "turn": 0.0, "push": 0.0}
    # No releaser is active downstream of search, so nothing flows on.
    assert passed == {"search": 0.0, "move_to_box": 0.0, "turn": 0.0, "push": 0.0}
    ev = evaluate(chain_task, percepts("search"))
    assert ev.dbm == CHAIN.index("search")


def test_push_situation_releases_values_through_the_chain(chain_task: Task) -> None:
    v, passed = values_by_name(chain_task, percepts("search", "push"))
    assert passed["search"] == passed["move_to_box"] == passed["turn"] == 1.0
    assert v["move_to_box"] == v["turn"] == 0.0
    assert v["push"] == 2.0
    assert evaluate(chain_task, percepts("search", "push")).dbm == CHAIN.index("push")


def test_every_pf_active_orders_values_towards_the_goal(chain_task: Task) -> None:
    v, _ = values_by_name(chain_task, percepts(*CHAIN))
    assert [v[n] for n in CHAIN] == [1.0, 2.0, 3.0, 4.0]
    assert v["push"] > v["turn"] > v["move_to_box"] > v["search"]


def test_accidental_state_change_jumps_straight_to_push(chain_task: Task) -> None:
    """A fully connected FSM: from the search situation straight to the push situation."""
    assert evaluate(chain_task, percepts("search")).dbm == 0
    assert evaluate(chain_task, percepts("push")).dbm == 3


def test_a_node_without_active_releaser_downstream_passes_nothing() -> None:
    graph = DbmGraph.from_children([1, 2, None])
    v, passed = dbm_values(graph, pf=[1.0, 1.0, 1.0], releaser=[1.0, 0.0, 0.0])
    assert passed == [0.0, 0.0, 0.0]  # neither child's releaser is active
    assert v == [1.0, 1.0, 1.0]  # so every node only has its own PF
    v, passed = dbm_values(graph, pf=[1.0, 1.0, 1.0], releaser=[0.0, 0.0, 0.5])
    assert passed == [1.0, 2.0, 0.0]
    assert v == [1.0, 2.0, 3.0]


def test_explicit_releaser_differs_from_the_pf() -> None:
    task = make_task(
        {
            "s": {
                "dbms": [
                    {"name": "a", "pf": "pa", "ap": "noop"},
                    {"name": "b", "pf": "pb", "ap": "noop", "releaser": "rb"},
                ]
            }
        },
        {"pa": "x.a", "pb": "x.b"},
        releasers={"rb": "x.r"},
    )
    ev = evaluate(task, {"x.a": 1.0, "x.b": 1.0, "x.r": 0.0})
    assert ev.dbm_values[0] == [1.0, 1.0]
    ev = evaluate(task, {"x.a": 1.0, "x.b": 1.0, "x.r": 1.0})
    assert ev.dbm_values[0] == [1.0, 2.0]


def test_in_tree_branches_merge_at_the_goal_leaf() -> None:
    """Two branches a1 -> a2 -> g and b1 -> g; g takes the larger V̂ of its parents."""
    task = make_task(
        {
            "s": {
                "dbms": [
                    {"name": "a1", "pf": "pa1", "ap": "noop"},
                    {"name": "a2", "pf": "pa2", "ap": "noop", "next": "g"},
                    {"name": "b1", "pf": "pb1", "ap": "noop", "next": "g"},
                    {"name": "g", "pf": "pg", "ap": "noop"},
                ]
            }
        },
        {n: f"x.{n}" for n in ("pa1", "pa2", "pb1", "pg")},
    )
    p = {"x.pa1": 1.0, "x.pa2": 0.5, "x.pb1": 2.0, "x.pg": 0.25}
    ev = evaluate(task, p)
    v, passed = ev.dbm_values[0], ev.dbm_passed[0]
    assert passed[:3] == [1.0, 1.5, 2.0]  # a1 -> a2 accumulates; b1 alone
    assert v[3] == pytest.approx(2.0 + 0.25)  # max(1.5, 2.0) + PF_g
    assert ev.dbm == 3
    # With g's releaser off, only a1 still passes its value on (a2's releaser is active).
    ev = evaluate(task, {**p, "x.pg": 0.0})
    assert ev.dbm_passed[0] == [1.0, 0.0, 0.0, 0.0]
    assert ev.dbm_values[0] == [1.0, 1.5, 2.0, 0.0]
    assert ev.dbm == 2  # b1 (2.0) beats a2 (1.5)


def test_ties_go_nearer_the_goal_then_declaration_order() -> None:
    graph = DbmGraph.from_children([2, 2, None])  # two parents of one leaf
    assert graph.depth == (1, 1, 0)
    assert select_dbm(graph, [1.0, 1.0, 1.0]) == 2
    assert select_dbm(graph, [1.0, 1.0, 0.0]) == 0
    assert select_dbm(graph, [0.0, 0.0, 0.0]) is None


def test_sbm_value_is_eq5_and_ties_go_to_declaration_order() -> None:
    assert sbm_value([0.3, 0.2], [1.0], 0.1, [1.0, 4.0, 2.0]) == pytest.approx(0.3 + 0.2 + 1 + 0.4)
    assert sbm_value([], [], 0.5, []) == 0.0
    assert select_sbm([0.4, 0.7, 0.7]) == 1


def test_cycle_in_children_is_rejected() -> None:
    with pytest.raises(ValueError, match="cycle"):
        DbmGraph.from_children([1, 0])
