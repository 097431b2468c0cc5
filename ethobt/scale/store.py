"""The shard store's file format: plain data in tagged JSON with a sha256 digest, never pickle.

A finished shard's result is one file ``KEY.json`` (docs/files.md): a header line
``{"format": "ethobt-shard", "version": 1, "key": KEY, "sha256": HEX, "bytes": N}``, then N
bytes of JSON whose sha256 is HEX. The data are ``None``, bools, ints, strs, finite floats,
lists and, tagged as ``{"$": TAG, ...}``: non-finite floats, tuples, dicts (any plain keys),
numpy arrays and scalars of plain dtypes (bool, integer, float, complex, str; bytes in base64)
and dataclasses of the types the caller names (``records``). Nothing in a file selects code:
a type is looked up in the caller's table, and a file naming another type, a damaged file, a
digest that does not match or a pickle (``KEY.pkl`` of an older ethobt, or planted) is refused
with a one-line :class:`~ethobt.base.errors.PathError` (exit 2).
"""

from __future__ import annotations

import base64
import dataclasses
import hashlib
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ethobt.base.bounded import loads, read_bytes
from ethobt.base.errors import PathError
from ethobt.base.fileio import write_atomic

FORMAT = "ethobt-shard"
VERSION = 1
MAX_SHARD_BYTES = 1 << 30  # 1 GiB: the 100-network experiment's shards are a few MiB
_PLAIN_KINDS = "biufcU"  # numpy dtype kinds stored: no objects, no datetimes, no voids
_FLOATS = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


class StoreFormatError(ValueError):
    """Why a stored document is not one this codec writes (becomes a PathError's message)."""


class Codec:
    """Encodes results to JSON-able data and back; ``records`` are the dataclasses allowed."""

    def __init__(self, records: Sequence[type] = ()) -> None:
        self.records = {cls.__qualname__: cls for cls in records}
        for name, cls in self.records.items():
            if not dataclasses.is_dataclass(cls):
                raise TypeError(f"{name} is not a dataclass; the shard store keeps plain data")

    def encode(self, value: object) -> object:
        """``value`` as JSON-able data; TypeError for anything this codec could not read back."""
        if value is None or isinstance(value, bool | int | str):
            return value
        if isinstance(value, np.ndarray | np.generic):
            return self._array(value)
        if isinstance(value, float):
            return value if math.isfinite(value) else {"$": "float", "v": repr(value)}
        if isinstance(value, list):
            return [self.encode(v) for v in value]
        if isinstance(value, tuple):
            return {"$": "tuple", "items": [self.encode(v) for v in value]}
        if isinstance(value, dict):
            return {"$": "dict", "items": [[self.encode(k), self.encode(v)] for k, v in
                                           value.items()]}
        cls = type(value)
        if self.records.get(cls.__qualname__) is cls and dataclasses.is_dataclass(value):
            fields = [[f.name, self.encode(getattr(value, f.name))]
                      for f in dataclasses.fields(value)]
            return {"$": "record", "type": cls.__qualname__, "fields": fields}
        raise TypeError(f"a shard result holds a {cls.__qualname__}, which the store cannot "
                        "keep (plain data, numpy arrays, or dataclasses passed as records)")

    def _array(self, value: np.ndarray | np.generic) -> dict[str, object]:
        arr = np.asarray(value)
        if arr.dtype.kind not in _PLAIN_KINDS:
            raise TypeError(f"a shard result holds an array of dtype {arr.dtype}")
        data = base64.b64encode(np.ascontiguousarray(arr).tobytes()).decode("ascii")
        tag = "scalar" if isinstance(value, np.generic) else "array"
        return {"$": tag, "dtype": arr.dtype.str, "shape": list(arr.shape), "data": data}

    def decode(self, data: object) -> Any:
        """The value :meth:`encode` gave ``data`` for; StoreFormatError for anything else."""
        if data is None or isinstance(data, bool | int | float | str):
            return data
        if isinstance(data, list):
            return [self.decode(v) for v in data]
        if not isinstance(data, dict) or not isinstance(data.get("$"), str):
            raise StoreFormatError(f"an untagged object {_short(data)}")
        tag = data["$"]
        if tag == "float" and data.get("v") in _FLOATS and len(data) == 2:
            return _FLOATS[data["v"]]
        if tag == "tuple":
            return tuple(self.decode(v) for v in _list(data, "items"))
        if tag == "dict":
            out = {}
            for key, item in (_pair(p) for p in _list(data, "items")):
                plain = self.decode(key)
                if isinstance(plain, list | dict | np.ndarray):
                    raise StoreFormatError("a dict key that is a list, a dict or an array")
                out[plain] = self.decode(item)
            return out
        if tag in ("array", "scalar"):
            arr = _read_array(data)
            return arr[()] if tag == "scalar" else arr
        if tag == "record":
            return self._record(data)
        raise StoreFormatError(f"an unknown tag {tag[:40]!r}")

    def _record(self, data: dict[str, Any]) -> object:
        name = data.get("type")
        cls = self.records.get(name) if isinstance(name, str) else None
        if cls is None:
            raise StoreFormatError(f"a record of type {str(name)[:60]!r}, which this run does "
                                   "not store")
        fields = dict(_pair(p) for p in _list(data, "fields"))
        names = {f.name for f in dataclasses.fields(cls)}
        if set(fields) != names:
            raise StoreFormatError(f"a {name} without the fields {sorted(names)}")
        try:
            return cls(**{k: self.decode(v) for k, v in fields.items()})
        except (TypeError, ValueError) as err:
            raise StoreFormatError(f"a {name} that does not build: {err}") from None


def _short(data: object) -> str:
    text = json.dumps(data)
    return text if len(text) <= 60 else text[:57] + "..."


def _list(data: dict[str, Any], name: str) -> list[Any]:
    value = data.get(name)
    if not isinstance(value, list):
        raise StoreFormatError(f"a {data['$']!r} whose {name!r} is not a list")
    return value


def _pair(item: object) -> tuple[Any, Any]:
    if not isinstance(item, list) or len(item) != 2:
        raise StoreFormatError(f"{_short(item)} where a pair belongs")
    return item[0], item[1]


def _read_array(data: dict[str, Any]) -> np.ndarray:
    dtype_text, shape, text = data.get("dtype"), data.get("shape"), data.get("data")
    if not (isinstance(dtype_text, str) and isinstance(text, str) and isinstance(shape, list)
            and all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape)):
        raise StoreFormatError("an array without a dtype, a shape of sizes and its data")
    try:
        dtype = np.dtype(dtype_text)
    except TypeError:
        raise StoreFormatError(f"an array of dtype {dtype_text[:40]!r}") from None
    if dtype.kind not in _PLAIN_KINDS or dtype.str != dtype_text:
        raise StoreFormatError(f"an array of dtype {dtype_text[:40]!r} (plain dtypes only)")
    if len(text) > 4 * (MAX_SHARD_BYTES // 3 + 1):
        raise StoreFormatError("an array larger than the store's limit")
    raw = base64.b64decode(text.encode("ascii"), validate=True)
    if len(raw) != math.prod(shape) * dtype.itemsize:
        raise StoreFormatError(f"an array whose {len(raw)} bytes do not make its shape {shape}")
    return np.frombuffer(raw, dtype=dtype).reshape(shape).copy()


def result_path(store: Path, key: str) -> Path:
    """Where shard ``key``'s result is kept."""
    return store / f"{key}.json"


def save(store: Path, key: str, result: object, codec: Codec) -> None:
    """Write shard ``key``'s result atomically (a kill leaves the old file or none)."""
    body = json.dumps(codec.encode(result), allow_nan=False, separators=(",", ":")).encode()
    head = {"format": FORMAT, "version": VERSION, "key": key, "bytes": len(body),
            "sha256": hashlib.sha256(body).hexdigest()}
    write_atomic(result_path(store, key), json.dumps(head).encode() + b"\n" + body)


def load(store: Path, key: str, codec: Codec) -> Any | None:
    """Shard ``key``'s stored result, or None if it has not finished; a PathError (one line,
    exit 2) for a file that is not one :func:`save` wrote for this key, or for a pickle."""
    planted = store / f"{key}.pkl"
    if planted.exists() or planted.is_symlink():
        raise PathError(planted, "a pickled shard result (an older ethobt's, or planted): ethobt "
                        "never unpickles; remove it and run again to compute the shard anew")
    path = result_path(store, key)
    if not (path.exists() or path.is_symlink()):
        return None
    raw = read_bytes(path, MAX_SHARD_BYTES, "shard result")
    try:
        return codec.decode(_body(raw, key))
    except (StoreFormatError, ValueError, RecursionError) as err:
        raise PathError(path, f"not a shard result of this run ({err}); remove it and run "
                        "again to compute the shard anew") from None


def _body(raw: bytes, key: str) -> object:
    """The checked JSON document after the header line."""
    head_bytes, newline, body = raw.partition(b"\n")
    if not newline:
        raise StoreFormatError("no header line")
    head = loads(head_bytes.decode("utf-8"))
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        raise StoreFormatError(f"the header does not say format {FORMAT!r}")
    if head.get("version") != VERSION:
        raise StoreFormatError(f"version {str(head.get('version'))[:20]} (this ethobt reads "
                               f"{VERSION})")
    if head.get("key") != key:
        raise StoreFormatError(f"the header names another shard, {str(head.get('key'))[:60]!r}")
    if head.get("bytes") != len(body):
        raise StoreFormatError(f"{len(body)} bytes of data where the header says "
                               f"{str(head.get('bytes'))[:20]}")
    if head.get("sha256") != hashlib.sha256(body).hexdigest():
        raise StoreFormatError("its data do not match the header's sha256 digest")
    return loads(body.decode("utf-8"))
