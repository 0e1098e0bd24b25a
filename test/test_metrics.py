"""Accuracy metrics on hand-made data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvm_correction.core.runners.metrics import ErrorSummary, accuracy_ratio, point_deviation, summarize


def test_point_deviation_is_the_euclidean_distance_per_sample() -> None:
    effector = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 2.0], [3.0, 4.0, 0.0]])
    desired = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 12.0]])
    assert point_deviation(effector, desired).tolist() == [0.0, 3.0, 13.0]


def test_point_deviation_checks_shapes() -> None:
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        point_deviation(np.zeros((4, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        point_deviation(np.zeros((4, 2)), np.zeros((4, 2)))


def test_summarize_over_a_window_includes_both_ends() -> None:
    times = [0.0, 1.0, 2.0, 3.0, 4.0]
    errors = [9.0, 3.0, 4.0, 0.0, 7.0]
    summary = summarize(times, errors, (1.0, 3.0))
    assert summary == ErrorSummary(maximum=4.0, rms=math.sqrt(25.0 / 3.0), window=(1.0, 3.0), samples=3)


def test_summarize_without_window_takes_every_sample() -> None:
    summary = summarize([0.5, 1.5], [3.0, 4.0])
    assert summary.maximum == 4.0
    assert summary.rms == pytest.approx(math.sqrt(12.5))
    assert summary.window == (0.5, 1.5) and summary.samples == 2


def test_empty_window_is_an_error_naming_it() -> None:
    with pytest.raises(ValueError, match=r"\[5\.0, 6\.0\]"):
        summarize([0.0, 1.0], [1.0, 2.0], (5.0, 6.0))
    with pytest.raises(ValueError, match="same length"):
        summarize([0.0, 1.0], [1.0])


def test_accuracy_ratio() -> None:
    without = ErrorSummary(0.11, 0.05, (0.0, 10.0), 100)
    with_ = ErrorSummary(0.002, 0.001, (0.0, 10.0), 100)
    assert accuracy_ratio(without, with_) == pytest.approx(55.0)
    perfect = ErrorSummary(0.0, 0.0, (0.0, 10.0), 100)
    assert accuracy_ratio(without, perfect) == math.inf
    assert accuracy_ratio(perfect, perfect) == 1.0
