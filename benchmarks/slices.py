"""Slices of the learning benchmarks a reviewer can rerun: a seed range and one record per run.

``--first-seed N --seeds K`` picks seeds N..N+K-1; ``--json FILE`` writes every run as one
JSON record (``method, ap, sbm, seed, start, trials, successes, primitives, succeeded`` and
what the benchmark adds), so that a slice can be checked or merged without the Markdown.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ethobt.base.fileio import write_atomic

#: The fields every record has (None where a field does not apply to that run).
FIELDS = ("method", "ap", "sbm", "seed", "start", "trials", "successes", "primitives", "succeeded")


def add_options(parser: argparse.ArgumentParser, seeds: int) -> None:
    parser.add_argument("--first-seed", type=int, default=0, help="first seed of the slice")
    parser.add_argument("--seeds", type=int, default=seeds, help="seeds from --first-seed")
    parser.add_argument("--json", type=Path, default=None, help="write one record per run here")


def seed_range(args: argparse.Namespace) -> range:
    return range(args.first_seed, args.first_seed + args.seeds)


def seeds_text(seeds: range) -> str:
    return f"seeds {seeds.start}–{seeds.stop - 1}"


def record(**fields: Any) -> dict[str, Any]:
    """One run's record: the common fields first (None if absent), then the rest."""
    return {**{f: fields.pop(f, None) for f in FIELDS}, **fields}


def write_records(path: Path | None, records: Iterable[dict[str, Any]]) -> None:
    """The records as one JSON document ``{"records": [...]}``, written atomically."""
    if path is not None:
        rows = list(records)
        write_atomic(path, json.dumps({"records": rows}, indent=1, allow_nan=False) + "\n")
        print(f"wrote {len(rows)} records to {path}")
