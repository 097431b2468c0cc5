"""What ``run --learn`` learns: an SBM's DBM sequence or an action pattern, one instance at a time.

A target runs one instance of the task, *exploiting* its learned result (compiled in) or
*exploring* the file as read, always through the one tick loop and the learning hooks of
:mod:`ethobt.learning.episodes`; and it says what it has learned so far (a shape, to tell
results apart, and the edits that would write it into a file). See :mod:`ethobt.learning.online`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

from ethobt.base.errors import InvalidInput
from ethobt.dsl.loading import LoadedTask
from ethobt.dsl.world import World
from ethobt.dsl.yamlio.edit import Edit, apply_edits
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.kinds.policy import PolicyAP
from ethobt.learning.episodes import (
    Episode,
    PolicyTrial,
    SequenceExplorer,
    run_ap_episode,
)
from ethobt.learning.insert import grow_in_tree
from ethobt.learning.results import load_text
from ethobt.learning.runner import (
    _encoder,
    _find_dbm,
    alone,
    greedy_policy,
    learnable_sbm,
    prepare_learner,
    sbm_edits,
)
from ethobt.learning.sprl import Sprl
from ethobt.learning.states import NO_PF, subgoal
from ethobt.learning.tabular import Learner
from ethobt.learning.writeback import policy_edit

#: A learned result's shape (what tells two results apart, JSON-able) and its edits to a file.
Shape = list[list[str]]


@dataclass(frozen=True)
class Learned:
    shape: Shape
    edits: Callable[[LoadedTask], list[Edit]]


class Target(ABC):
    """The learner of one AP or SBM and how an instance of the task runs with it."""

    key: str
    learner: Learner
    starts: tuple[str, ...] = ()  # the starts its instances take in turn (a simulator)

    def __init__(self, world: World) -> None:
        self.world = world

    @abstractmethod
    def rebase(self, loaded: LoadedTask) -> None:
        """The file as read (again, after a write): what exploring instances run."""

    @abstractmethod
    def exploit(self, loaded: LoadedTask, learned: Learned | None) -> None:
        """From now on, exploiting instances run with ``learned`` (None: nothing learned)."""

    @abstractmethod
    def instance(self, exploit: bool, seed: int, start: str | None, limit: int) -> Episode:
        """One instance; ``Episode.steps`` counts the learner's choices (0: no exploring)."""

    @abstractmethod
    def learned(self) -> Learned | None:
        """What the learner has learned so far, or None."""


class SbmTarget(Target):
    """An SBM's DBM sequence (Sec. 5.5), the SBM alone as ``ethobt learn --sbm`` runs it:
    its learned DBMs are exploited where released, the learner explores where none is."""

    def __init__(self, loaded: LoadedTask, world: World, sbm: str, seed: int, resume: bool):
        super().__init__(world)
        spec = learnable_sbm(loaded.task, sbm, "sprl")
        assert spec.learn is not None and spec.goal is not None
        self.sbm, self.pfs, self.goal = sbm, list(spec.learn.pfs), spec.goal
        self.starts = tuple(spec.learn.starts)
        self.key = f"sbm:{sbm}"
        learner = prepare_learner(loaded, self.key, "sprl", list(spec.learn.aps), seed, resume)
        assert isinstance(learner, Sprl)
        self.learner = self.sprl = learner
        self.spec = loaded.task.learning
        self.rebase(loaded)

    def _interp(self, loaded: LoadedTask, text: str | None) -> Interpreter:
        task = loaded.task if text is None else load_text(loaded, text)
        return Interpreter(alone(task, self.sbm), loaded.path.parent)

    def rebase(self, loaded: LoadedTask) -> None:
        self.as_read = self.with_learned = self._interp(loaded, None)

    def exploit(self, loaded: LoadedTask, learned: Learned | None) -> None:
        if learned is None:
            self.with_learned = self.as_read
        else:
            self.with_learned = self._interp(
                loaded, apply_edits(loaded.document, learned.edits(loaded))
            )

    def instance(self, exploit: bool, seed: int, start: str | None, limit: int) -> Episode:
        interp = self.with_learned if exploit else self.as_read
        explorer = SequenceExplorer(
            interp, self.learner, self.sbm, self.pfs, self.spec.ap_max_steps
        )
        result = interp.run(  # as run_dbm_episode, but a goal reached without choices counts
            self.world,
            seed=seed,
            start=start,
            max_steps=limit,
            explorer=explorer,
            until=[self.goal],
            observers=[explorer],
        )
        return Episode(result.success, result.reason, explorer.choices, result.steps, 0.0)

    def learned(self) -> Learned | None:
        nodes = grow_in_tree(self.sprl.ltm, self.spec.threshold, usable=lambda s: s != NO_PF)
        if not nodes:
            return None
        shape = [[n.state, n.action, n.next_state] for n in nodes]
        return Learned(shape, lambda loaded: sbm_edits(loaded.task, self.sbm, nodes, self.learner))


class ApTarget(Target):
    """An action pattern (Sec. 5.4) inside the whole task: an exploring instance lets the
    learner pick the AP's primitives; an exploiting one runs its greedy policy (Fig. 7)."""

    def __init__(self, loaded: LoadedTask, world: World, ap: str, seed: int, resume: bool):
        super().__init__(world)
        task = loaded.task
        if ap not in task.action_patterns:
            known = ", ".join(task.action_patterns)
            raise InvalidInput(f"unknown action pattern '{ap}' (known: {known})")
        sbm, dbm = _find_dbm(task, ap)
        self.ap, self.encoder_name = ap, _encoder(task, ap)
        self.key = f"ap:{ap}"
        self.learner = prepare_learner(loaded, self.key, None, list(task.primitives), seed, resume)
        self.rebase(loaded)
        goal = [self.interp.signal_index[name] for name in subgoal(task, sbm, dbm)]
        self.encoder = self.interp.encoders[self.encoder_name]
        self.reduces = dict(task.action_patterns[ap].reduces)
        self.trial = PolicyTrial(
            ap, self.learner, self.encoder, goal, task.learning.hold, self.reduces
        )
        self.policy: PolicyAP | None = None

    def rebase(self, loaded: LoadedTask) -> None:
        self.interp = Interpreter(loaded.task, loaded.path.parent)

    def exploit(self, loaded: LoadedTask, learned: Learned | None) -> None:
        table = None if learned is None else dict((s, a) for s, a in learned.shape)
        self.policy = (
            None if table is None else PolicyAP(self.ap, self.encoder, table, None, self.reduces)
        )

    def instance(self, exploit: bool, seed: int, start: str | None, limit: int) -> Episode:
        if not exploit or self.policy is None:
            episode = run_ap_episode(
                self.interp, self.world, self.trial, seed=seed, start=start, max_steps=limit
            )
            return Episode(
                episode.success,
                episode.reason,
                self.trial.choices,
                episode.primitives,
                episode.seconds,
            )
        result = self.interp.run(
            self.world, seed=seed, start=start, max_steps=limit, patterns={self.ap: self.policy}
        )
        return Episode(result.success, result.reason, 0, result.steps, 0.0)

    def learned(self) -> Learned | None:
        table = greedy_policy(self.learner)
        if not table:
            return None
        edit = policy_edit(self.ap, self.encoder_name, table)
        return Learned([[s, a] for s, a in sorted(table.items())], lambda loaded: [edit])
