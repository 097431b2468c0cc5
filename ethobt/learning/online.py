"""Learning while a task runs (Fig. 5 of the ASM paper in a running task): ``run --learn``.

The task runs as *instances*, one attempt at its goal each, through the one tick loop. In a
simulator the next instance starts from the world's next start (the simulator stands in for
the person who puts the next box down); on a robot (a world with no named starts) a process
runs one instance, and the learner and the record below live on in ``TASK.ltm.json``.

- ``--learn SBM``: the SBM's learned DBMs (Fig. 8, grown from the LTM) are compiled in, so it
  *exploits* them where one is released and *explores* (the learner picks an AP) where none is
  (Fig. 5). The LTM is updated at the end of every instance ("whenever a learning episode is
  completed", Sec. 3), and the learned DBMs follow it.
- ``--learn-ap NAME``: instances *explore* (the learner picks the AP's primitives) until the
  learner has a greedy policy (Fig. 7), then *exploit* it.

An instance that fails while exploiting is followed by one that explores the file as read from
the same start, so a wrong result cannot lock learning out. **The check before writing needs no
reset**: a learned result is written only after it alone (no exploring choice) reached the goal
in ``confirm`` instances in a row, counted since it last changed (docs/online-learning.md).
Writes happen at safe points only, the end of an instance (the learned SBM's goal, or its
end), through :func:`ethobt.learning.saved.save`, the one transaction of ``ethobt learn``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from ethobt.dsl import registry
from ethobt.dsl.loading import LoadedTask, load_task
from ethobt.dsl.world import World
from ethobt.dsl.yamlio.edit import apply_edits
from ethobt.learning.online_targets import ApTarget, Learned, SbmTarget, Shape, Target
from ethobt.learning.results import LearnRun
from ethobt.learning.saved import ltm_path, read_online, read_state, save


@dataclass(frozen=True)
class Instance:
    """One attempt at the goal within the run."""

    number: int
    start: str | None
    mode: str  # "exploit": with the learned result; "explore": the file as read
    success: bool
    reason: str
    primitives: int
    explored: int  # the learner's choices (0: the learned result alone)
    total: int  # primitives of the whole run so far, this instance's included
    record: int  # goals in a row of the learned result after this instance
    cut: bool = False  # cut short by the run's budget (says nothing about the result)


@dataclass(frozen=True)
class Write:
    """One write-back of the task file, at the end of instance ``instance``."""

    instance: int
    total: int  # primitives of the run when it was written
    shape: Shape


@dataclass
class Record:
    """The reset-free check before writing: goals in a row of one learned result, alone."""

    shape: Shape | None = None  # the learned result counted
    goals: int = 0
    written: Shape | None = None  # what the last write put into the file
    instances: int = 0  # instances so far, over every run on this file

    def to_json(self) -> dict[str, object]:
        return {
            "shape": self.shape,
            "goals": self.goals,
            "written": self.written,
            "instances": self.instances,
        }

    @classmethod
    def from_json(cls, data: object) -> Record:
        if not isinstance(data, dict):
            return cls()
        shape, written = data.get("shape"), data.get("written")
        return cls(
            shape if isinstance(shape, list) else None,
            int(data.get("goals", 0)),
            written if isinstance(written, list) else None,
            int(data.get("instances", 0)),
        )


@dataclass
class OnlineRun:
    """What ``run --learn`` did: its instances and writes, and the record at the end."""

    key: str
    confirm: int
    instances: list[Instance] = field(default_factory=list)
    writes: list[Write] = field(default_factory=list)
    record: Record = field(default_factory=Record)

    @property
    def primitives(self) -> int:
        return self.instances[-1].total if self.instances else 0


OnInstance = Callable[[Instance, OnlineRun], None]


def confirm_count(loaded: LoadedTask, starts: tuple[str, ...]) -> int:
    """Goals in a row a learned result needs before it is written: as many as the offline
    check has runs (``learning.check_seeds`` per start; a robot has one start, where it is)."""
    return loaded.task.learning.check_seeds * max(1, len(starts))


def learn_online(
    loaded: LoadedTask,
    world: World,
    *,
    sbm: str | None = None,
    ap: str | None = None,
    budget: int,
    seed: int = 0,
    starts: Sequence[str] | None = None,
    confirm: int | None = None,
    on_instance: OnInstance | None = None,
) -> OnlineRun:
    """Run the task for ``budget`` primitives, learning ``sbm`` or ``ap`` while it runs, and
    write what is learned into the task file once the record confirms it. Instances take
    ``starts`` in turn (default: the SBM's ``learn.starts``, else every start of the world)."""
    key = f"sbm:{sbm}" if sbm is not None else f"ap:{ap}"
    resume = key in read_state(ltm_path(loaded.path))  # a robot's learner lives on
    target: Target
    if sbm is not None:
        target = SbmTarget(loaded, world, sbm, seed, resume)
    else:
        assert ap is not None
        target = ApTarget(loaded, world, ap, seed, resume)
    declared = tuple(registry.world(loaded.task.world.backend).starts)
    if starts is None:
        starts = tuple(s for s in target.starts if s in declared) or declared
    starts = tuple(starts)
    run = OnlineRun(key, confirm or confirm_count(loaded, starts))
    run.record = Record.from_json(read_online(ltm_path(loaded.path)).get(key))
    exploiting: Shape | None = None
    failed_exploit = False
    total, turn = 0, run.record.instances
    start: str | None = None
    while total < budget:
        learned = target.learned()
        shape = None if learned is None else learned.shape
        if shape != exploiting or not run.instances:
            target.exploit(loaded, learned)
            exploiting = shape
            if shape != run.record.shape:  # a changed result: its record starts again
                run.record.shape, run.record.goals = shape, 0
        exploit = exploiting is not None and not failed_exploit
        number = run.record.instances
        if starts and not failed_exploit:  # after a failure, explore where it failed
            start, turn = starts[turn % len(starts)], turn + 1
        limit = min(loaded.task.learning.max_steps, budget - total)
        episode = target.instance(exploit, seed * 1000 + number, start, limit)
        total += episode.primitives
        run.record.instances += 1
        alone = exploit and episode.success and episode.steps == 0
        run.record.goals = run.record.goals + 1 if alone else 0
        failed_exploit = exploit and not episode.success
        done = Instance(
            number,
            start,
            "exploit" if exploit else "explore",
            episode.success,
            episode.reason,
            episode.primitives,
            episode.steps,
            total,
            run.record.goals,
            not episode.success and limit < loaded.task.learning.max_steps,
        )
        run.instances.append(done)
        loaded = _safe_point(loaded, target, run, learned if alone else None)
        if on_instance is not None:
            on_instance(done, run)
        if not starts:  # a robot: nothing puts it back, the next run goes on from here
            break
    return run


def _safe_point(
    loaded: LoadedTask, target: Target, run: OnlineRun, confirmed: Learned | None
) -> LoadedTask:
    """The end of an instance: save the learner and the record, and write the learned result
    into the task file if its record reached ``confirm`` and the file lacks it (one
    transaction). Returns the task as it now is on disk."""
    record = run.record
    write = (
        confirmed is not None and record.goals >= run.confirm and confirmed.shape != record.written
    )
    edits = confirmed.edits(loaded) if write and confirmed is not None else []
    text = apply_edits(loaded.document, edits) if edits else loaded.document.text
    if write:
        record.written = record.shape
    result = LearnRun(run.key, target.learner, [], edits, text)
    save(loaded, result, {**read_online(ltm_path(loaded.path)), run.key: record.to_json()})
    if not write or confirmed is None:
        return loaded
    run.writes.append(Write(run.instances[-1].number, run.primitives, confirmed.shape))
    fresh = load_task(loaded.path, loaded.task.world.backend)
    target.rebase(fresh)
    target.exploit(fresh, confirmed)
    return fresh
