"""Map a task over shards on local processes or a Ray cluster, with retry and resume.

An experiment that outgrows one process splits its work into shards (groups of networks,
seeds, methods x worlds) and calls :func:`run_shards`. Each shard's result is written to a
store folder as soon as it is known, one file per shard key, so a run that is killed
resumes where it stopped: shards with a stored result are loaded, not run again. A shard
whose process dies or whose task raises is run again, up to ``retries`` more times.

Backends (docs/scaling.md):

* ``inline``: the shards one after another in this process (tests, debugging); a task
  that raises is retried, a crash ends the run.
* ``local`` (default): at most ``jobs`` forked processes at a time, one per shard.
* ``ray``: one Ray task per shard (``pip install 'ethobt[ray]'``), on the cluster at
  ``address`` or on a Ray instance started here; the task, its specs and its results must
  be picklable, and on a cluster the task's module must be importable on every node.

A task may call :func:`report_progress`; on the inline and local backends the caller's
``on_progress`` sees it (a progress bar over shards that take an hour each).

The result list is in the order of the specs whatever the backend, so the merged tables
and figures are the same; a task that is deterministic in its spec gives the same numbers
on every backend.
"""

from __future__ import annotations

import multiprocessing
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any, Generic, TypeVar

from ethobt.scale import store as shard_store
from ethobt.scale.store import Codec

S = TypeVar("S")
R = TypeVar("R")

BACKENDS = ("local", "ray", "inline")


#: Where :func:`report_progress` sends in this process: set while a shard's task runs.
_reporter: Callable[[float], None] | None = None

#: A shard's progress is passed on when it has grown by this fraction of its work.
PROGRESS_STEP = 0.001


def report_progress(done: float) -> None:
    """A shard's task says which fraction (0..1) of its work is done. On the inline and
    local backends this reaches ``on_progress(key, done)`` of :func:`run_shards` (every
    PROGRESS_STEP at most); on Ray and outside a shard it is dropped."""
    if _reporter is not None:
        _reporter(done)


@contextmanager
def _reporting(send: Callable[[float], None]) -> Iterator[None]:
    """Route :func:`report_progress` to ``send``, thinned to steps of PROGRESS_STEP."""
    global _reporter
    last = -1.0

    def thinned(done: float) -> None:
        nonlocal last
        if done - last >= PROGRESS_STEP or (done >= 1.0 > last):
            last = done
            send(done)

    saved, _reporter = _reporter, thinned
    try:
        yield
    finally:
        _reporter = saved


class ShardError(RuntimeError):
    """A shard failed on every try; the message names the shard and the last failure."""


def load_result(store: Path, key: str, codec: Codec | None = None) -> Any | None:
    """The stored result of shard ``key`` (None if it has not finished); a file that is not
    one :func:`save_result` wrote is refused (:mod:`ethobt.scale.store`)."""
    return shard_store.load(store, key, codec or Codec())


def save_result(store: Path, key: str, result: object, codec: Codec | None = None) -> None:
    """Store shard ``key``'s result atomically (a kill leaves the old file or none)."""
    shard_store.save(store, key, result, codec or Codec())


def default_jobs() -> int:
    """Concurrent local shard processes: the usable cores."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, cores or 1)


def run_shards(
    task: Callable[[S], R],
    specs: Sequence[S],
    keys: Sequence[str],
    *,
    backend: str = "local",
    jobs: int | None = None,
    address: str | None = None,
    retries: int = 2,
    store: Path | None = None,
    on_done: Callable[[str, R], None] | None = None,
    on_progress: Callable[[str, float], None] | None = None,
    records: Sequence[type] = (),
) -> list[R]:
    """``[task(spec) for spec in specs]``, each spec a shard named by its key (unique, usable
    as a file name); finished shards found in ``store`` are loaded instead of run.

    ``on_done(key, result)`` is called once per shard as it finishes (loaded ones first);
    ``on_progress(key, done)`` whenever a running shard's task calls :func:`report_progress`.
    Results are stored as data (:mod:`ethobt.scale.store`): ``records`` names the dataclasses
    they may hold.
    Raises :class:`ShardError` when a shard fails ``retries + 1`` times, ValueError on a
    bad backend or on duplicate keys.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
    if len(keys) != len(specs) or len(set(keys)) != len(keys):
        raise ValueError("every shard needs its own key")
    results: dict[str, R] = {}
    codec = Codec(records)
    with tempfile.TemporaryDirectory(prefix="ethobt-shards-") as scratch:
        folder = Path(scratch) if store is None else store
        folder.mkdir(parents=True, exist_ok=True)

        def finish(key: str, result: R, stored: bool = False) -> None:
            if not stored:
                save_result(folder, key, result, codec)
            results[key] = result
            if on_done is not None:
                on_done(key, result)

        todo = []
        for key, spec in zip(keys, specs, strict=True):
            found = load_result(folder, key, codec) if store is not None else None
            if found is not None:
                finish(key, found, stored=True)
            else:
                todo.append((key, spec))
        progress = on_progress or (lambda key, done: None)
        if backend == "inline":
            for key, spec in todo:
                with _reporting(partial(progress, key)):
                    result = _inline(task, spec, key, retries)
                finish(key, result)
        elif backend == "local":
            _run_local(task, todo, jobs or default_jobs(), retries, (folder, codec), finish,
                       progress)
        else:
            _run_ray(task, todo, address, retries, finish)
    return [results[key] for key in keys]


def _inline(task: Callable[[S], R], spec: S, key: str, retries: int) -> R:
    tries = 0
    while True:
        try:
            return task(spec)
        except Exception as exc:  # retried, then reported with the shard's key
            tries += 1
            if tries > retries:
                message = f"{type(exc).__name__}: {exc}"
                raise ShardError(f"shard {key} failed {tries} times: {message}") from exc


def _child(
    task: Callable[[S], R], spec: S, key: str, place: tuple[Path, Codec], conn: Connection
) -> None:
    """A forked shard process: run the task, store its result, send its progress as it goes
    and then ``(DONE, None)`` or ``(DONE, the error in one line)``."""
    try:
        with _reporting(lambda done: conn.send((_PROGRESS, done))):
            save_result(place[0], key, task(spec), place[1])
        conn.send((_DONE, None))
    except BaseException as exc:  # reported to the parent in one line
        conn.send((_DONE, f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


_PROGRESS, _DONE = "progress", "done"


@dataclass
class _Running(Generic[S]):
    """A shard process of the local backend and what it has said so far."""

    key: str
    spec: S
    tries: int
    conn: Connection
    process: BaseProcess
    answered: bool = False
    error: str | None = None

    def read(self, progress: Callable[[str, float], None]) -> None:
        """One message: progress is passed on, the final answer kept (EOF: it died)."""
        try:
            kind, value = self.conn.recv()
        except EOFError:  # it died before it could say
            self.process.join()
            kind, value = _DONE, f"its process ended with status {self.process.exitcode}"
        if kind == _PROGRESS:
            progress(self.key, value)
        else:
            self.answered, self.error = True, value


def _run_local(
    task: Callable[[S], R],
    todo: list[tuple[str, S]],
    jobs: int,
    retries: int,
    place: tuple[Path, Codec],
    finish: Callable[..., None],
    progress: Callable[[str, float], None],
) -> None:
    """At most ``jobs`` forked shard processes at a time; a dead or failed one is rerun."""
    context = multiprocessing.get_context("fork")
    queue = [(key, spec, 0) for key, spec in todo]
    running: dict[Any, _Running[S]] = {}
    try:
        while queue or running:
            while queue and len(running) < jobs:
                key, spec, tries = queue.pop(0)
                ours, theirs = context.Pipe(duplex=False)
                proc = context.Process(target=_child, args=(task, spec, key, place, theirs))
                proc.start()
                theirs.close()
                running[proc.sentinel] = _Running(key, spec, tries, ours, proc)
            talking = {r.conn: r for r in running.values() if not r.answered}
            for ready in wait([*running, *talking]):
                if ready in talking:
                    if not talking[ready].answered:
                        talking[ready].read(progress)
                    continue
                shard = running.pop(ready)
                shard.process.join()
                while not shard.answered:
                    shard.read(progress)
                shard.conn.close()
                if shard.error is None:
                    finish(shard.key, load_result(place[0], shard.key, place[1]), stored=True)
                elif shard.tries < retries:
                    queue.append((shard.key, shard.spec, shard.tries + 1))
                else:
                    raise ShardError(f"shard {shard.key} failed {retries + 1} times: "
                                     f"{shard.error}")
    finally:
        for shard in running.values():
            shard.process.kill()
            shard.process.join()
            shard.conn.close()


def _run_ray(
    task: Callable[[S], R],
    todo: list[tuple[str, S]],
    address: str | None,
    retries: int,
    finish: Callable[..., None],
) -> None:
    """One Ray task per shard; Ray reruns a task whose worker died or that raised."""
    try:
        import ray
    except ImportError as exc:
        raise ShardError("--backend ray needs Ray: pip install 'ethobt[ray]'") from exc
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=True)(task)
    pending = {remote.remote(spec): key for key, spec in todo}
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        key = pending.pop(done[0])
        try:
            result = ray.get(done[0])
        except Exception as exc:  # RayTaskError, WorkerCrashedError: retries are spent
            for ref in pending:
                ray.cancel(ref)
            raise ShardError(f"shard {key} failed {retries + 1} times: {exc}") from exc
        finish(key, result)
