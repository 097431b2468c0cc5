"""N episodes of one task ticked together: :meth:`Interpreter.run` for a batch of agents.

Each tick evaluates eqs. (1)-(5) for every running agent at once
(:class:`~ethobt.engine.batch.BatchEvaluator`), takes the single loop's decisions as array
masks in the single loop's order (world terminal, terminal SBM's goal, ``max_steps``,
act), steps the action patterns per pattern for all agents that run it
(:mod:`ethobt.engine.batch_patterns`), advances every agent's drives and steps the batched
world once. An agent that has finished is frozen (its world no longer steps). The
timelines are rebuilt, when first read (:mod:`ethobt.engine.batch_results`), from one code
per agent and tick with the single loop's own bookkeeping
(:meth:`Interpreter.extend_timeline`), so agent k's
:class:`~ethobt.engine.observers.RunResult` is the one ``Interpreter.run`` gives for agent
k's seed and start (tests/test_batch.py).

Learners (``explorer``), replaced patterns and observers stay with the single loop.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from ethobt.dsl import registry
from ethobt.dsl.kind_table import Kinds, RegistryError
from ethobt.dsl.spec import DynamicDrive
from ethobt.dsl.world import PerceptLayout, PerceptVector, Terminal
from ethobt.engine.batch import BatchEvaluation, BatchEvaluator
from ethobt.engine.batch_expr import BatchExpression
from ethobt.engine.batch_patterns import BatchPatterns, step_patterns
from ethobt.engine.batch_results import BatchResults, Episodes, make_results
from ethobt.engine.interpreter import Interpreter, cannot_act, goal_message, limit_message
from ethobt.engine.nan import nan_error
from ethobt.engine.observers import Mode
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

    def rows(self) -> list[list[float | bool]]:
        """Every agent's :meth:`row` as a list (numbers and booleans only: they come from
        ``columns``, so all of them go into a result's ``final``)."""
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
    ) -> BatchResults:
        """One episode per agent (world seed and start each), ticked together. Each tick works
        on the agents still running only (``live``, their indices); how each ended is kept in
        arrays, and the :class:`~ethobt.engine.observers.RunResult`\\ s are made when first read
        (:mod:`ethobt.engine.batch_results`)."""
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
        #: how each agent ended: an index into ``ends``, or _GOAL, _LIMIT, _STOPPED, _NONE
        outcome = np.full(n, _NONE, dtype=np.intp)
        ended_sbm = np.zeros(n, dtype=np.intp)  # the SBM of a goal or a stop
        steps = np.zeros(n, dtype=np.int64)
        active = np.full(n, -2, dtype=np.intp)  # the AP that ran last (-2: none yet)
        #: a row per tick, written in one go; only an agent's ticks within its steps are read
        codes = np.empty((limit + 1, n), dtype=np.int64)
        live = np.arange(n)
        for tick in range(limit + 1):
            every = len(live) == n
            cols = columns if every else columns[:, live]
            rows = world.row if every else (lambda k, live=live: world.row(int(live[k])))
            levels = {name: v if every else v[live] for name, v in dynamic.items()}
            for name, expr in self._expr:
                levels[name] = expr(cols, rows)
            ev = self.evaluator.evaluate(cols, levels, rows)
            self._check_nan(tick, cols, levels, ev, live)
            m = len(live)
            how = np.full(m, _NONE, dtype=np.intp)
            for e, slot in enumerate(end_slots):  # the first terminal that holds
                how[(how == _NONE) & (cols[slot] != 0.0)] = e
            goal = (how == _NONE) & self._terminal_sbm[ev.sbm] & ev.goal_active
            how[goal] = _GOAL
            acting = how == _NONE
            ended_sbm[live] = ev.sbm
            if tick == limit:
                how[acting] = _LIMIT
                outcome[live] = how
                break
            ap = self._dbm_ap[ev.sbm, ev.dbm + 1]
            prim = np.full(m, -1, dtype=np.intp)
            ran = np.full(m, -1, dtype=np.intp)
            mine = active[live]
            step_patterns(patterns, ap, acting, mine, cols, rows, prim, ran, live)
            explore = acting & (prim < 0)
            step_patterns(
                patterns, self._explore[ev.sbm], explore, mine, cols, rows, prim, ran, live
            )
            stopped = acting & (prim < 0)
            how[stopped] = _STOPPED
            acting &= ~stopped
            outcome[live] = how
            going = live[acting]
            active[going] = ran[acting]
            code = ((ev.sbm * self._code_dbm + ev.dbm + 1) * self._code_ap + ran + 1) * 2 + explore
            codes[tick, going] = code[acting]
            self._advance(dynamic, patterns, ran[acting], going)
            chosen = np.full(n, -1, dtype=np.intp)
            chosen[going] = prim[acting]
            moving = np.zeros(n, dtype=bool)
            moving[going] = True
            columns = world.act(chosen, moving)
            steps[going] = tick + 1
            live = going
            if not live.size:
                break
        return self._results(outcome, ended_sbm, steps, codes, ends, limit, patterns.names)

    def _results(
        self,
        outcome: np.ndarray,
        ended_sbm: np.ndarray,
        steps: np.ndarray,
        codes: np.ndarray,
        ends: Sequence[Terminal],
        limit: int,
        ap_names: tuple[str, ...],
    ) -> BatchResults:
        """Every agent's :class:`~ethobt.engine.observers.RunResult`, made when first read,
        from how it ended, its steps and its codes (``codes[tick, k]``); its success and steps
        as arrays now."""
        episodes = Episodes(outcome, ended_sbm, steps, codes, self.world.rows())
        good = [_GOAL, *(e for e, end in enumerate(ends) if end.success)]
        return BatchResults(
            np.isin(outcome, good),
            steps,
            lambda: make_results(
                episodes,
                self.world.layout.names,
                lambda how, sbm: self._ending(how, sbm, ends, limit),
                lambda codes: self._segments(codes, ap_names),
            ),
        )

    def _ending(
        self, how: int, sbm: int, ends: Sequence[Terminal], limit: int
    ) -> tuple[bool, str, str, bool]:
        """(success, reason, message, terminated) of an episode that ended ``how`` in SBM
        ``sbm``, as the single loop words it."""
        name = self.interp.sbms[sbm].name
        if how == _GOAL:
            return True, "goal", goal_message(name), True
        if how == _LIMIT:
            return False, "max_steps", limit_message(limit), False
        if how == _STOPPED:
            return False, "stopped", cannot_act(name), False
        e = ends[how]
        return e.success, e.reason, e.message, True

    def _segments(
        self, codes: np.ndarray, ap_names: tuple[str, ...]
    ) -> dict[int, tuple[str, str | None, str | None, Mode, str]]:
        """What each of ``codes`` stands for: (SBM, DBM, AP, mode, counts key), as
        :meth:`Interpreter.extend_timeline` names a tick. A code's stretch of ticks is one
        segment, and the next stretch has another code, so each one after the first is a
        switch."""
        sbms = self.interp.sbms
        out = {}
        for code in np.unique(codes).tolist():
            mode: Mode = "explore" if code % 2 else "exploit"
            rest = code // 2
            ap = rest % self._code_ap - 1
            rest //= self._code_ap
            dbm = rest % self._code_dbm - 1
            sbm = sbms[rest // self._code_dbm]
            ap_name = None if ap < 0 else ap_names[ap]
            out[code] = (
                sbm.name, None if dbm < 0 else sbm.dbm_names[dbm], ap_name, mode,
                ap_name or "(explore)",
            )  # fmt: skip
        return out

    def _advance(
        self,
        dynamic: dict[str, np.ndarray],
        patterns: BatchPatterns,
        ran: np.ndarray,
        going: np.ndarray,
    ) -> None:
        """:meth:`~ethobt.engine.interpreter.DriveState.advance` for the agents ``going`` (that
        ran ``ran``): ``(level + growth) - reduced``, then ``min(max_, max(min_, level))`` as
        Python's builtins take them."""
        for name, d in self._dynamic.items():
            reduced = np.zeros(len(ran))
            for a, reduces in enumerate(patterns.reduces):
                if name in reduces:
                    reduced[ran == a] = reduces[name]
            level = (dynamic[name][going] + d.growth) - reduced
            level = np.where(level > d.min, level, d.min)
            dynamic[name][going] = np.where(level < d.max, level, d.max)

    # The compiled form's public interface, for tick loops built on it (a lane of batched
    # experiments: ethobt/learning/batch_lane.py); the private names above may change.

    @property
    def dynamic_drives(self) -> Mapping[str, DynamicDrive]:
        """The drives whose level the loop keeps and advances (the others are expressions)."""
        return self._dynamic

    @property
    def ap_index(self) -> Mapping[str, int]:
        """Each action pattern's index, as ``aps``, ``tick_codes`` and ``advance`` number them."""
        return self._ap_index

    def levels(
        self, dynamic: Mapping[str, np.ndarray], columns: np.ndarray,
        rows: Callable[[int], PerceptVector],
    ) -> dict[str, np.ndarray]:  # fmt: skip
        """Every drive's level this tick: the kept ones as given, the rest from the percepts."""
        levels = dict(dynamic)
        for name, expr in self._expr:
            levels[name] = expr(columns, rows)
        return levels

    def aps(self, sbm: np.ndarray, dbm: np.ndarray) -> np.ndarray:
        """The AP index of each agent's selected DBM (-1: no DBM)."""
        out: np.ndarray = self._dbm_ap[sbm, dbm + 1]
        return out

    def explore_aps(self, sbm: np.ndarray) -> np.ndarray:
        """The AP index of each agent's SBM's explore branch (-1: none)."""
        out: np.ndarray = self._explore[sbm]
        return out

    def terminal(self, sbm: np.ndarray) -> np.ndarray:
        """Whether each agent's SBM is terminal (its goal ends the run)."""
        out: np.ndarray = self._terminal_sbm[sbm]
        return out

    def tick_codes(
        self, sbm: np.ndarray, dbm: np.ndarray, ran: np.ndarray, explored: np.ndarray
    ) -> np.ndarray:
        """One number per agent for what its tick ran, as ``run`` codes it (``segments``)."""
        ap = (sbm * self._code_dbm + dbm + 1) * self._code_ap + ran + 1
        out: np.ndarray = ap * 2 + explored
        return out

    def segments(
        self, codes: np.ndarray, ap_names: tuple[str, ...]
    ) -> dict[int, tuple[str, str | None, str | None, Mode, str]]:
        """What each of ``codes`` stands for (see ``_segments``)."""
        return self._segments(codes, ap_names)

    def advance(
        self, dynamic: dict[str, np.ndarray], patterns: BatchPatterns, ran: np.ndarray,
        going: np.ndarray,
    ) -> None:  # fmt: skip
        """The kept drives of the agents ``going`` after they ran ``ran`` (see ``_advance``)."""
        self._advance(dynamic, patterns, ran, going)

    def _check_nan(
        self,
        tick: int,
        columns: np.ndarray,
        levels: dict[str, np.ndarray],
        ev: BatchEvaluation,
        live: np.ndarray,
    ) -> None:
        """The single loop's check (ethobt/engine/nan.py): the drives, signals and SBM values
        summed must be finite, and the percepts' sum not NaN; only a flagged agent is named
        (``live[k]`` is the batch's agent of column k)."""
        assert ev.signals is not None
        states = np.zeros(columns.shape[1])
        for row in levels.values():
            states = states + row
        total = states + ev.sbm_values.sum(axis=0) + ev.signals.sum(axis=0)
        flagged = ~np.isfinite(total) | np.isnan(columns.sum(axis=0))
        for k in np.flatnonzero(flagged).tolist():
            percepts = self.world.row(int(live[k]))
            one = {name: float(v[k]) for name, v in levels.items()}
            single = self.interp.evaluate(percepts, one)
            names = list(self.interp.signal_index)
            sbm_names = [s.name for s in self.interp.sbms]
            error = nan_error(tick, percepts, one, single, names, sbm_names)
            if error is not None:
                raise error


_GOAL, _LIMIT, _STOPPED, _NONE = -1, -2, -3, -4
