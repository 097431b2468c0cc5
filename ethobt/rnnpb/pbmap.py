"""PB-space analysis of Figs. 10-12 of the RNNPB paper (eq. 14).

For a grid of PB values one network generates a movement from each; eq. (14) names the
reference movement with the smallest E_shape, and the marker size in the figure is
inversely proportional to that error. The recognised PBs (eq. 10) of the references are
drawn on top.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ethobt.rnnpb.metrics import errors
from ethobt.rnnpb.network import Array, Params, Sizes
from ethobt.rnnpb.references import Timing
from ethobt.rnnpb.training import generate, recognize


@dataclass(frozen=True)
class PbMap:
    """Eq. (14) on a ``grid x grid`` lattice of PB values, plus the recognised PBs."""

    axis: Array  # (G,) PB values along each axis
    nearest: Array  # (G, G) index of the reference with minimal E_shape (S_x of eq. 14)
    error: Array  # (G, G) that minimal E_shape
    recognized: Array  # (S, 2) recognised PB of each reference
    recognized_e_goal: Array  # (S,) E_goal of regenerating each reference from its PB
    recognized_e_shape: Array  # (S,)
    generated: Array  # (L, S, n_io) movements regenerated from the recognised PBs


def pb_map(
    params: Params,
    sizes: Sizes,
    seqs: Array,
    timing: Timing,
    grid: int = 21,
    recognize_iterations: int = 300,
) -> PbMap:
    """Eq. (14) for one network (K = 1) and references seqs (L, S, n_io)."""
    if params.k != 1:
        raise ValueError(f"a PB map is drawn for one network, got K={params.k}")
    if sizes.n_pb != 2:
        raise ValueError("PB maps need exactly two PB units")
    axis = (np.arange(grid) + 0.5) / grid
    pbs = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(1, -1, 2)
    gen = generate(params, sizes, pbs, seqs[0, :1], seqs.shape[0])[:, 0]  # (L, G*G, n_io)
    shape = errors(seqs[:, None], gen[:, :, None], timing).e_shape  # (G*G, S)
    x_rec, _ = recognize(params, sizes, seqs, iterations=recognize_iterations)
    regen = generate(params, sizes, x_rec, seqs[0], seqs.shape[0])[:, 0]  # (L, S, n_io)
    err = errors(seqs, regen, timing)
    return PbMap(
        axis=axis,
        nearest=np.argmin(shape, axis=1).reshape(grid, grid),
        error=shape.min(axis=1).reshape(grid, grid),
        recognized=x_rec[0],
        recognized_e_goal=err.e_goal,
        recognized_e_shape=err.e_shape,
        generated=regen,
    )
