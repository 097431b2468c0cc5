"""Eqs. (12)-(13) of the RNNPB paper on hand-made sequences, and the reference movements."""

from __future__ import annotations

import numpy as np
import pytest

from ethobt.base.arm_geometry import forward_kinematics
from ethobt.rnnpb.metrics import errors, first_below, successful, successful_mean
from ethobt.rnnpb.references import ALPHA, T_MEANS, Timing, references

TIMING = Timing(4, 6, 4)  # t_start = 2, T_trans = steps 4..9, t_end = 12


def test_timing_midpoints() -> None:
    assert (TIMING.length, TIMING.t_start, TIMING.t_end) == (14, 2, 12)
    assert list(range(14))[TIMING.trans] == [4, 5, 6, 7, 8, 9]
    with pytest.raises(ValueError):
        Timing(0, 5, 5)


def test_errors_on_hand_made_sequences() -> None:
    ref = np.zeros((14, 2))
    gen = np.zeros((14, 2))
    gen[TIMING.t_start] = [0.3, 0.4]  # distance 0.5 at t_start
    gen[TIMING.t_end] = [0.0, 0.1]  # distance 0.1 at t_end
    gen[4:10, 0] = [0.6, 0.0, 0.0, 0.0, 0.0, 0.0]  # one transition step off by 0.6
    gen[3] = [5.0, 5.0]  # outside every measurement point: ignored
    e = errors(ref, gen, TIMING)
    assert e.e_start == pytest.approx(0.5)
    assert e.e_end == pytest.approx(0.1)
    assert e.e_goal == pytest.approx(0.3)
    assert e.e_shape == pytest.approx(0.1)


def test_errors_broadcast_over_networks_and_sequences() -> None:
    ref = np.zeros((14, 3, 2))
    gen = np.zeros((14, 4, 3, 2))
    gen[:, 2, 1] = [0.0, 0.2]
    e = errors(ref, gen, TIMING)
    assert e.e_goal.shape == (4, 3)
    assert e.e_goal[2, 1] == pytest.approx(0.2)
    assert e.e_shape[2, 1] == pytest.approx(0.2)
    assert e.e_goal.sum() == pytest.approx(0.2)
    with pytest.raises(ValueError, match="steps"):
        errors(ref[:10], gen[:10], TIMING)


def test_success_criteria() -> None:
    e_goal = np.array([[0.01, 0.02, 0.04], [0.01, 0.01, 0.09], [0.2, 0.2, 0.2]])
    assert successful(e_goal).tolist() == [True, False, False]
    assert successful_mean(e_goal).tolist() == [True, True, False]


def test_first_below() -> None:
    curves = np.array([[0.5, 0.2, 0.04, 0.01], [0.5, 0.4, 0.3, 0.2]])
    its = np.array([0, 100, 200, 300])
    got = first_below(curves, its, 0.05)
    assert got[0] == 200 and np.isnan(got[1])


def test_reference_movements() -> None:
    r1 = references(1)
    assert r1.names == ("A1", "A2", "A3", "B1", "B2", "B3")
    assert r1.sequences.shape == (6, 50, 2)
    seq = r1.sequences
    # wait at the initial posture, end and wait at the goal
    assert np.allclose(seq[:, :10], r1.robot.init)
    assert np.allclose(seq[:3, 39:], r1.robot.goals["A"])
    assert np.allclose(seq[3:, 39:], r1.robot.goals["B"])
    # case 1 is biased: the curved A1 and A3 bend to the same side; in case 2 they cancel
    line = np.linspace(0, 1, 31)[1:, None] * (np.subtract(r1.robot.goals["A"], r1.robot.init))
    straight = r1.robot.init + line
    assert np.abs(seq[[0, 2], 10:40].mean(axis=0) - straight).max() > 0.1
    r2 = references(2)
    assert np.abs(r2.sequences[[0, 2], 10:40].mean(axis=0) - straight).max() < 1e-9
    # hopping: the A2 offset from the straight line is a sinusoid of period T_means
    hop = np.linalg.norm(r2.sequences[1, 10:40] - straight, axis=1)
    assert 0.9 * ALPHA < hop.max() <= ALPHA + 1e-12
    assert np.allclose(hop[T_MEANS - 1], 0.0, atol=1e-9)
    r3 = references(1, "arm3")
    assert r3.names == ("A1", "A2", "B1", "B2") and r3.sequences.shape == (4, 50, 3)
    assert np.all((seq > 0) & (seq < 1))
    with pytest.raises(ValueError, match="robot"):
        references(1, "arm9")


def test_forward_kinematics() -> None:
    pts = forward_kinematics(np.array([0.5, 0.0]))  # shoulder 90 deg, elbow straight
    assert np.allclose(pts[2], [0.0, 1.8])
    pts = forward_kinematics(np.array([0.0, 0.5]))
    assert np.allclose(pts[2], [1.0, 0.8])
