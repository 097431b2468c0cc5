"""``ethobt plot TRACE``: motivation over time and the arena, drawn from a trace alone.

``values.png``: V_SBM of every SBM (eq. (5)) and, per SBM, V (eq. (1), solid) and V̂ (eq. (2),
dashed) of its DBMs over the ticks, with every switch of the selection marked.
``arena.png``: the scene's walls and zones, its bodies at start and end, the robot's path
coloured by the running AP and its last pose with the camera's field of view (or, for an arm
world, the joint angles over time). The geometry is the header's ``scene``.

A long trace is drawn from at most :data:`MAX_POINTS` evenly spaced ticks per curve (every tick
of a shorter one) and the path from those ticks and every switch, so that a plot costs what
reading the trace costs (docs/trace-format.md, "Limits").
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.axes import Axes

from ethobt.dsl.world import scene_pose
from ethobt.traces.reader import Trace
from ethobt.traces.records import TickLine
from ethobt.views.plots import save_figure
from ethobt.views.scene_draw import draw_arena

#: Most DBM curves per SBM panel: the ever-selected ones first, then the largest V.
MAX_CURVES = 8
#: Most ticks a curve is drawn from; a longer trace is sampled evenly (first and last kept).
MAX_POINTS = 4000
#: Most switches labelled with their SBM/DBM (all are marked).
MAX_LABELS = 60


def plot_trace(trace: Trace, out_dir: Path) -> list[Path]:
    """Write the trace's figures into ``out_dir``; return their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [out_dir / "values.png", out_dir / "arena.png"]
    plot_values(trace, written[0])
    plot_scene(trace, written[1])
    return written


def sampled(count: int, limit: int = MAX_POINTS) -> list[int]:
    """Indices of at most ``limit`` (+1) evenly spaced items of ``count``, first and last kept."""
    step = max(1, math.ceil(count / limit))
    picked = list(range(0, count, step))
    if count and picked[-1] != count - 1:
        picked.append(count - 1)
    return picked


def _sampled_ticks(trace: Trace) -> tuple[list[int], list[TickLine]]:
    """The tick numbers and lines a curve is drawn from."""
    picked = sampled(len(trace.ticks))
    return [trace.first + i for i in picked], [trace.ticks[i] for i in picked]


def _mark_switches(ax: Axes, trace: Trace, label: bool) -> None:
    ticks = [sw["tick"] for sw in trace.switches()[1:]]
    if ticks:
        ax.vlines(ticks, 0, 1, transform=ax.get_xaxis_transform(), color="#adb5bd", lw=0.8,
                  ls=":")  # fmt: skip
    if label:
        for sw in trace.switches()[:MAX_LABELS]:
            text = f"{sw['sbm']}/{sw['dbm'] or sw['ap'] or '-'}"
            ax.annotate(text, (sw["tick"], 1.0), xycoords=("data", "axes fraction"),
                        rotation=60, fontsize=6, va="bottom")  # fmt: skip


def _chosen_dbms(trace: Trace, lines: Sequence[TickLine], sbm: str) -> list[int]:
    names = trace.header["sbms"][sbm]["dbms"]
    picked = {s["dbm"] for s in trace.switches() if s["sbm"] == sbm and s["dbm"]}
    order = [i for i, n in enumerate(names) if n in picked]
    best = [max((t["dbms"][sbm]["V"][i] or 0.0 for t in lines), default=0.0)
            for i in range(len(names))]  # fmt: skip
    rest = sorted((i for i in range(len(names)) if i not in order), key=lambda i: -best[i])
    return [*order, *(i for i in rest if best[i] > 0)][:MAX_CURVES]


def plot_values(trace: Trace, out: Path) -> None:
    sbms = list(trace.header["sbms"])
    ticks, lines = _sampled_ticks(trace)
    fig, axes = plt.subplots(1 + len(sbms), 1, figsize=(9, 2.4 * (1 + len(sbms))), sharex=True)
    ax = axes[0]
    for name in sbms:
        ax.plot(ticks, [t["sbms"][name]["V"] for t in lines], lw=1.5, label=name)
    ax.set_ylabel("V_SBM (eq. 5)")
    ax.legend(fontsize=7, loc="upper right")
    _mark_switches(ax, trace, label=True)
    for ax, name in zip(axes[1:], sbms, strict=True):
        names = trace.header["sbms"][name]["dbms"]
        for k, i in enumerate(_chosen_dbms(trace, lines, name)):
            colour = plt.get_cmap("tab10")(k % 10)
            ax.plot(ticks, [t["dbms"][name]["V"][i] for t in lines], color=colour,
                    lw=1.3, label=f"{names[i]} V")  # fmt: skip
            ax.plot(ticks, [t["dbms"][name]["V_hat"][i] for t in lines], color=colour,
                    lw=1.0, ls="--", label=f"{names[i]} V̂")  # fmt: skip
        ax.set_ylabel(f"{name}: V, V̂")
        ax.legend(fontsize=6, loc="upper right", ncol=2)
        _mark_switches(ax, trace, label=False)
    axes[-1].set_xlabel("tick")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{trace.header['task']}: motivation over time", fontsize=10)
    save_figure(fig, out)


def plot_scene(trace: Trace, out: Path) -> None:
    scene = trace.header.get("scene") or {}
    if scene.get("kind") == "arm":
        _plot_joints(trace, out)
    else:
        _plot_arena(trace, scene, out)


def _plot_arena(trace: Trace, scene: Mapping[str, object], out: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 6))
    ticks = trace.ticks
    _draw_path(ax, trace)
    if ticks:
        first, last = ticks[0]["true"], ticks[-1]
        pose = scene_pose(scene)
        known = pose is not None and pose[0] in last["true"]
        state = last["true"] if known else {**last["percepts"], **last["true"]}
        draw_arena(ax, scene, state, first)
    else:
        draw_arena(ax, scene, None)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ok = None if trace.result is None else trace.result["success"]
    verdict = "unfinished" if ok is None else "success" if ok else "failure"
    ax.set_title(f"{trace.header['task']}: {verdict} after {len(ticks)} ticks", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    save_figure(fig, out)


def _draw_path(ax: Axes, trace: Trace) -> None:
    """The path, one line per AP (its segments split by gaps), from the sampled ticks and the
    first tick of every switch."""
    path = trace.path_xy()
    switches = trace.switches()
    starts = [sw["tick"] - trace.first for sw in switches]
    shown = sorted({*sampled(len(path)), *starts})
    lines: dict[str, tuple[list[float], list[float]]] = {}
    for i, sw in enumerate(switches):
        end = starts[i + 1] if i + 1 < len(starts) else len(path)
        xs, ys = lines.setdefault(sw["ap"] or "(learner)", ([], []))
        if xs:
            xs.append(math.nan)
            ys.append(math.nan)
        for j in shown[bisect_left(shown, starts[i]) : bisect_right(shown, end)]:
            xs.append(path[j][0])
            ys.append(path[j][1])
    for k, (name, (xs, ys)) in enumerate(lines.items()):
        ax.plot(xs, ys, "-", lw=2, color=plt.get_cmap("tab10")(k % 10), label=name)
    if path:
        ax.plot(*path[0], "ko", ms=5, label="start")


def _plot_joints(trace: Trace, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ticks, lines = _sampled_ticks(trace)
    joints = (trace.header.get("scene") or {}).get("joints")
    for j in range(joints if isinstance(joints, int) else 2):
        ys = [t["true"].get(f"q{j}", t["percepts"].get(f"arm.q{j}", math.nan)) for t in lines]
        ax.plot(ticks, ys, label=f"joint {j}")
    _mark_switches(ax, trace, label=True)
    ax.set_xlabel("tick")
    ax.set_ylabel("normalised joint angle")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    save_figure(fig, out)
