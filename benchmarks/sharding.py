"""The benchmarks' experiments as shards of ``ethobt.scale.shards.run_shards`` (docs/scaling.md).

A benchmark maps a job function over its jobs (seeds, methods, starts ...); each job is one
shard, keyed by its fields and a hash of the input files, so that a killed run resumes from
``--store`` and a changed task file never reuses a stale result. The same command line on
every benchmark: ``--backend local|ray|inline``, ``--address``, ``--jobs``, ``--retries``,
``--store``. The key does not know the code: after changing the code, remove the store
(or pass another) to measure anew.
"""

from __future__ import annotations

import argparse
import hashlib
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from ethobt.scale.shards import BACKENDS, run_shards

ROOT = Path(__file__).resolve().parent.parent

J = TypeVar("J")
R = TypeVar("R")


def add_options(parser: argparse.ArgumentParser, store: str) -> None:
    """The shard options, with ``results/<store>`` as the default store."""
    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help="local processes, a Ray cluster (ray) or this process (inline)")
    parser.add_argument("--address", default=None, help="Ray cluster (default: start Ray here)")
    parser.add_argument("--jobs", "--workers", type=int, default=None,
                        help="concurrent local shards (default: the cores)")
    parser.add_argument("--retries", type=int, default=2)
    parser.add_argument("--store", type=Path, default=ROOT / "results" / store,
                        help="finished shards; a rerun loads them (remove it after a code change)")


def digest(*paths: Path) -> str:
    """A short hash of the files a benchmark's results depend on."""
    h = hashlib.sha256()
    for path in paths:
        h.update(path.read_bytes())
    return h.hexdigest()[:10]


def job_key(name: str, job: Any, files: str) -> str:
    """A shard's key: the experiment's name, every field of its job, the files' hash."""
    fields = job if isinstance(job, tuple) else (job,)
    return "-".join([name, *map(str, fields), files])


class Shards:
    """Runs a benchmark's job lists on the backend its command line chose, with a progress
    bar per list."""

    def __init__(self, args: argparse.Namespace, files: str) -> None:
        self.args = args
        self.files = files
        if args.backend == "ray":  # Ray workers import the benchmark's jobs from the checkout
            os.environ["PYTHONPATH"] = os.pathsep.join(
                p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p
            )
        columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                   TimeElapsedColumn())
        self.bar = Progress(*columns)

    def __enter__(self) -> Shards:
        self.bar.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.bar.__exit__(None, None, None)

    def map(self, what: str, name: str, fn: Callable[[J], R], jobs: Sequence[J]) -> list[R]:
        """``[fn(job) for job in jobs]`` as shards named ``name-<job fields>-<files hash>``."""
        task = self.bar.add_task(what, total=len(jobs))
        a = self.args
        return run_shards(
            fn, jobs, [job_key(name, j, self.files) for j in jobs], backend=a.backend,
            jobs=a.jobs, address=a.address, retries=a.retries, store=a.store,
            on_done=lambda *_: self.bar.advance(task),
        )
