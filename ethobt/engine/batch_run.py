"""N episodes of one task ticked together: :meth:`Interpreter.run` for a batch of agents.

Each tick evaluates eqs. (1)-(5) for every running agent at once
(:class:`~ethobt.engine.batch.BatchEvaluator`), takes the single loop's decisions as array
masks in the single loop's order (world terminal, terminal SBM's goal, ``max_steps``,
act), steps the action patterns per pattern for all agents that run it
(:mod:`ethobt.engine.batch_patterns`), advances every agent's drives and steps the batched
world once. An agent that has finished is frozen (its world no longer steps). The
timelines are rebuilt at the end from one code per agent and tick with the single loop's
own bookkeeping (:meth:`Interpreter.extend_timeline`), so agent k's :class:`RunResult` is
the one ``Interpreter.run`` gives for agent k's seed and start (tests/test_batch.py).

Learners (``explorer``), replaced patterns and observers stay with the single loop.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from ethobt.dsl import registry
from ethobt.dsl.kind_table import Kinds, RegistryError
from ethobt.dsl.spec import DynamicDrive
from ethobt.dsl.world import PerceptLayout, PerceptVector
from ethobt.engine.batch import BatchEvaluation, BatchEvaluator
from ethobt.engine.batch_expr import BatchExpression
from ethobt.engine.batch_patterns import BatchPatterns, step_patterns
from ethobt.engine.interpreter import Interpreter, cannot_act, goal_message, limit_message
from ethobt.engine.nan import nan_error
from ethobt.engine.observers import Mode, RunResult
from ethobt.engine.patterns import build_patterns


class BatchWorld(Protocol):
    """N worlds stepped together; percepts are ``columns[slot, k]`` in ``layout``."""

    layout: PerceptLayout
    primitive_names: tuple[str, ...]

    def reset(self, seeds: Sequence[int], starts: Sequence[str | None]) -> np.ndarray: ...

    def act(self, primitives: np.ndarray, acting: np.ndarray) -> np.ndarray:
        """Step the agents where ``acting`` holds by their primitive index; the new columns."""
        ...

    def row(self, k: int) -> PerceptVector:
        """Agent k's percepts exactly as its single world hands them over."""
        ...


@dataclass(frozen=True)
class BatchWorldKind:
    """A world backend's batched form, found by the backend's name in the entry-point group
    ``ethobt.batch_worlds``: ``build(primitives, params)`` with a loaded task's validated
    world parameters."""

    name: str
    build: Callable[..., BatchWorld]


def _batch_world(kind: object) -> BatchWorldKind:
    if not isinstance(kind, BatchWorldKind):
        raise RegistryError(f"a batched world must be a BatchWorldKind, not {type(kind).__name__}")
    return kind


BATCH_WORLDS = Kinds("ethobt.batch_worlds", "batched world", _batch_world)


class BatchRunner:
    """A compiled task run for many agents at once; see the module docstring."""

    def __init__(self, interp: Interpreter, world: BatchWorld, base_dir: Path | None = None):
        self.interp = interp
        self.world = world
        task = interp.task
        self.evaluator = BatchEvaluator(interp.evaluator, world.layout)
        self._base = base_dir or Path(".")
        self._dynamic = {
            n: d for n, d in task.internal_states.items() if isinstance(d, DynamicDrive)
        }
        self._expr = [(n, BatchExpression(e, world.layout)) for n, e in interp.drives._expr.items()]
        names = tuple(interp.patterns)
        self._ap_index = {name: i for i, name in enumerate(names)}
        sbms = interp.sbms
        width = max((len(s.dbm_aps) for s in sbms), default=0) + 1
        #: per (SBM, DBM + 1): the DBM's AP index, -1 for "no DBM"
        self._dbm_ap = np.full((len(sbms), width), -1, dtype=np.intp)
        for j, s in enumerate(sbms):
            self._dbm_ap[j, 1 : len(s.dbm_aps) + 1] = [self._ap_index[a] for a in s.dbm_aps]
        self._explore = np.array(
            [-1 if s.explore is None else self._ap_index[s.explore] for s in sbms], dtype=np.intp
        )
        self._terminal_sbm = np.array([s.terminal for s in sbms])
        self._code_dbm = width
        self._code_ap = len(names) + 1

    def run(
        self,
        seeds: Sequence[int],
        starts: Sequence[str | None],
        max_steps: int | None = None,
    ) -> list[RunResult]:
        """One episode per agent (world seed and start each), ticked together."""
        interp, world = self.interp, self.world
        task = interp.task
        n = len(seeds)
        limit = task.world.max_steps if max_steps is None else max_steps
        ends = registry.world(task.world.backend).terminals
        end_slots = [world.layout.index[e.percept] for e in ends]
        patterns = BatchPatterns(
            interp.patterns,
            lambda: build_patterns(task, interp.encoders, self._base),
            world.layout,
            world.primitive_names,
            n,
        )
        columns = world.reset(seeds, starts)
        dynamic = {name: np.full(n, d.initial) for name, d in self._dynamic.items()}
        results = [RunResult(success=False, reason="max_steps", steps=0) for _ in range(n)]
        running = np.ones(n, dtype=bool)
        active = np.full(n, -2, dtype=np.intp)  # the AP that ran last (-2: none yet)
        codes = np.full((limit + 1, n), -1, dtype=np.int64)
        sbms = interp.sbms
        agents_all = np.arange(n)
        for tick in range(limit + 1):
            levels = dict(dynamic)
            for name, expr in self._expr:
                levels[name] = expr(columns, world.row)
            ev = self.evaluator.evaluate(columns, levels, world.row)
            self._check_nan(tick, columns, levels, ev, running)
            ended = np.zeros(n, dtype=bool)
            for e, slot in zip(ends, end_slots, strict=True):
                hit = running & ~ended & (columns[slot] != 0.0)
                for k in np.flatnonzero(hit).tolist():
                    r = results[k]
                    r.success, r.reason, r.message = e.success, e.reason, e.message
                    r.terminated = True
                ended |= hit
            goal = running & ~ended & self._terminal_sbm[ev.sbm] & ev.goal_active
            for k in np.flatnonzero(goal).tolist():
                r = results[k]
                r.success, r.reason, r.terminated = True, "goal", True
                r.message = goal_message(sbms[int(ev.sbm[k])].name)
            ended |= goal
            acting = running & ~ended
            if tick == limit:
                for k in np.flatnonzero(acting).tolist():
                    results[k].message = limit_message(limit)
                break
            ap = self._dbm_ap[ev.sbm, ev.dbm + 1]
            prim = np.full(n, -1, dtype=np.intp)
            ran = np.full(n, -1, dtype=np.intp)
            explore = np.zeros(n, dtype=bool)
            step_patterns(patterns, ap, acting, active, columns, world.row, prim, ran)
            missing = acting & (prim < 0)
            explore[missing] = True
            explore_ap = self._explore[ev.sbm]
            step_patterns(patterns, explore_ap, missing, active, columns, world.row, prim, ran)
            stopped = acting & (prim < 0)
            for k in np.flatnonzero(stopped).tolist():
                r = results[k]
                r.reason, r.message = "stopped", cannot_act(sbms[int(ev.sbm[k])].name)
            acting &= ~stopped
            active = np.where(acting, ran, active)
            mode = explore.astype(np.int64)
            codes[tick] = np.where(
                acting,
                ((ev.sbm * self._code_dbm + ev.dbm + 1) * self._code_ap + ran + 1) * 2 + mode,
                -1,
            )
            self._advance(dynamic, patterns, ran, acting)
            columns = world.act(prim, acting)
            for k in np.flatnonzero(acting).tolist():
                results[k].steps = tick + 1
            running = acting
            if not running.any():
                break
        for k in agents_all.tolist():
            self._timeline(results[k], codes[: results[k].steps, k], patterns.names)
            row = world.row(k)
            results[k].final = {
                key: v for key, v in row.items() if isinstance(v, float | int | bool)
            }
        return results

    def _advance(
        self,
        dynamic: dict[str, np.ndarray],
        patterns: BatchPatterns,
        ran: np.ndarray,
        acting: np.ndarray,
    ) -> None:
        """:meth:`~ethobt.engine.interpreter.DriveState.advance` for every acting agent:
        ``(level + growth) - reduced``, then ``min(max_, max(min_, level))`` as Python's
        builtins take them."""
        for name, d in self._dynamic.items():
            reduced = np.zeros(len(ran))
            for a, reduces in enumerate(patterns.reduces):
                if name in reduces:
                    reduced[ran == a] = reduces[name]
            level = (dynamic[name] + d.growth) - reduced
            level = np.where(level > d.min, level, d.min)
            level = np.where(level < d.max, level, d.max)
            dynamic[name] = np.where(acting, level, dynamic[name])

    def _check_nan(
        self,
        tick: int,
        columns: np.ndarray,
        levels: dict[str, np.ndarray],
        ev: BatchEvaluation,
        running: np.ndarray,
    ) -> None:
        """The single loop's check (ethobt/engine/nan.py): the drives, signals and SBM values
        summed must be finite, and the percepts' sum not NaN; only a flagged agent is named."""
        assert ev.signals is not None
        states = np.zeros(columns.shape[1])
        for row in levels.values():
            states = states + row
        total = states + ev.sbm_values.sum(axis=0) + ev.signals.sum(axis=0)
        flagged = ~np.isfinite(total) | np.isnan(columns.sum(axis=0))
        for k in np.flatnonzero(running & flagged).tolist():
            percepts = self.world.row(k)
            one = {name: float(v[k]) for name, v in levels.items()}
            single = self.interp.evaluate(percepts, one)
            names = list(self.interp.signal_index)
            sbm_names = [s.name for s in self.interp.sbms]
            error = nan_error(tick, percepts, one, single, names, sbm_names)
            if error is not None:
                raise error

    def _timeline(self, result: RunResult, codes: np.ndarray, ap_names: tuple[str, ...]) -> None:
        """The agent's timeline, counts and switches from its codes, one segment at a time."""
        if not codes.size:
            return
        cuts = [0, *(np.flatnonzero(np.diff(codes)) + 1).tolist(), len(codes)]
        sbms = self.interp.sbms
        for start, end in zip(cuts[:-1], cuts[1:], strict=True):
            code = int(codes[start])
            mode: Mode = "explore" if code % 2 else "exploit"
            code //= 2
            ap = code % self._code_ap - 1
            code //= self._code_ap
            dbm = code % self._code_dbm - 1
            sbm = sbms[code // self._code_dbm]
            Interpreter.extend_timeline(
                result, start, end, sbm.name, None if dbm < 0 else sbm.dbm_names[dbm],
                None if ap < 0 else ap_names[ap], mode,
            )  # fmt: skip
