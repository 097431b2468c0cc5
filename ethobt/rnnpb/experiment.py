"""The 100-network experiments of Sec. V of the RNNPB paper (Fig. 9, success counts, Figs. 10-12).

K networks with different initial psi^0 learn the same reference movements in one
ensemble. Every ``eval_every`` iterations each network generates every movement closed
loop from its learned PB and E_goal / E_shape (eqs. 12-13) are recorded; at the
checkpoints (default 0, 8000 and the last iteration, as in Figs. 10-11) the ensemble is
kept for the PB-space analysis.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ethobt.bounded import finite_json
from ethobt.fileio import open_atomic, write_atomic
from ethobt.rnnpb.metrics import GOAL_THRESHOLD, errors, first_below, successful, successful_mean
from ethobt.rnnpb.model_io import Model, save_model
from ethobt.rnnpb.network import Array, Params, init_params, init_pb_internal
from ethobt.rnnpb.pbmap import pb_map
from ethobt.rnnpb.references import ReferenceSet, Timing, references
from ethobt.rnnpb.training import Ensemble, Hyper, generate

#: Threshold on the mean E_shape for "means learned" (developmental order). A network that
#: reaches the goals along each goal's average path has E_shape 0.046 (case 1), 0.070
#: (case 2), 0.031 (arm3), so only a network that separates the styles gets below 0.02.
SHAPE_THRESHOLD = 0.02
#: The paper's success counts at 200,000 iterations (Sec. V-A and V-B).
PAPER_COUNTS = {"arm2-case1": 36, "arm2-case2": 31, "arm3": 6}


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: which movements, how many networks, how long, how to learn."""

    case: int = 1
    robot: str = "arm2"
    networks: int = 100
    iterations: int = 200_000
    hyper: Hyper = field(default_factory=Hyper)
    seed: int = 0
    init_scale: float = 1.0
    pb_spread: float = 1.0
    checkpoints: tuple[int, ...] = (0, 8000, 200_000)
    eval_every: int = 500
    timing: Timing = field(default_factory=Timing)

    @property
    def label(self) -> str:
        """Key of the paper's count: ``arm2-case1``, ``arm2-case2`` or ``arm3``."""
        return "arm3" if self.robot == "arm3" else f"arm2-case{self.case}"

    def seeds(self) -> list[int]:
        """One seed per network, so network k is the same in any ensemble size."""
        return [self.seed * 100_003 + k for k in range(self.networks)]


@dataclass
class ExperimentResult:
    """Error curves (T, K, S) at the evaluation iterations and the checkpointed ensembles."""

    config: ExperimentConfig
    refs: ReferenceSet
    iterations: Array  # (T,)
    e_goal: Array  # (T, K, S)
    e_shape: Array  # (T, K, S)
    checkpoints: dict[int, tuple[Params, Array]]  # iteration -> (psi, PBs (K, S, P))
    wall_s: float = 0.0

    def success(self) -> dict[str, int]:
        """Networks with E_goal < 0.05 for every action, and by the mean over actions."""
        final = self.e_goal[-1]
        return {
            "all_actions": int(successful(final).sum()),
            "mean_over_actions": int(successful_mean(final).sum()),
        }

    def developmental_order(self) -> dict[str, float | int | None]:
        """Per network, the first iterations where the mean E_goal < 0.05 and E_shape < 0.02."""
        goal_it = first_below(self.e_goal.mean(axis=2).T, self.iterations, GOAL_THRESHOLD)
        shape_it = first_below(self.e_shape.mean(axis=2).T, self.iterations, SHAPE_THRESHOLD)
        both = ~np.isnan(goal_it) & ~np.isnan(shape_it)
        return {
            "networks_reaching_both": int(both.sum()),
            "goal_first": int((goal_it[both] < shape_it[both]).sum()),
            "same_evaluation": int((goal_it[both] == shape_it[both]).sum()),
            "shape_first": int((goal_it[both] > shape_it[both]).sum()),
            "goal_only": int((~np.isnan(goal_it) & np.isnan(shape_it)).sum()),
            "median_goal_iteration": _median(goal_it),
            "median_shape_iteration": _median(shape_it),
        }

    def selected_network(self) -> int:
        """The network analysed in Figs. 10-11: the successful one with the lowest mean E_goal
        (or, if none succeeded, the one with the lowest worst-action E_goal)."""
        final = self.e_goal[-1]
        ok = successful(final)
        if ok.any():
            return int(np.flatnonzero(ok)[np.argmin(final[ok].mean(axis=1))])
        return int(np.argmin(final.max(axis=1)))

    def summary(self) -> dict[str, object]:
        """Everything ``summary.json`` holds."""
        cfg = asdict(self.config)
        final_goal, final_shape = self.e_goal[-1], self.e_shape[-1]
        return {
            "config": cfg,
            "references": list(self.refs.names),
            "success": self.success(),
            "paper_success_all_actions": PAPER_COUNTS[self.config.label],
            "developmental_order": self.developmental_order(),
            "selected_network": self.selected_network(),
            "mean_final_e_goal": float(final_goal.mean()),
            "mean_final_e_shape": float(final_shape.mean()),
            "final_e_goal": final_goal.round(5).tolist(),
            "final_e_shape": final_shape.round(5).tolist(),
            "wall_seconds": round(self.wall_s, 1),
        }


def _median(values: Array) -> float | None:
    """Median of the finite values (None when there are none, so JSON stays valid)."""
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if finite.size else None


def evaluate(ens: Ensemble, refs: ReferenceSet) -> tuple[Array, Array]:
    """E_goal and E_shape (K, S) of every network generating every movement from its PB."""
    seqs = np.swapaxes(refs.sequences, 0, 1)  # (L, S, n_io)
    gen = generate(ens.params, ens.sizes, ens.pb, seqs[0], seqs.shape[0])
    err = errors(seqs, gen, refs.timing)
    return err.e_goal, err.e_shape


def run_experiment(
    config: ExperimentConfig, progress: Callable[[int], None] | None = None
) -> ExperimentResult:
    """Train the ensemble for ``config.iterations``, recording curves and checkpoints.

    ``progress(iteration)`` is called after every iteration (for a progress bar).
    """
    refs = references(config.case, config.robot, config.timing)
    sizes = refs.robot.sizes
    seeds = config.seeds()
    params = init_params(sizes, seeds, config.init_scale)
    pb_u = init_pb_internal(len(refs.names), sizes.n_pb, seeds, config.pb_spread)
    ens = Ensemble(params, sizes, pb_u, config.hyper)
    seqs = np.swapaxes(refs.sequences, 0, 1).astype(params.w21.dtype)
    marks = set(range(0, config.iterations, config.eval_every)) | {config.iterations}
    keep = {c for c in config.checkpoints if c <= config.iterations} | {config.iterations}
    its, goals, shapes = [], [], []
    checkpoints: dict[int, tuple[Params, Array]] = {}
    start = time.perf_counter()
    for it in range(config.iterations + 1):
        if it in marks:
            g, s = evaluate(ens, refs)
            its.append(it)
            goals.append(g)
            shapes.append(s)
        if it in keep:
            checkpoints[it] = (ens.params.select(slice(None)), ens.pb.copy())
        if it < config.iterations:
            ens.step(seqs)
            if progress is not None:
                progress(it + 1)
    return ExperimentResult(
        config=config,
        refs=refs,
        iterations=np.asarray(its),
        e_goal=np.asarray(goals),
        e_shape=np.asarray(shapes),
        checkpoints=checkpoints,
        wall_s=time.perf_counter() - start,
    )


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
    seqs = np.swapaxes(refs.sequences, 0, 1)
    summary = result.summary()
    with open_atomic(out / "curves.npz") as fh:
        np.savez(fh, iterations=result.iterations, e_goal=result.e_goal, e_shape=result.e_shape)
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
            y0=refs.sequences[0, 0],
            demos=refs.sequences,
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
