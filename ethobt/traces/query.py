"""Questions asked of a trace's lines: the switches of the selection, the robot's path, a
DBM's row (``replay``, ``plot`` and the monitor)."""

from __future__ import annotations

from collections.abc import Sequence

from ethobt.dsl.world import PoseKeys, pose_xy
from ethobt.traces.records import (
    DBM_COLUMNS,
    SELECTION_KEYS,
    DbmColumn,
    Switch,
    TickLine,
    TraceHeader,
)


def switches(ticks: Sequence[TickLine]) -> list[Switch]:
    """The ticks where the selected SBM, DBM, AP or mode changed (the first tick included)."""
    out: list[Switch] = []
    last: tuple[str | None, ...] | None = None
    for t in ticks:
        sel = t["selected"]
        key = tuple(sel[k] for k in SELECTION_KEYS)
        if key != last:
            out.append(
                {"tick": t["tick"], "sbm": sel["sbm"], "dbm": sel["dbm"], "ap": sel["ap"],
                 "mode": sel["mode"]}
            )  # fmt: skip
            last = key
    return out


def robot_xy(tick: TickLine, pose: PoseKeys | None) -> tuple[float, float]:
    """The robot's position (the pose its scene names): the true one where the world reported
    it, else its estimate."""
    src = tick["true"] if pose is not None and pose[0] in tick["true"] else tick["percepts"]
    return pose_xy(src, pose)


def dbm_rows(
    header: TraceHeader, tick: TickLine, sbm: str
) -> dict[str, dict[DbmColumn, float | int]]:
    """One SBM's DBMs at a tick, by name: V, V̂, STEP and the released gate."""
    names = header["sbms"][sbm]["dbms"]
    cols = tick["dbms"][sbm]
    return {n: {k: cols[k][j] for k in DBM_COLUMNS} for j, n in enumerate(names)}
