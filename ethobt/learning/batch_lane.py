"""Episodes of one task for many agents at once, each with its own learner hooks.

A :class:`Lane` is :meth:`Interpreter.run` for a fixed number of slots of a batched world
(:class:`~ethobt.engine.batch_run.BatchRunner`'s compiled form): every tick evaluates eqs.
(1)-(5) for the agents in the slots in one call, and steps their worlds in one call. Unlike
``BatchRunner.run``, each slot holds its own episode request (:class:`Request`): its seed,
start and step limit, its replaced action patterns (a learner's trial, a policy being
checked), its explorer (Fig. 5's explore branch), its ``until`` signals and its observers.
What is per agent stays per agent and is called in the single loop's order for that agent;
only worlds and the evaluation are shared. A slot whose episode ends is handed back and can
take the next request at once, so agents of different lengths do not wait for each other.

Agent k's :class:`RunResult` (and every call its hooks see) is the one ``interp.run`` gives
for the same request (tests/test_batched_experiments.py).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Protocol

import numpy as np

from ethobt.dsl import registry
from ethobt.dsl.registry import ActionPattern
from ethobt.dsl.world import PerceptVector, World
from ethobt.engine.batch import BatchEvaluation
from ethobt.engine.batch_patterns import BatchPatterns, step_patterns
from ethobt.engine.batch_run import BatchRunner, BatchWorld
from ethobt.engine.interpreter import (
    Explorer,
    Interpreter,
    RunStopped,
    cannot_act,
    goal_message,
    limit_message,
)
from ethobt.engine.nan import nan_error
from ethobt.engine.observers import Observer, RunInfo, RunResult, TickRecord
from ethobt.engine.patterns import KnownStates, build_patterns
from ethobt.engine.values import Evaluation
from ethobt.learning.batch_states import BatchStates
from ethobt.learning.batch_views import AgentEvaluation, TickRows


class RefillWorld(BatchWorld, Protocol):
    """A batched world whose agents can be started anew one by one."""

    def reset_agents(
        self, agents: np.ndarray, seeds: Sequence[int], starts: Sequence[str | None]
    ) -> np.ndarray: ...


@dataclass(eq=False)
class Request:
    """One episode, as the arguments of :meth:`Interpreter.run` give it."""

    interp: Interpreter
    world: World  # the single world it stands for (what observers' RunInfo names)
    seed: int
    start: str | None
    max_steps: int | None = None
    explorer: Explorer | None = None
    patterns: Mapping[str, ActionPattern] | None = None
    until: Sequence[str] | None = None
    observers: Sequence[Observer] = ()
    result: RunResult | None = None
    error: BaseException | None = None


class Lane(BatchRunner):
    """``capacity`` slots of one task's episodes, ticked together; see the module docstring."""

    def __init__(self, interp: Interpreter, world: RefillWorld, capacity: int) -> None:
        super().__init__(interp, world)
        self.refill = world
        task = interp.task
        self.capacity = n = capacity
        self.patterns = BatchPatterns(
            interp.patterns,
            lambda: build_patterns(task, interp.encoders, Path(".")),
            world.layout,
            world.primitive_names,
            n,
        )
        self._prim = {p: i for i, p in enumerate(world.primitive_names)}
        self._ends = [
            (e, world.layout.index[e.percept]) for e in registry.world(task.world.backend).terminals
        ]
        self.columns = world.reset([0] * n, [None] * n)
        self.slots: list[Request | None] = [None] * n
        self.busy = np.zeros(n, dtype=bool)
        self.tick = np.zeros(n, dtype=np.intp)
        self.limit = np.zeros(n, dtype=np.intp)
        self.dynamic = {name: np.zeros(n) for name in self.dynamic_drives}
        self.active = np.full(n, -2, dtype=np.intp)  # the AP that ran last (-2: none yet)
        self.codes = np.full((1, n), -1, dtype=np.int64)
        self.own = np.zeros((len(self.patterns.names) + 1, n), dtype=bool)  # replaced APs
        self._own: list[dict[int, ActionPattern]] = [{} for _ in range(n)]
        self._stop: list[list[int] | None] = [None] * n
        self.plain = np.ones(n, dtype=bool)  # no ``until``: a terminal SBM's goal ends the run
        self.explores = np.zeros(n, dtype=bool)  # has an explorer
        self.watched = np.zeros(n, dtype=bool)  # has observers
        self.states = BatchStates(interp.encoders, world.layout)
        self._known: Mapping[object, list[str]] = {}  # this tick's states, per live column
        self._column = np.zeros(n, dtype=np.intp)  # slot -> its column in this tick's live
        self._rows: dict[int, PerceptVector] = {}  # this tick's percepts handed to hooks
        self._tick: TickRows | None = None  # this tick's percepts, as lists when read
        first = world.row(0).as_list()  # a row's booleans (flags) are in fixed slots
        self._flags = [i for i, v in enumerate(first) if isinstance(v, bool)]
        self._sbm_names = [s.name for s in interp.sbms]
        self._dbm_names = [[None, *s.dbm_names] for s in interp.sbms]  # by DBM index + 1
        self._ap_names = [None, *self.patterns.names]  # by AP index + 1

    @property
    def free(self) -> int:
        return int(self.capacity - self.busy.sum())

    def admit(self, requests: Sequence[Request]) -> None:
        """Start ``requests`` (at most :attr:`free`) in free slots, as ``interp.run`` starts."""
        slots = np.flatnonzero(~self.busy)[: len(requests)]
        index = self.ap_index
        for k, req in zip(slots.tolist(), requests, strict=True):
            limit = req.interp.task.world.max_steps if req.max_steps is None else req.max_steps
            info = RunInfo(req.interp.task, req.world, req.seed, req.start, limit)
            for observer in req.observers:
                observer.start(info)
            self.slots[k], self.busy[k] = req, True
            self.tick[k], self.limit[k], self.active[k] = 0, limit, -2
            for name, d in self.dynamic_drives.items():
                self.dynamic[name][k] = d.initial
            own = {index[n]: p for n, p in (req.patterns or {}).items() if n in index}
            self._own[k] = own
            self.own[:, k] = False
            self.own[list(own), k] = True
            until = req.until
            self._stop[k] = None if until is None else [self.interp.signal_index[u] for u in until]
            self.plain[k], self.explores[k] = until is None, req.explorer is not None
            self.watched[k] = bool(req.observers)
            req.result = RunResult(success=False, reason="max_steps", steps=0)
            if limit + 1 > len(self.codes):
                grow = np.full((limit + 1 - len(self.codes), self.capacity), -1, dtype=np.int64)
                self.codes = np.concatenate([self.codes, grow])
        self.columns = self.refill.reset_agents(
            slots, [r.seed for r in requests], [r.start for r in requests]
        )

    def step(self) -> list[Request]:
        """One tick of every busy slot; the requests that ended (result or error set)."""
        live = np.flatnonzero(self.busy)
        if not live.size:
            return []
        world, n, sbms = self.refill, self.capacity, self.interp.sbms
        cols = self.columns[:, live]

        def rows(j: int) -> PerceptVector:
            return world.row(int(live[j]))

        levels = self.levels({n: level[live] for n, level in self.dynamic.items()}, cols, rows)
        watched = bool(self.watched[live].any())
        self._rows = {}
        self._column[live] = np.arange(len(live))
        hooked = watched or bool(self.own[:, live].any())
        self._known = self.states(cols, rows) if hooked else {}
        self._tick = TickRows(world, cols, live, self._flags) if self._known else None
        ev = self.evaluator.evaluate(cols, levels, rows, keep=watched)
        done = np.zeros(n, dtype=bool)
        self._finite(live, cols, levels, ev, done)
        assert ev.signals is not None
        ended = done[live].copy()
        for e, slot in self._ends:
            hit = ~ended & (cols[slot] != 0.0)
            for j in np.flatnonzero(hit).tolist():
                self._end(int(live[j]), e.success, e.reason, e.message, done)
            ended |= hit
        plain = self.plain[live]
        goal = ~ended & plain & self.terminal(ev.sbm) & ev.goal_active
        for j in np.flatnonzero(goal).tolist():
            self._end(int(live[j]), True, "goal", goal_message(sbms[int(ev.sbm[j])].name), done)
        ended |= goal
        for j in np.flatnonzero(~ended & ~plain).tolist():
            k = int(live[j])
            if any(ev.signals[i, j] > 0.0 for i in self._stop[k] or ()):
                until = self.slots[k].until or ()  # type: ignore[union-attr]
                self._end(k, True, "goal", f"{' or '.join(until)} reached", done)
                ended[j] = True
        capped = ~ended & (self.tick[live] == self.limit[live])
        for j in np.flatnonzero(capped).tolist():
            k = int(live[j])
            self._result(k).message = limit_message(int(self.limit[k]))
            done[k] = True
        ended |= capped
        acting = np.zeros(n, dtype=bool)
        acting[live[~ended]] = True
        sbm = np.zeros(n, dtype=np.intp)
        dbm = np.full(n, -1, dtype=np.intp)
        sbm[live], dbm[live] = ev.sbm, ev.dbm
        prim = np.full(n, -1, dtype=np.intp)
        ran = np.full(n, -1, dtype=np.intp)
        self._patterns(self.aps(sbm, dbm), acting, prim, ran, done)
        missing = acting & (prim < 0)
        for k in np.flatnonzero(missing & self.explores).tolist():
            ran[k] = -1
            explorer = self.slots[k].explorer  # type: ignore[union-attr]
            self._call(k, done, self._explored, k, explorer, sbm, prim)
        still = missing & (prim < 0)
        self._patterns(np.where(still, self.explore_aps(sbm), -1), still, prim, ran, done)
        acting &= (prim >= 0) & ~done
        for k in np.flatnonzero(self.busy & ~acting & ~done).tolist():
            self._result(k).reason = "stopped"
            self._result(k).message = cannot_act(sbms[int(sbm[k])].name)
            done[k] = True
        self.active = np.where(acting, ran, self.active)
        code = self.tick_codes(sbm, dbm, ran, missing)
        at = np.flatnonzero(acting)
        self.codes[self.tick[at], at] = code[at]
        if watched:
            self._observe(live, ev, levels, acting, sbm, dbm, ran, prim, missing, done)
            acting &= ~done
        self.advance(self.dynamic, self.patterns, ran, acting)
        if self._tick is not None:
            self._tick.current = False  # percepts read later come from this tick's columns
        self.columns = world.act(prim, acting)
        self.tick[acting] += 1
        return [self._finish(k) for k in np.flatnonzero(done).tolist()]

    def _result(self, k: int) -> RunResult:
        result = self.slots[k].result  # type: ignore[union-attr]
        assert result is not None
        return result

    def _end(self, k: int, success: bool, reason: str, message: str, done: np.ndarray) -> None:
        r = self._result(k)
        r.success, r.reason, r.message, r.terminated = success, reason, message, True
        done[k] = True

    def _call(
        self, k: int, done: np.ndarray, hook: Callable[..., object], *args: object
    ) -> None:
        """A per-agent hook (explorer, replaced pattern, observer): an error it raises ends
        that agent's episode with the error, as the single loop would raise it."""
        if done[k]:
            return
        try:
            hook(*args)
        except Exception as error:  # noqa: BLE001 - handed to the request's caller
            self.slots[k].error = error  # type: ignore[union-attr]
            done[k] = True

    def _explored(self, k: int, explorer: Explorer, sbm: np.ndarray, prim: np.ndarray) -> None:
        action = explorer(self.interp.sbms[int(sbm[k])].name, self._row(k))
        if action is not None:
            prim[k] = self._primitive(action)

    def _row(self, k: int) -> PerceptVector:
        """Slot k's percepts of this tick as its hooks get them (one object per tick, as the
        single loop hands one to all of them), with the tick's batched states."""
        got = self._rows.get(k)
        if got is None:
            if self._tick is not None:
                j = int(self._column[k])
                got = KnownStates(self.refill.layout, partial(self._tick.values, j), self._known, j)
            else:
                got = self.refill.row(k)
            self._rows[k] = got
        return got

    def _primitive(self, action: object) -> int:
        if not isinstance(action, str):
            raise RunStopped("an rnnpb action pattern needs a world with joints (act_joints)")
        return self._prim[action]

    def _patterns(
        self, ap: np.ndarray, mask: np.ndarray, prim: np.ndarray, ran: np.ndarray,
        done: np.ndarray,
    ) -> None:  # fmt: skip
        """Step AP ``ap[k]`` of each agent in ``mask``: the task's own in one call per AP, a
        replaced one (the request's instance) agent by agent; reset first on a take-over."""
        own = mask & (ap >= 0) & self.own[ap, np.arange(self.capacity)]
        rows = self.refill.row
        step_patterns(self.patterns, ap, mask & ~own, self.active, self.columns, rows, prim, ran)
        ks = np.flatnonzero(own)
        aps, active = ap[ks].tolist(), self.active[ks].tolist()
        ran[ks] = ap[ks]
        for k, a, last in zip(ks.tolist(), aps, active, strict=True):
            self._call(k, done, self._own_step, k, a, last, prim)

    def _own_step(self, k: int, a: int, last: int, prim: np.ndarray) -> None:
        pattern = self._own[k][a]
        if last != a:
            pattern.reset()
        action = pattern.step(self._row(k))
        if action is not None:
            prim[k] = self._primitive(action)

    def _observe(
        self, live: np.ndarray, ev: BatchEvaluation, levels: Mapping[str, np.ndarray],
        acting: np.ndarray, sbm: np.ndarray, dbm: np.ndarray, ran: np.ndarray, prim: np.ndarray,
        explored: np.ndarray, done: np.ndarray,
    ) -> None:  # fmt: skip
        """Each acting agent's observers see its tick as the single loop's record (its
        fields looked up for all of them at once)."""
        go = np.flatnonzero(acting[live] & self.watched[live])
        ks = live[go]
        values = [(name, level[go].tolist()) for name, level in levels.items()]
        primitives, aps, dbms = self.refill.primitive_names, self._ap_names, self._dbm_names
        fields = zip(
            go.tolist(), ks.tolist(), self.tick[ks].tolist(), sbm[ks].tolist(),
            (dbm[ks] + 1).tolist(), (ran[ks] + 1).tolist(), prim[ks].tolist(),
            explored[ks].tolist(), strict=True,
        )  # fmt: skip
        for i, (j, k, tick, s, d, a, p, explore) in enumerate(fields):
            record = TickRecord(
                tick,
                self._row(k),
                {name: level[i] for name, level in values},
                self._evaluation(ev, j),
                self._sbm_names[s],
                dbms[s][d],
                aps[a],
                "explore" if explore else "exploit",
                primitives[p],
            )
            for observer in self.slots[k].observers:
                self._call(k, done, observer.tick, record)

    def _evaluation(self, ev: BatchEvaluation, j: int) -> Evaluation:
        """Agent j's tick as :meth:`~ethobt.engine.batch.BatchEvaluator.agent` gives it, its
        lists built only when an observer reads them (:class:`Evaluation` converts arrays on
        first access)."""
        assert ev.signals is not None and ev.values is not None and ev.passed is not None
        return AgentEvaluation(ev, j, self.evaluator.bounds, self.evaluator.evaluator.names)

    def _finite(
        self, live: np.ndarray, cols: np.ndarray, levels: Mapping[str, np.ndarray],
        ev: BatchEvaluation,
        done: np.ndarray,
    ) -> None:  # fmt: skip
        """The single loop's finite check per agent, at that agent's own tick (an agent that
        fails it ends with the single loop's error)."""
        states = np.zeros(len(live))
        for row in levels.values():
            states = states + row
        assert ev.signals is not None
        total = states + ev.sbm_values.sum(axis=0) + ev.signals.sum(axis=0)
        flagged = ~np.isfinite(total) | np.isnan(cols.sum(axis=0))
        signal_names = list(self.interp.signal_index)
        sbm_names = [s.name for s in self.interp.sbms]
        for j in np.flatnonzero(flagged).tolist():
            k = int(live[j])
            percepts = self.refill.row(k)
            one = {name: float(v[j]) for name, v in levels.items()}
            single = self.interp.evaluate(percepts, one)
            error = nan_error(int(self.tick[k]), percepts, one, single, signal_names, sbm_names)
            if error is not None:
                self.slots[k].error = error  # type: ignore[union-attr]
                done[k] = True

    def _timeline(self, result: RunResult, codes: np.ndarray, ap_names: tuple[str, ...]) -> None:
        """The episode's timeline, counts and switches from its codes, a segment at a time, as
        the single loop names them (:meth:`BatchRunner.segments`)."""
        if not codes.size:
            return
        cuts = [0, *(np.flatnonzero(np.diff(codes)) + 1).tolist(), len(codes)]
        named = self.segments(codes, ap_names)
        for start, end in zip(cuts[:-1], cuts[1:], strict=True):
            sbm, dbm, ap, mode, _ = named[int(codes[start])]
            Interpreter.extend_timeline(result, start, end, sbm, dbm, ap, mode)

    def _finish(self, k: int) -> Request:
        """The ended episode of slot k as ``interp.run`` returns it; the slot is free again."""
        req = self.slots[k]
        assert req is not None and req.result is not None
        self.slots[k], self.busy[k] = None, False
        if req.error is not None:
            return req
        result = req.result
        result.steps = int(self.tick[k])
        self._timeline(result, self.codes[: result.steps, k], self.patterns.names)
        row = self.refill.row(k)
        result.final = {key: v for key, v in row.items() if isinstance(v, float | int | bool)}
        for observer in req.observers:
            try:
                observer.end(result)
            except Exception as error:  # noqa: BLE001 - handed to the request's caller
                req.error = error
                break
        return req
