"""Matplotlib figures of the RNNPB paper: Fig. 9 error curves, Figs. 10-12 PB maps and movements."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ethobt.base.arm_geometry import forward_kinematics  # noqa: E402
from ethobt.rnnpb.network import Array  # noqa: E402
from ethobt.rnnpb.pbmap import PbMap  # noqa: E402
from ethobt.views.plots import save_figure  # noqa: E402

#: Marker per goal (direction) and colour per style, as in Figs. 10-11.
_MARKERS = {"A": "^", "B": "v"}
_COLOURS = {"1": "tab:red", "2": "tab:green", "3": "tab:blue"}


def _save(fig: Figure, path: Path) -> None:
    save_figure(fig, path, dpi=110)


def plot_error_curves(iterations: Array, e_goal: Array, e_shape: Array, path: Path) -> None:
    """Fig. 9: E_goal and E_shape averaged over networks and actions against iterations."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(iterations, e_goal, label="E_goal", color="tab:red")
    ax.plot(iterations, e_shape, label="E_shape", color="tab:blue")
    ax.axhline(0.05, color="grey", lw=0.8, ls="--", label="0.05")
    ax.set_xlabel("iteration")
    ax.set_ylabel("error (normalised joints)")
    ax.legend()
    _save(fig, path)


def plot_training_loss(iterations: Array, loss: Array, path: Path) -> None:
    """Training error E of eq. (4) per iteration (log scale)."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.semilogy(iterations, loss)
    ax.set_xlabel("iteration")
    ax.set_ylabel("E (eq. 4)")
    _save(fig, path)


def _style(name: str) -> tuple[str, str]:
    return _MARKERS.get(name[:1], "o"), _COLOURS.get(name[1:], "tab:purple")


def plot_pb_map(pmap: PbMap, names: tuple[str, ...], path: Path, title: str = "") -> None:
    """Figs. 10-11 (left): eq. (14) over the PB grid, markers sized by 1/E_shape."""
    fig, ax = plt.subplots(figsize=(4.6, 4.4))
    gx, gy = np.meshgrid(pmap.axis, pmap.axis, indexing="ij")
    size = 4.0 / np.maximum(pmap.error, 1e-3)
    size = 80.0 * size / size.max()
    for i, name in enumerate(names):
        marker, colour = _style(name)
        sel = pmap.nearest == i
        ax.scatter(gx[sel], gy[sel], s=size[sel], marker=marker, color=colour, label=name)
        rx, ry = pmap.recognized[i]
        ax.scatter([rx], [ry], s=160, facecolors="none", edgecolors="k")
        ax.scatter([rx], [ry], s=40, marker=marker, color=colour, edgecolors="k")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel("PB 1")
    ax.set_ylabel("PB 2")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    _save(fig, path)


def plot_movements(
    refs: Array, gens: Array, names: tuple[str, ...], path: Path, arm2: bool = True
) -> None:
    """Figs. 10-11 (right): generated (thick) against reference (thin) movements (L, S, n_io).

    With ``arm2`` the hand paths of the virtual two-joint arm are drawn too.
    """
    n = len(names)
    cols = 2 if arm2 else 1
    fig, axes = plt.subplots(n, cols, figsize=(3.2 * cols + 1, 1.5 * n), squeeze=False)
    for i, name in enumerate(names):
        ax = axes[i, 0]
        for j in range(refs.shape[-1]):
            line = ax.plot(refs[:, i, j], lw=0.8)[0]
            ax.plot(gens[:, i, j], lw=2.2, color=line.get_color(), alpha=0.8)
        ax.set_ylim(0, 1)
        ax.set_ylabel(name)
        if arm2:
            hr, hg = forward_kinematics(refs[:, i])[:, 2], forward_kinematics(gens[:, i])[:, 2]
            axes[i, 1].plot(hr[:, 0], hr[:, 1], lw=0.8, color="k")
            axes[i, 1].plot(hg[:, 0], hg[:, 1], lw=2.2, color=_style(name)[1])
            axes[i, 1].set_aspect("equal")
    axes[-1, 0].set_xlabel("step")
    _save(fig, path)


def plot_generation(gen: Array, path: Path, arm2: bool) -> None:
    """One generated movement (L, n_io): joint angles and, for the two-joint arm, the hand path."""
    cols = 2 if arm2 else 1
    fig, axes = plt.subplots(1, cols, figsize=(4 * cols, 3.2), squeeze=False)
    for j in range(gen.shape[-1]):
        axes[0, 0].plot(gen[:, j], label=f"q{j}")
    axes[0, 0].set_ylim(0, 1)
    axes[0, 0].set_xlabel("step")
    axes[0, 0].legend()
    if arm2:
        pts = forward_kinematics(gen)
        axes[0, 1].plot(pts[:, 2, 0], pts[:, 2, 1], color="tab:red")
        for k in (0, len(gen) - 1):
            axes[0, 1].plot(pts[k, :, 0], pts[k, :, 1], "-o", color="grey", lw=1)
        axes[0, 1].set_aspect("equal")
    _save(fig, path)
