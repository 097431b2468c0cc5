"""No code from data: the shard store holds plain data behind a digest, and no reader of a
file or network input unpickles, evals or loads YAML/numpy/torch objects (docs/files.md)."""

from __future__ import annotations

import ast
import base64
import hashlib
import json
import math
import os
import pickle
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ethobt.base.errors import EXIT_BAD_INPUT, PathError
from ethobt.cli.imitate import imitate_app
from ethobt.scale.shards import load_result, run_shards, save_result
from ethobt.scale.store import Codec
from tests.conftest import ROOT

SOURCES = sorted([*ROOT.glob("ethobt/**/*.py"), *ROOT.glob("sims/**/*.py")])
#: (file, line's call) allowed, each with why it takes no code from data
ALLOWED = {
    # the tick function generated from validated expression trees: its text holds only
    # generated names (s0, v0_1, ...); every constant and function is bound in a namespace
    ("ethobt/engine/unrolled.py", "exec"),
}
PICKLERS = {"pickle", "cPickle", "_pickle", "dill", "cloudpickle", "shelve", "marshal", "joblib"}


def _name(node: ast.expr) -> str:
    """``a.b.c`` of a call's function, or ''."""
    if isinstance(node, ast.Attribute):
        head = _name(node.value)
        return f"{head}.{node.attr}" if head else node.attr
    return node.id if isinstance(node, ast.Name) else ""


def _keyword(call: ast.Call, name: str) -> object:
    for k in call.keywords:
        if k.arg == name:
            return k.value.value if isinstance(k.value, ast.Constant) else "not a constant"
    return None


def code_from_data(source: str) -> list[tuple[int, str]]:
    """(line, what) of every import of a pickler, eval/exec, unsafe YAML, numpy load that may
    unpickle, and torch.load without ``weights_only=True`` in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import | ast.ImportFrom):
            modules = [a.name for a in node.names] if isinstance(node, ast.Import) else [
                node.module or ""]
            found += [(node.lineno, f"import {m}") for m in modules
                      if m.split(".")[0] in PICKLERS]
        if not isinstance(node, ast.Call):
            continue
        name = _name(node.func)
        last = name.rsplit(".", 1)[-1]
        if name in ("eval", "exec", "builtins.eval", "builtins.exec"):
            found.append((node.lineno, last))
        elif last in ("unsafe_load", "full_load", "load_all", "unsafe_load_all") and "yaml" in name:
            found.append((node.lineno, name))
        elif name.endswith("yaml.load") and "Safe" not in ast.unparse(node):
            found.append((node.lineno, name))
        elif last == "YAML" and _keyword(node, "typ") in ("unsafe", "full"):
            found.append((node.lineno, "YAML(typ=unsafe)"))
        elif name in ("np.load", "numpy.load") and _keyword(node, "allow_pickle") is not False:
            found.append((node.lineno, f"{name} without allow_pickle=False"))
        elif name == "torch.load" and _keyword(node, "weights_only") is not True:
            found.append((node.lineno, "torch.load without weights_only=True"))
    return found


@pytest.mark.parametrize(
    "snippet",
    [
        "import pickle",
        "from pickle import loads",
        "import dill as d",
        "import marshal",
        "eval(text)",
        "exec(code, ns)",
        "yaml.load(text)",
        "yaml.load(text, Loader=yaml.Loader)",
        "yaml.unsafe_load(text)",
        "ruamel.yaml.YAML(typ='unsafe')",
        "np.load(path)",
        "np.load(path, allow_pickle=True)",
        "numpy.load(path, allow_pickle=flag)",
        "torch.load(path)",
        "torch.load(path, weights_only=False)",
    ],
)
def test_the_audit_finds_each_way_of_taking_code_from_data(snippet: str) -> None:
    assert code_from_data(snippet), snippet


@pytest.mark.parametrize(
    "snippet",
    ["yaml.load(text, Loader=yaml.SafeLoader)", "np.load(path, allow_pickle=False)",
     "torch.load(path, weights_only=True)", "json.loads(text)", "re.compile(rx)"],
)
def test_the_audit_lets_data_readers_be(snippet: str) -> None:
    assert code_from_data(snippet) == []


def test_no_reader_in_the_package_takes_code_from_data() -> None:
    offenders = []
    for path in SOURCES:
        rel = path.relative_to(ROOT).as_posix()
        for line, what in code_from_data(path.read_text(encoding="utf-8")):
            if (rel, what) not in ALLOWED:
                offenders.append(f"{rel}:{line}: {what}")
    assert offenders == []


# ---- the shard store ------------------------------------------------------------------------


@dataclass
class Part:
    """A shard result as the experiments have them: arrays, a nested record, int keys."""

    curve: np.ndarray
    kept: dict[int, tuple[np.ndarray, float]]
    inner: Inner
    wall_s: float


@dataclass
class Inner:
    pb: np.ndarray
    names: tuple[str, ...]


def _part() -> Part:
    return Part(
        curve=np.arange(12, dtype=np.float32).reshape(3, 4) / 7,
        kept={0: (np.array([1, 2], dtype=np.int16), math.nan), 200: (np.eye(2), -math.inf)},
        inner=Inner(np.array([[0.1, 0.2]]), ("A1", "B1")),
        wall_s=0.1 + 0.2,
    )


def test_a_stored_result_comes_back_with_its_types_and_bits(tmp_path: Path) -> None:
    value = {"job": ("t3", 1), "part": _part(), "flags": [True, None, np.float64(2.5)],
             "n": np.int64(7), "text": "é"}
    codec = Codec((Part, Inner))
    save_result(tmp_path, "k", value, codec)
    back = load_result(tmp_path, "k", codec)
    assert back["job"] == ("t3", 1) and back["text"] == "é" and back["flags"][:2] == [True, None]
    assert type(back["flags"][2]) is np.float64 and type(back["n"]) is np.int64
    part = back["part"]
    assert isinstance(part, Part) and isinstance(part.inner, Inner)
    assert part.curve.dtype == np.float32 and part.curve.tobytes() == value["part"].curve.tobytes()
    assert set(part.kept) == {0, 200} and part.kept[0][0].dtype == np.int16
    assert math.isnan(part.kept[0][1]) and part.kept[200][1] == -math.inf
    assert part.wall_s == 0.1 + 0.2 and part.inner.names == ("A1", "B1")


def test_a_result_the_store_cannot_keep_is_refused_when_written(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="Part"):
        save_result(tmp_path, "k", _part())  # Part is not among the records
    with pytest.raises(TypeError, match="dtype object"):
        save_result(tmp_path, "k", np.array([object()]))


class Planted:
    """A pickle that creates a file when it is unpickled."""

    def __init__(self, mark: Path) -> None:
        self.mark = mark

    def __reduce__(self) -> tuple[Callable[..., object], tuple[str, str]]:
        return (Path.write_text, (str(self.mark), "pwned"))  # type: ignore[return-value]


def _body(data: object) -> bytes:
    return json.dumps(data).encode()


def _file(body: bytes, key: str = "k", **head: object) -> bytes:
    fields = {"format": "ethobt-shard", "version": 1, "key": key, "bytes": len(body),
              "sha256": hashlib.sha256(body).hexdigest(), **head}
    return json.dumps(fields).encode() + b"\n" + body


def _array(dtype: str, shape: list[int], raw: bytes) -> dict[str, object]:
    return {"$": "array", "dtype": dtype, "shape": shape, "data": base64.b64encode(raw).decode()}


STORE_CASES: list[tuple[str, Callable[[Path], None], str]] = [
    ("planted pickle", lambda d: (d / "k.pkl").write_bytes(pickle.dumps(Planted(d / "pwned"))),
     "never unpickles"),
    ("garbage", lambda d: (d / "k.json").write_bytes(b"\x80\x04garbage"), "not a shard result"),
    ("empty", lambda d: (d / "k.json").write_bytes(b""), "no header line"),
    ("a pickle renamed", lambda d: (d / "k.json").write_bytes(pickle.dumps({"key": "k"})),
     "not a shard result"),
    ("other format", lambda d: (d / "k.json").write_bytes(_file(b"1", format="npz")), "format"),
    ("other version", lambda d: (d / "k.json").write_bytes(_file(b"1", version=9)), "version"),
    ("other key", lambda d: (d / "k.json").write_bytes(_file(b"1", key="j")), "another shard"),
    ("digest mismatch", lambda d: (d / "k.json").write_bytes(
        _file(b"[1]", sha256="0" * 64)), "sha256"),
    ("truncated", lambda d: (d / "k.json").write_bytes(_file(b"[1, 2, 3]")[:-3]), "bytes"),
    ("a type it does not store", lambda d: (d / "k.json").write_bytes(_file(_body(
        {"$": "record", "type": "posix.system", "fields": [["command", "touch x"]]}))),
     "'posix.system'"),
    ("a record without its fields", lambda d: (d / "k.json").write_bytes(_file(_body(
        {"$": "record", "type": "Inner", "fields": [["pb", 1]]}))), "without the fields"),
    ("an object dtype", lambda d: (d / "k.json").write_bytes(_file(_body(
        _array("|O", [1], b"\0" * 8)))), "plain dtypes only"),
    ("a datetime dtype", lambda d: (d / "k.json").write_bytes(_file(_body(
        _array("<M8[s]", [1], b"\0" * 8)))), "plain dtypes only"),
    ("array bytes not its shape", lambda d: (d / "k.json").write_bytes(_file(_body(
        _array("<f8", [1000, 1000], b"\0" * 8)))), "do not make its shape"),
    ("an unknown tag", lambda d: (d / "k.json").write_bytes(_file(_body({"$": "eval"}))),
     "unknown tag"),
    ("an untagged object", lambda d: (d / "k.json").write_bytes(_file(_body({"a": 1}))),
     "untagged"),
    ("a list as dict key", lambda d: (d / "k.json").write_bytes(_file(_body(
        {"$": "dict", "items": [[[1], 2]]}))), "dict key"),
    ("a NaN token", lambda d: (d / "k.json").write_bytes(_file(b"[NaN]")), "not a number"),
    ("nested too deep", lambda d: (d / "k.json").write_bytes(_file(b"[" * 500 + b"]" * 500)),
     "deeper"),
    ("a FIFO", lambda d: os.mkfifo(d / "k.json"), "not a regular file"),
]


@pytest.mark.parametrize(
    ("plant", "fragment"), [c[1:] for c in STORE_CASES], ids=[c[0] for c in STORE_CASES]
)
def test_a_store_file_ethobt_did_not_write_is_refused_in_one_line(
    tmp_path: Path, plant: Callable[[Path], None], fragment: str
) -> None:
    plant(tmp_path)
    with pytest.raises(PathError) as caught:
        run_shards(lambda spec: spec, [1], ["k"], backend="inline", store=tmp_path,
                   records=(Part, Inner))
    message = str(caught.value)
    assert caught.value.exit_code == EXIT_BAD_INPUT and "\n" not in message
    assert fragment in message and str(tmp_path) in message, message
    assert not (tmp_path / "pwned").exists()


@pytest.fixture(scope="module")
def experiment(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tiny Sec. V experiment with its shard store."""
    out = tmp_path_factory.mktemp("exp") / "out"
    res = CliRunner().invoke(imitate_app, _experiment_args(out))
    assert res.exit_code == 0, res.output
    return out


def _experiment_args(out: Path) -> list[str]:
    return ["experiment", "--networks", "2", "--iterations", "4", "--eval-every", "2",
            "--checkpoints", "0", "--grid", "3", "--recognize-iterations", "2",
            "--out", str(out)]


def test_a_resumed_experiment_loads_its_shards_as_data(experiment: Path, tmp_path: Path) -> None:
    again = tmp_path / "out"
    shutil.copytree(experiment, again)
    (again / "summary.json").unlink()
    res = CliRunner().invoke(imitate_app, _experiment_args(again))
    assert res.exit_code == 0, res.output
    first, second = (json.loads((d / "summary.json").read_text()) for d in (experiment, again))
    first.pop("wall_seconds"), second.pop("wall_seconds")
    assert first == second
    assert [p.suffix for p in (again / "shards").iterdir() if p.is_file()] == [".json"]


@pytest.mark.parametrize(
    "tamper", ["planted pickle", "digest mismatch", "a type it does not store"]
)
def test_resuming_an_experiment_from_a_tampered_store_exits_2(
    experiment: Path, tmp_path: Path, tamper: str
) -> None:
    out = tmp_path / "out"
    shutil.copytree(experiment, out)
    (stored,) = (p for p in (out / "shards").iterdir() if p.is_file())
    key = stored.name.removesuffix(".json")
    if tamper == "planted pickle":
        (out / "shards" / f"{key}.pkl").write_bytes(pickle.dumps(Planted(out / "pwned")))
    elif tamper == "digest mismatch":
        stored.write_bytes(stored.read_bytes().replace(b'"$":"array"', b'"$":"tuple"', 1))
    else:
        head, _, body = stored.read_bytes().partition(b"\n")
        body = body.replace(b'"ShardResult"', b'"posix.system"', 1)
        fields = json.loads(head) | {"sha256": hashlib.sha256(body).hexdigest()}
        stored.write_bytes(json.dumps(fields).encode() + b"\n" + body)
    res = CliRunner().invoke(imitate_app, _experiment_args(out))
    assert res.exit_code == EXIT_BAD_INPUT, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.output and key in lines[0], res.output
    assert not (out / "pwned").exists()
