"""Matplotlib figures people would rather look at than read (Agg backend, PNG files)."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ethobt.fileio import write_atomic  # noqa: E402
from ethobt.interpreter import RunResult  # noqa: E402


def plot_trajectory(result: RunResult, out: Path, title: str = "", half_size: float = 1.0) -> None:
    """The robot's path coloured by active action pattern (cf. Fig. 14 of the ASM paper)."""
    fig, ax = plt.subplots(figsize=(5, 5))
    colours = plt.get_cmap("tab10")
    names: list[str] = []
    for seg in result.timeline:
        name = seg.ap or "(learner)"
        label = None if name in names else name
        if label:
            names.append(name)
        xs, ys = zip(*result.path[seg.start : seg.end + 1], strict=True)
        ax.plot(xs, ys, "-", color=colours(names.index(name) % 10), lw=2, label=label)
    if result.path:
        ax.plot(*result.path[0], "ko", label="start")
    ax.set_xlim(-half_size, half_size)
    ax.set_ylim(-half_size, half_size)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    verdict = "success" if result.success else "failure"
    ax.set_title(f"{title}: {verdict} in {result.steps} primitives".strip(": "))
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(True, alpha=0.3)
    save_figure(fig, out)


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


def figure_bytes(fig: plt.Figure, fmt: str = "png", dpi: int = 120, **options: Any) -> bytes:
    """The figure rendered in memory (then closed), ready for :func:`ethobt.fileio.write_atomic`."""
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, **options)
    plt.close(fig)
    return buf.getvalue()


def save_figure(fig: plt.Figure, out: Path, dpi: int = 120) -> None:
    """Lay out and write the figure as a PNG, atomically."""
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    write_atomic(out, figure_bytes(fig, "png", dpi))
