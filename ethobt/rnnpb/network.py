"""The RNNPB of Park, Kim & Nagai as an ensemble of K networks (one leading K axis).

Eqs. (1)-(2) of the RNNPB paper: a Jordan-type network whose input layer holds the
previous output ``y``, the parametric bias ``x`` and the previous context ``c``; a
sigmoid hidden layer; a sigmoid output layer ``[y; c]`` that is fed back. Every array
carries the network index first, so the paper's 100 networks with different initial
parameters train in one batched numpy computation with hand-written BPTT (eqs. 5-9).

Choices where the paper is silent (docs/reproduction-rnnpb.md):

* the network runs closed loop in training as in generation: the generated ``y_n``
  is the next input (the context is recurrent anyway), so the training error is the
  generation error measured by eqs. (12)-(13); ``y_0`` is the demonstrated first
  posture and ``c_0 = 0.5`` (Sec. III-D);
* a PB is stored as an internal value ``u`` with ``x = sigmoid(u)`` so PBs live in (0, 1);
* the loss is ``E = 1/2 sum ||y_ref - y_gen||^2`` over sequences and steps (eq. 4).

Trajectory arrays inside the ensemble have shape ``(L, K, S, ...)``: steps, networks,
sequences, so that each step's slice is contiguous; the sums over steps and sequences of
eqs. (5)-(8) are one batched matmul each after one transposing copy.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import DTypeLike, NDArray

Array = NDArray[np.floating]

#: Initial value of the context units in generation (Sec. III-D of the RNNPB paper).
CONTEXT_INIT = 0.5


def sigmoid(a: Array) -> Array:
    """Logistic function of eqs. (1)-(2), overflow-safe."""
    return 0.5 * (np.tanh(0.5 * a) + 1.0)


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
    """A forward pass in tanh form, time first: ``t = tanh(a / 2)`` of each layer's input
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


class Workspace:
    """Reusable big buffers of the training loop: an ensemble keeps its (L, K, S, ...)
    trajectories here instead of allocating them every iteration."""

    def __init__(self) -> None:
        self._buffers: dict[str, Array] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: DTypeLike) -> Array:
        """An uninitialised array of this shape, the same one on every call."""
        buf = self._buffers.get(name)
        if buf is None or buf.shape != shape or buf.dtype != np.dtype(dtype):
            buf = np.empty(shape, dtype=dtype)
            self._buffers[name] = buf
        return buf


def _buffer(work: Workspace | None, name: str, shape: tuple[int, ...], dtype: DTypeLike) -> Array:
    return np.empty(shape, dtype=dtype) if work is None else work.get(name, shape, dtype)


#: The step loops run over chunks of networks whose weights fit this many bytes, so that a
#: chunk's weights stay in the 2 MiB L2 cache of this machine's cores (measured: a K = 100
#: forward pass takes 5.5 ms in two chunks of 50, 8.5 ms in one).
CHUNK_BYTES = 1 << 20


def _chunks(k: int, bytes_per_network: int) -> list[slice]:
    """Near-equal slices of the K axis, each with at most about CHUNK_BYTES of weights."""
    n = min(k, max(1, -(-k * bytes_per_network // CHUNK_BYTES)))
    bounds = [round(i * k / n) for i in range(n + 1)]
    return [slice(lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)]


def _split_w21(params: Params, sizes: Sizes) -> tuple[Array, Array]:
    """W21 split into the recurrent columns ``[y; c]`` (K, H, n_out) and the PB columns."""
    io, pb = sizes.n_io, sizes.n_pb
    w_rec = np.concatenate([params.w21[..., :io], params.w21[..., io + pb :]], axis=-1)
    return w_rec, params.w21[..., io : io + pb]


def _to_tanh(s: Array) -> Array:
    """A sigmoid unit's value s in tanh form ``2 s - 1``."""
    return 2.0 * s - 1.0


def forward(
    params: Params,
    sizes: Sizes,
    x: Array,
    start: Array,
    length: int,
    teacher: Array | None = None,
    work: Workspace | None = None,
) -> Trace:
    """Eqs. (1)-(2) closed loop for ``length`` steps with static PBs x (K, S, P) in (0, 1).

    ``start`` is either the first posture y_0 (context then starts at 0.5) or a whole first
    state ``[y_0; c_0]`` of shape (K, S, n_out). With ``teacher`` (L, S, n_io) the joint
    input at step n is the demonstrated y_{n-1} instead of the generated one (teacher
    forcing; the context stays recurrent). With sigmoid(a) = (tanh(a / 2) + 1) / 2 every
    layer is ``t' = tanh(t W / 4 + bias)`` on the tanh forms t: one matmul, one add, one
    tanh per layer and step, the static PB term and the constants folded into the bias.
    With ``work`` the trajectories are written into its buffers (valid until the next call).
    """
    k, n_seq, _ = x.shape
    dtype = params.w21.dtype
    io, n_out, quarter = sizes.n_io, sizes.n_out, dtype.type(0.25)
    x = x.astype(dtype, copy=False)
    w_rec, w_pb = _split_w21(params, sizes)
    w_in = np.ascontiguousarray(np.swapaxes(w_rec, 1, 2)) * quarter  # (K, n_out, H)
    w_out = np.ascontiguousarray(np.swapaxes(params.w32, 1, 2)) * quarter  # (K, H, n_out)
    pb_term = np.matmul(x, np.swapaxes(w_pb, 1, 2)) + params.b1[:, None, :]
    bias_h = 0.5 * pb_term + w_in.sum(axis=1)[:, None, :]  # (K, S, H)
    bias_o = np.repeat((0.5 * params.b2 + w_out.sum(axis=1))[:, None, :], n_seq, axis=1)
    t_out = _buffer(work, "t_out", (length, k, n_seq, n_out), dtype)
    t_hid = _buffer(work, "t_hid", (length - 1, k, n_seq, sizes.n_hidden), dtype)
    full = start.ndim == 3 and start.shape[-1] == n_out and sizes.n_context > 0
    t_out[0] = _to_tanh(start if full else initial_state(start, k, n_seq, sizes, dtype))
    t_in = t_out[:-1]
    if teacher is not None:
        t_in = _buffer(work, "t_in", (length - 1, k, n_seq, n_out), dtype)
        demo = _to_tanh(np.asarray(teacher, dtype))
    for c in _chunks(k, w_in[0].nbytes + w_out[0].nbytes):
        w_in_c, w_out_c, bias_h_c, bias_o_c = w_in[c], w_out[c], bias_h[c], bias_o[c]
        outs, hids, ins = t_out[:, c], t_hid[:, c], t_in[:, c]
        for n in range(1, length):
            inp, hid, out = ins[n - 1], hids[n - 1], outs[n]
            if teacher is not None:
                np.copyto(inp, outs[n - 1])
                inp[..., :io] = demo[n - 1]
            np.matmul(inp, w_in_c, out=hid)
            hid += bias_h_c
            np.tanh(hid, out=hid)
            np.matmul(hid, w_out_c, out=out)
            out += bias_o_c
            np.tanh(out, out=out)
    return Trace(t_out=t_out, t_hid=t_hid, t_in=t_in, x=x, teacher=teacher)


@dataclass
class Gradients:
    """dE/dpsi per network and dE/du for the internal PB values."""

    params: Params
    pb_internal: Array  # (K, S, P)
    loss: Array  # (K,) E of eq. (4) with the 1/2 factor


def _per_network(a: Array, name: str, work: Workspace | None) -> Array:
    """(L-1, K, S, n) as (K, (L-1) S, n), contiguous: the rows one weight gradient sums."""
    steps, k, n_seq, n = a.shape
    buf = _buffer(work, name, (k, steps, n_seq, n), a.dtype)
    np.copyto(buf, np.swapaxes(a, 0, 1))
    return buf.reshape(k, steps * n_seq, n)


def backward(
    params: Params,
    sizes: Sizes,
    trace: Trace,
    refs: Array,
    mask: Array | None = None,
    work: Workspace | None = None,
) -> Gradients:
    """BPTT of eqs. (5)-(9) for E = 1/2 sum mask * ||y_ref - y_gen||^2 over steps 1..L-1.

    refs is (L, S, n_io), shared by all networks; mask (L, S) weights steps (padding = 0).
    The deltas of the paper are the negative of the gradients returned here. On the tanh
    forms a sigmoid's derivative is (1 - t^2) / 4; the 1/4 factors are folded into the
    back-propagating weights and into the injected errors.
    """
    io, n_out = sizes.n_io, sizes.n_out
    t_out, t_hid, t_in = trace.t_out, trace.t_hid, trace.t_in
    length, k, n_seq, _ = t_out.shape
    dtype = params.w21.dtype
    quarter = dtype.type(0.25)
    w_rec, w_pb = _split_w21(params, sizes)
    back_in = w_rec * quarter  # (K, H, n_out): dE/ds_{n-1} / 4 from delta_hid_n
    if trace.teacher is not None:
        back_in[..., :io] = 0.0  # the joint input was the demonstration, not y_{n-1}
    back_out = params.w32 * quarter  # (K, n_out, H)
    err = 0.5 * (t_out[1:, ..., :io] + 1.0) - refs[1:, None]  # (L-1, K, S, io): dE/dy_n
    if mask is not None:
        err *= mask[1:, None, :, None]
    loss = 0.5 * np.einsum("lksi,lksi->k", err, err)
    inject = _buffer(work, "inject", t_in.shape, dtype)  # dE/ds_n / 4 from step n itself
    inject[..., io:] = 0.0
    np.multiply(err, quarter, out=inject[..., :io])
    d_out = _buffer(work, "d_out", t_in.shape, dtype)  # 1 - t^2, then -delta_out/ctx (5)-(6)
    np.square(t_out[1:], out=d_out)
    np.subtract(1.0, d_out, out=d_out)
    d_hid = _buffer(work, "d_hid", t_hid.shape, dtype)  # 1 - t^2, then -delta_hid (7)-(8)
    np.square(t_hid, out=d_hid)
    np.subtract(1.0, d_hid, out=d_hid)
    for c in _chunks(k, back_in[0].nbytes + back_out[0].nbytes):
        back_in_c, back_out_c = back_in[c], back_out[c]
        outs, hids, injs = d_out[:, c], d_hid[:, c], inject[:, c]
        g = np.array(injs[length - 2])  # dE/ds_{L-1} / 4: only its own error
        dh = np.empty(hids.shape[1:], dtype=dtype)
        for j in range(length - 2, -1, -1):
            if j < length - 2:
                np.matmul(hids[j + 1], back_in_c, out=g)
                g += injs[j]
            np.multiply(outs[j], g, out=outs[j])
            np.matmul(outs[j], back_out_c, out=dh)
            hids[j] *= dh
    # Weight gradients summed over steps and sequences in one batched matmul each; with
    # unit = (t + 1) / 2 the constant half goes into a column sum.
    d_out_k = _per_network(d_out, "d_out_k", work)
    d_hid_k = _per_network(d_hid, "d_hid_k", work)
    sum_out = d_out_k.sum(axis=1)  # (K, n_out) = dE/db2
    d_hid_seq = d_hid.sum(axis=0)  # (K, S, H)
    sum_hid = d_hid_seq.sum(axis=1)  # (K, H) = dE/db1
    t_hid_k = _per_network(t_hid, "t_hid_k", work)
    g_w32 = 0.5 * (np.matmul(np.swapaxes(d_out_k, 1, 2), t_hid_k) + sum_out[:, :, None])
    t_in_k = _per_network(t_in, "t_in_k", work)
    g_w_rec = 0.5 * (np.matmul(np.swapaxes(d_hid_k, 1, 2), t_in_k) + sum_hid[:, :, None])
    g_w_pb = np.matmul(np.swapaxes(d_hid_seq, 1, 2), trace.x)  # (K, H, P)
    g_w21 = np.concatenate([g_w_rec[..., :io], g_w_pb, g_w_rec[..., io:]], axis=-1)
    g_params = Params(g_w21, sum_hid, g_w32, sum_out)
    g_x = np.matmul(d_hid_seq, w_pb)  # eq. (9), (K, S, P)
    g_u = g_x * trace.x * (1.0 - trace.x)
    return Gradients(g_params, g_u.astype(dtype), loss)


def loss_and_gradients(
    params: Params,
    sizes: Sizes,
    pb_internal: Array,
    refs: Array,
    mask: Array | None = None,
    teacher: bool = False,
    work: Workspace | None = None,
) -> tuple[Trace, Gradients]:
    """One forward pass from the references' first postures (L, S, n_io) and its gradients."""
    forced = refs if teacher else None
    x = sigmoid(pb_internal)
    trace = forward(params, sizes, x, refs[0], refs.shape[0], forced, work)
    return trace, backward(params, sizes, trace, refs, mask, work)


def joints(trace: Trace, sizes: Sizes) -> Array:
    """The generated joint trajectories of a pass, time first: (L, K, S, n_io)."""
    return 0.5 * (trace.t_out[..., : sizes.n_io] + 1.0)
