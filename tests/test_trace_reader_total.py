"""Every trace reader is total: a header or line of the wrong shape is one positioned line, exit 2,
in ``replay``, ``replay --check`` and ``plot`` (the cases of issue 24), never a traceback."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli import app
from ethobt.traces.reader import read_trace
from ethobt.traces.records import TraceFormatError
from tests.conftest import TASKS

Lines = list[dict[str, object]]
COMMANDS = {
    "replay": ["replay", "--no-serve"],
    "replay --check": ["replay", "--check"],
    "plot": ["plot", "--out", "{tmp}/plots"],
}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Lines:
    """The lines of a short pbig run's trace."""
    trace = tmp_path_factory.mktemp("recorded") / "t.jsonl"
    args = ["run", str(TASKS / "pbig.yaml"), "--max-steps", "6", "--trace", str(trace), "--quiet"]
    assert CliRunner().invoke(app, args).exit_code in (0, 1)
    return [json.loads(line) for line in trace.read_text().splitlines()]


def _header(change: Callable[[dict[str, object]], None]) -> Callable[[Lines], None]:
    return lambda lines: change(lines[0])


def _tick(change: Callable[[dict[str, object]], None]) -> Callable[[Lines], None]:
    return lambda lines: change(lines[1])


def _sbm(lines: Lines) -> dict[str, object]:
    sbms = lines[0]["sbms"]
    assert isinstance(sbms, dict)
    return sbms["pbig"]  # type: ignore[no-any-return]


def _set_next(value: list[object]) -> Callable[[Lines], None]:
    return lambda lines: _sbm(lines).__setitem__("next", value)


#: (what is wrong, the change, the line and field the error names)
CASES: list[tuple[str, Callable[[Lines], None], str]] = [
    ("header without sbms", _header(lambda h: h.pop("sbms")), ":1:1: header: sbms: Field required"),
    ("header without world", _header(lambda h: h.pop("world")), ":1:1: header: world: Field"),
    ("header without task_sha256", _header(lambda h: h.pop("task_sha256")),
     ":1:1: header: task_sha256: Field required"),
    ("sbms a list", _header(lambda h: h.__setitem__("sbms", [1, 2])), ":1:1: header: sbms: "),
    ("next unknown", _set_next(["move_to_box", "nowhere", "push", None]),
     ":1:1: header: sbms.pbig: next[1]: 'nowhere' is not a DBM"),
    ("next cyclic", _set_next(["move_to_box", "turn", "search", None]),
     ":1:1: header: sbms.pbig: next[0]: the path from 'search' is a cycle"),
    ("selected not an object", _tick(lambda t: t.__setitem__("selected", "push")),
     ":2:1: tick line: selected: "),
    ("true a number", _tick(lambda t: t.__setitem__("true", 3)), ":2:1: tick line: true: "),
    ("scene a string", _header(lambda h: h.__setitem__("scene", "arena")), ":1:1: header: scene"),
    ("result a string", lambda lines: lines[-1].__setitem__("result", "goal"),
     "1: result line: result: "),
    ("percepts a list", _tick(lambda t: t.__setitem__("percepts", [])),
     ":2:1: tick line: percepts"),
    ("DBM arrays short", _tick(lambda t: t["dbms"]["pbig"]["V"].pop()),  # type: ignore[index]
     ":2:1: tick line: dbms.pbig.V: 3 values for 4 DBMs"),
    ("selected SBM unknown", _tick(lambda t: t["selected"].__setitem__("sbm", "x")),  # type: ignore[attr-defined]
     ":2:1: tick line: selected.sbm: 'x' is not an SBM"),
    ("a tick a string", _tick(lambda t: t.__setitem__("tick", "0")), ":2:1: tick line: tick: "),
    ("max_steps 1e9", _header(lambda h: h.__setitem__("max_steps", 1_000_000_000)),
     ":1:1: header: max_steps: Input should be less than or equal to 1000000"),
    ("scene joints 1e9",
     _header(lambda h: h.__setitem__("scene", {"kind": "arm", "joints": 10**9})),
     ":1:1: header: scene.joints: "),
    ("a zone without a radius", _header(lambda h: h["scene"]["zones"][0].pop("r")),  # type: ignore[index]
     ":1:1: header: scene.zones[0].r: Field required"),
]  # fmt: skip


def _write(tmp_path: Path, lines: Lines) -> Path:
    path = tmp_path / "bad.jsonl"
    path.write_text("".join(json.dumps(line) + "\n" for line in lines), encoding="utf-8")
    return path


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize(("case", "change", "message"), CASES, ids=[c[0] for c in CASES])
def test_a_bad_trace_is_one_line_naming_its_first_bad_field_and_exit_2(
    recorded: Lines,
    tmp_path: Path,
    command: str,
    case: str,
    change: Callable[[Lines], None],
    message: str,
) -> None:
    lines = json.loads(json.dumps(recorded))
    change(lines)
    path = _write(tmp_path, lines)
    args = [a.format(tmp=tmp_path) for a in COMMANDS[command]]
    result = CliRunner().invoke(app, [args[0], str(path), *args[1:]])
    out = result.output.strip()
    assert result.exit_code == 2, out
    assert "\n" not in out and "Traceback" not in out
    assert f"{path}" in out and message in out, out


def test_the_recorded_trace_itself_reads(recorded: Lines, tmp_path: Path) -> None:
    trace = read_trace(_write(tmp_path, recorded))
    assert len(trace.ticks) == len(recorded) - 2 and trace.result is not None


def test_more_ticks_than_the_header_allows_are_refused(recorded: Lines, tmp_path: Path) -> None:
    lines = json.loads(json.dumps(recorded))
    lines[0]["max_steps"] = 2
    with pytest.raises(TraceFormatError, match=r":4:1: more ticks than the header's max_steps"):
        read_trace(_write(tmp_path, lines))


def test_the_models_validate_every_key_the_typed_dicts_declare() -> None:
    from typing import get_type_hints

    from ethobt.traces import models, records

    pairs = [
        (models.HeaderModel, records.TraceHeader), (models.WorldModel, records.WorldRecord),
        (models.SbmModel, records.SbmStructure), (models.TickModel, records.TickLine),
        (models.TermsModel, records.SbmTerms), (models.ColumnsModel, records.DbmColumns),
        (models.SelectionModel, records.Selection), (models.OutcomeModel, records.RunOutcome),
        (models.ResultModel, records.ResultLine),
    ]  # fmt: skip
    for model, shape in pairs:
        extra = {"first_tick"} if model is models.HeaderModel else set()
        assert set(model.model_fields) == set(get_type_hints(shape)) | extra, model


@pytest.mark.parametrize("number", ["1e400", "Infinity", "NaN"])
def test_a_number_beyond_a_float_in_a_tick_is_refused(
    recorded: Lines, tmp_path: Path, number: str
) -> None:
    path = _write(tmp_path, recorded)
    lines = path.read_text().splitlines()
    lines[1] = lines[1].replace('"task_urge": 0.3', f'"task_urge": {number}', 1)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(TraceFormatError, match=r":2:1: .*(finite|not a number JSON allows)"):
        read_trace(path)
