"""The lines of a trace, format version 2 (docs/trace-format.md), as typed dicts.

A trace is JSON Lines: one :class:`TraceHeader`, one :class:`TickLine` per tick, and a
:class:`ResultLine` once the run has ended. A number that was not finite is written as ``null``
(so a read-back ``float`` field may hold ``None``); the writer (:mod:`ethobt.traces.writer`) and
the reader (:mod:`ethobt.traces.reader`) both use these shapes.
"""

from __future__ import annotations

from typing import Literal, TypedDict

from ethobt.base.errors import EthobtError

TRACE_VERSION = 2

Reason = Literal["argmax", "tie"]
TickKey = Literal["tick", "percepts", "true", "drives", "signals", "sbms", "dbms", "selected"]
#: the keys every tick line has, in the order they are written
TICK_KEYS: tuple[TickKey, ...] = (
    "tick", "percepts", "true", "drives", "signals", "sbms", "dbms", "selected",
)  # fmt: skip
SelectionKey = Literal["sbm", "dbm", "ap", "mode"]
#: what makes a switch of the selection (:func:`ethobt.traces.query.switches`)
SELECTION_KEYS: tuple[SelectionKey, ...] = ("sbm", "dbm", "ap", "mode")
DbmColumn = Literal["V", "V_hat", "STEP", "released"]
DBM_COLUMNS: tuple[DbmColumn, ...] = ("V", "V_hat", "STEP", "released")


class TraceFormatError(EthobtError, ValueError):
    """A trace file that is not a version-2 ethobt trace; ``str()`` is ``FILE:LINE:COL: why``."""


class WorldRecord(TypedDict):
    """The world a run used: backend (after ``--world``), parameters, seed and start."""

    name: str
    backend: str
    params: dict[str, object]
    seed: int
    start: str | None


class SbmStructure(TypedDict):
    """One SBM of the header: its DBMs in the order of the tick arrays, and what links them."""

    dbms: list[str]
    next: list[str | None]
    pf: list[str]
    releaser: list[str]
    ap: list[str]
    drives: list[str]
    perception: list[str]
    effect_gain: float
    goal: str | None
    terminal: bool
    explore: str | None


class TraceHeader(TypedDict):
    """Line 1: the task, its file's sha256, the world, the run's arguments and the structure."""

    ethobt_trace: int
    ethobt_version: str
    created: str
    task: str
    task_file: str | None
    task_sha256: str | None
    world: WorldRecord
    seed: int | None
    start: str | None
    max_steps: int
    scene: dict[str, object] | None
    signals: list[str]
    sbms: dict[str, SbmStructure]


class SbmTerms(TypedDict):
    """Eq. (5) for one SBM: ``V = drives + perception + effect``."""

    V: float
    drives: float
    perception: float
    effect: float


class DbmColumns(TypedDict):
    """Per DBM of one SBM (header order): eqs. (1)-(3) and the release gate of eq. (2)."""

    V: list[float]
    V_hat: list[float]
    STEP: list[int]
    released: list[int]


class Selection(TypedDict):
    """The selection of eqs. (4)-(5), why it was made, and the action sent to the world."""

    sbm: str
    sbm_reason: Reason
    dbm: str | None
    reason: Literal["argmax", "tie", "explore"]
    ap: str | None
    mode: Literal["exploit", "explore"]
    action: str | list[float]


class TickLine(TypedDict):
    """One tick of the loop (Fig. 5), written after the selection."""

    tick: int
    percepts: dict[str, float | bool]
    true: dict[str, float | bool]
    drives: dict[str, float]
    signals: list[float]
    sbms: dict[str, SbmTerms]
    dbms: dict[str, DbmColumns]
    selected: Selection


class RunOutcome(TypedDict):
    """How the run ended, as :class:`ethobt.engine.observers.RunResult` says."""

    success: bool
    reason: str
    steps: int
    message: str


class ResultLine(TypedDict):
    """The last line, once the run has ended."""

    result: RunOutcome


class Switch(TypedDict):
    """A tick where the selected SBM, DBM, AP or mode changed."""

    tick: int
    sbm: str
    dbm: str | None
    ap: str | None
    mode: str

