"""The trace format, version 2: header, every value of every tick, the reasons, reading back."""

from __future__ import annotations

import hashlib
import io
import json
import re
from pathlib import Path

import pytest

from ethobt import load_task, run
from ethobt.dsl.world import TABLE2_PRIMITIVES
from ethobt.sims.kinematic import KinematicWorld
from ethobt.sims.scene import describe
from ethobt.traces.query import dbm_rows
from ethobt.traces.reader import TraceFormatError, read_trace
from ethobt.traces.records import (
    DBM_COLUMNS,
    TICK_KEYS,
    TRACE_VERSION,
    DbmColumns,
    ResultLine,
    RunOutcome,
    SbmStructure,
    SbmTerms,
    Selection,
    Switch,
    TickLine,
    TraceHeader,
    WorldRecord,
)
from ethobt.traces.writer import TraceSource, TraceWriter
from tests.conftest import ROOT, TASKS, make_task


def _trace(task_file: Path, tmp_path: Path, **run_args: object) -> Path:
    task = load_task(task_file).task
    world = KinematicWorld()
    out = io.StringIO()
    source = TraceSource(task_file, "kinematic", {}, 0, describe(world))
    run(task, world, observers=[TraceWriter(out, source)], **run_args)  # type: ignore[arg-type]
    path = tmp_path / "t.jsonl"
    path.write_text(out.getvalue(), encoding="utf-8")
    return path


def test_header_names_task_file_hash_world_seed_and_structure(tmp_path: Path) -> None:
    trace = read_trace(_trace(TASKS / "pbig.yaml", tmp_path, max_steps=5, start="right"))
    h = trace.header
    assert h["ethobt_trace"] == TRACE_VERSION == 2
    assert h["task_sha256"] == hashlib.sha256((TASKS / "pbig.yaml").read_bytes()).hexdigest()
    assert h["world"]["backend"] == "kinematic" and h["world"]["seed"] == 0
    assert (h["start"], h["max_steps"]) == ("right", 5)
    assert h["sbms"]["pbig"]["dbms"] == ["search", "move_to_box", "turn", "push"]
    assert h["sbms"]["pbig"]["next"] == ["move_to_box", "turn", "push", None]
    assert h["scene"]["kind"] == "arena" and h["scene"]["zones"][0]["name"] == "goal"
    assert "box_far" in h["signals"]


def test_every_tick_records_values_terms_gates_selection_and_true_state(tmp_path: Path) -> None:
    trace = read_trace(_trace(TASKS / "pbig.yaml", tmp_path, max_steps=5))
    assert [t["tick"] for t in trace.ticks] == list(range(5))
    assert trace.result is not None and trace.result["steps"] == 5
    first = trace.ticks[0]
    rows = dbm_rows(trace.header, first, "pbig")
    assert rows["move_to_box"] == {"V": 1.0, "V_hat": 0.0, "STEP": 1.0, "released": 0.0}
    assert rows["push"]["STEP"] == 0.0
    sbm = first["sbms"]["pbig"]
    assert sbm == pytest.approx({"V": 0.4, "drives": 0.3, "perception": 0.0, "effect": 0.1})
    assert first["selected"] == {
        "sbm": "pbig",
        "sbm_reason": "argmax",
        "dbm": "move_to_box",
        "reason": "argmax",
        "ap": "move_to_box",
        "mode": "exploit",
        "action": first["selected"]["action"],
    }
    assert first["selected"]["action"] in TABLE2_PRIMITIVES
    assert len(first["signals"]) == len(trace.header["signals"])
    assert "box.x" in first["true"] and not any(k.startswith("true.") for k in first["percepts"])


def test_released_gate_follows_the_releasers_downstream(tmp_path: Path) -> None:
    # Sec. 2.3: "not found" and "lined up" active: a, b and c are released by d downstream.
    task = make_task(
        {"s": {"dbms": [{"name": n, "pf": f"p{n}", "ap": "noop"} for n in "abcd"]}},
        {f"p{n}": f"x.{n}" for n in "abcd"},
    )

    class World(KinematicWorld):
        def _percepts(self) -> dict[str, float | bool]:
            return {**super()._percepts(), "x.a": 1.0, "x.b": 0.0, "x.c": 0.0, "x.d": 1.0}

    out = io.StringIO()
    run(task, World(), max_steps=1, observers=[TraceWriter(out)])
    tick = json.loads(out.getvalue().splitlines()[1])
    assert tick["dbms"]["s"]["released"] == [1.0, 1.0, 1.0, 0.0]  # the goal has nothing below
    assert tick["dbms"]["s"]["STEP"] == [1.0, 0.0, 0.0, 1.0]
    assert tick["dbms"]["s"]["V"] == [1.0, 0.0, 0.0, 2.0]


def test_tie_and_explore_reasons_are_recorded() -> None:
    tied = make_task(
        {
            "s": {
                "explore": "noop",
                "dbms": [
                    {"name": "a", "pf": "on", "ap": "noop", "next": None},
                    {"name": "b", "pf": "on", "ap": "noop", "next": None},
                    {"name": "c", "pf": "off", "ap": "noop"},
                ],
            }
        },
        {"on": "1", "off": "0"},
    )
    out = io.StringIO()
    run(tied, KinematicWorld(), max_steps=1, observers=[TraceWriter(out)])
    assert json.loads(out.getvalue().splitlines()[1])["selected"]["reason"] == "tie"
    idle = make_task(
        {"s": {"explore": "noop", "dbms": [{"name": "a", "pf": "off", "ap": "noop"}]}}, {"off": "0"}
    )
    out = io.StringIO()
    run(idle, KinematicWorld(), max_steps=1, observers=[TraceWriter(out)])
    assert json.loads(out.getvalue().splitlines()[1])["selected"]["reason"] == "explore"


def test_switches_list_every_change_of_selection(tmp_path: Path) -> None:
    trace = read_trace(_trace(TASKS / "pbig.yaml", tmp_path, start="right"))
    aps = [s["ap"] for s in trace.switches()]
    assert aps == ["move_to_box", "turn", "push"] and trace.switches()[0]["tick"] == 0
    assert len(trace.path_xy()) == len(trace.ticks)


def test_non_finite_numbers_become_null() -> None:
    from ethobt.traces.writer import dumps

    assert json.loads(dumps({"a": float("inf"), "b": [1.0, float("nan")]})) == {
        "a": None,
        "b": [1.0, None],
    }


#: a valid header of one SBM with one DBM (the reader validates the header before any tick)
HEADER = json.dumps({
    "ethobt_trace": 2, "ethobt_version": "0", "created": "", "task": "t", "task_file": None,
    "task_sha256": None, "world": {"name": "w", "backend": "kinematic", "params": {}, "seed": 0,
    "start": None}, "seed": None, "start": None, "max_steps": 5, "scene": None, "signals": ["s"],
    "sbms": {"a": {"dbms": ["d"], "next": [None], "pf": ["s"], "releaser": ["s"], "ap": ["d"],
                   "drives": [], "perception": [], "effect_gain": 0.0, "goal": None,
                   "terminal": False, "explore": None}},
})  # fmt: skip


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", ":1:1: empty trace"),
        ('{"ethobt_trace": 1}\n', ":1:1: not an ethobt trace of version 2 (version 1)"),
        ("[1]\n", ":1:1: expected a JSON object"),
        (HEADER + '\n{"tick": 0\n', ":2:11: not JSON"),
        (HEADER + '\n{"tick": 3}\n', ":2:1: a tick line without percepts"),
    ],
)
def test_bad_traces_are_one_positioned_error(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.jsonl"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(TraceFormatError) as err:
        read_trace(path)
    assert str(err.value).startswith(f"{path}{message}")


def test_arm_runs_record_joint_targets_and_true_joint_angles() -> None:
    from ethobt import Interpreter
    from ethobt.sims import make_world

    loaded = load_task(TASKS / "arm_reach.yaml")
    world = make_world("arm", primitives=loaded.task.primitive_table(), start="A")
    out = io.StringIO()
    source = TraceSource(scene=describe(world))
    Interpreter(loaded.task, loaded.path.parent).run(
        world, max_steps=3, observers=[TraceWriter(out, source)]
    )
    header, tick, *_ = (json.loads(line) for line in out.getvalue().splitlines())
    assert header["scene"]["kind"] == "arm" and header["scene"]["links"] == [1.0, 0.8]
    action = tick["selected"]["action"]
    assert isinstance(action, list) and len(action) == 2 and all(0 <= a <= 1 for a in action)
    assert set(tick["true"]) == {"q0", "q1"}


def _shape(record: type) -> set[str]:
    return set(record.__annotations__)


def test_every_line_has_exactly_the_keys_its_typed_dict_declares(tmp_path: Path) -> None:
    trace = read_trace(_trace(TASKS / "pbig_charging.yaml", tmp_path, max_steps=3))
    h, tick = trace.header, trace.ticks[0]
    assert set(h) == _shape(TraceHeader) and set(h["world"]) == _shape(WorldRecord)
    assert all(set(s) == _shape(SbmStructure) for s in h["sbms"].values())
    assert set(tick) == _shape(TickLine) == set(TICK_KEYS)
    assert all(set(s) == _shape(SbmTerms) for s in tick["sbms"].values())
    assert all(set(d) == _shape(DbmColumns) == set(DBM_COLUMNS) for d in tick["dbms"].values())
    assert set(tick["selected"]) == _shape(Selection)
    assert trace.result is not None and set(trace.result) == _shape(RunOutcome)
    assert all(set(s) == _shape(Switch) for s in trace.switches())


def _documented_lines() -> list[dict[str, object]]:
    text = (ROOT / "docs" / "trace-format.md").read_text(encoding="utf-8")
    return [json.loads(block) for block in re.findall(r"```json\n(.*?)```", text, re.S)]


def test_the_format_doc_shows_every_key_of_the_header_tick_and_result_lines() -> None:
    header, tick, result = _documented_lines()
    assert set(header) == _shape(TraceHeader)
    assert set(tick) == _shape(TickLine)
    selected = tick["selected"]
    assert isinstance(selected, dict) and set(selected) == _shape(Selection)
    assert set(result) == _shape(ResultLine)
