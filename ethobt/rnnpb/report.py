"""What an experiment writes: summary.json, curves.npz, the Fig. 9 curves, and for the
analysed network at each checkpoint its PB map (Figs. 10-12), movements and model file."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from ethobt.base.bounded import finite_json
from ethobt.base.fileio import write_atomic
from ethobt.rnnpb.experiment import ExperimentResult
from ethobt.rnnpb.model_io import Model, save_model
from ethobt.rnnpb.pbmap import pb_map


def write_results(
    result: ExperimentResult, out: Path, grid: int = 21, recognize_iterations: int = 300
) -> dict[str, object]:
    """Write summary.json, curves.npz, the selected network per checkpoint and the figures.

    Figures: ``errors.png`` (Fig. 9), ``pbmap_<it>.png`` and ``movements_<it>.png``
    (Figs. 10-12) for the selected network at each checkpoint.
    """
    from ethobt.rnnpb import plots

    out.mkdir(parents=True, exist_ok=True)
    refs = result.refs
    seqs = np.swapaxes(result.demos, 0, 1)
    summary = result.summary()
    buffer = io.BytesIO()
    np.savez(
        buffer,
        iterations=result.iterations,
        e_goal=result.e_goal,
        e_shape=result.e_shape,
        recognized_pb=result.imitation.pb,
        recognized_e_goal=result.imitation.e_goal,
        recognized_e_shape=result.imitation.e_shape,
    )
    write_atomic(out / "curves.npz", buffer.getvalue())
    plots.plot_error_curves(
        result.iterations,
        result.e_goal.mean(axis=(1, 2)),
        result.e_shape.mean(axis=(1, 2)),
        out / "errors.png",
    )
    k = result.selected_network()
    maps: dict[str, object] = {}
    for it, (params, pb) in sorted(result.checkpoints.items()):
        one = params.select(slice(k, k + 1))
        pmap = pb_map(one, refs.robot.sizes, seqs, refs.timing, grid, recognize_iterations)
        plots.plot_pb_map(pmap, refs.names, out / f"pbmap_{it}.png", f"network {k}, iteration {it}")
        plots.plot_movements(
            seqs, pmap.generated, refs.names, out / f"movements_{it}.png", refs.robot.name == "arm2"
        )
        model = Model(
            params=one,
            sizes=refs.robot.sizes,
            timing=refs.timing,
            hyper=result.config.hyper,
            names=refs.names,
            pb=pb[k],
            y0=result.demos[0, 0],
            demos=result.demos,
            iterations=it,
        )
        save_model(out / f"network{k}_{it}.npz", model)
        maps[str(it)] = {
            "recognized_pb": pmap.recognized.round(4).tolist(),
            "recognized_e_goal": pmap.recognized_e_goal.round(5).tolist(),
            "recognized_e_shape": pmap.recognized_e_shape.round(5).tolist(),
        }
    summary["checkpoints"] = maps
    write_atomic(out / "summary.json", json.dumps(finite_json(summary), indent=2) + "\n")
    return summary
