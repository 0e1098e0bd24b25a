"""Header-stamp checks and the throttled fault log shared by every subscribing node.

A stamp is refused when it is zero (an unset header), more than ``max_future``
seconds ahead of the receiver's clock (a clock from another epoch or a unit
error), or not newer than the last stamp accepted on the same stream (out of
order or repeated). Times are integer nanoseconds; ``max_future`` is seconds.
The checker never raises: it returns ``None`` for an accepted stamp, else the
reason as text that names the stream and the value, ready for a log line
(:meth:`StampCheck.check` also gives the kind, for counting and throttling).

:class:`FaultLog` rate-limits those log lines. rclpy throttles per call site,
so warnings routed through one helper would share a single throttle and one
kind of fault would silence every other; the log throttles per key instead
(a node uses topic, field and kind), counts every occurrence, and keeps the
last lines it emitted, so a node's own status and its tests can see them.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from enum import Enum
from typing import NamedTuple

NS_PER_S = 1_000_000_000

DEFAULT_MAX_FUTURE = 0.5
"""[s] how far ahead of the receiver's clock a stamp may be (clock offsets between hosts)."""

DEFAULT_THROTTLE = 1.0
"""[s] least interval between two log lines of one key."""


class StampFault(Enum):
    """Why a stamp was refused."""

    ZERO = "zero stamp"
    FUTURE = "stamp in the future"
    OUT_OF_ORDER = "stamp out of order"


class StampVerdict(NamedTuple):
    """A refused stamp: the kind and the log text (stream, field, value)."""

    fault: StampFault
    text: str


def seconds_text(stamp_ns: int) -> str:
    """``"<s>.<ns, 9 digits> s"``, exact: a float would round a present-day stamp to 0.2 us."""
    sign = "-" if stamp_ns < 0 else ""
    sec, nanosec = divmod(abs(int(stamp_ns)), NS_PER_S)
    return f"{sign}{sec}.{nanosec:09d} s"


class StampCheck:
    """Accepts strictly increasing, non-zero stamps not far ahead of ``now``, per stream."""

    def __init__(self, stream: str, max_future: float = DEFAULT_MAX_FUTURE) -> None:
        self.stream = stream
        self.max_future = max_future
        self.last_ns: int | None = None

    @property
    def max_future(self) -> float:
        """[s] how far ahead of the receiver's clock a stamp may be."""
        return self.max_future_ns / NS_PER_S

    @max_future.setter
    def max_future(self, seconds: float) -> None:
        if not seconds > 0.0:
            raise ValueError(f"max_future must be > 0 s, got {seconds!r}")
        self.max_future_ns = round(seconds * NS_PER_S)

    def check(self, stamp_ns: int, now_ns: int | None) -> StampVerdict | None:
        """Like :meth:`problem`, with the kind of fault."""
        if stamp_ns <= 0:
            return StampVerdict(
                StampFault.ZERO, f"{self.stream}: field header.stamp = {stamp_ns} ns (zero: header not set)"
            )
        if now_ns and stamp_ns - now_ns > self.max_future_ns:
            ahead = (stamp_ns - now_ns) / NS_PER_S
            return StampVerdict(
                StampFault.FUTURE,
                f"{self.stream}: field header.stamp = {seconds_text(stamp_ns)} is {ahead:.3f} s "
                f"ahead of this node's clock (limit {self.max_future_ns / NS_PER_S:g} s)",
            )
        if self.last_ns is not None and stamp_ns <= self.last_ns:
            behind = (self.last_ns - stamp_ns) / NS_PER_S
            return StampVerdict(
                StampFault.OUT_OF_ORDER,
                f"{self.stream}: field header.stamp = {seconds_text(stamp_ns)} is not newer than "
                f"the last accepted one ({behind:.6f} s older or equal: out of order)",
            )
        self.last_ns = stamp_ns
        return None

    def problem(self, stamp_ns: int, now_ns: int | None) -> str | None:
        """Why ``stamp_ns`` is refused, or ``None`` (and it becomes the last stamp) if accepted.

        ``now_ns`` is the receiver's clock; ``None`` or 0 (a sim clock not yet
        received) skips the future check.
        """
        verdict = self.check(stamp_ns, now_ns)
        return None if verdict is None else verdict.text

    def reset(self) -> None:
        """Forget the last stamp (a clock that jumped back: a restarted simulation or bag loop)."""
        self.last_ns = None


class FaultLog:
    """Throttled warnings per key; every occurrence counted, the last emitted lines kept.

    ``emit`` writes one line (a node passes its logger's ``warning``). A key's
    first occurrence is emitted at once; later ones within ``throttle`` [s] are
    only counted, and the next line emitted for the key says how many were
    suppressed. ``clock`` is a steady clock in seconds.
    """

    def __init__(
        self,
        emit: Callable[[str], object],
        throttle: float = DEFAULT_THROTTLE,
        keep: int = 100,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not throttle >= 0.0:
            raise ValueError(f"throttle must be >= 0 s, got {throttle!r}")
        self._emit = emit
        self.throttle = float(throttle)
        self._clock = clock
        self.recent: deque[str] = deque(maxlen=keep)
        """The last lines emitted, oldest first."""
        self.counts: dict[str, int] = {}
        """Occurrences per key, emitted or not."""
        self.suppressed = 0
        """Occurrences held back by the throttle so far, all keys."""
        self._emitted_at: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self._seen_at: dict[str, float] = {}
        self._last_text: dict[str, str] = {}

    def warn(self, key: str, text: str) -> bool:
        """Record one occurrence of ``key``; emit ``text`` unless throttled. True if emitted."""
        now = self._clock()
        self.counts[key] = self.counts.get(key, 0) + 1
        self._seen_at[key] = now
        self._last_text[key] = text
        last = self._emitted_at.get(key)
        if last is not None and now - last < self.throttle:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            self.suppressed += 1
            return False
        suppressed = self._suppressed.pop(key, 0)
        line = text if not suppressed else f"{text} (and {suppressed} more since the last report)"
        self._emitted_at[key] = now
        self.recent.append(line)
        self._emit(line)
        return True

    def active(self, window: float, prefix: str = "") -> list[str]:
        """Keys starting with ``prefix`` that occurred within the last ``window`` [s], newest first."""
        now = self._clock()
        keys = [k for k, t in self._seen_at.items() if k.startswith(prefix) and now - t <= window]
        return sorted(keys, key=lambda k: self._seen_at[k], reverse=True)

    def last_text(self, key: str) -> str:
        """The text of the last occurrence of ``key`` ('' if none)."""
        return self._last_text.get(key, "")

    def total(self, prefix: str = "") -> int:
        """Occurrences of every key starting with ``prefix``."""
        return sum(n for k, n in self.counts.items() if k.startswith(prefix))
