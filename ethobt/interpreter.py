"""The tick loop: perceive -> value -> select -> act -> trace (Fig. 5 of the ASM paper).

Every tick all perception filters and releasers are evaluated once, then eqs.
(1)-(2) for the DBMs of every SBM, eq. (5) for every SBM, and the winner acts:
*exploit* runs the selected DBM's action pattern for one step; *explore* (no
DBM with V > 0) asks the learner, else the SBM's ``explore`` AP.

Speed (docs/performance.md): expressions are compiled once; the signals of a
tick are one :class:`~ethobt.expr.ExpressionBatch` (numpy for many simple
comparisons); each SBM's PF and releaser values are gathered by index in C;
large DBM graphs use the vectorised :func:`~ethobt.motivation.dbm_values_array`
(many small SBMs together, as one disjoint union), small ones the list loop of
:func:`~ethobt.motivation.dbm_values`.
"""

from __future__ import annotations

import json
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Literal, cast

import numpy as np

from ethobt.expr import Expression, ExpressionBatch, compile_expression
from ethobt.motivation import (
    DbmGraph,
    dbm_values,
    dbm_values_array,
    disjoint_union,
    pays_to_vectorise,
    sbm_value,
    select_dbm,
    select_sbm,
)
from ethobt.patterns import Action, ActionPattern, StateEncoder, build_patterns
from ethobt.spec import DynamicDrive, Task, dbm_children
from ethobt.world import JointWorld, Percepts, World

Mode = Literal["exploit", "explore"]
#: A learner's hook for the explore branch of Fig. 5: (SBM name, percepts) -> action.
Explorer = Callable[[str, Percepts], Action]


class RunStopped(RuntimeError):
    """The run cannot go on (e.g. nothing to explore with); the message says why."""


@dataclass(frozen=True)
class CompiledSbm:
    name: str
    graph: DbmGraph
    dbm_names: tuple[str, ...]
    dbm_aps: tuple[str, ...]
    pf: tuple[int, ...]  # signal index of each DBM's PF
    releaser: tuple[int, ...]  # signal index of each DBM's releaser
    perception: tuple[int, ...]  # signal indices summed in eq. (5)
    drives: tuple[str, ...]
    effect_gain: float
    goal: int | None
    terminal: bool
    explore: str | None


_Pick = Callable[[Any], tuple[float, ...]]
#: One SBM's values: a list, or an array where numpy computed them (see :class:`Evaluation`).
_Values = list[float] | np.ndarray
#: Per SBM: V (eq. (1)), V̂ (eq. (2)) and max V.
_PerSbm = tuple[list[_Values], list[_Values], list[float]]


def _picker(keys: Sequence[int] | Sequence[str]) -> _Pick:
    """``values -> tuple(values[k] for k in keys)``, done in C by ``itemgetter``."""
    if len(keys) > 1:
        return operator.itemgetter(*keys)
    if keys:
        only = keys[0]
        return lambda values: (values[only],)
    return lambda values: ()


@dataclass(frozen=True)
class _Gathers:
    """How one SBM reads the tick's signals, prepared once."""

    pf: _Pick
    releaser: _Pick
    perception: _Pick
    drives: _Pick
    vector: bool  # a large graph: numpy arrays of its PF and releaser values
    pf_index: np.ndarray
    releaser_index: np.ndarray

    @classmethod
    def of(cls, sbm: CompiledSbm) -> _Gathers:
        return cls(
            _picker(sbm.pf),
            _picker(sbm.releaser),
            _picker(sbm.perception),
            _picker(sbm.drives),
            pays_to_vectorise(sbm.graph),
            np.array(sbm.pf, dtype=np.intp),
            np.array(sbm.releaser, dtype=np.intp),
        )


@dataclass(frozen=True)
class _Union:
    """Every SBM's DBMs as one disjoint union: one pass of eqs. (1)-(2) per tick."""

    graph: DbmGraph
    bounds: list[tuple[int, int]]
    vector: bool  # numpy; else the list loop over the union
    pf: _Pick
    releaser: _Pick
    pf_index: np.ndarray
    releaser_index: np.ndarray
    starts: np.ndarray  # where each SBM with DBMs starts, for the max of eq. (5)
    filled: list[int]  # those SBMs

    @classmethod
    def of(cls, sbms: Sequence[CompiledSbm]) -> _Union | None:
        """The union, or None where SBM by SBM is faster (one SBM, or some SBM is large
        enough for numpy on its own while the union is not)."""
        if len(sbms) < 2:
            return None
        graph, bounds = disjoint_union([s.graph for s in sbms])
        vector = pays_to_vectorise(graph)
        if not vector and any(pays_to_vectorise(s.graph) for s in sbms):
            return None
        pf = [i for s in sbms for i in s.pf]
        releaser = [i for s in sbms for i in s.releaser]
        filled = [j for j, (a, b) in enumerate(bounds) if b > a]
        return cls(
            graph,
            bounds,
            vector,
            _picker(pf),
            _picker(releaser),
            np.array(pf, dtype=np.intp),
            np.array(releaser, dtype=np.intp),
            np.array([bounds[j][0] for j in filled], dtype=np.intp),
            filled,
        )

    def values(self, sig: list[float] | None, array: np.ndarray | None) -> _PerSbm:
        """Per SBM: V, V̂ and max V (0 for an SBM without DBMs)."""
        bounds = self.bounds
        if array is None:
            v, vh = dbm_values(self.graph, self.pf(sig), self.releaser(sig))
            per_v: list[_Values] = [v[a:b] for a, b in bounds]
            best = [max(v[a:b], default=0.0) for a, b in bounds]
            return per_v, [vh[a:b] for a, b in bounds], best
        va, vha = dbm_values_array(self.graph, array[self.pf_index], array[self.releaser_index])
        best = [0.0] * len(bounds)
        for j, m in zip(self.filled, np.maximum.reduceat(va, self.starts).tolist(), strict=True):
            best[j] = m
        return [va[a:b] for a, b in bounds], [vha[a:b] for a, b in bounds], best


class Evaluation:
    """Values of eqs. (1)-(5) for one set of percepts and the selection of eq. (4).

    ``signals`` (every PF and releaser, by signal index), ``dbm_values`` (V of eq. (1),
    per SBM) and ``dbm_passed`` (V̂ of eq. (2), per SBM) are lists of floats. Where
    numpy computed them they are kept as arrays and converted on first access, so a
    tick that only acts on the selection builds no per-DBM lists.
    """

    __slots__ = ("_signals", "sbm_values", "_v", "_vh", "_lists", "sbm", "dbm")

    def __init__(
        self,
        signals: _Values,
        sbm_values: list[float],
        dbm_values: list[_Values],
        dbm_passed: list[_Values],
        sbm: int,
        dbm: int | None,
    ):
        self._signals = signals
        self.sbm_values = sbm_values
        self._v, self._vh = dbm_values, dbm_passed
        self._lists = False
        self.sbm = sbm
        self.dbm = dbm

    @property
    def signals(self) -> list[float]:
        values = self._signals
        if isinstance(values, np.ndarray):
            values = self._signals = values.tolist()
        return values

    @property
    def dbm_values(self) -> list[list[float]]:
        return self._as_lists()[0]

    @property
    def dbm_passed(self) -> list[list[float]]:
        return self._as_lists()[1]

    def signal(self, index: int) -> float:
        """One signal's value, without building the list of all of them."""
        return float(self._signals[index])

    def _as_lists(self) -> tuple[list[list[float]], list[list[float]]]:
        if not self._lists:
            self._v = [x.tolist() if isinstance(x, np.ndarray) else x for x in self._v]
            self._vh = [x.tolist() if isinstance(x, np.ndarray) else x for x in self._vh]
            self._lists = True
        return self._v, self._vh  # type: ignore[return-value]

    def _fields(self) -> tuple[object, ...]:
        return (self.signals, self.sbm_values, self.dbm_values, self.dbm_passed, self.sbm, self.dbm)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Evaluation) and self._fields() == other._fields()

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        names = ("signals", "sbm_values", "dbm_values", "dbm_passed", "sbm", "dbm")
        shown = ", ".join(f"{n}={v!r}" for n, v in zip(names, self._fields(), strict=True))
        return f"Evaluation({shown})"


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


@dataclass
class Segment:
    """A stretch of ticks during which the same SBM/DBM/AP was active."""

    start: int
    end: int
    sbm: str
    dbm: str | None
    ap: str | None
    mode: Mode


@dataclass
class RunResult:
    success: bool
    reason: str  # goal | max_steps | out_of_arena | stopped
    steps: int
    message: str = ""
    timeline: list[Segment] = field(default_factory=list)
    path: list[tuple[float, float]] = field(default_factory=list)
    final: dict[str, float | bool] = field(default_factory=dict)

    def primitives_per_ap(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for seg in self.timeline:
            key = seg.ap or "(explore)"
            counts[key] = counts.get(key, 0) + seg.end - seg.start
        return counts


class Interpreter:
    """A compiled task: evaluates eqs. (1)-(5) every tick and runs the winning AP."""

    def __init__(self, task: Task, base_dir: Path | None = None):
        self.task = task
        signal_names = [*task.perception, *task.releasers]
        sources = [*task.perception.values(), *task.releasers.values()]
        self.signal_index = {name: i for i, name in enumerate(signal_names)}
        self.signals = [compile_expression(s) for s in sources]
        self._batch = ExpressionBatch(self.signals)
        self.encoders = {n: StateEncoder(n, f) for n, f in task.state_encoders.items()}
        self.patterns: dict[str, ActionPattern] = build_patterns(
            task, self.encoders, base_dir or Path(".")
        )
        self.sbms = [self._compile_sbm(name) for name in task.sbms]
        self._gathers = [_Gathers.of(sbm) for sbm in self.sbms]
        self._union = _Union.of(self.sbms)
        if self._union is not None:
            self._arrays = self._union.vector
            lists = not self._union.vector
        else:
            self._arrays = any(g.vector for g in self._gathers)
            lists = not all(g.vector for g in self._gathers)
        #: whether a tick reads the signals as a list (list-loop SBMs, SBM perception)
        self._lists_read = lists or any(sbm.perception for sbm in self.sbms)
        self.drives = DriveState(task)

    def _compile_sbm(self, name: str) -> CompiledSbm:
        sbm = self.task.sbms[name]
        idx = self.signal_index
        return CompiledSbm(
            name=name,
            graph=DbmGraph.from_children(dbm_children(sbm)),
            dbm_names=tuple(d.name for d in sbm.dbms),
            dbm_aps=tuple(d.ap for d in sbm.dbms),
            pf=tuple(idx[d.pf] for d in sbm.dbms),
            releaser=tuple(idx[d.releaser_name] for d in sbm.dbms),
            perception=tuple(idx[p] for p in sbm.perception),
            drives=tuple(sbm.drives),
            effect_gain=sbm.effect_gain,
            goal=None if sbm.goal is None else idx[sbm.goal],
            terminal=sbm.terminal,
            explore=sbm.explore,
        )

    def evaluate(self, percepts: Percepts, drives: Mapping[str, float] | None = None) -> Evaluation:
        """All values of eqs. (1)-(5) for these percepts, and the selection (eq. (4))."""
        levels = self.drives.values(percepts) if drives is None else drives
        array: np.ndarray | None = None
        sig: list[float] | None = None
        if self._arrays:
            array = self._batch.array(percepts)
            if self._lists_read:
                sig = array.tolist()
        else:
            sig = self._batch.values(percepts)
        if self._union is not None:
            all_v, all_vh, best = self._union.values(sig, array)
        else:
            all_v, all_vh, best = self._sbm_by_sbm(sig, array)
        sbm_vals = [
            sbm_value(get.drives(levels), get.perception(sig), sbm.effect_gain, (m,))
            for sbm, get, m in zip(self.sbms, self._gathers, best, strict=True)
        ]
        chosen = select_sbm(sbm_vals)
        dbm = select_dbm(self.sbms[chosen].graph, all_v[chosen])
        signals = sig if sig is not None else cast(np.ndarray, array)
        return Evaluation(signals, sbm_vals, all_v, all_vh, chosen, dbm)

    def _sbm_by_sbm(self, sig: list[float] | None, array: np.ndarray | None) -> _PerSbm:
        """Eqs. (1)-(2) per SBM: numpy for a large graph, the list loop for a small one."""
        all_v: list[_Values] = []
        all_vh: list[_Values] = []
        best: list[float] = []
        for sbm, get in zip(self.sbms, self._gathers, strict=True):
            if get.vector and array is not None:
                va, vha = dbm_values_array(
                    sbm.graph, array[get.pf_index], array[get.releaser_index]
                )
                best.append(float(va.max()))
                all_v.append(va)
                all_vh.append(vha)
            else:
                v, vh = dbm_values(sbm.graph, get.pf(sig), get.releaser(sig))
                best.append(max(v, default=0.0))
                all_v.append(v)
                all_vh.append(vh)
        return all_v, all_vh, best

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
        trace: IO[str] | None = None,
        on_tick: Callable[[int, Percepts, Evaluation, str | None, Action], None] | None = None,
    ) -> RunResult:
        """Run one episode until a terminal SBM's goal, ``max_steps`` or ``out_of_arena``."""
        limit = self.task.world.max_steps if max_steps is None else max_steps
        percepts = world.reset(seed=seed, start=start)
        self.drives.reset()
        result = RunResult(success=False, reason="max_steps", steps=0)
        active: str | None = None
        for tick in range(limit + 1):
            result.path.append(
                (float(percepts.get("robot.x", 0.0)), float(percepts.get("robot.y", 0.0)))
            )
            levels = self.drives.values(percepts)
            ev = self.evaluate(percepts, levels)
            sbm = self.sbms[ev.sbm]
            if percepts.get("out_of_arena", False):
                result.reason, result.message = "out_of_arena", "the robot left the arena"
                break
            if sbm.terminal and self.goal_reached(ev):
                result.success, result.reason = True, "goal"
                result.message = f"goal of '{sbm.name}' reached"
                break
            if tick == limit:
                result.message = f"no terminal goal reached within {limit} steps"
                break
            mode: Mode = "exploit"
            ap_name = sbm.dbm_aps[ev.dbm] if ev.dbm is not None else None
            action = self._step_pattern(ap_name, percepts, active) if ap_name else None
            if action is None:
                mode = "explore"
                if explorer is not None:
                    ap_name, action = None, explorer(sbm.name, percepts)
                elif sbm.explore is not None:
                    ap_name = sbm.explore
                    action = self._step_pattern(ap_name, percepts, active)
            if action is None:
                why = "it has no active DBM, no learner and no 'explore' action pattern"
                result.reason, result.message = "stopped", f"SBM '{sbm.name}' cannot act: {why}"
                break
            active = ap_name
            dbm_name = sbm.dbm_names[ev.dbm] if ev.dbm is not None else None
            self._extend_timeline(result.timeline, tick, sbm.name, dbm_name, ap_name, mode)
            if on_tick is not None:
                on_tick(tick, percepts, ev, ap_name, action)
            if trace is not None:
                self._write_trace(trace, tick, percepts, ev, ap_name, mode, action)
            self.drives.advance(self.patterns[ap_name].reduces if ap_name else {})
            percepts = _act(world, action)
            result.steps = tick + 1
        result.final = {k: v for k, v in percepts.items() if isinstance(v, float | int | bool)}
        return result

    def _step_pattern(self, name: str, percepts: Percepts, active: str | None) -> Action:
        ap = self.patterns[name]
        if name != active:
            ap.reset()
        return ap.step(percepts)

    @staticmethod
    def _extend_timeline(
        timeline: list[Segment], tick: int, sbm: str, dbm: str | None, ap: str | None, mode: Mode
    ) -> None:
        last = timeline[-1] if timeline else None
        if last and (last.sbm, last.dbm, last.ap, last.mode) == (sbm, dbm, ap, mode):
            last.end = tick + 1
        else:
            timeline.append(Segment(tick, tick + 1, sbm, dbm, ap, mode))

    def _write_trace(
        self,
        out: IO[str],
        tick: int,
        percepts: Percepts,
        ev: Evaluation,
        ap: str | None,
        mode: Mode,
        action: Action,
    ) -> None:
        sbm = self.sbms[ev.sbm]
        record = {
            "tick": tick,
            "percepts": dict(percepts),
            "sbms": {s.name: ev.sbm_values[i] for i, s in enumerate(self.sbms)},
            "dbms": {
                s.name: {
                    d: {"V": ev.dbm_values[i][j], "V_hat": ev.dbm_passed[i][j]}
                    for j, d in enumerate(s.dbm_names)
                }
                for i, s in enumerate(self.sbms)
            },
            "selected": {
                "sbm": sbm.name,
                "dbm": None if ev.dbm is None else sbm.dbm_names[ev.dbm],
                "ap": ap,
                "mode": mode,
            },
            "action": action if isinstance(action, str) else list(map(float, action or [])),
        }
        out.write(json.dumps(record, default=float) + "\n")


def _act(world: World, action: str | Sequence[float]) -> Percepts:
    if isinstance(action, str):
        return world.act(action)
    if not isinstance(world, JointWorld):
        raise RunStopped("an rnnpb action pattern needs a world with joints (act_joints)")
    return world.act_joints(action)
