"""Batched experiments: the episodes of independent seeds and starts run as one batch.

An experiment stays the sequential code it is (learn an AP, check it, run the result), one
job per seed and start; :func:`map_jobs` runs its jobs in threads of one process, and every
episode a job asks for through :func:`run_episode` or :func:`run_many` joins a batch
(:class:`~ethobt.learning.batch_lane.Lane`) with the episodes the other jobs ask for at the
same time. The driver ticks the batch only while every job waits for an episode, so the
jobs take turns and never run at once. Learner state (LTM graph, Q tables) stays in each
job; only worlds and the evaluation of eqs. (1)-(5) are shared. Every episode gives, bit
for bit, what ``interp.run`` gives for it, so results, tables and learned files are those
of the one-at-a-time path (tests/test_batched_experiments.py; docs/scaling.md).

Episodes batch only on a world made :func:`batchable` (a single world that also says how
to build its batched form). Anything else (a world with no batched form, ``seed=None``, no
named start, a replaced pattern that reduces drives unlike the task's) runs one at a time,
in the job, as before, and so do the episodes of a task with fewer than :data:`MIN_BATCH`
running and waiting. Outside :func:`map_jobs`, :func:`run_many` still batches its own
episodes (a check's every start and check seed at once) by the same rule.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from pydantic import BaseModel

from ethobt.dsl import registry
from ethobt.dsl.registry import ActionPattern
from ethobt.dsl.world import Percepts, Primitive, World
from ethobt.engine.batch_run import BATCH_WORLDS, BatchWorldKind
from ethobt.engine.interpreter import Explorer, Interpreter
from ethobt.engine.observers import Observer, RunResult
from ethobt.engine.settings import RunSettings
from ethobt.learning.batch_lane import Lane, Request

J = TypeVar("J")
R = TypeVar("R")

#: Slots of a new lane: twice the episodes waiting for it, within these bounds.
LANE_SLOTS = (32, 2048)
#: Fewer episodes of one task than this (running and waiting) run alone: a batch tick costs
#: about as much as this many single ticks (measured: docs/scaling.md, "Batched experiments").
MIN_BATCH = 128


class BatchableWorld:
    """A single world that also says how to build its batched form; as a world it is the
    single one (every call goes to it), so code that runs it directly is unchanged."""

    def __init__(self, world: World, kind: BatchWorldKind, params: BaseModel | None) -> None:
        self.inner = world
        self.kind = kind
        self.params = params
        self.primitives: Mapping[str, Primitive] = world.primitives

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        return self.inner.reset(seed=seed, start=start)

    def act(self, primitive: str) -> Percepts:
        return self.inner.act(primitive)

    def close(self) -> None:
        self.inner.close()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def batchable(world: World, settings: RunSettings) -> World:
    """``world`` (built as ``settings`` say) marked for batched episodes, where its backend
    has a batched form and no caller parameter (``settings.extra``) changes it."""
    kind = BATCH_WORLDS.get(settings.backend)
    if kind is None or settings.extra:
        return world
    return BatchableWorld(world, kind, settings.world_params)


def run_episode(
    interp: Interpreter,
    world: World,
    *,
    seed: int,
    start: str | None,
    max_steps: int | None = None,
    explorer: Explorer | None = None,
    patterns: Mapping[str, ActionPattern] | None = None,
    until: Sequence[str] | None = None,
    observers: Sequence[Observer] = (),
) -> RunResult:
    """``interp.run(world, ...)``, in the job's batch where it can join one."""
    req = Request(interp, world, seed, start, max_steps, explorer, patterns, until, observers)
    return run_many([req])[0]


def run_many(requests: Sequence[Request]) -> list[RunResult]:
    """Every request's episode, batched where it can be (see the module docstring); in the
    order given. An episode's error is raised after all of them ran."""
    batch = [r for r in requests if _joins(r)]
    for r in requests:
        if r not in batch:
            _alone(r)
    if batch:
        pool: Pool | None = getattr(_here, "pool", None)
        if pool is None:
            Pool().run_now(batch)
        else:
            pool.submit(batch)
    for r in requests:
        if r.error is not None:
            raise r.error
    out = [r.result for r in requests]
    assert all(r is not None for r in out)
    return out  # type: ignore[return-value]


def map_jobs(fn: Callable[[J], R], jobs: Sequence[J]) -> list[R]:
    """``[fn(job) for job in jobs]``, each job in its own thread, their episodes batched
    together; the first job's error (in job order) is raised after every job ended."""
    pool = Pool()
    out: list[Any] = [None] * len(jobs)
    errors: list[BaseException | None] = [None] * len(jobs)

    def work(i: int, job: J) -> None:
        _here.pool = pool
        try:
            out[i] = fn(job)
        except BaseException as error:  # noqa: BLE001 - raised in the caller below
            errors[i] = error
        finally:
            pool.leave()

    pool.enter(len(jobs))
    threads = [threading.Thread(target=work, args=(i, j), daemon=True) for i, j in enumerate(jobs)]
    for t in threads:
        t.start()
    pool.drive()
    for t in threads:
        t.join()
    for error in errors:
        if error is not None:
            raise error
    return out


@dataclass(frozen=True)
class JobBatch(Generic[J, R]):
    """``map_jobs(fn, jobs)`` as one picklable task (a shard of ``ethobt.scale.shards``)."""

    fn: Callable[[J], R]

    def __call__(self, jobs: Sequence[J]) -> list[R]:
        return map_jobs(self.fn, jobs)


def in_batch() -> bool:
    """Whether this thread is a job of :func:`map_jobs` (its episodes join a batch)."""
    return getattr(_here, "pool", None) is not None


_here = threading.local()  # the pool of a job thread


def _joins(r: Request) -> bool:
    w = r.world
    if not isinstance(w, BatchableWorld) or r.seed is None or r.start is None:
        return False
    if r.start not in registry.world(r.interp.task.world.backend).starts:
        return False
    aps = r.interp.patterns  # the batch advances drives by the task's own patterns
    return all(
        name not in aps or dict(p.reduces) == dict(aps[name].reduces)
        for name, p in (r.patterns or {}).items()
    )


def _alone(r: Request) -> None:
    """The request's episode by the single loop (its error kept for its caller)."""
    try:
        r.result = r.interp.run(
            r.world, seed=r.seed, start=r.start, max_steps=r.max_steps,
            explorer=r.explorer, patterns=r.patterns, until=r.until, observers=r.observers,
        )  # fmt: skip
    except Exception as error:  # noqa: BLE001 - raised in the caller
        r.error = error


@dataclass(eq=False)
class _Submission:
    """Episodes one job waits for (``job``: a job thread, which runs again once they ended;
    else the driver's own)."""

    left: int
    job: bool = True
    ended: threading.Event = field(default_factory=threading.Event)


class Pool:
    """The lanes of one process's batched episodes, and the turn-taking of its jobs."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._queue: list[tuple[Request, _Submission]] = []
        self._running = 0  # jobs that run Python now (not waiting for episodes)
        self._lanes: dict[tuple[str, ...], list[Lane]] = {}
        self._owner: dict[int, _Submission] = {}
        self._keys: dict[int, tuple[Any, tuple[str, ...]]] = {}

    def enter(self, jobs: int) -> None:
        with self._cond:
            self._running += jobs

    def leave(self) -> None:
        with self._cond:
            self._running -= 1
            if not self._running:
                self._cond.notify()

    def submit(self, requests: Sequence[Request]) -> None:
        """From a job thread: queue ``requests`` and wait until all of them ended."""
        sub = _Submission(len(requests))
        with self._cond:
            self._queue.extend((r, sub) for r in requests)
            self._running -= 1
            if not self._running:
                self._cond.notify()
        sub.ended.wait()

    def run_now(self, requests: Sequence[Request]) -> None:
        """From the one thread there is: run ``requests`` as a batch, to their end."""
        sub = _Submission(len(requests), job=False)
        self._queue.extend((r, sub) for r in requests)
        self.drive()

    def drive(self) -> None:
        """Tick the lanes while every job waits; return when no job or episode is left."""
        while True:
            with self._cond:
                while self._running:
                    self._cond.wait()
                queue, self._queue = self._queue, []
            ended = self._admit(queue)
            # an idle lane is kept for the next episodes of its task (building one compiles
            # the task's evaluation, patterns and states anew)
            lanes = [ln for group in self._lanes.values() for ln in group if ln.busy.any()]
            if not lanes and not ended:
                return
            ended += [req for lane in lanes for req in lane.step()]
            woken = []
            for req in ended:
                sub = self._owner.pop(id(req))
                sub.left -= 1
                if not sub.left and sub.job:
                    woken.append(sub)
            if woken:
                with self._cond:
                    self._running += len(woken)
                for sub in woken:
                    sub.ended.set()

    def _admit(self, queue: list[tuple[Request, _Submission]]) -> list[Request]:
        """Queued requests into lanes of their task; those of a task with fewer than
        :data:`MIN_BATCH` episodes running and waiting run alone now (they are returned)."""
        waiting: dict[tuple[str, ...], list[Request]] = {}
        alone: list[Request] = []
        for req, sub in queue:
            self._owner[id(req)] = sub
            waiting.setdefault(self._key(req), []).append(req)
        for key, reqs in waiting.items():
            group = self._lanes.get(key, [])
            if sum(int(lane.busy.sum()) for lane in group) + len(reqs) < MIN_BATCH:
                for req in reqs:
                    _alone(req)
                alone += reqs
                continue
            self._lanes[key] = group
            while reqs:
                lane = next((ln for ln in group if ln.free), None)
                if lane is None:
                    lane = self._lane(reqs[0], len(reqs))
                    group.append(lane)
                take, reqs = reqs[: lane.free], reqs[lane.free :]
                lane.admit(take)
        return alone

    def _lane(self, req: Request, waiting: int) -> Lane:
        world = req.world
        assert isinstance(world, BatchableWorld)
        low, high = LANE_SLOTS
        slots = min(high, max(low, 2 * waiting))
        batch = world.kind.build(world.primitives, world.params)
        return Lane(Interpreter(req.interp.task), batch, slots)  # type: ignore[arg-type]

    def _key(self, req: Request) -> tuple[str, ...]:
        """Episodes share a lane when their task, world parameters and primitives are equal."""
        task = req.interp.task
        got = self._keys.get(id(task))
        if got is None or got[0] is not task:
            world = req.world
            assert isinstance(world, BatchableWorld)
            params = "" if world.params is None else world.params.model_dump_json()
            key = (world.kind.name, repr(list(world.primitives.items())), params,
                   task.model_dump_json())  # fmt: skip
            got = self._keys[id(task)] = (task, key)
        return got[1]
