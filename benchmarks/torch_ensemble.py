"""The RNNPB ensemble written as a PyTorch user would: K networks as batched tensors.

The peer of ``benchmarks/rnnpb_speed.py``: the same case-1 problem (K networks, six
50-step movements, closed loop, eqs. 1-2), the same BPTT loss (eq. 4) and the same SGD
update, with every network in one batched matmul per layer and step (``torch.baddbmm``
over the K axis), the static PB term computed once per pass, gradients by autograd and
the update in place. ``compiled=True`` compiles the step cell (eqs. 1-2 for one step, its
backward included) with ``torch.compile`` (inductor, CPU); compiling the whole unrolled
49-step loss instead took 243 s to compile on this machine.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import torch

from ethobt.rnnpb.network import Sizes, init_params, init_pb_internal


def make_step(
    refs_np: np.ndarray, sizes: Sizes, k: int, lr: float = 0.01, k_bp: float = 0.1,
    compiled: bool = False,
) -> Callable[[], float]:
    """One SGD iteration of a K-network ensemble on references (L, S, n_io); returns E."""
    refs = torch.from_numpy(np.ascontiguousarray(refs_np, dtype=np.float32))
    length, n_seq, io = refs.shape
    p = init_params(sizes, list(range(k)))
    u0 = init_pb_internal(n_seq, sizes.n_pb, list(range(k)))
    w21, b1, w32, b2 = (torch.from_numpy(a).requires_grad_() for a in p.arrays())
    u = torch.from_numpy(u0).requires_grad_()
    params = [w21, b1, w32, b2, u]
    rates = [-lr] * 4 + [-k_bp]
    context0 = torch.full((k, n_seq, sizes.n_context), 0.5)
    y0 = refs[0].expand(k, n_seq, io)
    targets = refs[1:].unsqueeze(1)  # (L-1, 1, S, io)

    def cell(
        state: torch.Tensor,
        bias_h: torch.Tensor,
        w_rec_t: torch.Tensor,
        bias_o: torch.Tensor,
        w32_t: torch.Tensor,
    ) -> torch.Tensor:
        """Eqs. (1)-(2) for one step of every network and sequence: [y; c] -> [y; c]."""
        h = torch.sigmoid(torch.baddbmm(bias_h, state, w_rec_t))
        return torch.sigmoid(torch.baddbmm(bias_o, h, w32_t))

    step_fn = torch.compile(cell, dynamic=False) if compiled else cell

    def loss_fn(
        w21: torch.Tensor, b1: torch.Tensor, w32: torch.Tensor, b2: torch.Tensor, u: torch.Tensor
    ) -> torch.Tensor:
        x = torch.sigmoid(u)  # (K, S, P)
        w_y, w_x, w_c = torch.split(w21, [io, sizes.n_pb, sizes.n_context], dim=2)
        w_rec_t = torch.cat([w_y, w_c], dim=2).transpose(1, 2)  # (K, n_out, H)
        bias_h = torch.baddbmm(b1.unsqueeze(1), x, w_x.transpose(1, 2))  # (K, S, H)
        w32_t, bias_o = w32.transpose(1, 2), b2.unsqueeze(1)
        state = torch.cat([y0, context0], dim=2)
        outs = []
        for _ in range(length - 1):
            state = step_fn(state, bias_h, w_rec_t, bias_o, w32_t)
            outs.append(state[..., :io])
        gen = torch.stack(outs)  # (L-1, K, S, io)
        return 0.5 * ((gen - targets) ** 2).sum()

    def step() -> float:
        loss = loss_fn(*params)
        grads = torch.autograd.grad(loss, params)
        with torch.no_grad():
            for param, grad, rate in zip(params, grads, rates, strict=True):
                param.add_(grad, alpha=rate)
        return float(loss.detach())

    return step


def rate(step: Callable[[], float], k: int, iterations: int, warmup: int = 2) -> float:
    """Network-iterations per second of ``step`` after ``warmup`` calls."""
    for _ in range(warmup):
        step()
    start = time.perf_counter()
    for _ in range(iterations):
        step()
    return k * iterations / (time.perf_counter() - start)
