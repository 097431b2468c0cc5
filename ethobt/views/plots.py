"""Matplotlib figures people would rather look at than read (Agg backend, PNG files)."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from functools import cache
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backend_bases import FigureCanvasBase  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ethobt.base.errors import PathError  # noqa: E402
from ethobt.base.fileio import (
    open_atomic,  # noqa: E402
)
from ethobt.dsl import registry  # noqa: E402
from ethobt.dsl.world import PoseKeys, pose_xy, scene_pose  # noqa: E402
from ethobt.engine.observers import (  # noqa: E402
    RunInfo,
    RunResult,  # noqa: E402
    TickRecord,
)
from ethobt.traces.writer import TRUE_PREFIX  # noqa: E402


class PathRecorder:
    """An observer keeping the robot's (x, y) at every tick and the AP that moved it, and the
    true state (the scene's bodies, the robot) at the first and the last tick: what
    :func:`plot_trajectory` draws. It grows with the run, so only ``run --plot`` uses it."""

    def __init__(self) -> None:
        self.path: list[tuple[float, float]] = []
        self.pose: PoseKeys | None = None  # the pose percepts the world's scene names
        self.scene: Mapping[str, object] | None = None  # the world's scene, if it has one
        self.aps: list[str] = []  # the AP (or "(learner)") of each step from path[i]
        self.first: dict[str, object] = {}  # the true state (``true.*`` percepts) at tick 0
        self.last: dict[str, object] = {}  # ... and at the end
        self.result: RunResult | None = None  # how the run ended, once it has

    def start(self, info: RunInfo) -> None:
        self.path, self.aps, self.first, self.last = [], [], {}, {}
        kind = registry.world(info.task.world.backend)
        self.scene = None if kind.scene is None else kind.scene(info.world)
        self.pose = scene_pose(self.scene)

    def tick(self, record: TickRecord) -> None:
        self.path.append(pose_xy(record.percepts, self.pose))
        self.aps.append(record.ap or "(learner)")
        if not self.path[1:]:
            self.first = _true_state(record.percepts)

    def end(self, result: RunResult) -> None:
        self.path.append(pose_xy(result.final, self.pose))
        self.last = _true_state(result.final)
        self.result = result

    def segments(self) -> list[tuple[str, int, int]]:
        """(AP, first step, last step + 1) of every stretch of one AP."""
        out: list[tuple[str, int, int]] = []
        for i, ap in enumerate(self.aps):
            if out and out[-1][0] == ap:
                out[-1] = (ap, out[-1][1], i + 1)
            else:
                out.append((ap, i, i + 1))
        return out


def _true_state(percepts: Mapping[str, object]) -> dict[str, object]:
    """The world's true state in a tick's percepts (``true.NAME.x`` -> ``NAME.x``), with the
    percepts under it (the robot's pose of a world that reports no true state)."""
    true = {k[len(TRUE_PREFIX) :]: v for k, v in percepts.items() if k.startswith(TRUE_PREFIX)}
    return {**percepts, **true}


def trajectory_figure(recorded: PathRecorder, result: RunResult, title: str = "") -> Figure:
    """The robot's path coloured by active action pattern (cf. Fig. 14 of the ASM paper),
    over the world's scene (walls, zones, the bodies where they started and ended) if the
    world is a plane; the title on two lines, whole: ``title``, then the verdict."""
    from ethobt.views.scene_draw import draw_arena

    fig, ax = plt.subplots(figsize=(5, 5.4))
    if recorded.scene is not None and recorded.scene.get("kind") != "arm":  # a plane's scene
        draw_arena(ax, recorded.scene, recorded.last or None, recorded.first or None)
    else:
        ax.set_xlim(-1.0, 1.0)
        ax.set_ylim(-1.0, 1.0)
        ax.set_aspect("equal")
    colours = plt.get_cmap("tab10")
    names: list[str] = []
    for name, start, end in recorded.segments():
        label = None if name in names else name
        if label:
            names.append(name)
        xs, ys = zip(*recorded.path[start : end + 1], strict=True)
        ax.plot(xs, ys, "-", color=colours(names.index(name) % 10), lw=2, label=label)
    if recorded.path:
        ax.plot(*recorded.path[0], "ko", label="start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    verdict = "success" if result.success else "failure"
    ax.set_title("\n".join(filter(None, [title, f"{verdict} in {result.steps} primitives"])))
    ax.legend(loc="lower right", fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def plot_trajectory(recorded: PathRecorder, result: RunResult, out: Path, title: str = "") -> None:
    """:func:`trajectory_figure`, saved to ``out``."""
    save_figure(trajectory_figure(recorded, result, title), out)


def plot_curves(
    curves: Mapping[str, Sequence[float]],
    out: Path,
    *,
    xlabel: str = "episode",
    ylabel: str = "steps",
    title: str = "",
    spread: Mapping[str, Sequence[float]] | None = None,
) -> None:
    """Learning curves, one line per method, with an optional ±spread band."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, ys in curves.items():
        xs = range(1, len(ys) + 1)
        (line,) = ax.plot(xs, ys, marker="o", ms=3, label=name)
        if spread and name in spread:
            lo = [y - s for y, s in zip(ys, spread[name], strict=True)]
            hi = [y + s for y, s in zip(ys, spread[name], strict=True)]
            ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.15)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    save_figure(fig, out)


@cache
def _image_formats() -> list[str]:
    return sorted(FigureCanvasBase.get_supported_filetypes())


def figure_format(out: Path) -> str:
    """The image format named by ``out``'s extension; PathError if matplotlib cannot write it
    (checked before a run, so that a bad name never wastes one)."""
    known = _image_formats()
    kind = out.suffix.lower().lstrip(".")
    if kind not in known:
        raise PathError(out, f"unknown image format '{out.suffix}' (known: {', '.join(known)})")
    return kind


def save_figure(fig: Figure, out: Path, dpi: int = 120) -> None:
    """Save and close ``fig``, atomically (:mod:`ethobt.base.fileio`)."""
    kind = figure_format(out)
    fig.tight_layout()
    with open_atomic(out) as fh:
        fig.savefig(fh, dpi=dpi, format=kind)
    plt.close(fig)


#: No date in a picture's metadata (svg, pdf): the same figure gives the same bytes.
_UNDATED: dict[str, dict[str, None]] = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}


def figure_bytes(
    fig: Figure, fmt: str = "png", dpi: int = 120, bbox_inches: str | None = None
) -> bytes:
    """The figure rendered in memory (then closed), ready for
    :func:`ethobt.base.fileio.write_atomic`; ``bbox_inches="tight"`` crops it to its content."""
    buffer = io.BytesIO()
    with plt.rc_context({"svg.hashsalt": "ethobt"}):  # the same figure, the same bytes
        undated = _UNDATED.get(fmt)
        fig.savefig(buffer, format=fmt, dpi=dpi, bbox_inches=bbox_inches, metadata=undated)
    plt.close(fig)
    return buffer.getvalue()
