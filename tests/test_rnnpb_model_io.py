"""Model files (.npz + JSON header) and demonstration files: round trip and clear errors."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from ethobt.rnnpb.model_io import (
    Model,
    ModelFileError,
    load_demos,
    load_model,
    save_demos_csv,
    save_model,
)
from ethobt.rnnpb.network import Sizes, init_params
from ethobt.rnnpb.references import Timing, references
from ethobt.rnnpb.training import Hyper


def _model() -> Model:
    refs = references(1)
    sizes = Sizes(2, 6, 4, 2)
    return Model(
        params=init_params(sizes, [3]),
        sizes=sizes,
        timing=refs.timing,
        hyper=Hyper("adam", 0.003, 0.03),
        names=refs.names,
        pb=np.linspace(0.1, 0.9, 12).reshape(6, 2),
        y0=np.array([0.25, 0.5]),
        demos=refs.sequences,
        iterations=123,
    )


def test_round_trip(tmp_path: Path) -> None:
    m = _model()
    save_model(tmp_path / "m.npz", m)
    back = load_model(tmp_path / "m.npz")
    assert back.sizes == m.sizes and back.timing == m.timing and back.hyper == m.hyper
    assert back.names == m.names and back.iterations == 123
    for a, b in zip(back.params.arrays(), m.params.arrays(), strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(back.pb, m.pb) and np.array_equal(back.demos, m.demos)


def test_missing_and_damaged_files(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match="no such model file"):
        load_model(tmp_path / "none.npz")
    (tmp_path / "text.npz").write_text("not a model")
    with pytest.raises(ModelFileError, match="not an .npz"):
        load_model(tmp_path / "text.npz")
    save_model(tmp_path / "m.npz", _model())
    raw = (tmp_path / "m.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ModelFileError, match=r"cut\.npz"):
        load_model(tmp_path / "cut.npz")
    np.savez(tmp_path / "other.npz", weights=np.zeros(3))
    with pytest.raises(ModelFileError, match="missing header"):
        load_model(tmp_path / "other.npz")


def test_wrong_header_and_shapes(tmp_path: Path) -> None:
    save_model(tmp_path / "m.npz", _model())
    with np.load(tmp_path / "m.npz") as data:
        arrays = {k: data[k] for k in data.files}
    bad = dict(
        arrays, header=np.array(str(arrays["header"]).replace('"version": 1', '"version": 7'))
    )
    np.savez(tmp_path / "v7.npz", **bad)
    with pytest.raises(ModelFileError, match="version 7"):
        load_model(tmp_path / "v7.npz")
    np.savez(tmp_path / "shape.npz", **dict(arrays, w32=np.zeros((1, 3, 3))))
    with pytest.raises(ModelFileError, match="w32"):
        load_model(tmp_path / "shape.npz")
    np.savez(tmp_path / "nan.npz", **dict(arrays, b1=np.full((1, 6), np.nan)))
    with pytest.raises(ModelFileError, match="non-finite"):
        load_model(tmp_path / "nan.npz")
    assert zipfile.is_zipfile(tmp_path / "nan.npz")


def test_demo_csv_round_trip_and_errors(tmp_path: Path) -> None:
    r = references(2)
    save_demos_csv(tmp_path / "d.csv", r.names, r.sequences)
    names, seqs = load_demos(tmp_path / "d.csv")
    assert names == r.names and np.allclose(seqs, r.sequences, atol=1e-6)
    (tmp_path / "one.csv").write_text("q0,q1\n0.1,0.2\n0.3,0.4\n")
    names, seqs = load_demos(tmp_path / "one.csv")
    assert names == ("one",) and seqs.tolist() == [[[0.1, 0.2], [0.3, 0.4]]]
    np.savez(tmp_path / "d.npz", up=np.zeros((5, 2)), down=np.ones((5, 2)))
    assert load_demos(tmp_path / "d.npz")[1].shape == (2, 5, 2)
    cases = {
        "text.csv": ("q0,q1\n0.1,abc\n", "line 2: not a number"),
        "cells.csv": ("q0,q1\n0.1\n", "line 2"),
        "range.csv": ("q0,q1\n0.1,1.5\n0.2,0.3\n", "normalised"),
        "ragged.csv": ("sequence,q0\na,0.1\na,0.2\nb,0.3\n", "one shape"),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(ModelFileError, match=message):
            load_demos(tmp_path / name)
    with pytest.raises(ModelFileError, match="no such"):
        load_demos(tmp_path / "absent.csv")


def test_model_checks_timing_matches_demos() -> None:
    m = _model()
    with pytest.raises(ValueError, match="demos"):
        Model(**{**m.__dict__, "timing": Timing(10, 30, 11)})
