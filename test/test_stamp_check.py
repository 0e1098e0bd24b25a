"""Header-stamp checks and the throttled fault log, without ROS."""

from __future__ import annotations

import pytest

from uvm_correction.core.vehicle.stamp_check import (
    DEFAULT_MAX_FUTURE,
    FaultLog,
    StampCheck,
    StampFault,
    seconds_text,
)

S = 1_000_000_000
NOW = 1_800_000_000 * S


def test_good_stamps_are_accepted_in_order() -> None:
    check = StampCheck("/nav/pose")
    assert check.max_future == DEFAULT_MAX_FUTURE
    for stamp in (NOW - 2 * S, NOW - S, NOW, NOW + S // 4):
        assert check.problem(stamp, NOW) is None
        assert check.last_ns == stamp


def test_zero_stamp_is_refused_and_not_remembered() -> None:
    check = StampCheck("/gyro/imu")
    verdict = check.check(0, NOW)
    assert verdict is not None and verdict.fault is StampFault.ZERO
    assert verdict.text == "/gyro/imu: field header.stamp = 0 ns (zero: header not set)"
    assert check.last_ns is None


def test_future_stamp_is_refused_beyond_the_limit_only() -> None:
    check = StampCheck("/fps/target", max_future=0.5)
    verdict = check.check(NOW + S, NOW)
    assert verdict is not None and verdict.fault is StampFault.FUTURE
    assert "/fps/target" in verdict.text and "header.stamp = 1800000001.000000000 s" in verdict.text
    assert "1.000 s ahead" in verdict.text and "limit 0.5 s" in verdict.text
    assert check.check(NOW + S // 2, NOW) is None  # exactly at the limit
    check.max_future = 2.0
    assert check.check(NOW + S, NOW) is None


def test_future_check_is_skipped_without_a_clock() -> None:
    for now in (None, 0):  # a sim clock that has not ticked yet
        assert StampCheck("/nav/pose").problem(NOW + 100 * S, now) is None


@pytest.mark.parametrize("offset", [0, -1, -S])
def test_older_or_equal_stamp_is_out_of_order(offset: int) -> None:
    check = StampCheck("/cmt/target")
    assert check.problem(NOW, NOW) is None
    verdict = check.check(NOW + offset, NOW)
    assert verdict is not None and verdict.fault is StampFault.OUT_OF_ORDER
    assert "out of order" in verdict.text and seconds_text(NOW + offset) in verdict.text
    assert check.last_ns == NOW
    check.reset()
    assert check.problem(NOW + offset, NOW) is None


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_max_future_must_be_positive(bad: float) -> None:
    with pytest.raises(ValueError, match="max_future"):
        StampCheck("/nav/pose", max_future=bad)
    check = StampCheck("/nav/pose")
    with pytest.raises(ValueError, match="max_future"):
        check.max_future = bad
    assert check.max_future == DEFAULT_MAX_FUTURE


def test_seconds_text_is_exact() -> None:
    assert seconds_text(1_797_227_259_586_350_679) == "1797227259.586350679 s"
    assert seconds_text(5) == "0.000000005 s"
    assert seconds_text(-1_500_000_000) == "-1.500000000 s"


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_fault_log_throttles_per_key_and_counts_everything() -> None:
    lines: list[str] = []
    clock = Clock()
    log = FaultLog(lines.append, throttle=1.0, keep=3, clock=clock)
    assert log.warn("a", "first a")
    assert log.warn("b", "first b")  # another key is not silenced by a
    clock.t += 0.5
    assert not log.warn("a", "second a")
    assert not log.warn("a", "third a")
    clock.t += 0.6
    assert log.warn("a", "fourth a")
    assert lines == ["first a", "first b", "fourth a (and 2 more since the last report)"]
    assert list(log.recent) == lines
    assert log.counts == {"a": 4, "b": 1}
    assert log.total() == 5 and log.total("a") == 4
    assert log.last_text("a") == "fourth a" and log.last_text("c") == ""
    log.warn("c", "c")
    assert list(log.recent) == ["first b", "fourth a (and 2 more since the last report)", "c"]  # the last 3


def test_fault_log_active_keys_expire() -> None:
    clock = Clock()
    log = FaultLog(lambda _: None, clock=clock)
    log.warn("rejected|/nav/pose|x", "x")
    clock.t += 0.3
    log.warn("rejected|/gyro/imu|y", "y")
    log.warn("other|z", "z")
    assert log.active(1.0, "rejected|") == ["rejected|/gyro/imu|y", "rejected|/nav/pose|x"]
    clock.t += 0.8
    assert log.active(1.0, "rejected|") == ["rejected|/gyro/imu|y"]
    clock.t += 0.3
    assert log.active(1.0, "rejected|") == []


def test_fault_log_refuses_a_negative_throttle() -> None:
    with pytest.raises(ValueError, match="throttle"):
        FaultLog(lambda _: None, throttle=-1.0)
