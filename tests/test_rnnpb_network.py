"""Eqs. (1)-(9) of the RNNPB paper: forward pass, BPTT against finite differences, eq. (11)."""

from __future__ import annotations

import numpy as np
import pytest

from ethobt.rnnpb.network import (
    CONTEXT_INIT,
    Sizes,
    forward,
    init_params,
    init_pb_internal,
    loss_and_gradients,
    sigmoid,
)
from ethobt.rnnpb.references import references
from ethobt.rnnpb.training import Generator, generate

SIZES = Sizes(n_io=2, n_hidden=7, n_context=5, n_pb=2)


def _problem() -> tuple[np.ndarray, list[int]]:
    refs = np.swapaxes(references(1).sequences, 0, 1)[::4]  # (13, 6, 2): a short sequence
    return refs, [3, 4]


@pytest.mark.parametrize("teacher", [False, True])
def test_gradients_match_finite_differences(teacher: bool) -> None:
    refs, seeds = _problem()
    params = init_params(SIZES, seeds, dtype=np.float64)
    u = init_pb_internal(6, 2, seeds, dtype=np.float64)
    _, grads = loss_and_gradients(params, SIZES, u, refs, teacher=teacher)

    def loss() -> float:
        return float(loss_and_gradients(params, SIZES, u, refs, teacher=teacher)[1].loss.sum())

    pairs = [*zip(params.arrays(), grads.params.arrays(), strict=True), (u, grads.pb_internal)]
    rng = np.random.default_rng(0)
    for array, grad in pairs:
        for _ in range(6):
            ix = tuple(int(rng.integers(n)) for n in array.shape)
            old = array[ix]
            array[ix] = old + 1e-6
            up = loss()
            array[ix] = old - 1e-6
            down = loss()
            array[ix] = old
            assert grad[ix] == pytest.approx((up - down) / 2e-6, rel=1e-5, abs=1e-8)


def test_forward_starts_from_posture_with_context_half() -> None:
    params = init_params(SIZES, [0])
    x = np.full((1, 3, 2), 0.5, dtype=np.float32)
    trace = forward(params, SIZES, x, np.array([0.2, 0.7]), 5)
    assert trace.s.shape == (1, 5, 3, SIZES.n_out)
    assert np.allclose(trace.s[0, 0, :, :2], [0.2, 0.7])
    assert np.allclose(trace.s[0, 0, :, 2:], CONTEXT_INIT)
    # eq. (1)-(2) by hand for the first step
    z = np.concatenate([[0.2, 0.7], [0.5, 0.5], np.full(5, 0.5)])
    h = sigmoid(params.w21[0] @ z + params.b1[0])
    out = sigmoid(params.w32[0] @ h + params.b2[0])
    assert np.allclose(trace.s[0, 1, 0], out, atol=1e-6)


def test_ensemble_network_equals_single_network() -> None:
    refs, _ = _problem()
    both = init_params(SIZES, [5, 9])
    alone = init_params(SIZES, [9])
    u = init_pb_internal(6, 2, [5, 9])
    _, g_both = loss_and_gradients(both, SIZES, u, refs)
    _, g_alone = loss_and_gradients(alone, SIZES, u[1:], refs)
    assert np.allclose(g_both.params.w21[1], g_alone.params.w21[0], atol=1e-5)
    assert g_both.loss[1] == pytest.approx(g_alone.loss[0], rel=1e-5)


def test_generator_without_blend_reproduces_closed_loop_generation() -> None:
    params = init_params(SIZES, [1])
    pb = np.array([0.3, 0.6])
    y0 = np.array([0.25, 0.5])
    batch = generate(params, SIZES, pb[None, None], y0, 8)[:, 0, 0]
    gen = Generator(params, SIZES, pb, blend=0.0)
    gen.reset(y0)
    steps = [gen.step(np.zeros(2)) for _ in range(7)]
    assert np.allclose(steps, batch[1:], atol=1e-6)


def test_generator_blend_follows_the_robot() -> None:
    """Eq. (11) with a = 1: the input is the sensed posture only."""
    params = init_params(SIZES, [1])
    pb = np.array([0.3, 0.6])
    gen = Generator(params, SIZES, pb, blend=1.0)
    gen.reset(np.array([0.25, 0.5]))
    gen.step(np.array([0.9, 0.1]))
    expected = generate(params, SIZES, pb[None, None], np.array([0.9, 0.1]), 2)[1, 0, 0]
    assert np.allclose(gen.state[0, 0, :2], expected, atol=1e-6)
    with pytest.raises(ValueError, match="blend"):
        Generator(params, SIZES, pb, blend=1.5)


def test_ensemble_split_over_processes_gives_the_same_gradients(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from ethobt.rnnpb import training

    refs, _ = _problem()
    seeds = list(range(2 * training.MIN_PER_WORKER))
    params = init_params(SIZES, seeds, dtype=np.float64)
    u = init_pb_internal(6, 2, seeds, dtype=np.float64)
    alone = loss_and_gradients(params, SIZES, u, refs)[1]
    monkeypatch.setattr(training, "WORKERS", 2)
    split = training.ensemble_gradients(params, SIZES, u, refs)
    assert len(training._workers) >= 1  # a worker process really took half the networks
    for a, b in zip(alone.params.arrays(), split.params.arrays(), strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(alone.pb_internal, split.pb_internal)
    assert np.array_equal(alone.loss, split.loss)
