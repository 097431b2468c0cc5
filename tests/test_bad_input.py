"""Malformed task files: one positioned line FILE:LINE:COL: message and exit status 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli import app

GOOD = """\
ethobt: 1
name: tiny
perception:
  near: box.dist < 0.3
  far: box.dist >= 0.3
action_patterns:
  go: {repeat: [MOVE_F]}
  steer:
    rules:
      - {if: "box.bearing > 5", do: MOVE_FFL}
      - {do: MOVE_F}
sbms:
  pbig:
    goal: near
    dbms:
      - {name: approach, pf: far, ap: steer}
      - {name: arrive, pf: near, ap: go}
"""

# (name, replace this, with this, expected line, expected column, message fragment)
CASES = [
    ("syntax", "  go: {repeat: [MOVE_F]}", "  go: {repeat: [MOVE_F}", 7, 23, "expected"),
    ("unknown top key", "name: tiny", "name: tiny\ncolour: red", 3, 1, "unknown key 'colour'"),
    ("unknown dbm key", "ap: go}", "ap: go, speed: 3}", 17, 42, "unknown key 'speed'"),
    ("wrong type", "ethobt: 1", "ethobt: one", 1, 9, "unsupported DSL version 'one'"),
    ("bad version", "ethobt: 1", "ethobt: 2", 1, 9, "reads version 1"),
    ("missing name", "name: tiny\n", "", 1, 1, "missing required key 'name'"),
    ("dangling ap", "ap: steer}", "ap: stear}", 16, 39, "unknown action pattern 'stear'"),
    ("dangling pf", "pf: far,", "pf: faraway,", 16, 30, "unknown perception filter 'faraway'"),
    ("dangling primitive", "do: MOVE_FFL", "do: MOVE_FFX", 10, 37, "unknown primitive 'MOVE_FFX'"),
    ("dangling goal", "goal: near", "goal: nearby", 14, 11, "unknown perception filter 'nearby'"),
    ("dangling next", "ap: steer}", "ap: steer, next: nowhere}", 16, 52, "unknown DBM 'nowhere'"),
    (
        "next cycle",
        "ap: go}",
        "ap: go, next: approach}",
        17,
        48,
        "cycle",
    ),
    ("duplicate dbm", "name: arrive", "name: approach", 17, 16, "used twice"),
    ("unsafe import", "box.dist < 0.3", "__import__('os')", 4, 9, "not allowed"),
    ("unsafe attribute call", "box.dist >= 0.3", "box.dist.real()", 5, 8, "not allowed"),
    ("expression syntax", "box.dist < 0.3", "box.dist <", 4, 9, "syntax"),
    ("unsafe in rule", '"box.bearing > 5"', '"open(1) > 5"', 10, 14, "'open' is not allowed"),
    (
        "object tag",
        "name: tiny",
        "name: !!python/object/apply:os.system ['true']",
        2,
        7,
        "tag",
    ),
    ("custom tag", "  far: box.dist >= 0.3", "  far: !pf box.dist >= 0.3", 5, 8, "tag"),
    (
        "duplicate key",
        "  far: box.dist >= 0.3",
        "  far: box.dist >= 0.3\n  far: 1",
        6,
        3,
        "duplicate",
    ),
    ("pattern kind", "  go: {repeat: [MOVE_F]}", "  go: {loop: [MOVE_F]}", 7, 7, "kind 'loop'"),
    (
        "two kinds",
        "  go: {repeat: [MOVE_F]}",
        "  go: {repeat: [MOVE_F], rules: []}",
        7,
        7,
        "exactly one",
    ),
    (
        "negative gain",
        "    goal: near",
        "    goal: near\n    effect_gain: -1",
        15,
        18,
        "greater than",
    ),
    ("empty repeat", "repeat: [MOVE_F]", "repeat: []", 7, 16, "at least 1"),
    # what validate knows of the world before a run (ethobt/dsl/checks.py)
    ("unknown percept", "box.dist < 0.3", "box.visible < 0.3", 4, 9, "percept 'box.visible'"),
    ("percept near match", "box.dist < 0.3", "box.dst < 0.3", 4, 9, "did you mean 'box.dist'"),
    ("percept in rule", '"box.bearing > 5"', '"box.angle > 5"', 10, 14, "percept 'box.angle'"),
    ("pf reads a pf", "far: box.dist >= 0.3", "far: not near", 5, 12, "is a perception filter"),
    ("dunder percept", "box.dist >= 0.3", "robot.__class__.__bases__", 5, 8, "not a percept"),
    ("ground truth", "box.dist >= 0.3", "true.box.x > 0", 5, 8, "percept 'true.box.x'"),
    ("unknown function", "box.dist < 0.3", "sqr(box.dist) < 0.3", 4, 9, "'sqr' is not allowed"),
    (
        "unknown backend",
        "name: tiny",
        "name: tiny\nworld: {backend: kinematik}",
        3,
        18,
        "mean 'kinematic'",
    ),
    ("unknown start", "name: tiny", "name: tiny\nworld: {start: middle}", 3, 16, "start 'middle'"),
    (
        "unknown param",
        "name: tiny",
        "name: tiny\nworld: {params: {motion_nosie: 1}}",
        3,
        32,
        "mean 'motion_noise'",
    ),
    (
        "param type",
        "name: tiny",
        "name: tiny\nworld: {params: {sensor_noise: loud}}",
        3,
        32,
        "'sensor_noise'",
    ),
    (
        "param range",
        "name: tiny",
        "name: tiny\nworld: {params: {half_fov: -1}}",
        3,
        28,
        "'half_fov'",
    ),
    (
        "missing model",
        "{repeat: [MOVE_F]}",
        "{rnnpb: {model: no.npz, pb: [0.5, 0.5]}}",
        7,
        15,
        "no.npz",
    ),
    # how to fix it
    (
        "kind near match",
        "  go: {repeat: [MOVE_F]}",
        "  go: {repeats: [MOVE_F]}",
        7,
        7,
        "mean 'repeat'",
    ),
    ("key near match", "    goal: near", "    gaol: near", 14, 5, "did you mean 'goal'"),
    ("allowed keys", "ap: go}", "ap: go, speed: 3}", 17, 42, "(allowed: ap, learned, name, next"),
    (
        "field in type error",
        "    goal: near",
        "    goal: near\n    effect_gain: fast",
        15,
        18,
        "'effect_gain': ",
    ),
    ("indentation", "    goal: near", "    goal: near\n     terminal: true", 15, 14, "indentation"),
    ("tab indentation", "  pbig:", "\tpbig:", 13, 1, "not tabs"),
    ("max_steps type", "name: tiny", "name: tiny\nworld: {max_steps: many}", 3, 20, "'max_steps'"),
]


def _check(tmp_path: Path, text: str, line: int, col: int, fragment: str) -> None:
    path = tmp_path / "task.yaml"
    path.write_text(text)
    for args in (["validate", str(path)], ["run", str(path), "--quiet"]):
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 2, (args, result.output)
        assert "Traceback" not in result.output
        first = result.stderr.strip().splitlines()[0]
        assert first.startswith(f"{path}:{line}:{col}: "), first
        assert fragment in first, first


def test_the_good_file_is_ok(tmp_path: Path) -> None:
    path = tmp_path / "task.yaml"
    path.write_text(GOOD)
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 0 and "ok" in result.output


@pytest.mark.parametrize(
    ("name", "old", "new", "line", "col", "fragment"), CASES, ids=[c[0] for c in CASES]
)
def test_malformed_task_gives_a_positioned_error(
    tmp_path: Path, name: str, old: str, new: str, line: int, col: int, fragment: str
) -> None:
    assert old in GOOD, name
    _check(tmp_path, GOOD.replace(old, new, 1), line, col, fragment)


def test_alias_bomb_is_refused(tmp_path: Path) -> None:
    levels = ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 10):
        refs = ", ".join([f"*a{i - 1}"] * 9)
        levels.append(f"a{i}: &a{i} [{refs}]")
    text = GOOD.replace("name: tiny", "name: tiny\ndescription:\n  " + "\n  ".join(levels))
    path = tmp_path / "task.yaml"
    path.write_text(text)
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 2
    assert f"{path}:" in result.stderr and "alias" in result.stderr


def test_oversized_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "task.yaml"
    path.write_text(GOOD + "#" * 1_100_000 + "\n")
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 2
    assert result.stderr.startswith(f"{path}:1:1: ") and "limit" in result.stderr


def test_missing_file_is_refused(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["run", str(tmp_path / "nope.yaml")])
    assert result.exit_code == 2 and "not found" in result.stderr


def test_missing_percept_at_run_time_names_expression_and_percept(tmp_path: Path) -> None:
    path = tmp_path / "task.yaml"
    path.write_text(GOOD.replace("box.dist < 0.3", "lidar.range < 0.3"))
    result = CliRunner().invoke(app, ["run", str(path)])
    assert result.exit_code == 2
    assert "lidar.range" in result.stderr and "Traceback" not in result.output
