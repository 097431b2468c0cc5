"""The pydantic models every trace line is validated with before it is used (the reader's check).

The typed dicts of :mod:`ethobt.traces.records` are what code reads; these models say what a
line must hold for that reading to be safe: every key of its typed dict with the right type
(strict: no ``"3"`` for 3, no ``true`` for a number, no infinite number: one that was not finite
is written ``null``),
an in-tree per SBM whose ``next`` links name its own DBMs and reach a goal leaf without a
cycle, and tick lines whose per-SBM arrays match the header's structure. Keys a model does not
name are ignored, so a later writer may add some. The first bad field is reported with its path,
e.g. ``header: sbms.pbig.next[1]: 'nowhere' is not a DBM of the SBM``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ethobt.engine.settings import MAX_STEPS

#: a number as written: ``null`` where it was not finite
Num = float | None


class _Model(BaseModel):
    model_config = ConfigDict(strict=True, extra="ignore", frozen=True, allow_inf_nan=False)


class WorldModel(_Model):
    name: str
    backend: str
    params: dict[str, object]
    seed: int
    start: str | None


class SbmModel(_Model):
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

    @model_validator(mode="after")
    def _in_tree(self) -> SbmModel:
        """One entry per DBM in every list, and ``next`` links that end at a goal leaf."""
        n = len(self.dbms)
        for key in ("next", "pf", "releaser", "ap"):
            if len(getattr(self, key)) != n:
                raise ValueError(f"'{key}' has {len(getattr(self, key))} entries for {n} DBMs")
        index = {name: i for i, name in enumerate(self.dbms)}
        if len(index) != n:
            raise ValueError("a DBM name appears twice in 'dbms'")
        for i, child in enumerate(self.next):
            if child is not None and child not in index:
                raise ValueError(f"next[{i}]: {child!r} is not a DBM of the SBM")
        for i in range(n):  # follow each DBM's path: a cycle never reaches a leaf
            seen, j = set(), i
            while (child := self.next[j]) is not None:
                if j in seen:
                    raise ValueError(f"next[{i}]: the path from {self.dbms[i]!r} is a cycle")
                seen.add(j)
                j = index[child]
        return self


class ZoneModel(_Model):
    name: str
    x: float
    y: float
    r: float
    colour: str


class BodyModel(_Model):
    name: str
    half: float
    colour: str


class SceneModel(_Model):
    """The keys of a scene that ``plot`` and the monitor draw; a world kind may add others."""

    kind: str | None = None
    half_size: float = 1.0
    zones: list[ZoneModel] = []
    bodies: list[BodyModel] = []
    pose: list[str] | None = Field(None, min_length=3, max_length=3)
    robot_radius: float = 0.12
    half_fov: float = 30.0
    camera_range: float = 1.0
    joints: int = Field(2, ge=0, le=64)
    links: list[float] = []
    goals: dict[str, list[float]] = {}


class HeaderModel(_Model):
    ethobt_trace: int
    ethobt_version: str
    created: str
    task: str
    task_file: str | None
    task_sha256: str | None
    world: WorldModel
    seed: int | None
    start: str | None
    max_steps: int = Field(ge=1, le=MAX_STEPS)
    scene: SceneModel | None
    signals: list[str]
    sbms: dict[str, SbmModel] = Field(min_length=1)
    #: a rotated part after the first: the number of its first tick (absent: 0)
    first_tick: int = Field(0, ge=0)


class TermsModel(_Model):
    V: Num
    drives: Num
    perception: Num
    effect: Num


class ColumnsModel(_Model):
    V: list[Num]
    V_hat: list[Num]
    STEP: list[Literal[0, 1]]
    released: list[Literal[0, 1]]


class SelectionModel(_Model):
    sbm: str
    sbm_reason: Literal["argmax", "tie"]
    dbm: str | None
    reason: Literal["argmax", "tie", "explore"]
    ap: str | None
    mode: Literal["exploit", "explore"]
    action: str | list[Num]


class TickModel(_Model):
    tick: int = Field(ge=0)
    percepts: dict[str, bool | Num]
    true: dict[str, bool | Num]
    drives: dict[str, Num]
    signals: list[Num]
    sbms: dict[str, TermsModel]
    dbms: dict[str, ColumnsModel]
    selected: SelectionModel


class OutcomeModel(_Model):
    success: bool
    reason: str
    steps: int = Field(ge=0)
    message: str


class ResultModel(_Model):
    result: OutcomeModel


def first_error(err: ValidationError) -> str:
    """The first bad field of a line: its path (``sbms.pbig.next[1]``) and what is wrong."""
    first = err.errors(include_url=False)[0]
    path = ""
    for part in first["loc"]:
        path += f"[{part}]" if isinstance(part, int) else f".{part}" if path else str(part)
    message = first["msg"].removeprefix("Value error, ")
    return f"{path}: {message}" if path else message


def tick_fits(tick: TickModel, header: HeaderModel) -> str | None:
    """Why a valid tick line does not fit the header's structure (None if it does): the same
    SBMs, one array entry per DBM and per signal, a selection of its own SBMs and DBMs."""
    sbms: Mapping[str, SbmModel] = header.sbms
    if len(tick.signals) != len(header.signals):
        return f"signals: {len(tick.signals)} values for {len(header.signals)} signals"
    for key, given in (("sbms", tick.sbms), ("dbms", tick.dbms)):
        if given.keys() != sbms.keys():
            return f"{key}: the SBMs {sorted(given)}, the header's are {sorted(sbms)}"
    for name, cols in tick.dbms.items():
        n = len(sbms[name].dbms)
        for key in ("V", "V_hat", "STEP", "released"):
            if len(getattr(cols, key)) != n:
                return f"dbms.{name}.{key}: {len(getattr(cols, key))} values for {n} DBMs"
    sel = tick.selected
    if sel.sbm not in sbms:
        return f"selected.sbm: {sel.sbm!r} is not an SBM of the header"
    if sel.dbm is not None and sel.dbm not in sbms[sel.sbm].dbms:
        return f"selected.dbm: {sel.dbm!r} is not a DBM of {sel.sbm!r}"
    return None
