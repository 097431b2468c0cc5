"""RNNPB model files: one trained network as ``.npz`` (``allow_pickle=False``) plus a JSON header.

The header holds the format name and version, the layer sizes, the timing of the
demonstrations, the hyperparameters and the sequence names; the arrays are psi (with a
K = 1 axis), the learned PB of every demonstration, the initial posture and the
demonstrations themselves (so that ``recognize`` can report errors against them).
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.lib import format as npformat

from ethobt.base.bounded import parse_json, read_bytes
from ethobt.base.errors import EthobtError, PathError
from ethobt.base.fileio import open_atomic, write_atomic
from ethobt.rnnpb.network import Array, Params, Sizes
from ethobt.rnnpb.references import Timing
from ethobt.rnnpb.training import Hyper

FORMAT = "ethobt-rnnpb"
VERSION = 1
_ARRAYS = ("w21", "b1", "w32", "b2", "pb", "y0", "demos")
#: the dtypes a model's arrays may have (the kernels compute in these; docs/errors.md)
FLOAT_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))
MAX_MODEL_BYTES = 1 << 28  # 256 MiB: a 60-hidden-unit model is well under 1 MiB


class ModelFileError(EthobtError, ValueError):
    """A model file that is missing, damaged or of the wrong kind; str() is one line."""


def expected_shapes(s: Sizes, timing: Timing, sequences: int) -> dict[str, tuple[int, ...]]:
    """The shape of every array of a model file, from the sizes in its header."""
    return {
        "w21": (1, s.n_hidden, s.n_in),
        "b1": (1, s.n_hidden),
        "w32": (1, s.n_out, s.n_hidden),
        "b2": (1, s.n_out),
        "pb": (sequences, s.n_pb),
        "y0": (s.n_io,),
        "demos": (sequences, timing.length, s.n_io),
    }


@dataclass
class Model:
    """One trained RNNPB with its demonstrations and their learned PBs."""

    params: Params  # K = 1
    sizes: Sizes
    timing: Timing
    hyper: Hyper
    names: tuple[str, ...]
    pb: Array  # (S, P) learned PBs of the demonstrations
    y0: Array  # (n_io,) initial posture used when generating without a robot
    demos: Array  # (S, L, n_io)
    iterations: int = 0

    def __post_init__(self) -> None:
        for name, shape in expected_shapes(self.sizes, self.timing, len(self.names)).items():
            arr = self._array(name)
            if arr.shape != shape:
                raise ValueError(f"array {name} has shape {arr.shape}, expected {shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"array {name} holds non-finite values")

    def _array(self, name: str) -> Array:
        if name in ("w21", "b1", "w32", "b2"):
            return np.asarray(getattr(self.params, name))
        return np.asarray(getattr(self, name))

    def header(self) -> dict[str, object]:
        """The JSON header written next to the arrays."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "sizes": asdict(self.sizes),
            "timing": asdict(self.timing),
            "hyper": asdict(self.hyper),
            "names": list(self.names),
            "iterations": self.iterations,
        }


def save_model(path: Path, model: Model) -> None:
    """Write ``model`` to ``path`` (.npz)."""
    arrays: dict[str, np.ndarray] = {name: model._array(name) for name in _ARRAYS}
    arrays["header"] = np.array(json.dumps(model.header()))
    with open_atomic(path) as fh:
        np.savez(fh, allow_pickle=False, **arrays)


def load_model(path: Path) -> Model:
    """Read a model file; any problem is a :class:`ModelFileError` with a one-line message."""
    if not path.is_file():
        raise ModelFileError(f"{path}: no such model file")
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f"{path}: not an .npz model file (not a zip archive)")
    try:
        shapes = check_archive(path)
        missing = [n for n in ("header", *_ARRAYS) if n not in shapes]
        if missing:
            raise ModelFileError(f"{path}: not an RNNPB model file (missing {', '.join(missing)})")
        with np.load(path, allow_pickle=False) as data:
            head = parse_json(str(data["header"]), path)
            if not isinstance(head, dict):
                raise ValueError("the header is not a JSON object")
            if head.get("format") != FORMAT:
                raise ValueError(f"format is {head.get('format')!r}, expected {FORMAT!r}")
            if head.get("version") != VERSION:
                raise ValueError(f"version {head.get('version')} is not supported (need {VERSION})")
            sizes, timing = Sizes(**head["sizes"]), Timing(**head["timing"])
            names = tuple(str(n) for n in head["names"])
            for name, shape in expected_shapes(sizes, timing, len(names)).items():
                if shapes[name] != shape:  # checked before the array is read
                    raise ValueError(f"array {name} has shape {shapes[name]}, expected {shape}")
            contents = {name: np.array(data[name]) for name in _ARRAYS}
        for name, arr in contents.items():
            if arr.dtype not in FLOAT_DTYPES:
                raise ValueError(f"array {name} has dtype {arr.dtype}, expected float32 or "
                                 "float64")
        dtype = contents["w21"].dtype
        params = Params(*(contents[n].astype(dtype) for n in ("w21", "b1", "w32", "b2")))
        return Model(
            params=params,
            sizes=sizes,
            timing=timing,
            hyper=Hyper(**head["hyper"]),
            names=names,
            pb=contents["pb"],
            y0=contents["y0"],
            demos=contents["demos"],
            iterations=int(head["iterations"]),
        )
    except ModelFileError:
        raise
    except PathError as exc:
        raise ModelFileError(f"{path}: damaged model header ({exc.message})") from None
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise ModelFileError(f"{path}: not a readable .npz model file ({exc})") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise ModelFileError(f"{path}: damaged model file ({exc})") from None


def check_archive(path: Path, max_bytes: int = MAX_MODEL_BYTES) -> dict[str, tuple[int, ...]]:
    """Read every member's ``.npy`` header before any array is loaded: plain (non-object)
    dtypes, a member size that matches its header, and at most ``max_bytes`` in all (a model
    whose header claims terabytes, or a zip bomb, is refused before anything is allocated)."""
    total, shapes = 0, {}
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            if not info.filename.endswith(".npy"):
                raise ModelFileError(f"{path}: unexpected member {info.filename!r}")
            with archive.open(info) as member:
                version = npformat.read_magic(member)
                read = npformat.read_array_header_1_0
                if version != (1, 0):
                    read = npformat.read_array_header_2_0
                shape, _, dtype = read(member, max_header_size=10_000)
                header_end = member.tell()
            if dtype.hasobject:
                raise ModelFileError(f"{path}: {info.filename} holds Python objects")
            nbytes = math.prod(shape) * dtype.itemsize
            total += nbytes
            if total > max_bytes:
                raise ModelFileError(
                    f"{path}: arrays of over {max_bytes} bytes (the limit); not loaded"
                )
            if info.file_size != header_end + nbytes:
                raise ModelFileError(f"{path}: {info.filename} does not match its header")
            shapes[info.filename.removesuffix(".npy")] = tuple(shape)
    return shapes


def load_demos(path: Path) -> tuple[tuple[str, ...], Array]:
    """Demonstrated joint trajectories (S, L, n_io), normalised to [0, 1], from CSV or .npz.

    CSV: a header row of joint columns (``q0,q1,...``) and optionally a ``sequence`` column
    naming the sequence of each row (rows in time order); without it the file is one
    sequence named after the file. ``.npz``: one (L, n_io) array per sequence. All
    sequences must have the same length and number of joints.
    """
    if not path.is_file():
        raise ModelFileError(f"{path}: no such demonstration file")
    try:
        named = _read_npz(path) if path.suffix == ".npz" else _read_csv(path)
        seqs = [np.asarray(s, dtype=float) for s in named.values()]
        if not seqs:
            raise ValueError("no sequences")
        shapes = {s.shape for s in seqs}
        if len(shapes) != 1 or seqs[0].ndim != 2 or seqs[0].shape[0] < 2:
            raise ValueError(f"sequences must be (steps >= 2, joints) of one shape, got {shapes}")
        arr = np.stack(seqs)
        if not np.all(np.isfinite(arr)) or arr.min() < 0.0 or arr.max() > 1.0:
            raise ValueError("joint values must be finite and normalised to [0, 1]")
    except PathError as exc:
        raise ModelFileError(str(exc)) from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise ModelFileError(f"{path}: {exc}") from None
    return tuple(named), arr


def _read_npz(path: Path) -> dict[str, Array]:
    check_archive(path)
    with np.load(path, allow_pickle=False) as data:
        named = {name: np.array(data[name]) for name in data.files}
    for name, arr in named.items():
        if arr.dtype.kind not in "iuf":
            raise ValueError(f"sequence {name} has dtype {arr.dtype}, expected numbers")
    return named


def _read_csv(path: Path) -> dict[str, Array]:
    text = read_bytes(path, MAX_MODEL_BYTES, "demonstration file").decode("utf-8")
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if len(lines) < 2:
        raise ValueError("expected a header row and at least one data row")
    header = [c.strip() for c in lines[0].split(",")]
    joints = [i for i, c in enumerate(header) if c != "sequence"]
    seq_col = header.index("sequence") if "sequence" in header else None
    rows: dict[str, list[list[float]]] = {}
    for lineno, line in enumerate(lines[1:], start=2):
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != len(header):
            raise ValueError(f"line {lineno}: {len(cells)} cells, header has {len(header)}")
        name = cells[seq_col] if seq_col is not None else path.stem
        try:
            rows.setdefault(name, []).append([float(cells[i]) for i in joints])
        except ValueError:
            raise ValueError(f"line {lineno}: not a number in {line!r}") from None
    return {name: np.asarray(r) for name, r in rows.items()}


def save_demos_csv(path: Path, names: tuple[str, ...], sequences: Array) -> None:
    """Write sequences (S, L, n_io) in the CSV format :func:`load_demos` reads."""
    n_io = sequences.shape[-1]
    lines = [",".join(["sequence"] + [f"q{i}" for i in range(n_io)])]
    for name, seq in zip(names, sequences, strict=True):
        lines += [",".join([name] + [f"{v:.6f}" for v in row]) for row in seq]
    write_atomic(path, "\n".join(lines) + "\n")
