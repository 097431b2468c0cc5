"""Bad inputs and faults through the CLI: one line, a documented exit status, no traceback, no
hang, and the user's files untouched (docs/errors.md). CASES is the bad-input corpus whose
count the hardening note reports."""

from __future__ import annotations

import json
import os
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from numpy.lib import format as npformat
from typer.testing import CliRunner

from cli import app
from ethobt.base.errors import EXIT_LOCKED, EXIT_OS
from ethobt.base.fileio import locked
from tests.conftest import ROOT, TASKS

PBIG = TASKS / "pbig.yaml"
MODEL = ROOT / "demos" / "arm2_model.npz"
Setup = Callable[[Path], list[str]]


def _task(tmp: Path, old: str, new: str, source: Path = PBIG, name: str = "t.yaml") -> str:
    text = source.read_text()
    assert old in text, old
    (tmp / name).write_text(text.replace(old, new, 1))
    return str(tmp / name)


def _file(tmp: Path, name: str, data: bytes) -> str:
    (tmp / name).write_bytes(data)
    return str(tmp / name)


def _fifo(tmp: Path) -> str:
    os.mkfifo(tmp / "fifo")
    return str(tmp / "fifo")


def _read_only(tmp: Path, name: str = "ro.out") -> str:
    (tmp / name).write_text("keep me")
    (tmp / name).chmod(0o444)
    return str(tmp / name)


def _npy_header_claiming(tmp: Path, shape: tuple[int, ...]) -> str:
    with zipfile.ZipFile(tmp / "huge.npz", "w") as archive, archive.open("w21.npy", "w") as fh:
        npformat.write_array_header_1_0(
            fh, {"descr": "<f8", "fortran_order": False, "shape": shape}
        )
    return str(tmp / "huge.npz")


def _zip_bomb(tmp: Path) -> str:
    """A 300 kB archive whose one array unpacks to 300 MB of zeros."""
    size = 300 << 20
    bomb = zipfile.ZipFile(tmp / "bomb.npz", "w", zipfile.ZIP_DEFLATED, compresslevel=1)
    with bomb, bomb.open("w21.npy", "w", force_zip64=True) as fh:
        npformat.write_array_header_1_0(
            fh, {"descr": "|u1", "fortran_order": False, "shape": (size,)}
        )
        zeros = bytes(1 << 20)
        for _ in range(size >> 20):
            fh.write(zeros)
    return str(tmp / "bomb.npz")


def _model_with_header(tmp: Path, header: str) -> str:
    with np.load(MODEL) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["header"] = np.array(header)
    np.savez(tmp / "m.npz", **arrays)
    return str(tmp / "m.npz")


def _percepts(tmp: Path, text: str | bytes) -> list[str]:
    raw = text.encode() if isinstance(text, str) else text
    return ["show-tree", str(PBIG), "--at", _file(tmp, "p.json", raw)]


def _learn_with_ltm(tmp: Path, ltm: bytes | None) -> list[str]:
    shutil.copy(TASKS / "pbig_learn.yaml", tmp / "t.yaml")
    if ltm is None:
        (tmp / "t.ltm.json").mkdir()
    else:
        (tmp / "t.ltm.json").write_bytes(ltm)
    return ["learn", str(tmp / "t.yaml"), "--ap", "move_to_box", "--episodes", "1"]


def _demo_csv(tmp: Path) -> str:
    rows = ["sequence,q0,q1"] + [f"A,{0.2 + t / 50:.3f},{0.8 - t / 50:.3f}" for t in range(20)]
    return _file(tmp, "demo.csv", ("\n".join(rows) + "\n").encode())


def _train(tmp: Path, *extra: str) -> list[str]:
    small = ["--iterations", "2", "--networks", "1", "--hidden", "4", "--context", "2"]
    timing = ["--t-start", "2", "--t-trans", "5"]
    return ["imitate", "train", _demo_csv(tmp), *small, *timing, *extra]


NAN_FIELDS = [
    ("primitive speed", "MOVE_F:   {forward: 40", "MOVE_F:   {forward: .nan"),
    ("primitive turn", "TURN_L:   {forward: 0,   turn: 5}", "TURN_L:   {forward: 0,   turn: .inf}"),
    ("effect gain", "effect_gain: 0.1", "effect_gain: .nan"),
    ("constant drive", "task_urge: {value: 0.3}", "task_urge: {value: .nan}"),
]

# (id, setup -> argv, exit status, fragment of the one line)
CASES: list[tuple[str, Setup, int, str]] = [
    ("task is a FIFO", lambda t: ["validate", _fifo(t)], 2, "not a regular file"),
    ("task is /dev/zero", lambda t: ["validate", "/dev/zero"], 2, "not a regular file"),
    ("task is a directory", lambda t: ["validate", str(t)], 2, "is a directory"),
    ("task is missing", lambda t: ["run", str(t / "none.yaml")], 2, "file not found"),
    (
        "self-merging alias",
        lambda t: ["validate", _file(t, "m.yaml", b"p: &p {<<: *p}\n")],
        2,
        "merges a mapping into itself",
    ),
    (
        "5000-digit integer in YAML",
        lambda t: ["validate", _task(t, "seed: 0", "seed: " + "9" * 5000)],
        2,
        "5000 digits",
    ),
    ("deep YAML", lambda t: ["validate", _file(t, "d.yaml", b"a: " + b"[" * 300)], 2, ""),
    ("non-UTF-8 YAML", lambda t: ["validate", _file(t, "u.yaml", b"name: \xff\n")], 2, "UTF-8"),
    ("huge YAML", lambda t: ["validate", _file(t, "h.yaml", b"#" * 2_000_001)], 2, "limit"),
    *[
        (
            f"NaN {what}",
            (lambda o, n: lambda t: ["validate", _task(t, o, n)])(old, new),
            2,
            "finite",
        )
        for what, old, new in NAN_FIELDS
    ],
    (
        "negative motion noise",
        lambda t: ["validate", _task(t, "seed: 0,", "seed: 0, params: {motion_noise: -0.1},")],
        2,
        "'motion_noise' must be >= 0",
    ),
    (
        "negative battery drain",
        lambda t: ["validate", _task(t, "seed: 0,", "seed: 0, params: {battery_drain: -1},")],
        2,
        "'battery_drain' must be >= 0",
    ),
    (
        "NaN world parameter",
        lambda t: ["validate", _task(t, "seed: 0,", "seed: 0, params: {motion_noise: .nan},")],
        2,
        "finite",
    ),
    (
        "NaN temperature",
        lambda t: [
            "validate",
            _task(t, "temperature: 0.1", "temperature: .nan", TASKS / "pbig_learn.yaml"),
        ],
        2,
        "finite",
    ),
    (
        "NaN bins",
        lambda t: [
            "validate",
            _task(t, "bins: [0.3, 0.5, 0.8]", "bins: [0.3, .nan, 0.8]", TASKS / "pbig_learn.yaml"),
        ],
        2,
        "finite",
    ),
    (
        "inf in an expression",
        lambda t: ["validate", _task(t, "{value: 0.3}", '{value: "1e999 * 2"}')],
        2,
        "",
    ),
    (
        "percepts from a FIFO",
        lambda t: ["show-tree", str(PBIG), "--at", _fifo(t)],
        2,
        "not a regular file",
    ),
    (
        "percepts from /dev/zero",
        lambda t: ["show-tree", str(PBIG), "--at", "/dev/zero"],
        2,
        "not a regular file",
    ),
    (
        "percepts missing",
        lambda t: ["show-tree", str(PBIG), "--at", str(t / "no.json")],
        2,
        "file not found",
    ),
    ("deep percepts JSON", lambda t: _percepts(t, "[" * 100_000), 2, "nested deeper"),
    ("5000-digit percept", lambda t: _percepts(t, '{"box.dist": ' + "1" * 5000 + "}"), 2, "digits"),
    ("NaN percept token", lambda t: _percepts(t, '{"box.dist": NaN}'), 2, "NaN"),
    ("infinite percept", lambda t: _percepts(t, '{"box.dist": 1e400}'), 2, "not a finite number"),
    ("non-UTF-8 percepts", lambda t: _percepts(t, b'{"a": "\xff"}'), 2, "UTF-8"),
    ("percepts not an object", lambda t: _percepts(t, "[1, 2]"), 2, "JSON object"),
    (
        "trace into a directory",
        lambda t: ["run", str(PBIG), "--trace", str(t)],
        EXIT_OS,
        "is a directory",
    ),
    (
        "trace over a read-only file",
        lambda t: ["run", str(PBIG), "--trace", _read_only(t)],
        EXIT_OS,
        "read-only",
    ),
    (
        "trace under a file",
        lambda t: ["run", str(PBIG), "--trace", _file(t, "f", b"") + "/x"],
        EXIT_OS,
        "cannot write",
    ),
    (
        "plot with an unknown extension",
        lambda t: ["run", str(PBIG), "--plot", str(t / "p.xyz")],
        2,
        "unknown image format",
    ),
    (
        "plot into a directory",
        lambda t: (
            ["run", str(PBIG), "--plot", str(t / "d.png")] if (t / "d.png").mkdir() is None else []
        ),
        EXIT_OS,
        "is a directory",
    ),
    (
        "snapshot every 0",
        lambda t: [
            "run",
            str(PBIG),
            "--world",
            "bullet",
            "--snapshots",
            str(t / "s"),
            "--snapshot-every",
            "0",
        ],
        2,
        "at least 1",
    ),
    ("schema into a directory", lambda t: ["schema", "--out", str(t)], EXIT_OS, "is a directory"),
    (
        "schema over a read-only file",
        lambda t: ["schema", "--out", _read_only(t)],
        EXIT_OS,
        "read-only",
    ),
    (
        "model header claims 8 TB",
        lambda t: ["imitate", "generate", _npy_header_claiming(t, (10**6, 10**6)), "--pb", ".5,.5"],
        2,
        "the limit",
    ),
    (
        "zip bomb model",
        lambda t: ["imitate", "generate", _zip_bomb(t), "--pb", ".5,.5"],
        2,
        "the limit",
    ),
    (
        "deep model header",
        lambda t: ["imitate", "generate", _model_with_header(t, "[" * 10_000), "--pb", ".5,.5"],
        2,
        "damaged model header",
    ),
    (
        "model is not a zip",
        lambda t: ["imitate", "generate", _file(t, "m.npz", b"no"), "--pb", ".5,.5"],
        2,
        "not a zip",
    ),
    (
        "generate a billion steps",
        lambda t: ["imitate", "generate", str(MODEL), "--pb", ".5,.5", "--steps", "1000000000"],
        2,
        "MiB",
    ),
    (
        "generate CSV into a directory",
        lambda t: ["imitate", "generate", str(MODEL), "--pb", ".5,.5", "--csv", str(t)],
        EXIT_OS,
        "is a directory",
    ),
    ("train 10^8 hidden units", lambda t: _train(t, "--hidden", "100000000"), 2, "MiB"),
    ("train 10^7 networks", lambda t: _train(t, "--networks", "10000000"), 2, "MiB"),
    ("train with lr NaN", lambda t: _train(t, "--lr", "nan"), 2, "finite"),
    ("train into a directory", lambda t: _train(t, "--out", str(t)), EXIT_OS, "is a directory"),
    (
        "train over a read-only model",
        lambda t: _train(t, "--out", _read_only(t, "m.npz")),
        EXIT_OS,
        "read-only",
    ),
    ("corrupt LTM", lambda t: _learn_with_ltm(t, b"{not json"), 2, "cannot read the saved LTM"),
    ("LTM is a directory", lambda t: _learn_with_ltm(t, None), 2, "is a directory"),
    ("LTM deeply nested", lambda t: _learn_with_ltm(t, b"[" * 100_000), 2, "nested deeper"),
    (
        "learn into a read-only task",
        lambda t: [
            "learn",
            _read_only(t, "t.yaml") if shutil.copy(TASKS / "pbig_learn.yaml", t / "x") else "",
            "--ap",
            "move_to_box",
        ],
        EXIT_OS,
        "read-only",
    ),
]


@pytest.mark.parametrize(
    ("setup", "code", "fragment"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_input_is_one_line_and_a_documented_status(
    tmp_path: Path, setup: Setup, code: int, fragment: str
) -> None:
    args = setup(tmp_path)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file() and not p.is_fifo()}
    result = CliRunner().invoke(app, args)
    assert result.exit_code == code, (result.stdout, result.stderr)
    assert "Traceback" not in result.stdout + result.stderr
    line = result.stderr.strip()
    assert line and "\n" not in line and fragment in line, result.stderr
    for path, data in before.items():  # nothing the user had was changed
        assert path.read_bytes() == data, path


def test_a_second_learn_refuses_at_once_naming_the_holder(tmp_path: Path) -> None:
    shutil.copy(TASKS / "pbig_learn.yaml", tmp_path / "t.yaml")
    with locked(tmp_path / "t.yaml"):
        result = CliRunner().invoke(app, ["learn", str(tmp_path / "t.yaml"), "--ap", "move_to_box"])
    assert result.exit_code == EXIT_LOCKED
    assert f"being written by process {os.getpid()}" in result.stderr


def test_nan_at_run_time_stops_the_run_naming_the_percept_and_tick(tmp_path: Path) -> None:
    from ethobt.base.errors import NonFiniteValue
    from ethobt.dsl.loading import load_task
    from ethobt.engine.interpreter import Interpreter

    class NanAfter:
        """A world whose box distance becomes NaN on the third tick."""

        primitives: dict[str, object] = {}

        def __init__(self) -> None:
            self.ticks = 0

        def percepts(self) -> dict[str, float | bool]:
            nan = self.ticks >= 3
            return {
                "box.seen": True,
                "box.bearing": 0.0,
                "goal.seen": True,
                "goal.bearing": 0.0,
                "box.dist": float("nan") if nan else 1.0,
                "goal.dist": 1.0,
                "box_in_goal": False,
                "out_of_arena": False,
            }

        def reset(self, seed: int | None = None, start: str | None = None) -> dict:
            self.ticks = 0
            return self.percepts()

        def act(self, primitive: str) -> dict:
            self.ticks += 1
            return self.percepts()

        def close(self) -> None:
            pass

    interp = Interpreter(load_task(PBIG).task)
    with pytest.raises(NonFiniteValue, match="percept 'box.dist' became nan at tick 3"):
        interp.run(NanAfter(), max_steps=10)  # type: ignore[arg-type]


def test_show_tree_json_is_valid_json(tmp_path: Path) -> None:
    seen = {"box.seen": True, "box.dist": 0.1, "box.bearing": 1.0, "box_in_goal": False}
    seen |= {"goal.seen": True, "goal.dist": 0.5, "goal.bearing": 2.0}
    args = _percepts(tmp_path, json.dumps(seen))
    result = CliRunner().invoke(app, [*args, "--format", "json"])
    assert result.exit_code == 0, result.stderr
    json.loads(result.stdout, parse_constant=lambda name: pytest.fail(f"{name} in the output"))
