"""The 100-network experiments of Sec. V of the RNNPB paper (Fig. 9, success counts, Figs. 10-12).

K networks with different initial psi^0 learn the same movements. The K networks are
split into shards (groups of networks, each seeded per network, so a network is the same
in any shard) that :func:`ethobt.scale.shards.run_shards` runs inline, on local processes or on
Ray; a shard saves its whole state every ``save_every`` iterations and resumes from it
after a kill. Every ``eval_every`` iterations each network generates every movement
closed loop from its learned PB and E_goal / E_shape (eqs. 12-13) are recorded; at the
checkpoints (default 0, 8000 and the last iteration, as in Figs. 10-11) the networks are
kept for the PB-space analysis; at the end each demonstration is imitated through
recognition (eq. 10, :mod:`ethobt.rnnpb.protocol`).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ethobt.rnnpb import training
from ethobt.rnnpb.metrics import (
    ORDER_THRESHOLDS,
    developmental_order,
    errors,
    order_sensitivity,
    successful,
    successful_mean,
    wilson_interval,
)
from ethobt.rnnpb.network import Array, Params, init_params, init_pb_internal, sigmoid
from ethobt.rnnpb.plant import NaoLike
from ethobt.rnnpb.protocol import Imitation, check_protocol, demonstrations, imitate
from ethobt.rnnpb.references import ReferenceSet, Timing, references
from ethobt.rnnpb.state_io import Kept, load_state, save_state
from ethobt.rnnpb.training import Ensemble, Hyper, generate, refine_pb
from ethobt.scale.shards import report_progress, run_shards

#: The paper's success counts at 200,000 iterations (Sec. V-A and V-B).
PAPER_COUNTS = {"arm2-case1": 36, "arm2-case2": 31, "arm3": 6}
#: The one threshold of the developmental-order test reported in the summary.
ORDER_THRESHOLD = 0.05


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: which movements, how many networks, how long, how to learn and score.

    ``shard_size`` networks per shard (0: one shard); ``save_every`` iterations between a
    shard's saved states. Under ``protocol="paper"`` training is teacher-forced and the
    curves come from PBs recognised in ``track_iterations`` eq. (10) steps.
    """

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
    protocol: str = "ours"
    nao: NaoLike = field(default_factory=NaoLike)
    recognize_iterations: int = 300
    track_iterations: int = 30
    shard_size: int = 0
    save_every: int = 10_000

    def __post_init__(self) -> None:
        check_protocol(self.protocol)
        if self.protocol == "paper" and not self.hyper.teacher_forcing:
            object.__setattr__(self, "hyper", replace(self.hyper, teacher_forcing=True))

    @property
    def label(self) -> str:
        """Key of the paper's count: ``arm2-case1``, ``arm2-case2`` or ``arm3``."""
        return "arm3" if self.robot == "arm3" else f"arm2-case{self.case}"

    def seeds(self) -> list[int]:
        """One seed per network, so network k is the same in any ensemble or shard."""
        return [self.seed * 100_003 + k for k in range(self.networks)]

    def digest(self) -> str:
        """What a network's numbers depend on (not the network count or the sharding)."""
        cfg = asdict(self)
        for key in ("networks", "shard_size", "save_every"):
            cfg.pop(key)
        if cfg["hyper"]["kernel"] == "numpy":  # the digests of runs before the kernel existed
            cfg["hyper"].pop("kernel")
        return hashlib.sha1(json.dumps(cfg, sort_keys=True).encode()).hexdigest()[:10]


@dataclass(frozen=True)
class ShardSpec:
    """Networks lo..hi-1 of an experiment; ``state`` folder for saved states (or None)."""

    config: ExperimentConfig
    lo: int
    hi: int
    state: str | None = None
    processes: int = 1

    @property
    def key(self) -> str:
        c = self.config
        return f"{c.label}-{c.protocol}-{c.digest()}-{self.lo:05d}-{self.hi:05d}"


@dataclass
class ShardResult:
    """Curves (T, k, S), checkpointed networks and the final imitation of one shard."""

    iterations: Array
    e_goal: Array
    e_shape: Array
    checkpoints: dict[int, tuple[Params, Array]]
    imitation: Imitation
    wall_s: float


def shard_specs(config: ExperimentConfig, state: Path | None, jobs: int) -> list[ShardSpec]:
    """The experiment's shards; with several concurrent shards each uses one process."""
    size = config.shard_size or config.networks
    bounds = [*range(0, config.networks, size), config.networks]
    processes = 1 if jobs > 1 and len(bounds) > 2 else training.WORKERS
    folder = None if state is None else str(state)
    pairs = zip(bounds[:-1], bounds[1:], strict=True)
    return [ShardSpec(config, lo, hi, folder, processes) for lo, hi in pairs]


def evaluate(
    ens: Ensemble, refs: ReferenceSet, demos: Array, track_iterations: int = 0
) -> tuple[Array, Array]:
    """E_goal and E_shape (K, S) of every network generating every demonstration closed loop
    from its learned PB, or with ``track_iterations`` from the PB recognised by that many
    eq. (10) steps started at the learned PB (the paper protocol's curves: a teacher-forced
    network's learned PB is not the one that regenerates its demonstration)."""
    seqs = np.swapaxes(demos, 0, 1)  # (L, S, n_io)
    pb = ens.pb
    if track_iterations:
        demo = seqs.astype(ens.params.w21.dtype)
        u = ens.pb_internal.copy()
        u = refine_pb(ens.params, ens.sizes, demo, u, track_iterations, kernel=ens.hyper.kernel)
        pb = sigmoid(u)
    gen = generate(ens.params, ens.sizes, pb, seqs[0], seqs.shape[0])
    err = errors(seqs, gen, refs.timing)
    return err.e_goal, err.e_shape


def train_shard(spec: ShardSpec, progress: Callable[[int], None] | None = None) -> ShardResult:
    """Train networks lo..hi of the experiment, resuming from a saved state if there is one,
    on ``spec.processes`` processes (the caller's setting is restored afterwards)."""
    saved, training.WORKERS = training.WORKERS, spec.processes
    try:
        return _train(spec, progress)
    finally:
        training.WORKERS = saved


def _train(spec: ShardSpec, progress: Callable[[int], None] | None) -> ShardResult:
    config = spec.config
    refs = references(config.case, config.robot, config.timing)
    demos = demonstrations(refs, config.protocol, config.nao, config.seed)
    sizes = refs.robot.sizes
    seeds = config.seeds()[spec.lo : spec.hi]
    params = init_params(sizes, seeds, config.init_scale)
    pb_u = init_pb_internal(len(refs.names), sizes.n_pb, seeds, config.pb_spread)
    ens = Ensemble(params, sizes, pb_u, config.hyper)
    seqs = np.swapaxes(demos, 0, 1).astype(params.w21.dtype)
    marks = set(range(0, config.iterations, config.eval_every)) | {config.iterations}
    keep = {c for c in config.checkpoints if c <= config.iterations} | {config.iterations}
    path = None if spec.state is None else Path(spec.state) / f"{spec.key}.state.npz"
    track = config.track_iterations if config.protocol == "paper" else 0
    curves: dict[str, list[Array]] = {"it": [], "goal": [], "shape": []}
    kept: dict[int, Kept] = {}
    start = time.perf_counter()

    def record(it: int) -> None:
        if it in marks:
            g, s = evaluate(ens, refs, demos, track)
            curves["it"].append(np.asarray(it))
            curves["goal"].append(g)
            curves["shape"].append(s)
        if it in keep:
            kept[it] = (ens.params.select(slice(None)), ens.pb.copy())

    if path is not None and path.is_file():
        curves, kept = load_state(path, ens)
    else:
        record(0)
    while ens.iteration < config.iterations:
        ens.step(seqs)
        record(ens.iteration)
        if progress is not None:
            progress(ens.iteration)
        report_progress(ens.iteration / config.iterations)
        if path is not None and ens.iteration % config.save_every == 0:
            save_state(path, ens, curves, kept)
    imitation = imitate(
        ens.params, sizes, demos, refs, config.protocol, config.nao, seeds,
        config.recognize_iterations, config.hyper.kernel,
    )
    return ShardResult(
        iterations=np.asarray(curves["it"]),
        e_goal=np.asarray(curves["goal"]),
        e_shape=np.asarray(curves["shape"]),
        checkpoints=kept,
        imitation=imitation,
        wall_s=time.perf_counter() - start,
    )


@dataclass
class ExperimentResult:
    """Error curves (T, K, S), checkpointed networks and the imitation of all K networks."""

    config: ExperimentConfig
    refs: ReferenceSet
    demos: Array  # (S, L, n_io) what the networks learned from
    iterations: Array  # (T,)
    e_goal: Array  # (T, K, S)
    e_shape: Array  # (T, K, S)
    checkpoints: dict[int, tuple[Params, Array]]  # iteration -> (psi, PBs (K, S, P))
    imitation: Imitation
    wall_s: float = 0.0

    def success(self) -> dict[str, int]:
        """Networks with E_goal < 0.05 on every action (learned PBs and recognised PBs), and
        by the mean over actions (learned PBs)."""
        final = self.e_goal[-1]
        return {
            "all_actions": int(successful(final).sum()),
            "mean_over_actions": int(successful_mean(final).sum()),
            "recognized_all_actions": int(successful(self.imitation.e_goal).sum()),
        }

    def developmental_order(
        self, threshold: float = ORDER_THRESHOLD
    ) -> dict[str, float | int | None]:
        """Goal before means with one threshold for both (see metrics.developmental_order)."""
        return developmental_order(self.e_goal, self.e_shape, self.iterations, threshold)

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
        n = self.config.networks
        success = self.success()
        failed = ~successful(self.imitation.e_goal)
        missed = (self.imitation.e_goal[failed] >= 0.05).sum(axis=1)
        return {
            "config": asdict(self.config),
            "references": list(self.refs.names),
            "success": success,
            "success_interval_95": {
                k: [round(v * n, 1) for v in wilson_interval(c, n)] for k, c in success.items()
            },
            "recognized_failures_missed_actions": np.bincount(
                missed, minlength=len(self.refs.names) + 1
            ).tolist(),
            "paper_success_all_actions": PAPER_COUNTS[self.config.label],
            "developmental_order": self.developmental_order(),
            "order_sensitivity": order_sensitivity(
                self.e_goal, self.e_shape, self.iterations, ORDER_THRESHOLDS
            ),
            "selected_network": self.selected_network(),
            "mean_final_e_goal": float(self.e_goal[-1].mean()),
            "mean_final_e_shape": float(self.e_shape[-1].mean()),
            "final_e_goal": self.e_goal[-1].round(5).tolist(),
            "final_e_shape": self.e_shape[-1].round(5).tolist(),
            "recognized_e_goal": self.imitation.e_goal.round(5).tolist(),
            "recognized_e_shape": self.imitation.e_shape.round(5).tolist(),
            "wall_seconds": round(self.wall_s, 1),
        }


def merge(config: ExperimentConfig, parts: list[ShardResult], wall_s: float) -> ExperimentResult:
    """The shards' results joined along the network axis, in network order."""
    refs = references(config.case, config.robot, config.timing)

    def cat(arrays: list[Array], axis: int = 0) -> Array:
        return np.concatenate(arrays, axis=axis)

    checkpoints = {
        it: (
            Params(*(cat(list(a)) for a in zip(*(p.checkpoints[it][0].arrays() for p in parts),
                                                strict=True))),
            cat([p.checkpoints[it][1] for p in parts]),
        )
        for it in parts[0].checkpoints
    }
    return ExperimentResult(
        config=config,
        refs=refs,
        demos=demonstrations(refs, config.protocol, config.nao, config.seed),
        iterations=parts[0].iterations,
        e_goal=cat([p.e_goal for p in parts], 1),
        e_shape=cat([p.e_shape for p in parts], 1),
        checkpoints=checkpoints,
        imitation=Imitation(*(cat([getattr(p.imitation, f) for p in parts]) for f in
                              ("pb", "e_goal", "e_shape"))),
        wall_s=wall_s,
    )


def run_experiment(
    config: ExperimentConfig,
    *,
    backend: str = "inline",
    jobs: int = 1,
    address: str | None = None,
    store: Path | None = None,
    retries: int = 2,
    on_shard: Callable[[str, ShardResult], None] | None = None,
    on_progress: Callable[[str, float], None] | None = None,
) -> ExperimentResult:
    """Train all shards on ``backend`` (see :func:`ethobt.scale.shards.run_shards`) and merge them.

    With ``store`` finished shards and saved states are kept there and a rerun resumes;
    ``on_progress(shard key, fraction of its iterations done)`` follows the training.
    """
    start = time.perf_counter()
    store = None if store is None else store.resolve()  # Ray workers run in other folders
    specs = shard_specs(config, None if store is None else store / "state", jobs)
    if store is not None:
        (store / "state").mkdir(parents=True, exist_ok=True)
    parts = run_shards(
        train_shard,
        specs,
        [s.key for s in specs],
        backend=backend,
        jobs=jobs,
        address=address,
        retries=retries,
        store=store,
        on_done=on_shard,
        on_progress=on_progress,
        records=(ShardResult, Params, Imitation),
    )
    return merge(config, parts, time.perf_counter() - start)
