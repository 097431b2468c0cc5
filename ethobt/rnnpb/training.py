"""Learning (eqs. 3-9), recognition (eq. 10) and generation (Sec. III-D, eq. 11) of the RNNPB paper.

The optimisers update psi and the internal PB values of a whole ensemble in place. ``sgd``
is the paper's naive BPTT (Delta psi = eps * delta, Delta x = k_bp * delta_PB); ``adam`` is
the "advanced optimization technique" the paper's discussion expects to converge more
networks (Kingma & Ba, with eps and k_bp as the step sizes).
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection

import numpy as np

from ethobt.rnnpb.kernel import KERNELS
from ethobt.rnnpb.network import (
    Array,
    Gradients,
    Params,
    Sizes,
    backward,
    forward,
    initial_state,
    joints,
    logit,
    loss_and_gradients,
    sigmoid,
)
from ethobt.rnnpb.workspace import Workspace

OPTIMIZERS = ("sgd", "adam")

#: Processes that share an ensemble's BPTT (``ETHOBT_WORKERS``; default the usable cores, at
#: most 2). Processes, not threads: the step loops make thousands of small numpy calls per
#: iteration and threads serialise on the GIL between them (measured 1.25x with 2 threads).
_CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
WORKERS = int(os.environ.get("ETHOBT_WORKERS", min(2, _CORES or 1)))

#: An ensemble is split over processes only with at least this many networks per process:
#: the parameters and gradients travel through a pipe every iteration.
MIN_PER_WORKER = 16

_workers: list[Connection] = []
# A forked child (a shard process, see ethobt.scale.shards) must not talk to its parent's workers.
os.register_at_fork(after_in_child=_workers.clear)


def _serve(conn: Connection) -> None:
    """A worker process: gradients (or the exception) for each share it is sent."""
    work = Workspace()
    while True:
        try:
            params, sizes, pb_internal, refs, mask, teacher, kernel = conn.recv()
        except EOFError:
            return
        try:
            answer = loss_and_gradients(
                params, sizes, pb_internal, refs, mask, teacher, work, kernel
            )[1]
            conn.send(answer)
        except Exception as exc:  # handed back to the caller
            conn.send(exc)


def _worker(i: int) -> Connection:
    """The pipe to worker process i, forked on first use (daemonic: ends with this process)."""
    while len(_workers) <= i:
        context = multiprocessing.get_context("fork")
        ours, theirs = context.Pipe()
        context.Process(target=_serve, args=(theirs,), daemon=True).start()
        theirs.close()
        _workers.append(ours)
    return _workers[i]


def ensemble_gradients(
    params: Params,
    sizes: Sizes,
    pb_internal: Array,
    refs: Array,
    mask: Array | None = None,
    teacher: bool = False,
    work: Workspace | None = None,
    kernel: str = "numpy",
) -> Gradients:
    """:func:`loss_and_gradients` of a whole ensemble, its networks split over WORKERS
    forked processes when there are enough of them; every network's arithmetic is the same
    either way (the gradients are bitwise equal)."""
    k = params.k
    shares = max(1, min(WORKERS, k // MIN_PER_WORKER))
    if shares == 1 or multiprocessing.current_process().daemon:  # a daemon cannot fork
        return loss_and_gradients(params, sizes, pb_internal, refs, mask, teacher, work, kernel)[1]
    bounds = [round(i * k / shares) for i in range(shares + 1)]
    parts = [slice(lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)]
    remote = [_worker(i) for i in range(len(parts) - 1)]
    for conn, c in zip(remote, parts[1:], strict=True):
        conn.send((_part(params, c), sizes, pb_internal[c], refs, mask, teacher, kernel))
    try:
        mine = parts[0]
        local = loss_and_gradients(
            _part(params, mine), sizes, pb_internal[mine], refs, mask, teacher, work, kernel
        )[1]
    finally:
        answers = [conn.recv() for conn in remote]  # read even on an error: no stale answers
    grads = [local, *(_checked(a) for a in answers)]
    joined = Params(
        *(np.concatenate(a) for a in zip(*(g.params.arrays() for g in grads), strict=True))
    )
    return Gradients(
        joined,
        np.concatenate([g.pb_internal for g in grads]),
        np.concatenate([g.loss for g in grads]),
    )


def _checked(answer: Gradients | Exception) -> Gradients:
    """A worker's answer; its exception is raised here."""
    if isinstance(answer, Exception):
        raise answer
    grads: Gradients = answer
    return grads


def _part(params: Params, c: slice) -> Params:
    """Networks c of an ensemble as views."""
    return Params(*(a[c] for a in params.arrays()))


@dataclass(frozen=True)
class Hyper:
    """Step sizes: eps for psi, k_bp for the PBs (values chosen in docs/reproduction-rnnpb.md);
    ``kernel``: the step loops in numpy or compiled (ethobt/rnnpb/kernel.py)."""

    optimizer: str = "sgd"
    lr: float = 0.01
    k_bp: float = 0.1
    teacher_forcing: bool = False
    kernel: str = "numpy"

    def __post_init__(self) -> None:
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"unknown optimizer {self.optimizer!r}; choose one of {OPTIMIZERS}")
        if self.kernel not in KERNELS:
            raise ValueError(f"unknown kernel {self.kernel!r}; choose one of {KERNELS}")
        if not (math.isfinite(self.lr) and math.isfinite(self.k_bp)):
            raise ValueError("learning rates must be finite numbers")
        if self.lr <= 0 or self.k_bp <= 0:
            raise ValueError("learning rates must be positive")

    @staticmethod
    def default(optimizer: str) -> Hyper:
        """The measured defaults for each optimiser."""
        return Hyper("adam", 1e-3, 1e-2) if optimizer == "adam" else Hyper(optimizer)


@dataclass
class Optimizer:
    """SGD or Adam over the arrays [W21, b1, W32, b2, u]; state per array, K axis kept."""

    hyper: Hyper
    beta1: float = 0.9
    beta2: float = 0.999
    eps: float = 1e-8
    step_count: int = 0
    moments: list[tuple[Array, Array]] = field(default_factory=list)
    scratch: list[tuple[Array, Array]] = field(default_factory=list, repr=False)

    def update(self, arrays: list[Array], grads: list[Array], rates: list[float]) -> None:
        """One step on every array in place (gradients of E, so we descend).

        Adam works in two scratch arrays per parameter array, in the textbook order of
        operations (no temporaries allocated per step)."""
        self.step_count += 1
        if self.hyper.optimizer == "sgd":
            for a, g, r in zip(arrays, grads, rates, strict=True):
                a -= r * g
            return
        if not self.moments:
            self.moments = [(np.zeros_like(a), np.zeros_like(a)) for a in arrays]
            self.scratch = [(np.empty_like(a), np.empty_like(a)) for a in arrays]
        c1 = 1.0 - self.beta1**self.step_count
        c2 = 1.0 - self.beta2**self.step_count
        moments = zip(arrays, grads, rates, self.moments, self.scratch, strict=True)
        for a, g, r, (m, v), (s, t) in moments:
            m *= self.beta1
            np.multiply(g, 1.0 - self.beta1, out=s)
            m += s
            v *= self.beta2
            np.multiply(g, 1.0 - self.beta2, out=s)
            s *= g
            v += s
            np.multiply(m, r / c1, out=s)  # (r / c1) * m / (sqrt(v / c2) + eps)
            np.divide(v, c2, out=t)
            np.sqrt(t, out=t)
            t += self.eps
            s /= t
            a -= s


@dataclass
class Ensemble:
    """K networks learning the same S reference sequences (L, S, n_io) with their own PBs."""

    params: Params
    sizes: Sizes
    pb_internal: Array  # (K, S, P)
    hyper: Hyper
    optimizer: Optimizer = field(init=False)
    work: Workspace = field(init=False, repr=False)
    iteration: int = 0

    def __post_init__(self) -> None:
        self.optimizer = Optimizer(self.hyper)
        self.work = Workspace()

    @property
    def pb(self) -> Array:
        """The PBs x = sigmoid(u) of every network and sequence (K, S, P)."""
        return sigmoid(self.pb_internal)

    def step(self, refs: Array, mask: Array | None = None) -> Array:
        """One BPTT iteration over all sequences (eq. 4); returns E per network before it."""
        grads = ensemble_gradients(
            self.params,
            self.sizes,
            self.pb_internal,
            refs,
            mask,
            self.hyper.teacher_forcing,
            self.work,
            self.hyper.kernel,
        )
        arrays = [*self.params.arrays(), self.pb_internal]
        g = [*grads.params.arrays(), grads.pb_internal]
        rates = [self.hyper.lr] * 4 + [self.hyper.k_bp]
        self.optimizer.update(arrays, g, rates)
        self.iteration += 1
        return grads.loss

    def train(
        self,
        refs: Array,
        iterations: int,
        mask: Array | None = None,
        callback: Callable[[int, Array], None] | None = None,
    ) -> None:
        """Run ``iterations`` steps; ``callback(iteration, loss)`` sees each step's E (K,)."""
        refs = refs.astype(self.params.w21.dtype)
        for _ in range(iterations):
            it = self.iteration
            loss = self.step(refs, mask)
            if callback is not None:
                callback(it, loss)


def generate(params: Params, sizes: Sizes, pb: Array, y0: Array, length: int) -> Array:
    """Closed-loop generation with static PBs (K, S, P): returns y (L, K, S, n_io)."""
    dtype = params.w21.dtype
    trace = forward(params, sizes, np.asarray(pb, dtype=dtype), np.asarray(y0, dtype), length)
    return joints(trace, sizes)


def refine_pb(
    params: Params,
    sizes: Sizes,
    refs: Array,
    u: Array,
    iterations: int,
    rate: float = 0.05,
    kernel: str = "numpy",
) -> Array:
    """Eq. (10) from given internal PBs u (K, R, P): ``iterations`` Adam steps on u alone
    for the sequences refs (L, R, n_io), psi frozen. Returns the new u (u is updated)."""
    opt = Optimizer(Hyper("adam", rate, rate))
    work = Workspace()
    length = refs.shape[0]
    for _ in range(iterations):
        trace = forward(params, sizes, sigmoid(u), refs[0], length, work=work, kernel=kernel)
        grads = backward(params, sizes, trace, refs, work=work, kernel=kernel)
        opt.update([u], [grads.pb_internal], [rate])
    return u


def recognize(
    params: Params,
    sizes: Sizes,
    refs: Array,
    starts: int = 3,
    iterations: int = 300,
    rate: float = 0.05,
    kernel: str = "numpy",
) -> tuple[Array, Array]:
    """Eq. (10): psi frozen, the PB of each sequence refs (L, R, n_io) found by BPTT.

    Adam on the internal PB values from a ``starts x starts`` grid of PBs in (0, 1), for
    every network, sequence and start at once; per network and sequence the PB with the
    smallest generation error is kept. Returns PBs (K, R, P) and errors E (K, R).
    """
    k, (length, n_ref, _) = params.k, refs.shape
    grid = (np.arange(starts) + 0.5) / starts
    mesh = np.stack(np.meshgrid(*([grid] * sizes.n_pb), indexing="ij"), axis=-1)
    m = mesh.reshape(-1, sizes.n_pb)  # (M, P)
    dtype = params.w21.dtype
    u = np.broadcast_to(logit(m), (k, n_ref, *m.shape)).reshape(k, -1, sizes.n_pb).astype(dtype)
    batch = np.repeat(np.asarray(refs, dtype), m.shape[0], axis=1)  # (L, R*M, n_io)
    x = sigmoid(refine_pb(params, sizes, batch, u, iterations, rate, kernel))
    e = generate(params, sizes, x, batch[0], length) - batch[:, None]
    loss = 0.5 * np.einsum("lksi,lksi->ks", e, e).reshape(k, n_ref, m.shape[0])
    best = np.argmin(loss, axis=2)  # (K, R)
    x = x.reshape(k, n_ref, m.shape[0], sizes.n_pb)
    kk, rr = np.meshgrid(np.arange(k), np.arange(n_ref), indexing="ij")
    return x[kk, rr, best], loss[kk, rr, best]


@dataclass
class Generator:
    """Step-by-step generation with a robot in the loop, eq. (11) of the RNNPB paper.

    The network's input is ``a * y_robot + (1 - a) * y_net`` from the previous step; with
    ``a = 0`` this is the purely closed-loop generation of Sec. III-D.
    """

    params: Params  # one network (K = 1)
    sizes: Sizes
    pb: Array  # (P,)
    blend: float = 0.7
    state: Array = field(init=False)
    steps: int = 0

    def __post_init__(self) -> None:
        if self.params.k != 1:
            raise ValueError(f"a generator drives one network, got K={self.params.k}")
        if not 0.0 <= self.blend <= 1.0:
            raise ValueError(f"blend must be in [0, 1], got {self.blend}")

    def reset(self, y0: Array) -> None:
        """Context to 0.5 and the previous output to the sensed first posture."""
        dtype = self.params.w21.dtype
        self.state = initial_state(np.asarray(y0, dtype), 1, 1, self.sizes, dtype)
        self.steps = 0

    def step(self, sensed: Array) -> Array:
        """Blend (eq. 11), run eqs. (1)-(2) one step, return the new joint targets (n_io,)."""
        io = self.sizes.n_io
        prev = self.state[..., :io]
        self.state[..., :io] = self.blend * np.asarray(sensed) + (1.0 - self.blend) * prev
        pb = np.asarray(self.pb, self.params.w21.dtype)[None, None]
        self.state = forward(self.params, self.sizes, pb, self.state, 2).s[:, 1]
        self.steps += 1
        return np.array(self.state[0, 0, :io], dtype=float)
