"""Learning episodes, run by the interpreter's one tick loop with the learner hooked in.

An action pattern (Sec. 5.4 of the ASM paper) is learned by putting a :class:`PolicyTrial` in
its place: the task runs as written, and whenever its DBM is selected the learner picks the
primitive. A DBM sequence (Sec. 5.5) is learned by a :class:`SequenceExplorer` on the explore
branch of Fig. 5: while the SBM has no active DBM, the learner picks the action pattern to run.
Both watch the loop as observers, so they see every tick, an interruption (another AP or SBM
takes over) and the end of the episode: its goal (success), a terminal percept of the world
(failure: ``terminated``) or the time bound (``truncated``; SPRL then leaves its model
untouched).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from ethobt.dsl.registry import Action
from ethobt.dsl.world import Percepts, World
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.observers import RunInfo, RunResult, TickRecord
from ethobt.engine.patterns import StateEncoder
from ethobt.learning.batched import run_episode
from ethobt.learning.ltm import GOAL
from ethobt.learning.states import PatternStates
from ethobt.learning.tabular import Learner, Outcome


@dataclass
class Episode:
    success: bool
    reason: str  # goal | max_steps | stopped | no_trial | a world terminal's reason
    steps: int  # primitives chosen by the learner (AP) or action patterns it ran (DBM sequence)
    primitives: int  # every primitive of the episode
    seconds: float


def _outcome(result: RunResult) -> Outcome:
    if result.success:
        return "goal"
    return "fail" if result.terminated else None


@dataclass
class _Pending:
    state: str
    action: str
    repeats: int = 1


@dataclass
class PolicyTrial:
    """An AP whose every primitive the learner picks (an observer, and an action pattern:
    :class:`~ethobt.dsl.registry.ActionPattern`).

    A chosen primitive is kept while the state stays the same, at most ``hold`` times; then
    the transition (s, a, s') goes to the learner. When another AP takes over with the AP's
    subgoal active (a signal of ``subgoal``), the transition is held back: it ends in the goal
    only if the AP is not selected again before the episode ends; if the task hands back to
    the AP (a push that lost the box the turn lined up at the edge of ``lined_up``), it ends in
    the state the AP is handed back in. When another AP takes over without the subgoal, the
    transition ends in the state the robot is in at that tick. The episode runs on to the
    task's goal, and succeeds only if the task does: a turn that lines the box up where it
    cannot be pushed teaches nothing.
    """

    name: str
    learner: Learner
    encoder: StateEncoder
    subgoal: Sequence[int]
    hold: int = 1
    reduces: Mapping[str, float] = field(default_factory=dict)
    choices: int = 0  # learner decisions this episode
    primitives: int = 0  # primitives this AP produced this episode
    _pending: _Pending | None = None
    _handed: _Pending | None = None  # handed over at the subgoal; the goal if never handed back

    def reset(self) -> None:
        pass

    def step(self, percepts: Percepts) -> Action:
        state = self.encoder.encode(percepts)
        self.primitives += 1
        handed, self._handed = self._handed, None
        if handed is not None:  # handed back: the subgoal did not hold
            self.learner.step(handed.state, handed.action, state, None)
        pending = self._pending
        if pending is not None:
            if state == pending.state and pending.repeats < self.hold:
                pending.repeats += 1
                return pending.action
            self.learner.step(pending.state, pending.action, state, None)
        action = self.learner.act(state)
        self._pending = _Pending(state, action)
        self.choices += 1
        return action

    def start(self, info: RunInfo) -> None:
        self._pending, self._handed, self.choices, self.primitives = None, None, 0, 0

    def tick(self, record: TickRecord) -> None:
        pending = self._pending
        if pending is None or record.ap == self.name:
            return
        if any(record.evaluation.signal(i) > 0.0 for i in self.subgoal):
            self._handed = pending
        else:
            following = self.encoder.encode(record.percepts)
            self.learner.step(pending.state, pending.action, following, None)
        self._pending = None

    def end(self, result: RunResult) -> None:
        _close(self.learner, self._pending or self._handed, result, self.choices)
        self._pending = self._handed = None


def _close(learner: Learner, pending: _Pending | None, result: RunResult, choices: int) -> None:
    """The last transition of an episode (into the goal or out of the arena), then its end.

    An episode in which the learner made no choice teaches nothing, and is closed as failed
    so that SPRL does not reinforce its paths again without new evidence.
    """
    outcome = _outcome(result)
    if pending is not None and outcome is not None:
        following = GOAL if outcome == "goal" else pending.state
        learner.step(pending.state, pending.action, following, outcome)
    learner.end_episode(result.success and choices > 0)


class SequenceExplorer:
    """The explore hook of Fig. 5 for one SBM: the learner picks an AP per PF-pattern state.

    The AP runs until the state changes or ``ap_max_steps`` primitives pass, then the learner
    sees (s, AP, s'). If the SBM's own DBMs take over, the transition ends where they start; if
    another SBM takes over, the interrupted transition is dropped (it says nothing about the AP).

    ``goal`` (the signal index of the SBM's goal PF) is for an SBM whose goal does not end the
    run, learned beside others (:mod:`ethobt.learning.together`): when its goal becomes active
    after the learner chose, that is one successful episode of this learner, closed there; at
    the run's end an open one is closed as failed.
    """

    def __init__(
        self,
        interp: Interpreter,
        learner: Learner,
        sbm: str,
        pfs: Sequence[str],
        ap_max_steps: int,
        goal: int | None = None,
    ) -> None:
        self.learner = learner
        self.sbm = sbm
        self.states = PatternStates(interp, pfs)
        self.patterns = interp.patterns
        self.ap_max_steps = ap_max_steps
        self.goal = goal
        self.choices = 0
        self.reached = 0  # episodes closed at the SBM's own goal during this run
        self._pending: _Pending | None = None

    def __call__(self, sbm: str, percepts: Percepts) -> Action:
        if sbm != self.sbm:
            return None
        state = self.states.encode(percepts)
        pending = self._pending
        if pending is not None:
            if state == pending.state and pending.repeats < self.ap_max_steps:
                pending.repeats += 1
                return self.patterns[pending.action].step(percepts)
            self.learner.step(pending.state, pending.action, state, None)
        name = self.learner.act(state)
        pattern = self.patterns[name]
        pattern.reset()
        self._pending = _Pending(state, name)
        self.choices += 1
        return pattern.step(percepts)

    def start(self, info: RunInfo) -> None:
        self._pending, self.choices, self.reached = None, 0, 0

    def tick(self, record: TickRecord) -> None:
        pending = self._pending
        if self.goal is not None and self.choices and record.evaluation.signal(self.goal) > 0.0:
            if pending is not None:
                self.learner.step(pending.state, pending.action, GOAL, "goal")
            self.learner.end_episode(True)
            self._pending, self.choices = None, 0
            self.reached += 1
            return
        if pending is None or (record.sbm == self.sbm and record.mode == "explore"):
            return
        if record.sbm == self.sbm:
            following = self.states.encode(record.percepts)
            self.learner.step(pending.state, pending.action, following, None)
        self._pending = None

    def end(self, result: RunResult) -> None:
        if self.goal is None:
            _close(self.learner, self._pending, result, self.choices)
        elif self.choices:  # the run ended before this SBM's goal: a failed episode
            pending = self._pending
            if pending is not None and result.terminated:
                self.learner.step(pending.state, pending.action, pending.state, "fail")
            self.learner.end_episode(False)
        self._pending = None


def run_ap_episode(
    interp: Interpreter,
    world: World,
    trial: PolicyTrial,
    *,
    seed: int,
    start: str | None,
    max_steps: int,
) -> Episode:
    """One AP-learning episode: the whole task with ``trial`` in place of its AP."""
    clock = time.perf_counter()
    result = run_episode(
        interp,
        world,
        seed=seed,
        start=start,
        max_steps=max_steps,
        patterns={trial.name: trial},
        observers=[trial],
    )
    reason = result.reason if trial.choices else "no_trial"
    success = result.success and trial.choices > 0
    return Episode(success, reason, trial.primitives, result.steps, time.perf_counter() - clock)


def run_dbm_episode(
    interp: Interpreter,
    world: World,
    explorer: SequenceExplorer,
    *,
    goal: str,
    seed: int,
    start: str | None,
    max_steps: int,
) -> Episode:
    """One DBM-sequence episode (Sec. 5.5): the task's SBMs compete; the learner explores."""
    clock = time.perf_counter()
    result = run_episode(
        interp,
        world,
        seed=seed,
        start=start,
        max_steps=max_steps,
        explorer=explorer,
        until=[goal],
        observers=[explorer],
    )
    reason = result.reason if explorer.choices else "no_trial"
    success = result.success and explorer.choices > 0
    return Episode(success, reason, explorer.choices, result.steps, time.perf_counter() - clock)
