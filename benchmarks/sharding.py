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
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from ethobt.learning.batched import JobBatch
from ethobt.scale.shards import BACKENDS, default_jobs, run_shards

ROOT = Path(__file__).resolve().parent.parent

J = TypeVar("J")
R = TypeVar("R")

#: Batched shards per worker: a worker that ends its shard early takes another, since jobs
#: differ much in length (to the stopping rule, SPRL took 11 episodes on average, Dyna-Q 30,
#: in learn_reliability's slice); with one shard per worker, one worker idled while the other
#: ran on (docs/scaling.md).
SHARDS_PER_WORKER = 4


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


def add_batch_options(parser: argparse.ArgumentParser) -> None:
    """``--one-at-a-time`` (the episodes one after another, as before batching) and
    ``--compare`` (both, in one run: the wall-time ratio and whether the outputs agree)."""
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--one-at-a-time", action="store_true",
                      help="run every episode alone (default: a shard's episodes as one batch)")
    mode.add_argument("--compare", action="store_true",
                      help="run one at a time, then batched; print the ratio and MET/MISSED")


def by_mode(
    args: argparse.Namespace,
    run: Callable[[bool], R],
    output: Callable[[R], str],
    target: float,
    name: str,
) -> R:
    """``run(batched)`` as the command line asks; with ``--compare`` both modes, one at a
    time first, each on a fresh store, then the wall-time ratio against ``target``, MET or
    MISSED, and whether ``output`` of the two agrees (the batched result is returned)."""
    if not args.compare:
        return run(not args.one_at_a_time)
    store, times, outs = args.store, [], []
    with tempfile.TemporaryDirectory() as folder:
        for batched in (False, True):
            args.store = Path(folder) / ("batched" if batched else "one-at-a-time")
            clock = time.perf_counter()
            outs.append(run(batched))
            times.append(time.perf_counter() - clock)
    args.store = store
    ratio, same = times[0] / times[1], output(outs[0]) == output(outs[1])
    print(
        f"{'MET   ' if ratio >= target and same else 'MISSED'}  {name}: one at a time "
        f"{times[0]:.1f} s, batched {times[1]:.1f} s, ratio {ratio:.2f} (target >= {target:g}); "
        f"outputs identical: {'yes' if same else 'NO'}"
    )
    return outs[1]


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

    def map(
        self, what: str, name: str, fn: Callable[[J], R], jobs: Sequence[J], batched: bool = False
    ) -> list[R]:
        """``[fn(job) for job in jobs]`` as shards named ``name-<job fields>-<files hash>``;
        ``batched``: as :data:`SHARDS_PER_WORKER` shards per worker (``--jobs``; one inline),
        each running its jobs' episodes as one batch (:func:`ethobt.learning.batched.map_jobs`),
        named by a hash of its jobs. Either way the results are in the order of ``jobs``."""
        a = self.args
        if not batched:
            task = self.bar.add_task(what, total=len(jobs))
            return run_shards(
                fn, jobs, [job_key(name, j, self.files) for j in jobs], backend=a.backend,
                jobs=a.jobs, address=a.address, retries=a.retries, store=a.store,
                on_done=lambda *_: self.bar.advance(task),
            )  # fmt: skip
        workers = a.jobs or default_jobs()
        k = 1 if a.backend == "inline" else min(len(jobs), SHARDS_PER_WORKER * workers)
        chunks = [list(jobs[i::k]) for i in range(k)]  # interleaved: alike jobs spread out
        keys = [job_key(f"{name}-batch", hashlib.sha256(repr(c).encode()).hexdigest()[:12],
                        self.files) for c in chunks]  # fmt: skip
        task = self.bar.add_task(f"{what} (batched)", total=len(chunks))
        parts = run_shards(
            JobBatch(fn), chunks, keys, backend=a.backend, jobs=a.jobs, address=a.address,
            retries=a.retries, store=a.store, on_done=lambda *_: self.bar.advance(task),
        )
        out: list[Any] = [None] * len(jobs)
        for i, part in enumerate(parts):
            out[i::k] = part
        return out
