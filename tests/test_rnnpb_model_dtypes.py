"""RNNPB files are checked for their dtypes as for their shapes: a model whose arrays are int8,
bool, datetime ... is one line and exit 2 in ``recognize`` and ``generate``; a shard's saved
state with a NaN, scalar or mistyped array is refused before it is restored."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ethobt.cli.imitate import imitate_app
from ethobt.rnnpb.model_io import ModelFileError
from ethobt.rnnpb.network import Sizes, init_params, init_pb_internal
from ethobt.rnnpb.state_io import load_state, save_state
from ethobt.rnnpb.training import Ensemble, Hyper

DEMOS = Path(__file__).resolve().parent.parent / "demos"
DTYPES = ["int8", "int64", "uint8", "bool", "float16", "complex128", "datetime64[s]",
          "timedelta64[ms]", "<U3", "|S2"]


def _with(tmp_path: Path, name: str, dtype: str) -> Path:
    """The shipped two-joint model with array ``name`` replaced by zeros of ``dtype``."""
    with np.load(DEMOS / "arm2_model.npz", allow_pickle=False) as z:
        arrays = {n: z[n] for n in z.files}
    arrays[name] = np.zeros(arrays[name].shape, dtype=dtype)
    path = tmp_path / "m.npz"
    np.savez(path, allow_pickle=False, **arrays)
    return path


COMMANDS = {
    "recognize": lambda m: ["recognize", str(m), str(DEMOS / "A1.csv"), "--iterations", "2"],
    "generate": lambda m: ["generate", str(m), "--pb", "0.2,0.8"],
}


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize("name", ["w21", "pb", "y0"])
def test_a_model_of_another_dtype_is_one_line_and_exit_2(
    tmp_path: Path, dtype: str, command: str, name: str
) -> None:
    model = _with(tmp_path, name, dtype)
    res = CliRunner().invoke(imitate_app, COMMANDS[command](model))
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.output, res.output
    assert f"array {name} has dtype" in lines[0] and str(model) in lines[0], lines[0]


def test_both_float_dtypes_are_models(tmp_path: Path) -> None:
    for dtype in ("float32", "float64"):
        model = _with(tmp_path, "w21", dtype)
        res = CliRunner().invoke(imitate_app, COMMANDS["generate"](model))
        assert res.exit_code == 0, res.output


def _ensemble() -> Ensemble:
    sizes = Sizes(2, 6, 4, 2)
    return Ensemble(init_params(sizes, [1, 2]), sizes, init_pb_internal(3, 2, [1, 2]),
                    Hyper("adam", 0.01, 0.1))


@pytest.fixture
def state(tmp_path: Path) -> Path:
    """A saved state of a 2-network ensemble after one Adam step."""
    ens = _ensemble()
    ens.step(np.full((5, 3, 2), 0.5, dtype=np.float32))
    curves = {"it": [np.asarray(0)], "goal": [np.zeros((2, 3))], "shape": [np.zeros((2, 3))]}
    path = tmp_path / "s.state.npz"
    save_state(path, ens, curves, {0: (ens.params.select(slice(None)), ens.pb.copy())})
    return path


def _nan(a: np.ndarray) -> np.ndarray:
    out = a.copy()
    out.flat[0] = np.nan
    return out


TAMPERED = [
    ("a NaN p0", "p0", _nan, "non-finite"),
    ("a scalar p0", "p0", lambda a: np.float32(0.5), "expected float32"),
    ("an int8 p0", "p0", lambda a: a.astype(np.int8), "expected float32"),
    ("an inf u", "u", lambda a: np.full_like(a, np.inf), "non-finite"),
    ("a moment of another shape", "m2", lambda a: a[:1], "expected float32"),
    ("a bool kept network", "k0_1", lambda a: a > 0, "expected float32"),
    ("a negative iteration", "meta", lambda a: -a - 1, "meta"),
    ("a datetime curve", "c_it", lambda a: a.astype("datetime64[s]"), "c_it"),
]


@pytest.mark.parametrize(("name", "change", "fragment"), [c[1:] for c in TAMPERED],
                         ids=[c[0] for c in TAMPERED])
def test_a_tampered_saved_state_is_refused_and_restores_nothing(
    state: Path, name: str, change: object, fragment: str
) -> None:
    with np.load(state, allow_pickle=False) as z:
        arrays = {n: z[n] for n in z.files}
    arrays[name] = change(arrays[name])  # type: ignore[operator]
    np.savez(state, allow_pickle=False, **arrays)
    ens = _ensemble()
    before = [a.copy() for a in ens.params.arrays()]
    with pytest.raises(ModelFileError) as caught:
        load_state(state, ens)
    assert fragment in str(caught.value) and "\n" not in str(caught.value)
    assert all(np.array_equal(a, b) for a, b in zip(ens.params.arrays(), before, strict=True))
    assert ens.iteration == 0 and not ens.optimizer.moments


def test_a_saved_state_restores_bitwise(state: Path) -> None:
    ens = _ensemble()
    curves, kept = load_state(state, ens)
    assert ens.iteration == 1 and ens.optimizer.step_count == 1
    assert len(ens.optimizer.moments) == 5 and set(kept) == {0} and len(curves["goal"]) == 1
    with np.load(state, allow_pickle=False) as z:
        assert z["p0"].tobytes() == ens.params.w21.tobytes()
