"""``ethobt imitate``: train, recognise and generate with an RNNPB, and the paper's experiments.

A thin typer layer over :mod:`ethobt.rnnpb`, which each command imports when it runs, so that
the other commands never load the network. Bad input ends with one line ``FILE: message`` on
stderr and exit status 2 (:mod:`ethobt.cli.boundary`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ethobt.base.bounded import ensure_fits
from ethobt.cli.boundary import Boundary, fail
from ethobt.cli.choices import Backend, Kernel, Optimizer, Protocol, Robot, parse

if TYPE_CHECKING:
    from rich.progress import Progress

    from ethobt.rnnpb.model_io import Model
    from ethobt.rnnpb.network import Sizes
    from ethobt.rnnpb.training import Hyper

imitate_app = typer.Typer(
    cls=Boundary,
    help="Imitation learning with an RNNPB (Park, Kim & Nagai).",
    no_args_is_help=True,
)


@contextmanager
def _progress(total: int, what: str) -> Iterator[Progress]:
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    columns = (TextColumn(what), BarColumn(), TextColumn("{task.completed}/{task.total}"))
    with Progress(*columns, TimeRemainingColumn(), transient=True) as bar:
        bar.add_task(what, total=total)
        yield bar


def _hyper(
    optimizer: Optimizer, lr: float | None, k_bp: float | None, teacher: bool, kernel: Kernel
) -> Hyper:
    from ethobt.rnnpb import kernel as step_kernel
    from ethobt.rnnpb.training import Hyper

    try:
        step_kernel.check(kernel.value)
    except step_kernel.KernelUnavailable as exc:
        fail(f"--kernel: {exc}")
    base = Hyper.default(optimizer.value)
    try:
        return Hyper(optimizer.value, lr or base.lr, k_bp or base.k_bp, teacher, kernel.value)
    except ValueError as exc:  # a learning rate that is not a positive finite number
        fail(f"--lr/--k-bp: {exc}")


_OPTIMIZER = "sgd (the paper) or adam"
_KERNEL = "step loops: numpy (the reference) or compiled (C, faster)"
_optimizer = parse(Optimizer, "--optimizer", "optimizer")
_kernel = parse(Kernel, "--kernel", "kernel")
_robot = parse(Robot, "--robot", "robot")
_protocol = parse(Protocol, "--protocol", "protocol")
_backend = parse(Backend, "--backend", "backend")

#: the training options that ``train`` and ``experiment`` share
OptimizerOption = Annotated[Optimizer, typer.Option(help=_OPTIMIZER, parser=_optimizer)]
LrOption = Annotated[float | None, typer.Option(help="learning rate eps for psi")]
KbpOption = Annotated[float | None, typer.Option(help="learning rate k_bp for the PBs")]
TeacherOption = Annotated[
    bool, typer.Option(help="feed the demonstrated joints as input while training")
]
KernelOption = Annotated[Kernel, typer.Option(help=_KERNEL, parser=_kernel)]


def rnnpb_bytes(sizes: Sizes, networks: int, sequences: int, steps: int, iterations: int) -> float:
    """A generous estimate of the bytes training or generating allocates: psi with its
    gradients and optimiser moments, the activations BPTT keeps per step, the loss curve."""
    psi = sizes.n_hidden * (sizes.n_in + 1) + sizes.n_out * (sizes.n_hidden + 1)
    layers = sizes.n_in + sizes.n_hidden + sizes.n_out
    return 8.0 * (networks * (6 * psi + 4 * steps * sequences * layers) + iterations * networks)


def _load_model(path: Path) -> Model:
    from ethobt.rnnpb.model_io import load_model

    return load_model(path)


def _parse_floats(text: str, option: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        fail(f"{option}: expected comma-separated numbers, got {text!r}")


@imitate_app.command()
def train(
    demos: Annotated[Path, typer.Argument(help="demonstrations: CSV or .npz of joint sequences")],
    out: Annotated[Path, typer.Option(help="model file to write (.npz)")] = Path("models/arm.npz"),
    iterations: Annotated[int, typer.Option(min=1, help="training iterations (eqs. 3-9)")] = 20_000,
    networks: Annotated[int, typer.Option(min=1, help="train K networks, keep the best")] = 8,
    optimizer: OptimizerOption = Optimizer.sgd,
    lr: LrOption = None,
    k_bp: KbpOption = None,
    teacher_forcing: TeacherOption = False,
    kernel: KernelOption = Kernel.numpy,
    hidden: Annotated[int, typer.Option(min=1, help="hidden neurons")] = 60,
    context: Annotated[int, typer.Option(min=1, help="context neurons")] = 40,
    t_start: Annotated[int, typer.Option(min=1, help="steps of the waiting phase T_start")] = 10,
    t_trans: Annotated[int, typer.Option(min=1, help="steps of the transition T_trans")] = 30,
    seed: Annotated[int, typer.Option(help="seed of the networks' initial weights")] = 0,
    png: Annotated[
        Path | None, typer.Option(help="error-curve PNG (default: next to --out)")
    ] = None,
) -> None:
    """Train an RNNPB on demonstrated joint trajectories (eqs. 3-9)."""
    import numpy as np

    from ethobt.rnnpb.metrics import errors
    from ethobt.rnnpb.model_io import Model, load_demos, save_model
    from ethobt.rnnpb.network import Sizes, init_params, init_pb_internal
    from ethobt.rnnpb.plots import plot_training_loss
    from ethobt.rnnpb.references import Timing
    from ethobt.rnnpb.training import Ensemble, generate

    names, seqs = load_demos(demos)
    length = seqs.shape[1]
    if length - t_start - t_trans < 1:
        fail(f"{demos}: {length} steps leave no T_end after T_start={t_start}, T_trans={t_trans}")
    timing = Timing(t_start, t_trans, length - t_start - t_trans)
    sizes = Sizes(seqs.shape[2], hidden, context, 2)
    ensure_fits(rnnpb_bytes(sizes, networks, len(names), length, iterations), "training")
    hyper = _hyper(optimizer, lr, k_bp, teacher_forcing, kernel)
    seeds = [seed * 100_003 + k for k in range(networks)]
    ens = Ensemble(init_params(sizes, seeds), sizes, init_pb_internal(len(names), 2, seeds), hyper)
    refs = np.swapaxes(seqs, 0, 1)
    losses = np.empty((iterations, networks))
    with _progress(iterations, "training") as bar:

        def record(it: int, loss: np.ndarray) -> None:
            losses[it] = loss
            bar.advance(bar.task_ids[0])

        ens.train(refs, iterations, callback=record)
    gen = generate(ens.params, sizes, ens.pb, refs[0], length)
    err = errors(refs, gen, timing)
    best = int(np.argmin(err.e_goal.max(axis=1)))
    model = Model(
        params=ens.params.select(slice(best, best + 1)),
        sizes=sizes,
        timing=timing,
        hyper=hyper,
        names=names,
        pb=ens.pb[best],
        y0=seqs[:, 0].mean(axis=0),
        demos=seqs,
        iterations=iterations,
    )
    save_model(out, model)
    png = png or out.with_suffix(".png")
    plot_training_loss(np.arange(iterations, dtype=float), losses[:, best], png)
    print(f"saved {out} (network {best} of {networks}); error curve {png}")
    for i, name in enumerate(names):
        pb = ", ".join(f"{v:.3f}" for v in model.pb[i])
        print(
            f"{name}: pb=[{pb}] E_goal={err.e_goal[best, i]:.4f} E_shape={err.e_shape[best, i]:.4f}"
        )


@imitate_app.command(name="recognize")
def recognize_cmd(
    model: Annotated[Path, typer.Argument(help="model file from `imitate train`")],
    demo: Annotated[Path, typer.Argument(help="demonstration(s) to recognise: CSV or .npz")],
    iterations: Annotated[
        int, typer.Option(min=1, help="BPTT steps recognising the PB (eq. 10)")
    ] = 300,
) -> None:
    """Recognise the PB of a demonstration (eq. 10) and report the regeneration errors."""
    import numpy as np

    from ethobt.rnnpb.metrics import errors
    from ethobt.rnnpb.model_io import load_demos
    from ethobt.rnnpb.training import generate, recognize

    m = _load_model(model)
    names, seqs = load_demos(demo)
    if seqs.shape[2] != m.sizes.n_io:
        fail(f"{demo}: {seqs.shape[2]} joints, the model has {m.sizes.n_io}")
    refs = np.swapaxes(seqs, 0, 1)
    pb, _ = recognize(m.params, m.sizes, refs, iterations=iterations)
    gen = generate(m.params, m.sizes, pb, refs[0], refs.shape[0])[:, 0]
    timed = seqs.shape[1] == m.timing.length
    err = errors(refs, gen, m.timing) if timed else None
    for i, name in enumerate(names):
        line = f"{name}: pb=[{', '.join(f'{v:.4f}' for v in pb[0, i])}]"
        if err is not None:
            line += (
                f" E_start={err.e_start[i]:.4f} E_end={err.e_end[i]:.4f}"
                f" E_goal={err.e_goal[i]:.4f} E_shape={err.e_shape[i]:.4f}"
            )
        else:
            rmse = float(np.sqrt(np.mean((gen[:, i] - refs[:, i]) ** 2)))
            line += f" rmse={rmse:.4f}"
        print(line)


@imitate_app.command(name="generate")
def generate_cmd(
    model: Annotated[Path, typer.Argument(help="model file from `imitate train`")],
    pb: Annotated[str, typer.Option(help="PB values, e.g. 0.2,0.8")],
    steps: Annotated[int | None, typer.Option(min=2, help="length (default: the model's)")] = None,
    png: Annotated[Path | None, typer.Option(help="plot of the generated movement")] = None,
    csv: Annotated[Path | None, typer.Option(help="write the trajectory as CSV")] = None,
) -> None:
    """Generate a closed-loop trajectory from a static PB (Sec. III-D)."""
    import numpy as np

    from ethobt.rnnpb.model_io import save_demos_csv
    from ethobt.rnnpb.plots import plot_generation
    from ethobt.rnnpb.training import generate

    m = _load_model(model)
    values = _parse_floats(pb, "--pb")
    if len(values) != m.sizes.n_pb or not all(0.0 < v < 1.0 for v in values):
        fail(f"--pb: need {m.sizes.n_pb} values in (0, 1), got {pb!r}")
    length = steps or m.timing.length
    ensure_fits(rnnpb_bytes(m.sizes, 1, 1, length, 0), f"generating {length} steps")
    x = np.asarray(values)[None, None]
    gen = generate(m.params, m.sizes, x, m.y0, length)[:, 0, 0]
    if png is not None:
        plot_generation(gen, png, arm2=m.sizes.n_io == 2)
    if csv is not None:
        save_demos_csv(csv, ("generated",), gen[None])
    print(f"generated {length} steps; final posture [{', '.join(f'{v:.4f}' for v in gen[-1])}]")


@imitate_app.command()
def experiment(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/case1"),
    case: Annotated[int, typer.Option(min=1, max=2, help="the paper's case 1 or 2 (Sec. V)")] = 1,
    robot: Annotated[
        Robot, typer.Option(help="arm2 (two-joint) or arm3 (NAO-like)", parser=_robot)
    ] = Robot.arm2,
    networks: Annotated[int, typer.Option(min=1, help="K networks trained from K seeds")] = 100,
    iterations: Annotated[
        int, typer.Option(min=1, help="training iterations per network")
    ] = 200_000,
    optimizer: OptimizerOption = Optimizer.sgd,
    lr: LrOption = None,
    k_bp: KbpOption = None,
    teacher_forcing: TeacherOption = False,
    kernel: KernelOption = Kernel.numpy,
    protocol: Annotated[
        Protocol,
        typer.Option(
            help="ours (closed-loop training) or paper (teacher forcing, NAO-like arm3 "
            "demonstrations, arm3 imitation through eq. 11)",
            parser=_protocol,
        ),
    ] = Protocol.ours,
    seed: Annotated[int, typer.Option(help="seed of the networks' initial weights")] = 0,
    checkpoints: Annotated[str, typer.Option(help="iterations kept for PB maps")] = "0,8000",
    eval_every: Annotated[
        int, typer.Option(min=1, help="iterations between error evaluations")
    ] = 500,
    grid: Annotated[int, typer.Option(min=3, help="PB-map grid size")] = 21,
    recognize_iterations: Annotated[
        int, typer.Option(min=1, help="BPTT steps recognising each PB (eq. 10)")
    ] = 300,
    shard_size: Annotated[int, typer.Option(min=0, help="networks per shard (0: one)")] = 50,
    backend: Annotated[
        Backend, typer.Option(help="local (processes), ray, or inline", parser=_backend)
    ] = Backend.local,
    address: Annotated[
        str | None, typer.Option(help="ray cluster address (default: start Ray here)")
    ] = None,
    jobs: Annotated[
        int | None, typer.Option(min=1, help="concurrent local shards (default: the cores)")
    ] = None,
    save_every: Annotated[
        int, typer.Option(min=1, help="iterations between a shard's saved states")
    ] = 10_000,
    retries: Annotated[int, typer.Option(min=0, help="reruns of a failed shard")] = 2,
    nao_lag: Annotated[
        int, typer.Option(min=0, help="paper protocol, arm3: steps before a target acts")
    ] = 1,
    nao_gain: Annotated[
        float,
        typer.Option(
            min=0.01,
            max=1.0,
            help="paper protocol, arm3: share of the error the servo closes per step",
        ),
    ] = 0.6,
    nao_noise: Annotated[
        float, typer.Option(min=0.0, help="paper protocol, arm3: joint-sensor noise (normalised)")
    ] = 0.004,
) -> None:
    """Sec. V of the RNNPB paper: K networks, error curves, success counts, PB maps.

    Resumable: shards and their saved states live in OUT/shards; rerun the same command
    after a kill and finished shards are loaded, unfinished ones go on from their state.
    """
    from ethobt.rnnpb.experiment import ExperimentConfig, run_experiment
    from ethobt.rnnpb.plant import NaoLike
    from ethobt.rnnpb.report import write_results
    from ethobt.scale.shards import ShardError, default_jobs

    marks = tuple(int(v) for v in _parse_floats(checkpoints, "--checkpoints"))
    config = ExperimentConfig(
        case=case,
        robot=robot.value,
        networks=networks,
        iterations=iterations,
        hyper=_hyper(optimizer, lr, k_bp, teacher_forcing, kernel),
        seed=seed,
        checkpoints=marks,
        eval_every=eval_every,
        protocol=protocol.value,
        recognize_iterations=recognize_iterations,
        shard_size=shard_size,
        save_every=save_every,
        nao=NaoLike(nao_lag, nao_gain, nao_noise),
    )
    n_shards = -(-networks // (shard_size or networks))
    what = f"{config.label} x{networks} ({protocol.value}, {n_shards} shards on {backend.value})"
    done: dict[str, float] = {}  # per shard, the fraction of its iterations done
    with _progress(iterations, what) as bar:
        task = bar.task_ids[0]

        def advance(key: str, fraction: float) -> None:
            done[key] = fraction
            bar.update(task, completed=round(iterations * sum(done.values()) / n_shards))

        try:
            result = run_experiment(
                config,
                backend=backend.value,
                jobs=jobs or (1 if backend is Backend.inline else default_jobs()),
                address=address,
                store=out / "shards",
                retries=retries,
                on_shard=lambda key, _: advance(key, 1.0),
                on_progress=advance,
            )
        except ShardError as exc:
            fail(f"{out}: {exc} (rerun the same command to resume)")
    summary = write_results(result, out, grid, recognize_iterations)
    succ, interval = summary["success"], summary["success_interval_95"]
    assert isinstance(succ, dict) and isinstance(interval, dict)
    low, high = interval["recognized_all_actions"]
    learned = (
        "learned PBs"
        if protocol is Protocol.ours
        else (f"learned PBs after {config.track_iterations} eq. (10) steps")
    )
    print(
        f"{config.label} ({protocol.value}): {succ['all_actions']}/{networks} networks with "
        f"E_goal < 0.05 on every action from the {learned}, {succ['recognized_all_actions']}"
        f"/{networks} from the recognised PBs (95 % interval {low:.0f}-{high:.0f}; paper: "
        f"{summary['paper_success_all_actions']}/100), {succ['mean_over_actions']}/{networks} "
        f"by the mean; {result.wall_s:.0f} s; results in {out}"
    )
    missed = summary["recognized_failures_missed_actions"]
    order = summary["developmental_order"]
    assert isinstance(missed, list) and isinstance(order, dict)
    by_count = ", ".join(f"{n} miss {m}" for m, n in enumerate(missed) if m and n) or "none"
    print(f"failed networks, by actions missed: {by_count}")
    print(
        f"developmental order (one threshold, {order['threshold']}): the goal first in "
        f"{order['goal_first']}, the means first in {order['shape_first']}, both at the same "
        f"evaluation in {order['same_evaluation']} of {order['networks']} networks; median "
        f"iteration goal {_iteration(order['median_goal_iteration'])}, means "
        f"{_iteration(order['median_shape_iteration'])}"
    )


def _iteration(value: object) -> str:
    """A median iteration of the developmental order ('never' when no network got there)."""
    return f"{value:,.0f}" if isinstance(value, int | float) else "never"
