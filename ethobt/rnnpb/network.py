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

Trajectory arrays inside the ensemble have shape ``(K, L, S, ...)``: networks, steps,
sequences, so that the sums over steps and sequences of eqs. (5)-(8) are one matmul each.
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
    """A forward pass: states ``[y_n; c_n]`` for n = 0..L-1 and hidden units for n = 1..L-1."""

    s: Array  # (K, L, S, n_out); s[:, 0] = [y_0; 0.5]
    h: Array  # (K, L-1, S, H)
    x: Array  # (K, S, P) the static PBs
    teacher: Array | None = None  # (L, S, n_io) joint inputs when teacher-forced


def initial_state(y0: Array, k: int, n_seq: int, sizes: Sizes, dtype: DTypeLike) -> Array:
    """``s_0 = [y_0; c_0]`` with the context at 0.5; y0 is (n_io,), (S, n_io) or (K, S, n_io)."""
    s0: Array = np.full((k, n_seq, sizes.n_out), CONTEXT_INIT, dtype=dtype)
    s0[..., : sizes.n_io] = np.broadcast_to(y0, (k, n_seq, sizes.n_io))
    return s0


class Workspace:
    """Reusable big buffers of the training loop: an ensemble keeps its (K, L, S, ...)
    trajectories here instead of allocating them every iteration (about 3 % faster)."""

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


def _split_w21(params: Params, sizes: Sizes) -> tuple[Array, Array]:
    """W21 split into the recurrent columns ``[y; c]`` (K, H, n_out) and the PB columns."""
    io, pb = sizes.n_io, sizes.n_pb
    w_rec = np.concatenate([params.w21[..., :io], params.w21[..., io + pb :]], axis=-1)
    return w_rec, params.w21[..., io : io + pb]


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
    forcing; the context stays recurrent). The sigmoids are computed in place as
    ``(tanh(a / 2) + 1) / 2`` with the 1/2 folded into the weights. With ``work`` the
    trajectories are written into its buffers (valid until the next call).
    """
    k, n_seq, _ = x.shape
    dtype = params.w21.dtype
    w_rec, w_pb = _split_w21(params, sizes)
    w_rec_t = np.ascontiguousarray(np.swapaxes(w_rec, 1, 2)) * dtype.type(0.5)
    w32_t = np.ascontiguousarray(np.swapaxes(params.w32, 1, 2)) * dtype.type(0.5)
    bias_h = 0.5 * (np.matmul(x.astype(dtype), np.swapaxes(w_pb, 1, 2)) + params.b1[:, None, :])
    bias_o = 0.5 * params.b2[:, None, :]
    s = _buffer(work, "s", (k, length, n_seq, sizes.n_out), dtype)
    h = _buffer(work, "h", (k, length - 1, n_seq, sizes.n_hidden), dtype)
    full = start.ndim == 3 and start.shape[-1] == sizes.n_out and sizes.n_context > 0
    s[:, 0] = start if full else initial_state(start, k, n_seq, sizes, dtype)
    inp = np.empty((k, n_seq, sizes.n_out), dtype=dtype)
    for n in range(1, length):
        if teacher is None:
            inp = s[:, n - 1]
        else:
            inp[...] = s[:, n - 1]
            inp[..., : sizes.n_io] = teacher[n - 1]
        steps = ((h[:, n - 1], inp, w_rec_t, bias_h), (s[:, n], h[:, n - 1], w32_t, bias_o))
        for out, src, w, b in steps:
            np.matmul(src, w, out=out)
            out += b
            np.tanh(out, out=out)
            out += 1.0
            out *= 0.5
    return Trace(s=s, h=h, x=x, teacher=teacher)


@dataclass
class Gradients:
    """dE/dpsi per network and dE/du for the internal PB values."""

    params: Params
    pb_internal: Array  # (K, S, P)
    loss: Array  # (K,) E of eq. (4) with the 1/2 factor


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
    The deltas of the paper are the negative of the gradients returned here.
    """
    io = sizes.n_io
    k, length, n_seq, _ = trace.s.shape
    dtype = params.w21.dtype
    w_rec, w_pb = _split_w21(params, sizes)
    s1, h = trace.s[:, 1:], trace.h
    err = s1[..., :io] - refs[1:]  # dE/dy_n from step n itself; context has no target
    if mask is not None:
        err *= mask[1:, :, None]
    loss = 0.5 * np.einsum("klsi,klsi->k", err, err)
    d_out = _buffer(work, "d_out", s1.shape, dtype)  # -delta_out/ctx of eqs. (5)-(6)
    np.subtract(1.0, s1, out=d_out)
    d_out *= s1
    d_hid = _buffer(work, "d_hid", h.shape, dtype)  # -delta_hid of eqs. (7)-(8)
    np.subtract(1.0, h, out=d_hid)
    d_hid *= h
    g_next = np.zeros((k, n_seq, sizes.n_out), dtype=dtype)  # dE/ds_n via step n+1
    for j in range(length - 2, -1, -1):
        g_next[..., :io] += err[:, j]
        d_out[:, j] *= g_next
        d_hid[:, j] *= np.matmul(d_out[:, j], params.w32)
        np.matmul(d_hid[:, j], w_rec, out=g_next)
        if trace.teacher is not None:
            g_next[..., :io] = 0.0  # the joint input was the demonstration, not y_n
    # Weight gradients summed over steps and sequences in one batched matmul each.
    flat = (k, (length - 1) * n_seq)
    d_out_k = d_out.reshape(*flat, sizes.n_out)
    d_hid_k = d_hid.reshape(*flat, sizes.n_hidden)
    g_w32 = np.matmul(np.swapaxes(d_out_k, 1, 2), h.reshape(*flat, sizes.n_hidden))
    s_prev = trace.s[:, :-1]
    if trace.teacher is not None:
        s_prev = s_prev.copy()
        s_prev[..., :io] = trace.teacher[:-1]
    g_w_rec = np.matmul(np.swapaxes(d_hid_k, 1, 2), s_prev.reshape(*flat, sizes.n_out))
    d_hid_seq = d_hid.sum(axis=1)  # (K, S, H)
    g_w_pb = np.matmul(np.swapaxes(d_hid_seq, 1, 2), trace.x.astype(dtype))  # (K, H, P)
    g_w21 = np.concatenate([g_w_rec[..., :io], g_w_pb, g_w_rec[..., io:]], axis=-1)
    g_params = Params(g_w21, d_hid_seq.sum(axis=1), g_w32, d_out_k.sum(axis=1))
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
    trace = forward(params, sizes, sigmoid(pb_internal), refs[0], refs.shape[0], forced)
    return trace, backward(params, sizes, trace, refs, mask)


def joints(trace: Trace, sizes: Sizes) -> Array:
    """The generated joint trajectories of a pass, time first: (L, K, S, n_io)."""
    return np.moveaxis(trace.s[..., : sizes.n_io], 1, 0)
