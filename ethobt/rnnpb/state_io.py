"""A shard's saved training state (``STATE/KEY.state.npz``): written atomically, read back only
after every array is checked against the ensemble it is restored into.

The archive's ``.npy`` headers are read first (:func:`ethobt.rnnpb.model_io.check_archive`:
no object dtypes, sizes bounded), then each array must have the shape and dtype of the array
it replaces and hold finite numbers; curves are plain numbers. A state that fails any check
(a NaN or scalar ``p0``, an int8 weight, a missing moment) is a one-line
:class:`~ethobt.rnnpb.model_io.ModelFileError` (exit 2), never a traceback or a silently
wrong network.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from ethobt.base.fileio import write_atomic
from ethobt.rnnpb.model_io import ModelFileError, check_archive
from ethobt.rnnpb.network import Array, Params
from ethobt.rnnpb.training import Ensemble

#: a network kept at an iteration for the PB-space analysis: its parameters and PBs
Kept = tuple[Params, Array]
_CURVES = ("it", "goal", "shape")


def save_state(
    path: Path, ens: Ensemble, curves: dict[str, list[Array]], kept: dict[int, Kept]
) -> None:
    """Everything a shard needs to go on bitwise as if never stopped, written atomically."""
    arrays: dict[str, np.ndarray] = {f"p{i}": a for i, a in enumerate(ens.params.arrays())}
    arrays["u"] = ens.pb_internal
    arrays["meta"] = np.array([ens.iteration, ens.optimizer.step_count])
    for i, (m, v) in enumerate(ens.optimizer.moments):
        arrays[f"m{i}"], arrays[f"v{i}"] = m, v
    for name, rows in curves.items():
        arrays[f"c_{name}"] = np.asarray(rows)
    for it, (params, pb) in kept.items():
        for i, a in enumerate(params.arrays()):
            arrays[f"k{it}_{i}"] = a
        arrays[f"k{it}_pb"] = pb
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, **arrays)
    write_atomic(path, buffer.getvalue())


def load_state(path: Path, ens: Ensemble) -> tuple[dict[str, list[Array]], dict[int, Kept]]:
    """Restore a saved shard into ``ens``; returns its curves and kept networks."""
    try:
        check_archive(path)
        with np.load(path, allow_pickle=False) as z:
            return _restore({name: np.array(z[name]) for name in z.files}, ens)
    except ModelFileError:
        raise
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise ModelFileError(f"{path}: not a readable saved state ({exc})") from None
    except ValueError as exc:
        raise ModelFileError(f"{path}: not a saved state of this experiment ({exc}); remove "
                             "it to train the shard from the start") from None


def _like(z: dict[str, Array], name: str, model: Array) -> Array:
    """``z[name]`` if it has ``model``'s shape and dtype and only finite numbers."""
    if name not in z:
        raise ValueError(f"no array {name}")
    arr = z[name]
    if arr.shape != model.shape or arr.dtype != model.dtype:
        raise ValueError(f"array {name} is {arr.dtype}{list(arr.shape)}, expected "
                         f"{model.dtype}{list(model.shape)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"array {name} holds non-finite values")
    return arr


def _numbers(z: dict[str, Array], name: str, ndim: int) -> Array:
    if name not in z:
        raise ValueError(f"no array {name}")
    arr = z[name]
    if arr.dtype.kind not in "iuf" or arr.ndim != ndim:
        raise ValueError(f"array {name} is {arr.dtype}{list(arr.shape)}, expected {ndim}-d numbers")
    return arr


def _restore(z: dict[str, Array], ens: Ensemble) -> tuple[dict[str, list[Array]], dict[int, Kept]]:
    """Check every array of the state against ``ens``, then copy it in (nothing is changed
    before every check has passed)."""
    models = [*ens.params.arrays(), ens.pb_internal]
    params = [_like(z, f"p{i}", a) for i, a in enumerate(models[:4])]
    u = _like(z, "u", ens.pb_internal)
    meta = _numbers(z, "meta", 1)
    if meta.shape != (2,) or meta.dtype.kind not in "iu" or meta.min() < 0:
        raise ValueError("array meta is not (iteration, optimizer step)")
    n_moments = sum(1 for name in z if name[0] == "m" and name[1:].isdigit())
    if n_moments not in (0, len(models)):
        raise ValueError(f"{n_moments} optimizer moments, expected 0 or {len(models)}")
    moments = [(_like(z, f"m{i}", models[i]), _like(z, f"v{i}", models[i]))
               for i in range(n_moments)]
    curves = {name: list(_numbers(z, f"c_{name}", 1 if name == "it" else 3)) for name in _CURVES}
    kept_its = {n[1:].split("_")[0] for n in z if n.startswith("k")}
    if not all(it.isdigit() for it in kept_its):
        raise ValueError("a kept network not named by its iteration")
    kept = {
        int(it): (Params(*(_like(z, f"k{it}_{i}", models[i]) for i in range(4))),
                  _like(z, f"k{it}_pb", ens.pb))
        for it in kept_its
    }
    for a, new in zip(models, [*params, u], strict=True):
        a[...] = new
    ens.iteration, ens.optimizer.step_count = (int(v) for v in meta)
    ens.optimizer.moments = moments
    if n_moments:
        ens.optimizer.scratch = [(np.empty_like(m), np.empty_like(v)) for m, v in moments]
    return curves, kept
