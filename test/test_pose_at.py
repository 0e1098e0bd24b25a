"""The one bracketing rule and its three policies (plant: clamp, sensor sync: refuse, report: nlerp)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvm_correction.core.rotation import slerp
from uvm_correction.core.vehicle.pose_at import Policy, Where, blend_quaternions, bracket, poses_at

TIMES = [0.0, 1.0, 3.0]


def _yaw(angle: float) -> np.ndarray:
    return np.array([0.0, 0.0, math.sin(0.5 * angle), math.cos(0.5 * angle)])


def test_inside_the_samples_every_policy_brackets_alike() -> None:
    for policy in Policy:
        assert bracket(TIMES, 2.0, 0.5, policy) == bracket(TIMES, 2.0, 0.5, Policy.CLAMP)
        found = bracket(TIMES, 2.0, 0.5, policy)
        assert (found.where, found.i, found.j, found.fraction) == (Where.BETWEEN, 1, 2, 0.5)
        assert bracket(TIMES, 1.0, 0.5, policy).where is Where.EXACT


def test_past_the_bound_clamp_holds_the_bound_and_refuse_refuses() -> None:
    inside = bracket(TIMES, 3.25, 0.5, Policy.REFUSE)
    assert (inside.where, inside.fraction) == (Where.AFTER, 1.125)  # 1 + 0.25 / 2
    assert bracket(TIMES, 3.25, 0.5, Policy.CLAMP) == inside
    assert bracket(TIMES, 4.0, 0.5, Policy.REFUSE).where is Where.BEYOND
    held = bracket(TIMES, 4.0, 0.5, Policy.CLAMP)
    assert (held.where, held.fraction) == (Where.AFTER, 1.25)  # held at 3.5 s: 1 + 0.5 / 2
    assert bracket(TIMES, 3.25, 0.5, Policy.NLERP).where is Where.BEYOND  # no extrapolation at all


def test_before_the_oldest_sample_clamp_holds_it() -> None:
    for policy in Policy:
        found = bracket(TIMES, -1.0, 0.5, policy)
        assert (found.where, found.i, found.j, found.fraction) == (Where.BEFORE, 0, 0, 0.0)


def test_integer_nanosecond_stamps_bracket_exactly() -> None:
    stamps = [1_700_000_000_000_000_000, 1_700_000_000_010_000_000]
    found = bracket(stamps, stamps[0] + 2_500_000, 5_000_000, Policy.REFUSE)
    assert (found.where, found.fraction) == (Where.BETWEEN, 0.25)


def test_nlerp_and_slerp_agree_at_the_ends_and_differ_little_between() -> None:
    q0, q1 = _yaw(0.0), _yaw(1.0)
    for f in (0.0, 1.0):
        assert np.allclose(blend_quaternions(q0, q1, f, Policy.NLERP), slerp(q0, q1, f), atol=1e-12)
    nlerp = blend_quaternions(q0, -q1, 0.25, Policy.NLERP)  # the short way despite the sign
    angle = 2.0 * math.atan2(abs(nlerp[2]), abs(nlerp[3]))
    # nlerp's angle error over 1 rad, a quarter of the way: 0.0040 rad (measured); slerp's is 0.
    assert 0.0015 < abs(angle - 0.25) < 0.012


def test_poses_at_nlerp_matches_one_by_one_and_refuses_times_outside() -> None:
    times = np.array([0.0, 1.0, 2.0])
    positions = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    quaternions = np.array([_yaw(0.0), -_yaw(0.4), _yaw(0.8)])
    query = np.array([0.0, 0.5, 1.5, 2.0])
    p, q = poses_at(query, times, positions, quaternions, Policy.NLERP)
    assert np.allclose(p, np.array([[0, 0, 0], [0.5, 0, 0], [1, 1, 0], [1, 2, 0]]))
    for k, t in enumerate(query):
        b = bracket(times.tolist(), float(t), 0.0, Policy.NLERP)
        expected = blend_quaternions(quaternions[b.i], quaternions[b.j], b.fraction, Policy.NLERP)
        assert abs(abs(float(np.dot(q[k], expected))) - 1.0) < 1e-12
    p_slerp, q_slerp = poses_at(query, times, positions, quaternions, Policy.CLAMP)
    assert np.allclose(p_slerp, p)
    assert np.allclose(np.abs(np.sum(q_slerp * q, axis=1)), 1.0, atol=1e-3)
    with pytest.raises(ValueError, match="not all inside"):
        poses_at([2.5], times, positions, quaternions, Policy.NLERP)
