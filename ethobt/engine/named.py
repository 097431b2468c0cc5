"""Reading an :class:`~ethobt.engine.values.Evaluation` by name instead of by index.

``ev.sbms["pbig"].dbms["push"].value`` is V of eq. (1), ``.passed`` V̂ of eq. (2),
``ev.sbms["pbig"].value`` V_SBM of eq. (5), ``ev.selected.dbm == "push"`` the selection of
eq. (4), ``ev.pfs["near"]`` a perception filter's value. The views are built on first access
from the index fields, which the tick loop keeps using for speed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Names:
    """The names behind an evaluation's indices, shared by every tick of one evaluator."""

    signals: tuple[str, ...]
    sbms: tuple[str, ...]
    dbms: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class DbmView:
    name: str
    value: float  # V of eq. (1)
    passed: float  # V̂ of eq. (2)
    selected: bool


@dataclass(frozen=True)
class SbmView:
    name: str
    value: float  # V_SBM of eq. (5)
    selected: bool
    dbms: Mapping[str, DbmView]


@dataclass(frozen=True)
class Selection:
    """The winners of eq. (4): the SBM, and its DBM (None when it explores)."""

    sbm: str
    dbm: str | None


def sbm_views(
    names: Names,
    sbm_values: Sequence[float],
    dbm_values: Sequence[Sequence[float]],
    dbm_passed: Sequence[Sequence[float]],
    sbm: int,
    dbm: int | None,
) -> dict[str, SbmView]:
    """Every SBM with its DBMs, by name."""
    out: dict[str, SbmView] = {}
    for i, sbm_name in enumerate(names.sbms):
        dbms = {
            d: DbmView(d, dbm_values[i][j], dbm_passed[i][j], i == sbm and j == dbm)
            for j, d in enumerate(names.dbms[i])
        }
        out[sbm_name] = SbmView(sbm_name, sbm_values[i], i == sbm, dbms)
    return out


def selection(names: Names, sbm: int, dbm: int | None) -> Selection:
    return Selection(names.sbms[sbm], None if dbm is None else names.dbms[sbm][dbm])
