"""The RNNPB of Park, Kim & Nagai as an ensemble of K networks (one leading K axis).

Eqs. (1)-(2) of the RNNPB paper: a Jordan-type network whose input layer holds the
previous output ``y``, the parametric bias ``x`` and the previous context ``c``; a
sigmoid hidden layer; a sigmoid output layer ``[y; c]`` that is fed back. Every parameter
array carries the network index first, so the paper's 100 networks with different initial
parameters train in one batched numpy computation with hand-written BPTT (eqs. 5-9).

Choices where the paper is silent (docs/reproduction-rnnpb.md):

* the network runs closed loop in training as in generation: the generated ``y_n``
  is the next input (the context is recurrent anyway), so the training error is the
  generation error measured by eqs. (12)-(13); ``y_0`` is the demonstrated first
  posture and ``c_0 = 0.5`` (Sec. III-D);
* a PB is stored as an internal value ``u`` with ``x = sigmoid(u)`` so PBs live in (0, 1);
* the loss is ``E = 1/2 sum ||y_ref - y_gen||^2`` over sequences and steps (eq. 4).

Trajectory arrays have shape ``(L, K, S, ...)``: steps, networks, sequences, so that each
step's slice is contiguous for the per-step matmuls and element-wise passes; the sums over
steps and sequences of eqs. (5)-(8) read them in place, S batched matmuls per weight.
Units are kept in tanh form ``t = tanh(a / 2) = 2 sigmoid(a) - 1``, which saves two
element-wise passes per layer and step (the paper's sigmoid units are ``(t + 1) / 2``).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import DTypeLike, NDArray

from ethobt.rnnpb import kernel as step_kernel
from ethobt.rnnpb.workspace import Workspace, buffer, chunks

Array = NDArray[np.floating]

#: Initial value of the context units in generation (Sec. III-D of the RNNPB paper).
CONTEXT_INIT = 0.5


def sigmoid(a: Array) -> Array:
    """Logistic function of eqs. (1)-(2), overflow-safe."""
    out: Array = 0.5 * (np.tanh(0.5 * a) + 1.0)
    return out


def logit(x: Array) -> Array:
    """Inverse of :func:`sigmoid`: the internal PB value of a PB in (0, 1)."""
    clipped = np.clip(x, 1e-6, 1.0 - 1e-6)
    return np.log(clipped / (1.0 - clipped))


@dataclass(frozen=True)
class Sizes:
    """Layer sizes: 2/60/40/2 for the two-joint arm, 3/40/30/2 for the NAO-like arm."""

    n_io: int
    n_hidden: int
    n_context: int
    n_pb: int = 2

    @property
    def n_in(self) -> int:
        """Input layer of eq. (1): ``[y; x; c]``."""
        return self.n_io + self.n_pb + self.n_context

    @property
    def n_out(self) -> int:
        """Output layer of eq. (2): ``[y; c]``."""
        return self.n_io + self.n_context


@dataclass
class Params:
    """psi = {W21, W32, b1, b2} of the RNNPB paper, each with a leading K axis.

    ``w21`` is (K, H, n_io + n_pb + n_context) with columns in the paper's order
    ``[y; x; c]``; ``w32`` is (K, n_io + n_context, H).
    """

    w21: Array
    b1: Array
    w32: Array
    b2: Array

    def arrays(self) -> Iterator[Array]:
        """The four arrays in a fixed order (optimisers update them in place)."""
        for f in fields(self):
            yield getattr(self, f.name)

    @property
    def k(self) -> int:
        """Number of networks in the ensemble."""
        return int(self.w21.shape[0])

    def select(self, index: int | slice | NDArray[np.integer]) -> Params:
        """A sub-ensemble (copies), e.g. one network as ``select(slice(k, k + 1))``."""
        return Params(*(np.array(a[index], copy=True) for a in self.arrays()))


def init_params(
    sizes: Sizes,
    seeds: list[int] | NDArray[np.integer],
    scale: float = 1.0,
    dtype: type = np.float32,
) -> Params:
    """Initial psi^0 per network: uniform in +-scale, network k drawn from seeds[k].

    Seeding per network makes network k identical whether trained alone or in an ensemble.
    """
    w21, b1, w32, b2 = [], [], [], []
    for seed in seeds:
        rng = np.random.default_rng(int(seed))
        r1 = r2 = scale
        w21.append(rng.uniform(-r1, r1, (sizes.n_hidden, sizes.n_in)))
        b1.append(rng.uniform(-r1, r1, sizes.n_hidden))
        w32.append(rng.uniform(-r2, r2, (sizes.n_out, sizes.n_hidden)))
        b2.append(rng.uniform(-r2, r2, sizes.n_out))
    return Params(*(np.asarray(a, dtype=dtype) for a in (w21, b1, w32, b2)))


def init_pb_internal(
    n_seq: int,
    n_pb: int,
    seeds: list[int] | NDArray[np.integer],
    spread: float = 1.0,
    dtype: type = np.float32,
) -> Array:
    """Initial internal PB values u (K, S, P) ~ N(0, spread^2), i.e. PBs scattered around 0.5."""
    rows = [np.random.default_rng([int(s), 1]).normal(0.0, spread, (n_seq, n_pb)) for s in seeds]
    return np.asarray(rows, dtype=dtype).reshape(len(rows), n_seq, n_pb)


@dataclass
class Trace:
    """A forward pass in tanh form, time first: ``t = tanh(a / 2)`` of each unit's net input
    ``a``, so that the sigmoid unit is ``(t + 1) / 2`` (``t_out[0] = 2 s_0 - 1``)."""

    t_out: Array  # (L, K, S, n_out): [y_n; c_n] in tanh form for n = 0..L-1
    t_hid: Array  # (L-1, K, S, H): hidden units of steps 1..L-1
    t_in: Array  # (L-1, K, S, n_out): the [y; c] inputs of steps 1..L-1 (t_out[:-1] unless forced)
    x: Array  # (K, S, P) the static PBs
    teacher: Array | None = None  # (L, S, n_io) joint inputs when teacher-forced

    @property
    def s(self) -> Array:
        """States ``[y_n; c_n]`` (K, L, S, n_out); ``s[:, 0] = [y_0; c_0]``."""
        return np.moveaxis(0.5 * (self.t_out + 1.0), 0, 1)

    @property
    def h(self) -> Array:
        """Hidden units (K, L-1, S, H) of steps 1..L-1."""
        return np.moveaxis(0.5 * (self.t_hid + 1.0), 0, 1)


def initial_state(y0: Array, k: int, n_seq: int, sizes: Sizes, dtype: DTypeLike) -> Array:
    """``s_0 = [y_0; c_0]`` with the context at 0.5; y0 is (n_io,), (S, n_io) or (K, S, n_io)."""
    s0: Array = np.full((k, n_seq, sizes.n_out), CONTEXT_INIT, dtype=dtype)
    s0[..., : sizes.n_io] = np.broadcast_to(y0, (k, n_seq, sizes.n_io))
    return s0


def _split_w21(w21: Array, sizes: Sizes) -> tuple[Array, Array]:
    """W21 split into the recurrent columns ``[y; c]`` (K, H, n_out) and the PB columns."""
    io, pb = sizes.n_io, sizes.n_pb
    return np.concatenate([w21[..., :io], w21[..., io + pb :]], axis=-1), w21[..., io : io + pb]


def _to_tanh(s: Array) -> Array:
    """A sigmoid unit's value s in tanh form ``2 s - 1``."""
    return 2.0 * s - 1.0


def _kernel_chunks(kernel: str, k: int, params: Params) -> list[slice]:
    """The numpy loops run in cache-sized chunks of networks
    (:func:`~ethobt.rnnpb.workspace.chunks`); the compiled kernel takes all K at once (it keeps
    one network's weights in cache)."""
    step_kernel.check(kernel)
    if kernel == "compiled":
        return [slice(0, k)]
    return chunks(k, int(params.w21[0].nbytes + params.w32[0].nbytes))


def forward(
    params: Params,
    sizes: Sizes,
    x: Array,
    start: Array,
    length: int,
    teacher: Array | None = None,
    work: Workspace | None = None,
    kernel: str = "numpy",
) -> Trace:
    """Eqs. (1)-(2) closed loop for ``length`` steps with static PBs x (K, S, P) in (0, 1).

    ``start`` is either the first posture y_0 (context then starts at 0.5) or a whole first
    state ``[y_0; c_0]`` of shape (K, S, n_out). With ``teacher`` (L, S, n_io) the joint
    input at step n is the demonstrated y_{n-1} instead of the generated one (teacher
    forcing; the context stays recurrent). With sigmoid(a) = (tanh(a / 2) + 1) / 2 every
    layer is ``t' = tanh(t W / 4 + bias)`` on the tanh forms t: one matmul, one add, one
    tanh per layer and step, the static PB term and the constants folded into the bias.
    With ``work`` the trajectories are written into its buffers (valid until the next call).
    ``kernel="compiled"`` runs the step loop in C (ethobt/rnnpb/kernel.py).
    """
    k, n_seq, _ = x.shape
    dtype = params.w21.dtype
    io, n_out, quarter = sizes.n_io, sizes.n_out, dtype.type(0.25)
    x = x.astype(dtype, copy=False)
    t_out = buffer(work, "t_out", (length, k, n_seq, n_out), dtype)
    t_hid = buffer(work, "t_hid", (length - 1, k, n_seq, sizes.n_hidden), dtype)
    full = start.ndim == 3 and start.shape[-1] == n_out and sizes.n_context > 0
    t_out[0] = _to_tanh(start if full else initial_state(start, k, n_seq, sizes, dtype))
    t_in = t_out[:-1]
    demo = None
    if teacher is not None:
        t_in = buffer(work, "t_in", (length - 1, k, n_seq, n_out), dtype)
        demo = _to_tanh(np.asarray(teacher, dtype))

    def chunk(c: slice) -> None:
        w_rec, w_pb = _split_w21(params.w21[c], sizes)
        w_in = np.ascontiguousarray(np.swapaxes(w_rec, 1, 2)) * quarter  # (Kc, n_out, H)
        w_out = np.ascontiguousarray(np.swapaxes(params.w32[c], 1, 2)) * quarter
        pb_term = np.matmul(x[c], np.swapaxes(w_pb, 1, 2)) + params.b1[c, None, :]
        bias_h = 0.5 * pb_term + w_in.sum(axis=1)[:, None, :]  # (Kc, S, H)
        bias_o = np.repeat((0.5 * params.b2[c] + w_out.sum(axis=1))[:, None, :], n_seq, axis=1)
        outs, hids, ins = t_out[:, c], t_hid[:, c], t_in[:, c]
        if demo is not None:
            ins[..., :io] = demo[:-1, None]  # the joint inputs of every step at once
        if kernel == "compiled":  # c is every network: outs, hids and ins are contiguous
            forced = None if demo is None else ins
            step_kernel.forward_steps(w_in, bias_h, w_out, bias_o, outs, hids, io, forced)
            return
        for n in range(1, length):
            inp, hid, out = ins[n - 1], hids[n - 1], outs[n]
            if demo is not None:
                np.copyto(inp[..., io:], outs[n - 1][..., io:])
            np.matmul(inp, w_in, out=hid)
            hid += bias_h
            np.tanh(hid, out=hid)
            np.matmul(hid, w_out, out=out)
            out += bias_o
            np.tanh(out, out=out)

    for c in _kernel_chunks(kernel, k, params):
        chunk(c)
    return Trace(t_out=t_out, t_hid=t_hid, t_in=t_in, x=x, teacher=teacher)


@dataclass
class Gradients:
    """dE/dpsi per network and dE/du for the internal PB values."""

    params: Params
    pb_internal: Array  # (K, S, P)
    loss: Array  # (K,) E of eq. (4) with the 1/2 factor


def _step_sums(a: Array, b: Array, work: Workspace | None, name: str) -> Array:
    """sum over steps and sequences of a_n^T b_n per network, (K, m, n), for a (L-1, K, S, m)
    and b (L-1, K, S, n): S batched matmuls over the steps, read in place (no transposing
    copy; each product is small enough for OpenBLAS to run it on the calling thread)."""
    k, n_seq = a.shape[1:3]
    per_seq = buffer(work, name, (k, n_seq, a.shape[-1], b.shape[-1]), a.dtype)
    np.matmul(np.moveaxis(a, 0, 2).swapaxes(-1, -2), np.moveaxis(b, 0, 2), out=per_seq)
    summed: Array = per_seq.sum(axis=1)
    return summed


def backward(
    params: Params,
    sizes: Sizes,
    trace: Trace,
    refs: Array,
    mask: Array | None = None,
    work: Workspace | None = None,
    kernel: str = "numpy",
) -> Gradients:
    """BPTT of eqs. (5)-(9) for E = 1/2 sum mask * ||y_ref - y_gen||^2 over steps 1..L-1.

    refs is (L, S, n_io), shared by all networks; mask (L, S) weights steps (padding = 0).
    The deltas of the paper are the negative of the gradients returned here. On the tanh
    forms a sigmoid's derivative is (1 - t^2) / 4; the 1/4 factors are folded into the
    back-propagating weights and into the injected errors. The weight gradients are summed
    over steps and sequences; with unit = (t + 1) / 2 the constant half of each unit goes
    into a column sum (the bias gradient).
    """
    io = sizes.n_io
    t_out, t_hid, t_in, x = trace.t_out, trace.t_hid, trace.t_in, trace.x
    length, k, n_seq, _ = t_out.shape
    dtype = params.w21.dtype
    quarter = dtype.type(0.25)
    d_out = buffer(work, "d_out", t_in.shape, dtype)  # -delta_out/ctx of eqs. (5)-(6)
    d_hid = buffer(work, "d_hid", t_hid.shape, dtype)  # -delta_hid of eqs. (7)-(8)
    g = Params(*(np.empty_like(a) for a in params.arrays()))
    g_u = np.empty_like(x)
    loss = np.empty(k, dtype=dtype)

    def chunk(c: slice) -> None:
        w_rec, w_pb = _split_w21(params.w21[c], sizes)
        back_in = w_rec * quarter  # (Kc, H, n_out): dE/ds_{n-1} / 4 from delta_hid_n
        if trace.teacher is not None:
            back_in[..., :io] = 0.0  # the joint input was the demonstration, not y_{n-1}
        back_out = params.w32[c] * quarter  # (Kc, n_out, H)
        t_outs, t_hids, d_outs, d_hids = t_out[1:, c], t_hid[:, c], d_out[:, c], d_hid[:, c]
        err = 0.5 * (t_outs[..., :io] + 1.0) - refs[1:, None]  # (L-1, Kc, S, io): dE/dy_n
        if mask is not None:
            err *= mask[1:, None, :, None]
        loss[c] = 0.5 * np.einsum("lksi,lksi->k", err, err)
        err *= quarter  # dE/dy_n / 4 from step n itself; the context has no target
        if kernel == "compiled":  # c is every network: the slices are contiguous
            step_kernel.backward_steps(back_in, back_out, err, t_out, t_hid, d_out, d_hid)
        else:
            _backward_steps(back_in, back_out, err, t_outs, t_hids, d_outs, d_hids)
        sum_out = d_outs.sum(axis=0).sum(axis=1)  # (Kc, n_out) = dE/db2
        d_hid_seq = d_hids.sum(axis=0)  # (Kc, S, H)
        sum_hid = d_hid_seq.sum(axis=1)  # (Kc, H) = dE/db1
        g_w32 = _step_sums(t_hids, d_outs, work, f"hid_out{c.start}").swapaxes(1, 2)
        g_w_rec = _step_sums(d_hids, t_in[:, c], work, f"hid_in{c.start}")
        g_w_rec += sum_hid[:, :, None]
        np.multiply(g_w32 + sum_out[:, :, None], 0.5, out=g.w32[c])
        g.w21[c, :, :io] = 0.5 * g_w_rec[..., :io]
        g.w21[c, :, io + sizes.n_pb :] = 0.5 * g_w_rec[..., io:]
        g.w21[c, :, io : io + sizes.n_pb] = np.matmul(np.swapaxes(d_hid_seq, 1, 2), x[c])
        g.b1[c], g.b2[c] = sum_hid, sum_out
        g_x = np.matmul(d_hid_seq, w_pb)  # eq. (9), (Kc, S, P)
        g_u[c] = g_x * x[c] * (1.0 - x[c])

    for c in _kernel_chunks(kernel, k, params):
        chunk(c)
    return Gradients(g, g_u, loss)


def _backward_steps(
    back_in: Array, back_out: Array, err: Array, t_outs: Array, t_hids: Array,
    d_outs: Array, d_hids: Array,
) -> None:
    """The deltas of eqs. (5)-(8) backwards in time, in numpy, into d_outs and d_hids."""
    length = t_outs.shape[0] + 1
    io = err.shape[-1]
    grad = np.zeros(d_outs.shape[1:], dtype=d_outs.dtype)  # dE/ds_n / 4
    grad_hid = np.empty(d_hids.shape[1:], dtype=d_hids.dtype)
    # the slopes 1 - t^2 of every step in two passes each; the step loop multiplies
    for slope, t in ((d_outs, t_outs), (d_hids, t_hids)):
        np.square(t, out=slope)
        np.subtract(1.0, slope, out=slope)
    for j in range(length - 2, -1, -1):
        if j < length - 2:
            np.matmul(d_hids[j + 1], back_in, out=grad)
        grad[..., :io] += err[j]
        np.multiply(d_outs[j], grad, out=d_outs[j])
        np.matmul(d_outs[j], back_out, out=grad_hid)
        np.multiply(d_hids[j], grad_hid, out=d_hids[j])


def loss_and_gradients(
    params: Params,
    sizes: Sizes,
    pb_internal: Array,
    refs: Array,
    mask: Array | None = None,
    teacher: bool = False,
    work: Workspace | None = None,
    kernel: str = "numpy",
) -> tuple[Trace, Gradients]:
    """One forward pass from the references' first postures (L, S, n_io) and its gradients."""
    forced = refs if teacher else None
    x = sigmoid(pb_internal)
    trace = forward(params, sizes, x, refs[0], refs.shape[0], forced, work, kernel)
    return trace, backward(params, sizes, trace, refs, mask, work, kernel)


def joints(trace: Trace, sizes: Sizes) -> Array:
    """The generated joint trajectories of a pass, time first: (L, K, S, n_io)."""
    return 0.5 * (trace.t_out[..., : sizes.n_io] + 1.0)
