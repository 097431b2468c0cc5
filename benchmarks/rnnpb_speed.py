"""RNNPB training throughput: the batched ensemble against a per-network loop and PyTorch.

Measures network-iterations per second (one iteration = one BPTT pass over the six
case-1 movements and one SGD update) for
  (ensemble) the K-network ensemble of ethobt.rnnpb in one batched numpy computation,
             split over ``training.WORKERS`` processes (``ETHOBT_WORKERS``, default 2 here),
  (sharded)  the same K networks as ``imitate experiment`` trains them: independent shards
             of K / WORKERS networks, one forked process each,
  (compiled) both again with the step loops in the compiled kernel (``--kernel compiled``,
             ethobt/rnnpb/kernel.py), where pip built it,
  (1 proc)   the same ensemble in this process alone,
  (adam)     the ensemble with Adam instead of SGD (its update runs in this process only),
  (loop)     the same networks trained one at a time in a Python loop,
  (torch)    a straightforward PyTorch autograd implementation of one network (CPU),
  (torch K)  the same K-network ensemble batched in PyTorch (``benchmarks/torch_ensemble.py``:
             baddbmm over the K axis, autograd, in-place SGD), with 1 intra-op thread and
             with torch's default threads, and sharded like ours (WORKERS processes of one
             thread); ``--torch-compile`` adds the torch.compile'd cell,
all in the same run, plus the fraction of this machine's float32 matmul peak the best
ensemble reaches, the same for the GEMMs alone at the ensemble's shapes (the ceiling numpy
allows), a per-phase profile of one iteration (forward, backward, update) and the
extrapolated wall time of the full case-1 experiment (100 x 200,000). The two targets
(best ensemble / best torch >= 1.5x, >= 30 % of peak) are printed as MET or MISSED.
Torch is optional (``pip install .[bench]``); without it those columns are skipped.
The ensemble's GEMMs are all small enough for OpenBLAS to run them on the calling thread,
so ``OPENBLAS_NUM_THREADS`` only changes the matmul peak measured here:

    python benchmarks/rnnpb_speed.py --networks 100
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from ethobt.base.fileio import write_atomic
from ethobt.rnnpb import kernel as step_kernel
from ethobt.rnnpb import training
from ethobt.rnnpb.kernel import KERNELS
from ethobt.rnnpb.network import (
    Sizes,
    _step_sums,
    backward,
    forward,
    init_params,
    init_pb_internal,
    sigmoid,
)
from ethobt.rnnpb.references import references
from ethobt.rnnpb.training import Ensemble, Hyper
from ethobt.rnnpb.workspace import Workspace

FULL_NETWORKS = 100
FULL_ITERATIONS = 200_000


def _refs() -> tuple[np.ndarray, Sizes]:
    rs = references(1)
    return np.swapaxes(rs.sequences, 0, 1).astype(np.float32), rs.robot.sizes


def ensemble_rate(k: int, iterations: int, workers: int, hyper: Hyper) -> float:
    """Network-iterations per second of one K-network ensemble on ``workers`` processes."""
    refs, sizes = _refs()
    seeds = list(range(k))
    pb = init_pb_internal(6, 2, seeds)
    ens = Ensemble(init_params(sizes, seeds), sizes, pb, hyper)
    saved, training.WORKERS = training.WORKERS, workers
    try:
        ens.step(refs)  # warm-up (starts the worker processes)
        start = time.perf_counter()
        for _ in range(iterations):
            ens.step(refs)
        return k * iterations / (time.perf_counter() - start)
    finally:
        training.WORKERS = saved


def _child(
    fn: Callable[[list[int], Callable[[], object]], float],
    seeds: list[int],
    ready: Callable[[], object],
    conn: Connection,
) -> None:
    """One process of :func:`_concurrently`: its rate, computed without worker processes."""
    training.WORKERS = 1
    conn.send(fn(seeds, ready))


def _concurrently(
    fn: Callable[[list[int], Callable[[], object]], float], k: int, processes: int
) -> float:
    """Sum of ``fn(seeds)``'s rates over ``processes`` forked processes started together,
    each with its share of the K network seeds (nothing passes between them)."""
    context = multiprocessing.get_context("fork")
    barrier = context.Barrier(processes)
    bounds = [round(i * k / processes) for i in range(processes + 1)]
    pipes = []
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        ours, theirs = context.Pipe()
        args = (fn, list(range(lo, hi)), barrier.wait, theirs)
        context.Process(target=_child, args=args, daemon=True).start()
        theirs.close()
        pipes.append(ours)
    return float(sum(conn.recv() for conn in pipes))


def _shard_rate(
    seeds: list[int], iterations: int, ready: Callable[[], object], kernel: str
) -> float:
    """Network-iterations per second of one shard's ensemble in this process."""
    refs, sizes = _refs()
    hyper = Hyper(kernel=kernel)
    ens = Ensemble(init_params(sizes, seeds), sizes, init_pb_internal(6, 2, seeds), hyper)
    ens.step(refs)
    ready()
    start = time.perf_counter()
    for _ in range(iterations):
        ens.step(refs)
    return len(seeds) * iterations / (time.perf_counter() - start)


def sharded_rate(k: int, iterations: int, processes: int, kernel: str = "numpy") -> float:
    """Network-iterations per second of K networks trained as ``ethobt imitate experiment``
    trains them: independent shards of K / processes networks, one forked process each."""
    return _concurrently(
        lambda seeds, ready: _shard_rate(seeds, iterations, ready, kernel), k, processes
    )


def _gemm_rate(seeds: list[int], iterations: int, ready: Callable[[], object]) -> float:
    """FLOP/s of one iteration's GEMMs alone, at the ensemble's shapes, on random data:
    per step the two forward and two backward batched products over the networks, then the
    two weight-gradient sums (``network._step_sums``); no element-wise work between them."""
    refs, sizes = _refs()
    length, n_seq = refs.shape[0], refs.shape[1]
    k, h, o = len(seeds), sizes.n_hidden, sizes.n_out
    rng = np.random.default_rng(0)

    def rand(*shape: int) -> np.ndarray:
        return rng.random(shape, dtype=np.float32)

    t_in, t_hid, w_in, w_out = rand(length - 1, k, n_seq, o), rand(length - 1, k, n_seq, h), \
        rand(k, o, h), rand(k, h, o)
    back_in, back_out, out_o, out_h = rand(k, h, o), rand(k, o, h), rand(k, n_seq, o), \
        rand(k, n_seq, h)
    work = Workspace()

    def gemms() -> None:
        for n in range(length - 1):
            np.matmul(t_in[n], w_in, out=out_h)
            np.matmul(t_hid[n], w_out, out=out_o)
            np.matmul(t_hid[n], back_in, out=out_o)
            np.matmul(t_in[n], back_out, out=out_h)
        _step_sums(t_hid, t_in, work, "hid_out")
        _step_sums(t_hid, t_in, work, "hid_in")

    gemms()
    ready()
    start = time.perf_counter()
    for _ in range(iterations):
        gemms()
    flops = k * iterations * flops_per_network_iteration(sizes, length, n_seq)
    return flops / (time.perf_counter() - start)


def gemm_ceiling(k: int, iterations: int, processes: int) -> float:
    """GFLOP/s of the GEMMs alone on ``processes`` processes: the most the ensemble's
    matrix shapes (six rows per product, one per movement) allow through numpy."""
    return _concurrently(lambda seeds, ready: _gemm_rate(seeds, iterations, ready), k,
                         processes) / 1e9


def loop_rate(k: int, iterations: int) -> float:
    """Network-iterations per second training K single-network ensembles one after another."""
    refs, sizes = _refs()
    nets = [
        Ensemble(init_params(sizes, [s]), sizes, init_pb_internal(6, 2, [s]), Hyper())
        for s in range(k)
    ]
    nets[0].step(refs)
    start = time.perf_counter()
    for _ in range(iterations):
        for net in nets:
            net.step(refs)
    return k * iterations / (time.perf_counter() - start)


def torch_rate(iterations: int) -> float | None:
    """Network-iterations per second of one RNNPB written plainly with torch autograd."""
    try:
        import torch
    except ImportError:
        return None
    refs_np, sizes = _refs()
    refs = torch.from_numpy(refs_np)
    length, n_seq, io = refs.shape
    gen = torch.Generator().manual_seed(0)

    def uniform(*shape: int) -> torch.Tensor:
        return (torch.rand(*shape, generator=gen) * 2 - 1).requires_grad_()

    w21 = uniform(sizes.n_hidden, sizes.n_in)
    b1 = uniform(sizes.n_hidden)
    w32 = uniform(sizes.n_out, sizes.n_hidden)
    b2 = uniform(sizes.n_out)
    u = (torch.randn(n_seq, sizes.n_pb, generator=gen)).requires_grad_()
    params = [w21, b1, w32, b2, u]

    def step() -> None:
        x = torch.sigmoid(u)
        y = refs[0]
        c = torch.full((n_seq, sizes.n_context), 0.5)
        loss = torch.zeros(())
        for n in range(1, length):
            h = torch.sigmoid(torch.cat([y, x, c], dim=1) @ w21.T + b1)
            out = torch.sigmoid(h @ w32.T + b2)
            y, c = out[:, :io], out[:, io:]
            loss = loss + 0.5 * ((y - refs[n]) ** 2).sum()
        loss.backward()
        with torch.no_grad():
            for p in params:
                assert p.grad is not None
                p -= 0.01 * p.grad
                p.grad.zero_()

    step()
    start = time.perf_counter()
    for _ in range(iterations):
        step()
    return iterations / (time.perf_counter() - start)


def _torch_shard_rate(seeds: list[int], iterations: int, ready: Callable[[], object]) -> float:
    """Network-iterations per second of one shard's batched torch ensemble, 1 thread."""
    import torch
    from torch_ensemble import make_step

    torch.set_num_threads(1)
    refs, sizes = _refs()
    step = make_step(refs, sizes, len(seeds))
    step()
    ready()
    start = time.perf_counter()
    for _ in range(iterations):
        step()
    return len(seeds) * iterations / (time.perf_counter() - start)


def torch_ensemble_rates(
    k: int, iterations: int, compiled: bool, processes: int
) -> dict[str, float] | None:
    """Network-iterations per second of the batched PyTorch ensemble, per thread setting,
    and sharded like ours: ``processes`` processes of K / processes networks, 1 thread each."""
    try:
        import torch
        from torch_ensemble import make_step, rate
    except ImportError:
        return None
    refs, sizes = _refs()
    default_threads = torch.get_num_threads()
    rates = {}
    if processes > 1:
        rates[f"{processes}_shards_1_thread"] = _concurrently(
            lambda seeds, ready: _torch_shard_rate(seeds, iterations, ready), k, processes
        )
    for threads in sorted({1, default_threads}):
        torch.set_num_threads(threads)
        rates[f"eager_{threads}_threads"] = rate(make_step(refs, sizes, k), k, iterations)
    if compiled:
        torch.set_num_threads(1)
        rates["compiled_cell_1_thread"] = rate(make_step(refs, sizes, k, compiled=True), k,
                                               iterations)
    torch.set_num_threads(default_threads)
    return rates


def profile(k: int, iterations: int, kernel: str = "numpy") -> dict[str, float]:
    """Milliseconds per iteration of each phase of the one-process ensemble step."""
    refs, sizes = _refs()
    seeds = list(range(k))
    hyper = Hyper(kernel=kernel)
    ens = Ensemble(init_params(sizes, seeds), sizes, init_pb_internal(6, 2, seeds), hyper)
    work = Workspace()
    x = sigmoid(ens.pb_internal)
    length = refs.shape[0]
    trace = forward(ens.params, sizes, x, refs[0], length, work=work, kernel=kernel)
    grads = backward(ens.params, sizes, trace, refs, work=work, kernel=kernel)
    arrays = [*ens.params.arrays(), ens.pb_internal]
    g = [*grads.params.arrays(), grads.pb_internal]
    phases = {
        "forward": lambda: forward(
            ens.params, sizes, x, refs[0], length, work=work, kernel=kernel
        ),
        "backward": lambda: backward(ens.params, sizes, trace, refs, work=work, kernel=kernel),
        "sgd_update": lambda: ens.optimizer.update(arrays, g, [1e-9] * 5),
        "whole_step_1_proc": lambda: ens.step(refs),
    }
    saved, training.WORKERS = training.WORKERS, 1
    try:
        out = {}
        for name, fn in phases.items():
            fn()
            start = time.perf_counter()
            for _ in range(iterations):
                fn()
            out[name] = 1e3 * (time.perf_counter() - start) / iterations
        return out
    finally:
        training.WORKERS = saved


def matmul_peak(bursts: int = 10) -> float:
    """This machine's float32 GEMM rate (GFLOP/s) on 1024 x 1024 matrices: the best of
    ``bursts`` bursts of three products (on a loaded machine, the closest to its peak)."""
    rng = np.random.default_rng(0)
    a = rng.random((1024, 1024), dtype=np.float32)
    b = rng.random((1024, 1024), dtype=np.float32)
    a @ b
    best = 0.0
    for _ in range(bursts):
        start = time.perf_counter()
        for _ in range(3):
            a @ b
        best = max(best, 2 * 1024**3 * 3 / (time.perf_counter() - start) / 1e9)
    return best


def flops_per_network_iteration(sizes: Sizes, length: int, n_seq: int) -> float:
    """Multiply-adds x 2 of one BPTT iteration: 2 forward, 2 backward, 2 weight-gradient GEMMs."""
    return 6 * 2 * (length - 1) * n_seq * sizes.n_out * sizes.n_hidden


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--networks", type=int, default=100)
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--loop-networks", type=int, default=10)
    parser.add_argument("--torch-iterations", type=int, default=20)
    parser.add_argument("--torch-compile", action="store_true")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()

    refs, sizes = _refs()
    workers, k = training.WORKERS, args.networks
    kernels = [name for name in KERNELS if name == "numpy" or step_kernel.available()]
    # every ensemble row (both ways of using the cores, each kernel) and the batched torch
    # peer alternate for --rounds rounds; each keeps its best round, so a burst of load on
    # the shared machine hurts none more than the others
    ours: dict[str, float] = {}
    batched: dict[str, float] | None = None

    def keep(rates: dict[str, float], into: dict[str, float]) -> None:
        for name, value in rates.items():
            into[name] = max(value, into.get(name, 0.0))

    for _ in range(args.rounds):
        for name in kernels:
            keep({
                f"{name}_split_{workers}_proc":
                    ensemble_rate(k, args.iterations, workers, Hyper(kernel=name)),
                f"{name}_{workers}_shards": sharded_rate(k, args.iterations, workers, name),
            }, ours)
        rates = torch_ensemble_rates(k, max(3, args.iterations // 3), args.torch_compile,
                                     workers)
        if rates is not None:
            batched = batched or {}
            keep(rates, batched)
    for name in kernels:
        ours[f"{name}_1_proc"] = ensemble_rate(k, args.iterations, 1, Hyper(kernel=name))
    best_name = max(ours, key=lambda name: ours[name])
    best = ours[best_name]
    adam = ensemble_rate(k, args.iterations, workers, Hyper.default("adam"))
    loop = loop_rate(args.loop_networks, max(1, args.iterations // 3))
    tor = torch_rate(args.torch_iterations)
    best_torch = None if batched is None else max(batched.values())
    phases = {name: profile(k, max(3, args.iterations // 3), name) for name in kernels}
    peak = matmul_peak()
    ceiling = gemm_ceiling(k, args.iterations, workers)
    flops = flops_per_network_iteration(sizes, refs.shape[0], refs.shape[1])
    gflops = best * flops / 1e9
    full_s = FULL_NETWORKS * FULL_ITERATIONS / best
    ratio = None if best_torch is None else best / best_torch
    rows = {
        "ensemble_net_it_per_s": {name: round(v, 1) for name, v in ours.items()},
        "best_ensemble": best_name,
        "workers": workers,
        "adam_net_it_per_s": round(adam, 1),
        "loop_net_it_per_s": round(loop, 1),
        "torch_net_it_per_s": None if tor is None else round(tor, 1),
        "ensemble_over_loop": round(best / loop, 2),
        "ensemble_over_torch": None if tor is None else round(best / tor, 2),
        "torch_ensemble_net_it_per_s": batched and {n: round(v, 1) for n, v in batched.items()},
        "ensemble_over_torch_ensemble": None if ratio is None else round(ratio, 2),
        "profile_ms_per_iteration": {
            name: {phase: round(ms, 2) for phase, ms in p.items()} for name, p in phases.items()
        },
        "ensemble_gflops": round(gflops, 2),
        "gemm_only_gflops": round(ceiling, 2),
        "matmul_peak_gflops": round(peak, 1),
        "fraction_of_peak": round(gflops / peak, 4),
        "gemm_only_fraction_of_peak": round(ceiling / peak, 4),
        "full_case1_run_minutes": round(full_s / 60, 1),
        "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default"),
        "networks": k,
        "iterations": args.iterations,
    }
    for name, value in ours.items():
        print(f"ensemble (K={k}, {name.replace('_', ' ')}): {value:10.1f} network-iterations/s")
    if "compiled" not in kernels:
        print("compiled kernel: skipped (not built: no C compiler when ethobt was installed)")
    print(f"ensemble (K={k}, {workers} proc, Adam): {adam:10.1f} network-iterations/s")
    print(f"loop     (one at a time): {loop:10.1f} network-iterations/s  ({best / loop:.1f}x)")
    if tor is None:
        print("torch: skipped (torch is not installed; pip install '.[bench]')")
    else:
        print(f"torch    (one network):   {tor:10.1f} network-iterations/s  ({best / tor:.1f}x)")
    if batched is None or ratio is None:
        print("torch ensemble: skipped (torch is not installed; pip install '.[bench]')")
    else:
        for name, value in batched.items():
            print(f"torch ensemble (K={k}, {name}): {value:10.1f} network-iterations/s")
        print(f"{'MET' if ratio >= 1.5 else 'MISSED'}  best ensemble ({best_name}) / best "
              f"batched torch ensemble: {ratio:.2f}x (target >= 1.5x)")
    for name, p in phases.items():
        print(f"profile, {name} kernel, one process, K={k}, ms per iteration: " + ", ".join(
            f"{phase} {ms:.1f}" for phase, ms in p.items()))
    print(f"the six GEMMs of an iteration are {k * flops / 1e6:.0f} MFLOP, "
          f"{k * flops / peak / 1e6:.1f} ms at the matmul peak")
    print(
        f"{'MET' if gflops >= 0.3 * peak else 'MISSED'}  ensemble ({best_name}) {gflops:.1f} "
        f"GFLOP/s of a {peak:.0f} GFLOP/s float32 matmul peak ({100 * gflops / peak:.1f}%, "
        "target >= 30%)"
    )
    print(f"numpy's GEMMs alone on {workers} proc, nothing between them: {ceiling:.1f} GFLOP/s "
          f"({100 * ceiling / peak:.1f}% of the peak: the most these shapes allow via numpy)")
    print(f"full case-1 run (100 networks x 200,000 iterations, {best_name}): "
          f"{full_s / 60:.0f} min")
    if args.json is not None:
        write_atomic(args.json, json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
