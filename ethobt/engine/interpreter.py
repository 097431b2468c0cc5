"""The tick loop: perceive -> value -> select -> act -> trace (Fig. 5 of the ASM paper).

Every tick all perception filters and releasers are evaluated once, then eqs.
(1)-(2) for the DBMs of every SBM, eq. (5) for every SBM, and the winner acts:
*exploit* runs the selected DBM's action pattern for one step; *explore* (no
DBM with V > 0) asks the learner, else the SBM's ``explore`` AP.

The values themselves are :mod:`ethobt.engine.evaluation`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from ethobt.base.errors import EthobtError
from ethobt.dsl import registry
from ethobt.dsl.expr.compiler import Expression, compile_expression
from ethobt.dsl.registry import Action, ActionPattern
from ethobt.dsl.spec import DynamicDrive, Task
from ethobt.dsl.world import JointWorld, Percepts, Terminal, World
from ethobt.engine.evaluation import Evaluator
from ethobt.engine.nan import nan_error, percept_total
from ethobt.engine.observers import Mode, Observer, RunInfo, RunResult, Segment, TickRecord
from ethobt.engine.patterns import StateEncoder, build_patterns
from ethobt.engine.values import Evaluation

#: A learner's hook for the explore branch of Fig. 5: (SBM name, percepts) -> action, or None
#: to leave that SBM to its own ``explore`` AP.
Explorer = Callable[[str, Percepts], Action]


class RunStopped(EthobtError, RuntimeError):
    """The run cannot go on (e.g. nothing to explore with); the message says why."""


class DriveState:
    """Internal states (V_IS of eq. (5)): expressions of percepts or Hull-style levels."""

    def __init__(self, task: Task):
        self._expr: dict[str, Expression] = {}
        self._dynamic: dict[str, DynamicDrive] = {}
        for name, spec in task.internal_states.items():
            if isinstance(spec, DynamicDrive):
                self._dynamic[name] = spec
            else:
                self._expr[name] = compile_expression(spec.value)
        self.levels: dict[str, float] = {}
        self.reset()

    def reset(self) -> None:
        self.levels = {name: d.initial for name, d in self._dynamic.items()}

    def values(self, percepts: Percepts) -> dict[str, float]:
        out = dict(self.levels)
        for name, expr in self._expr.items():
            out[name] = expr(percepts)
        return out

    def advance(self, reduces: Mapping[str, float]) -> None:
        """One tick of growth, minus what a consummatory AP reduced."""
        for name, d in self._dynamic.items():
            level = self.levels[name] + d.growth - reduces.get(name, 0.0)
            self.levels[name] = min(d.max, max(d.min, level))


class Interpreter:
    """A compiled task: evaluates eqs. (1)-(5) every tick and runs the winning AP."""

    def __init__(self, task: Task, base_dir: Path | None = None):
        self.task = task
        self.evaluator = Evaluator(task)
        self.signal_index = self.evaluator.signal_index
        self.signals = self.evaluator.signals
        self.sbms = self.evaluator.sbms
        self.encoders = {n: StateEncoder(n, f) for n, f in task.state_encoders.items()}
        self.patterns: dict[str, ActionPattern] = build_patterns(
            task, self.encoders, base_dir or Path(".")
        )
        self.drives = DriveState(task)

    def evaluate(self, percepts: Percepts, drives: Mapping[str, float] | None = None) -> Evaluation:
        """All values of eqs. (1)-(5) for these percepts, and the selection (eq. (4))."""
        levels = self.drives.values(percepts) if drives is None else drives
        return self.evaluator.evaluate(percepts, levels)

    def goal_reached(self, ev: Evaluation, sbm: int | None = None) -> bool:
        goal = self.sbms[ev.sbm if sbm is None else sbm].goal
        return goal is not None and ev.signal(goal) > 0.0

    def run(
        self,
        world: World,
        *,
        seed: int | None = None,
        start: str | None = None,
        max_steps: int | None = None,
        explorer: Explorer | None = None,
        patterns: Mapping[str, ActionPattern] | None = None,
        until: Sequence[str] | None = None,
        observers: Sequence[Observer] = (),
        terminals: Sequence[Terminal] | None = None,
    ) -> RunResult:
        """Run one episode until a terminal SBM's goal or a world's terminal percept
        (``terminated``), or ``max_steps`` (``truncated``).

        This is the one tick loop of ethobt: runs, learning episodes and benchmarks all go
        through it. ``terminals`` are the percepts that end the episode, by default those the
        task's world backend declares (:attr:`ethobt.dsl.registry.WorldKind.terminals`).
        ``observers`` watch every tick (:mod:`ethobt.engine.observers`). A learner hooks in
        as ``explorer`` (the explore branch of Fig. 5; it may return None for an SBM it does not
        learn, which then explores with its own ``explore`` AP) or by replacing action patterns
        (``patterns``, by name). ``until`` names PFs or releasers whose activity ends the run
        with success instead of a terminal SBM's goal (an AP's subgoal, a non-terminal goal).
        """
        limit = self.task.world.max_steps if max_steps is None else max_steps
        aps = self.patterns if patterns is None else {**self.patterns, **patterns}
        stop_at = None if until is None else [self.signal_index[n] for n in until]
        ends = registry.world(self.task.world.backend).terminals if terminals is None else terminals
        info = RunInfo(self.task, world, seed, start, limit)
        for observer in observers:
            observer.start(info)
        percepts = world.reset(seed=seed, start=start)
        self.drives.reset()
        result = RunResult(success=False, reason="max_steps", steps=0)
        active: str | None = None
        for tick in range(limit + 1):
            levels = self.drives.values(percepts)
            ev = self.evaluate(percepts, levels)
            total = sum(levels.values()) + sum(ev.sbm_values) + ev.signal_total()
            if not math.isfinite(total) or math.isnan(percept_total(percepts)):
                names = list(self.signal_index)
                error = nan_error(tick, percepts, levels, ev, names, [s.name for s in self.sbms])
                if error is not None:
                    raise error
            sbm = self.sbms[ev.sbm]
            end = _terminal(ends, percepts)
            if end is not None:
                result.success, result.reason, result.message = end.success, end.reason, end.message
                result.terminated = True
                break
            if stop_at is None and sbm.terminal and self.goal_reached(ev):
                result.success, result.reason, result.terminated = True, "goal", True
                result.message = goal_message(sbm.name)
                break
            if stop_at is not None and any(ev.signal(i) > 0.0 for i in stop_at):
                result.success, result.reason, result.terminated = True, "goal", True
                result.message = f"{' or '.join(until or ())} reached"
                break
            if tick == limit:
                result.message = limit_message(limit)
                break
            mode: Mode = "exploit"
            ap_name = sbm.dbm_aps[ev.dbm] if ev.dbm is not None else None
            action = _step(aps, ap_name, percepts, active) if ap_name else None
            if action is None:
                mode = "explore"
                if explorer is not None:
                    ap_name, action = None, explorer(sbm.name, percepts)
                if action is None and sbm.explore is not None:
                    ap_name = sbm.explore
                    action = _step(aps, ap_name, percepts, active)
            if action is None:
                result.reason, result.message = "stopped", cannot_act(sbm.name)
                break
            active = ap_name
            dbm_name = sbm.dbm_names[ev.dbm] if ev.dbm is not None else None
            self.extend_timeline(result, tick, tick + 1, sbm.name, dbm_name, ap_name, mode)
            if observers:
                record = TickRecord(
                    tick, percepts, levels, ev, sbm.name, dbm_name, ap_name, mode, action
                )
                for observer in observers:
                    observer.tick(record)
            self.drives.advance(aps[ap_name].reduces if ap_name else {})
            percepts = _act(world, action)
            result.steps = tick + 1
        result.final = {k: v for k, v in percepts.items() if isinstance(v, float | int | bool)}
        for observer in observers:
            observer.end(result)
        return result

    @staticmethod
    def extend_timeline(
        result: RunResult,
        start: int,
        end: int,
        sbm: str,
        dbm: str | None,
        ap: str | None,
        mode: Mode,
    ) -> None:
        """Count ticks ``start .. end - 1`` for their AP and extend the (bounded) recent
        timeline (one tick here; whole segments from :mod:`ethobt.engine.batch_run`)."""
        key = ap or "(explore)"
        result.counts[key] = result.counts.get(key, 0) + end - start
        timeline = result.timeline
        last = timeline[-1] if timeline else None
        if last and (last.sbm, last.dbm, last.ap, last.mode) == (sbm, dbm, ap, mode):
            last.end = end
        else:
            result.switches += last is not None
            timeline.append(Segment(start, end, sbm, dbm, ap, mode))


def goal_message(sbm: str) -> str:
    return f"goal of '{sbm}' reached"


def limit_message(limit: int) -> str:
    return f"no terminal goal reached within {limit} steps"


def cannot_act(sbm: str) -> str:
    why = "it has no active DBM, no learner and no 'explore' action pattern"
    return f"SBM '{sbm}' cannot act: {why}"


def _terminal(ends: Sequence[Terminal], percepts: Percepts) -> Terminal | None:
    """The first terminal percept that holds (a plain loop: it runs every tick)."""
    for end in ends:
        if percepts.get(end.percept, False):
            return end
    return None


def _step(
    aps: Mapping[str, ActionPattern], name: str, percepts: Percepts, active: str | None
) -> Action:
    """One step of AP ``name``, reset first when it takes over from another AP."""
    ap = aps[name]
    if name != active:
        ap.reset()
    return ap.step(percepts)


def _act(world: World, action: str | Sequence[float]) -> Percepts:
    if isinstance(action, str):
        return world.act(action)
    if not isinstance(world, JointWorld):
        raise RunStopped("an rnnpb action pattern needs a world with joints (act_joints)")
    return world.act_joints(action)
