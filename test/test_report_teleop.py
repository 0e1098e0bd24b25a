"""The report's teleop section: eps against the integrated target, the holds at rest."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from uvm_correction.reporting.teleop_section import summarize_teleop


def test_rest_spans_and_the_effector_drift_in_them() -> None:
    times = np.arange(0.0, 6.0, 0.01)
    desired = np.zeros((times.size, 3))
    jog = (times > 2.005) & (times < 2.995)
    desired[:, 0] = np.clip(times - 2.0, 0.0, 1.0) * 0.02  # at rest, a 1 s jog of 20 mm, at rest
    desired[times > 2.995, 0] = 0.02
    effector = desired.copy()
    effector[:, 1] = 0.001 * np.sin(times)  # 1 mm of sway at most
    effector[jog, 2] = 0.003  # 3 mm off while jogging only
    summary = summarize_teleop("run", times, effector, desired, Counter({"world": 50}))
    assert summary.rest_spans == 2
    assert summary.rest_time == pytest.approx(5.0, abs=0.03)
    assert summary.rest_drift_max == pytest.approx(0.001, rel=1e-3)
    assert summary.eps_max == pytest.approx(np.hypot(0.003, 0.001 * np.sin(times[jog])).max(), rel=1e-9)
    lines = summary.lines()
    assert "2 span(s)" in lines[1] and "1.000 mm" in lines[1]
    assert lines[2].endswith("twists recorded: 50 (world 50)")


def test_a_target_never_at_rest_is_said_so() -> None:
    times = np.arange(0.0, 2.0, 0.01)
    desired = np.c_[times, times, times] * 0.01
    summary = summarize_teleop("run", times, desired, desired, Counter())
    assert summary.rest_spans == 0 and "never at rest" in summary.lines()[1]
    assert summary.lines()[2].endswith("twists recorded: 0 (none)")
