"""The registry of world backends and action-pattern kinds, and a user's plug-in package."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from ethobt.dsl import registry
from ethobt.dsl.spec import LearningSpec
from ethobt.sims import arena
from ethobt.sims.backends import ARENA_STARTS, KINEMATIC

PLUGIN = Path(__file__).resolve().parent / "plugin"
ROOT = PLUGIN.parent.parent


def test_the_built_in_kinds_are_registered() -> None:
    assert set(registry.worlds()) >= {"kinematic", "bullet", "arm", "arm3"}
    assert set(registry.patterns()) >= {"repeat", "rules", "policy", "rnnpb"}


def test_arena_worlds_declare_every_start_of_the_arena() -> None:
    assert set(ARENA_STARTS) == set(arena.STARTS)
    assert KINEMATIC.default_start == arena.DEFAULT_START


@pytest.mark.parametrize("backend", ["arm", "arm3"])
def test_arm_worlds_report_what_they_declare(backend: str) -> None:
    from ethobt.sims import make_world

    world = make_world(backend, primitives={}, start="A")
    try:
        reported = {k for k in world.reset() if not k.startswith("true.")}
    finally:
        world.close()
    assert reported == registry.world(backend).percept_names()


def test_a_second_kind_of_the_same_name_is_refused() -> None:
    clash = registry.WorldKind("kinematic", "", KINEMATIC.build, ())
    with pytest.raises(registry.RegistryError, match="registered twice"):
        registry.register_world(clash)
    registry.register_world(KINEMATIC)  # the same object again is harmless


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The plug-in package installed with pip into a folder of its own (no venv needed)."""
    target = tmp_path_factory.mktemp("plugin")
    build = tmp_path_factory.mktemp("plugin_src")
    for name in ("pyproject.toml", "ethobt_corridor.py"):
        (build / name).write_text((PLUGIN / name).read_text())
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--target",
            str(target),
            str(build),
        ],
        check=True,
        capture_output=True,
    )
    return target


def _ethobt(plugin: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    # wide enough that --help prints each option's help on one line
    env = {**os.environ, "PYTHONPATH": f"{plugin}{os.pathsep}{ROOT}", "COLUMNS": "200"}
    return subprocess.run(
        [sys.executable, "-c", "from cli import app; app()", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
    )


def test_a_plugin_world_and_pattern_kind_run_from_yaml(plugin_path: Path, tmp_path: Path) -> None:
    task = PLUGIN / "corridor.yaml"
    done = _ethobt(plugin_path, "run", str(task), "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    # from 1 m (start 'middle') to the end of a 1.5 m corridor, 40 mm a step
    assert "success: goal of 'walk' reached after 13 primitives" in done.stdout


def test_a_plugin_observer_kind_runs_with_observe(plugin_path: Path, tmp_path: Path) -> None:
    task = PLUGIN / "corridor.yaml"
    done = _ethobt(
        plugin_path, "run", str(task), "--quiet", "--observe", "ticks=n.txt", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "n.txt").read_text() == "corridor_walk: 13 ticks\n"
    assert "ticks counted: n.txt" in done.stdout
    helped = _ethobt(plugin_path, "run", "--help", cwd=tmp_path)
    listed = " ".join(line.strip("│ ") for line in helped.stdout.splitlines())  # wrapped cells
    assert "ticks | plot | ros2 | trace" in listed


def test_a_plugin_appears_in_world_help_and_in_schema_with_plugins(
    plugin_path: Path, tmp_path: Path
) -> None:
    helped = _ethobt(plugin_path, "run", "--help", cwd=tmp_path)
    assert "corridor" in helped.stdout
    out = tmp_path / "schema.json"
    done = _ethobt(plugin_path, "schema", "--with-plugins", "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    schema = json.loads(out.read_text())
    assert "corridor" in schema["$defs"]["WorldSpec"]["properties"]["backend"]["enum"]
    assert "TowardPattern" in schema["$defs"] and "TowardSpec" in schema["$defs"]


def test_a_plugin_appears_in_the_reference_with_plugins(plugin_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "reference.md"
    done = _ethobt(plugin_path, "reference", "--with-plugins", "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    assert "### `toward`: step towards a target value of a percept (plug-in)" in text
    assert "| `ahead` | name | **required** | primitive while the percept is below" in text
    assert "### `corridor`" in text and "| `corridor.x` | m |" in text
    assert "| `ticks` | - | FILE | count the ticks of a run into a file (plug-in) |" in text


def test_the_committed_schema_and_reference_stay_current_with_a_plugin_installed(
    plugin_path: Path, tmp_path: Path
) -> None:
    for command, out in (
        ("schema", ROOT / "ethobt" / "ethobt.schema.json"),
        ("reference", ROOT / "docs" / "dsl-reference.md"),
    ):
        done = _ethobt(plugin_path, command, "--check", "--out", str(out), cwd=tmp_path)
        assert done.returncode == 0, done.stderr + done.stdout


def test_a_plugin_task_is_validated_against_the_plugin(plugin_path: Path, tmp_path: Path) -> None:
    text = (PLUGIN / "corridor.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("ahead: MOVE_F", "ahead: MOVE_FX"))
    done = _ethobt(plugin_path, "validate", str(bad), cwd=tmp_path)
    assert done.returncode == 2
    assert f"{bad}:8:" in done.stderr and "did you mean 'MOVE_F'" in done.stderr
    bad.write_text(text.replace("length", "lenght"))
    done = _ethobt(plugin_path, "validate", str(bad), cwd=tmp_path)
    assert f"{bad}:3:" in done.stderr and "did you mean 'length'" in done.stderr
    bad.write_text(text.replace("corridor.x, target", "corridor.y, target"))
    done = _ethobt(plugin_path, "validate", str(bad), cwd=tmp_path)
    assert f"{bad}:8:28: " in done.stderr and "did you mean 'corridor.x'" in done.stderr


def test_loading_a_task_loads_only_the_kinds_it_uses(tmp_path: Path) -> None:
    code = (
        "import sys; from ethobt.dsl import registry; from ethobt.dsl.loading import load_task; "
        "load_task('tasks/pbig.yaml'); "
        "print(sorted(registry.PATTERNS.loaded()), sorted(m for m in sys.modules if 'rnnpb' in m))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True
    )
    assert done.stdout.split("] ")[1].strip() == "[]", done.stdout
    assert "'rnnpb'" not in done.stdout.split("] ")[0]


def test_an_unknown_kind_is_named_without_loading_the_others() -> None:
    from ethobt.dsl.spec import Task

    with pytest.raises(ValueError, match="did you mean 'repeat'"):
        Task.model_validate(
            {
                "ethobt": 1,
                "name": "t",
                "action_patterns": {"a": {"repaet": ["MOVE_F"]}},
                "sbms": {"s": {}},
            }
        )
    assert set(registry.pattern_names()) >= {"repeat", "rules", "policy", "rnnpb"}


def test_a_run_loads_each_rnnpb_movement_once(monkeypatch: pytest.MonkeyPatch) -> None:
    from typer.testing import CliRunner

    from cli import app
    from ethobt.rnnpb import pattern

    loads: list[Path] = []
    real = pattern.load_model

    def counted(path: Path) -> Any:
        loads.append(path)
        return real(path)

    monkeypatch.setattr(pattern, "load_model", counted)
    result = CliRunner().invoke(app, ["run", str(ROOT / "tasks" / "arm_reach.yaml"), "--quiet"])
    assert result.exit_code == 0, result.output
    assert len(loads) == 2 and len(set(loads)) == 1  # reach_a and reach_b: one load each


def test_an_unknown_learning_method_is_a_positioned_error_naming_the_methods(
    tmp_path: Path,
) -> None:
    from ethobt.dsl.loading import TaskValidationError, load_task

    path = tmp_path / "task.yaml"
    text = (ROOT / "tasks" / "first_task.yaml").read_text()
    path.write_text(text + "learning: {method: sprll}\n")
    with pytest.raises(TaskValidationError) as caught:
        load_task(path)
    line = len(path.read_text().splitlines())
    assert str(caught.value) == (
        f"{path}:{line}:20: 'method': unknown learning method 'sprll' "
        "(known: dyna, q, sprl; did you mean 'sprl'?)"
    )


def test_learning_methods_are_kinds() -> None:
    from ethobt.learning.tabular import make_learner

    assert list(registry.learner_names(plugins=False)) == ["dyna", "q", "sprl"]
    assert make_learner("q", ["A"], LearningSpec(), 0).method == "q"
    with pytest.raises(ValueError, match="unknown method 'sarsa'"):
        make_learner("sarsa", ["A"], LearningSpec(), 0)


def test_a_kinds_ports_give_its_references_and_expressions() -> None:
    from ethobt.dsl.ports import Reference, expressions, references
    from ethobt.engine.kinds.policy import PolicyPattern
    from ethobt.engine.kinds.rules import RulesPattern

    rules = RulesPattern.model_validate(
        {"rules": [{"if": "box.dist < 0.3", "do": "STAY"}, {"do": "MOVE_F"}]}
    )
    assert list(references(rules)) == [
        Reference(("rules", 0, "do"), "STAY", "primitive"),
        Reference(("rules", 1, "do"), "MOVE_F", "primitive"),
    ]
    assert list(expressions(rules)) == [(("rules", 0, "if"), "box.dist < 0.3")]
    policy = PolicyPattern.model_validate(
        {"policy": {"state": "fig11", "table": {"0,1": "TURN_L"}, "default": "MOVE_F"}}
    )
    assert [(r.loc, r.what) for r in references(policy)] == [
        (("policy", "state"), "state encoder"),
        (("policy", "table", "0,1"), "primitive"),
        (("policy", "default"), "primitive"),
    ]
    assert list(expressions(policy)) == []


def test_every_reference_port_names_its_table_of_the_task() -> None:
    from ethobt.dsl import spec
    from ethobt.dsl.ports import TABLES, references

    class Everything(spec.Strict):
        p: spec.PrimitiveName
        f: spec.FilterName
        e: spec.EncoderName
        d: list[spec.DriveName]
        a: dict[str, spec.PatternName | None]

    model = Everything(p="P", f="F", e="E", d=["D"], a={"x": "A", "y": None})
    found = [(r.loc, r.name, r.what) for r in references(model)]
    assert found == [
        (("p",), "P", "primitive"),
        (("f",), "F", "perception filter"),
        (("e",), "E", "state encoder"),
        (("d", 0), "D", "internal state"),
        (("a", "x"), "A", "action pattern"),
    ]
    assert {what for _, _, what in found} == set(TABLES)


def test_a_port_names_a_table_of_the_task() -> None:
    from ethobt.dsl.ports import Port

    with pytest.raises(ValueError, match="unknown port 'primitve'"):
        Port("primitve")


def test_an_entry_point_must_name_its_kind_by_its_own_name(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from importlib import metadata

    from ethobt.engine.kinds.repeat import REPEAT

    kinds = registry.Kinds(registry.PATTERN_GROUP, "action-pattern kind", registry.PATTERNS._check)
    entry = metadata.EntryPoint("again", "ethobt.engine.kinds.repeat:REPEAT", kinds.group)
    monkeypatch.setattr(kinds, "_entries", {"again": entry})
    with pytest.raises(registry.RegistryError, match="declares 'repeat'"):
        kinds["again"]
    assert "repeat" not in kinds.loaded() and REPEAT.name == "repeat"


def test_the_schema_and_reference_do_not_depend_on_the_order_of_the_installed_entry_points(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from importlib import metadata

    from ethobt.dsl import docgen, kind_table
    from ethobt.dsl.schema import json_schema

    listed = metadata.entry_points

    def reversed_entry_points(**select: str) -> list[metadata.EntryPoint]:
        return list(reversed(list(listed(**select))))  # as another build tool may list them

    monkeypatch.setattr(kind_table.metadata, "entry_points", reversed_entry_points)
    for table in (registry.WORLDS, registry.PATTERNS, registry.LEARNERS, registry.OBSERVERS):
        monkeypatch.setattr(table, "_entries", None)
    assert list(registry.worlds(plugins=False)) == ["arm", "arm3", "bullet", "kinematic", "ros2"]
    committed = (ROOT / "schemas" / "ethobt.schema.json").read_text(encoding="utf-8")
    assert json.dumps(json_schema(), indent=2) + "\n" == committed
    reference = (ROOT / "docs" / "dsl-reference.md").read_text(encoding="utf-8")
    assert docgen.reference() == reference
