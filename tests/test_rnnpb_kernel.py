"""The compiled step kernel computes eqs. (1)-(2) and (5)-(9) as the numpy loops do."""

from __future__ import annotations

import shutil
import sysconfig

import numpy as np
import pytest

from ethobt.rnnpb import kernel
from ethobt.rnnpb.experiment import ExperimentConfig
from ethobt.rnnpb.kernel import KERNELS
from ethobt.rnnpb.network import (
    Sizes,
    init_params,
    init_pb_internal,
    loss_and_gradients,
)
from ethobt.rnnpb.references import references
from ethobt.rnnpb.training import Ensemble, Hyper, recognize

compiled = pytest.mark.skipif(not kernel.available(), reason="the C kernel is not built")

ARM2 = references(1)
ARM3 = references(robot="arm3")


def test_the_kernel_is_built_wherever_pip_had_a_c_compiler() -> None:
    compiler = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(compiler) is None:
        pytest.skip(f"no C compiler {compiler!r} here")
    assert kernel.available()


def test_the_rational_tanh_is_within_4e_7_of_tanh_everywhere() -> None:
    x = np.linspace(-20.0, 20.0, 400_001).astype(np.float32)
    approx = kernel.rational_tanh(x)
    assert np.abs(approx - np.tanh(x.astype(np.float64))).max() < 4e-7
    assert np.abs(approx).max() <= 1.0  # the slope 1 - t^2 never goes negative


def _refs(rs: object, rows: int | None = None) -> np.ndarray:
    refs = np.swapaxes(rs.sequences, 0, 1).astype(np.float32)  # type: ignore[attr-defined]
    if rows is not None:  # more rows than one register block of 6
        refs = np.concatenate([refs, refs[:, : rows - refs.shape[1]]], axis=1)
    return refs


def _both(sizes: Sizes, refs: np.ndarray, teacher: bool, networks: int = 5) -> tuple:
    seeds = list(range(networks))
    params = init_params(sizes, seeds)
    u = init_pb_internal(refs.shape[1], sizes.n_pb, seeds)
    ours = loss_and_gradients(params, sizes, u, refs, teacher=teacher)
    theirs = loss_and_gradients(params, sizes, u, refs, teacher=teacher, kernel="compiled")
    return ours, theirs


def _assert_close(ours: tuple, theirs: tuple) -> None:
    (trace_a, grads_a), (trace_b, grads_b) = ours, theirs
    assert np.abs(trace_a.t_out - trace_b.t_out).max() < 1e-5
    assert np.abs(trace_a.t_hid - trace_b.t_hid).max() < 1e-5
    np.testing.assert_allclose(grads_a.loss, grads_b.loss, rtol=1e-5)
    pairs = [*zip(grads_a.params.arrays(), grads_b.params.arrays(), strict=True)]
    pairs.append((grads_a.pb_internal, grads_b.pb_internal))
    for a, b in pairs:
        assert np.abs(a - b).max() <= 1e-5 * np.abs(a).max()


@compiled
@pytest.mark.parametrize("teacher", [False, True], ids=["closed-loop", "teacher-forced"])
@pytest.mark.parametrize(
    ("rs", "rows"), [(ARM2, None), (ARM3, None), (ARM2, 7)], ids=["arm2", "arm3", "7-rows"]
)
def test_compiled_pass_and_gradients_match_numpy(
    rs: object, rows: int | None, teacher: bool
) -> None:
    sizes = rs.robot.sizes  # type: ignore[attr-defined]
    _assert_close(*_both(sizes, _refs(rs, rows), teacher))


@compiled
def test_the_generic_c_copy_matches_numpy_too() -> None:
    had_simd = kernel.simd()
    try:
        assert not kernel.simd(allow=False)
        _assert_close(*_both(ARM2.robot.sizes, _refs(ARM2), teacher=True, networks=2))
    finally:
        kernel.simd(allow=had_simd)


@compiled
def test_the_kernel_refuses_float64_in_one_sentence() -> None:
    refs = _refs(ARM2)[::5]
    params = init_params(ARM2.robot.sizes, [0], dtype=np.float64)
    u = init_pb_internal(6, 2, [0], dtype=np.float64)
    with pytest.raises(ValueError, match="C-contiguous float32"):
        loss_and_gradients(params, ARM2.robot.sizes, u, refs, kernel="compiled")


@compiled
def test_teacher_forced_training_learns_on_both_kernels_from_the_same_start() -> None:
    refs, sizes, seeds = _refs(ARM2), ARM2.robot.sizes, [0, 1, 2]
    final = {}
    for name in KERNELS:
        hyper = Hyper("sgd", teacher_forcing=True, kernel=name)
        ens = Ensemble(init_params(sizes, seeds), sizes, init_pb_internal(6, 2, seeds), hyper)
        losses: list[np.ndarray] = []
        ens.train(refs, 300, callback=lambda _, loss, seen=losses: seen.append(loss.copy()))
        assert (losses[-1] < 0.1 * losses[0]).all()
        final[name] = np.array(losses)
    # the same run for the first iterations; SGD's early jumps then part the two roundings
    np.testing.assert_allclose(final["compiled"][:5], final["numpy"][:5], rtol=1e-3)


def test_an_unknown_kernel_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown kernel 'cuda'"):
        Hyper(kernel="cuda")


def test_the_kernel_is_part_of_an_experiments_digest_but_numpy_keeps_old_digests() -> None:
    paper = ExperimentConfig(
        case=2, protocol="paper", checkpoints=(0, 8000, 200_000), eval_every=2000
    )
    # the digest of results/arm2-case2-paper-sgd-200k, made before the kernel existed
    assert paper.digest() == "cd9fe24eee"
    fast = ExperimentConfig(
        case=2,
        protocol="paper",
        checkpoints=(0, 8000, 200_000),
        eval_every=2000,
        hyper=Hyper(kernel="compiled"),
    )
    assert fast.digest() != paper.digest()


def test_asking_for_a_kernel_that_was_not_built_is_one_line_and_exit_2(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from typer.testing import CliRunner

    from ethobt.cli.imitate import imitate_app

    monkeypatch.setattr(kernel, "_library", lambda: None)  # as after a build without a compiler
    res = CliRunner().invoke(imitate_app, ["experiment", "--kernel", "compiled", "--networks", "1"])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "--kernel: the compiled RNNPB kernel is not built here" in lines[0]


@compiled
def test_eq_10_recognition_finds_the_same_pbs_on_both_kernels() -> None:
    refs, sizes = _refs(ARM2), ARM2.robot.sizes
    params = init_params(sizes, [0, 1])
    found = {name: recognize(params, sizes, refs, iterations=20, kernel=name) for name in KERNELS}
    np.testing.assert_allclose(found["compiled"][0], found["numpy"][0], atol=1e-4)
    np.testing.assert_allclose(found["compiled"][1], found["numpy"][1], rtol=1e-3)
