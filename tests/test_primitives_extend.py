"""A task's ``primitives:`` adds to (or overrides) the ten of Table 2; replacing them all takes
``primitives_replace_defaults: true``; the shipped tasks keep their primitives exactly."""

from __future__ import annotations

from pathlib import Path

import yaml

import ethobt
from ethobt.dsl.world import TABLE2_PRIMITIVES, Primitive
from tests.conftest import ROOT, TASKS
from tests.test_doc_drift import BLOCKS

TASK = """\
ethobt: 1
name: t
world: {{backend: kinematic, start: left, max_steps: 50}}
{flag}primitives:
  STAY: {{forward: 0, turn: 0}}
  MOVE_F: {{forward: 30, turn: 0}}
perception:
  always: "1"
action_patterns:
  wander: {{repeat: [TURN_L, STAY, MOVE_F]}}
sbms:
  s:
    drives: [urge]
    dbms: [{{name: d, pf: always, ap: wander}}]
internal_states:
  urge: {{value: 1}}
"""


def write(tmp_path: Path, flag: str = "") -> Path:
    path = tmp_path / "t.yaml"
    path.write_text(TASK.format(flag=flag))
    return path


def test_a_task_primitive_adds_to_the_ten_and_a_known_name_overrides_one(tmp_path: Path) -> None:
    table = ethobt.load_task(write(tmp_path)).task.primitive_table()
    assert list(table) == [*TABLE2_PRIMITIVES, "STAY"]
    assert table["STAY"] == Primitive(0, 0) and table["MOVE_F"] == Primitive(30, 0)
    assert table["TURN_L"] == TABLE2_PRIMITIVES["TURN_L"]


def test_replacing_the_ten_takes_the_explicit_flag(tmp_path: Path) -> None:
    path = write(tmp_path, "primitives_replace_defaults: true\n")
    (error,) = ethobt.validate(path)
    assert "unknown primitive 'TURN_L'" in error.message and "known: MOVE_F, STAY" in error.message
    assert (error.line, error.col) == (11, 21)  # the TURN_L of wander


def test_a_task_without_primitives_has_exactly_the_ten() -> None:
    loaded = ethobt.load_task(TASKS / "first_task.yaml")
    assert loaded.task.primitive_table() == TABLE2_PRIMITIVES
    assert "primitives" not in loaded.task.model_fields_set


def test_the_shipped_tasks_keep_their_primitives_exactly() -> None:
    ten = list(TABLE2_PRIMITIVES)
    expected = {
        "pbig.yaml": ten,
        "pbig_learn.yaml": ten,
        "pbig_charging.yaml": [*ten, "STAY"],
        "pbig_charging_learn.yaml": [*ten, "STAY"],
        "pbig_ros2.yaml": ten,
        "pbig_charging_ros2.yaml": [*ten, "STAY"],
        "first_task.yaml": ten,
        "charging.yaml": ["TURN_L", "TURN_R", "MOVE_FFL", "MOVE_F", "MOVE_FFR", "STAY"],
        "arm_reach.yaml": ["HOLD"],
        "arm3_reach.yaml": ["HOLD"],
    }
    got = {p.name: list(ethobt.load_task(p).task.primitives) for p in sorted(TASKS.glob("*.yaml"))}
    assert got == expected


def test_the_reference_lists_the_ten_defaults_with_their_values() -> None:
    reference = (ROOT / "docs" / "dsl-reference.md").read_text()
    for name, p in TABLE2_PRIMITIVES.items():
        assert f"| `{name}` | {p.forward:g} | {p.turn:g} |" in reference


def _named_primitives(pattern: object) -> list[str]:
    """The primitives a ``repeat`` or ``rules`` pattern of a snippet names."""
    if not isinstance(pattern, dict):
        return []
    rules = pattern.get("rules") or []
    return [*pattern.get("repeat", []), *(r["do"] for r in rules if isinstance(r, dict))]


def test_every_primitive_a_docs_snippet_names_is_a_default_or_declared_beside_it() -> None:
    """A fragment validates key by key, so ``charge: {repeat: [STAY]}`` would pass without a
    ``STAY``: this reads the names against the ten and the snippet's own ``primitives``."""
    missing = []
    for where, _, key, text in BLOCKS:
        data = yaml.safe_load(text)
        if not isinstance(data, dict):
            continue
        patterns = data if key == "action_patterns" else data.get("action_patterns") or {}
        own = set(data.get("primitives") or {}) if key is None else set()
        known = own if data.get("primitives_replace_defaults") else {*TABLE2_PRIMITIVES, *own}
        for name, pattern in patterns.items():
            unknown = [p for p in _named_primitives(pattern) if p not in known]
            missing += [f"{where}: {name}: {p}" for p in unknown]
    assert missing == []
