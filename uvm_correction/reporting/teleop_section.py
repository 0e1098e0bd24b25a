"""The report's section on a teleoperated run (``fps`` ``source`` teleop, docs/teleop.md).

A run is teleoperated when its bag holds ``fps/twist`` messages or ``fps``'s status says
``source: teleop``. Printed per run:

* eps of the effector against the integrated target (fps/target), over the window;
* the spans where the target was at rest (no twist in force: the gripper should hold in the
  world), and how far the effector moved from the resting target in them: the
  corrected run's hold, or the uncorrected run's ride with the vehicle;
* the twists recorded, per frame id.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uvm_correction.bags.bag_io import read_bag

TWIST_TOPIC = "fps/twist"
STATUS_TOPIC = "status"
REST_MIN = 0.5
"""[s] a span of a resting target shorter than this is not reported (a reversal's instant)."""


@dataclass(frozen=True)
class TeleopSummary:
    """What a teleoperated run's section says."""

    label: str
    eps_max: float  # [m]
    eps_rms: float  # [m]
    rest_time: float  # [s] total time the target was at rest
    rest_spans: int
    rest_drift_max: float  # [m] effector from the resting target, at worst (nan: no span)
    twists: Counter[str]

    def lines(self) -> list[str]:
        out = [
            f"teleop: {self.label}: eps against the integrated target max {self.eps_max * 1000:.3f} mm, "
            f"rms {self.eps_rms * 1000:.3f} mm"
        ]
        if self.rest_spans:
            out.append(
                f"teleop: {self.label}: target at rest (zero twist) in {self.rest_spans} span(s), "
                f"{self.rest_time:.1f} s: effector moved from it by "
                f"{self.rest_drift_max * 1000:.3f} mm at most"
            )
        else:
            out.append(f"teleop: {self.label}: the target was never at rest for {REST_MIN:g} s")
        frames = ", ".join(f"{frame} {count}" for frame, count in sorted(self.twists.items())) or "none"
        out.append(f"teleop: {self.label}: twists recorded: {sum(self.twists.values())} ({frames})")
        return out


def _topic(namespace: str, name: str) -> str:
    return f"/{namespace.strip('/')}/{name}" if namespace.strip("/") else f"/{name}"


def teleop_twists(bag: Path, namespace: str = "") -> Counter[str] | None:
    """Twists per frame id if the run was teleoperated, else None."""
    twist_topic, status_topic = _topic(namespace, TWIST_TOPIC), _topic(namespace, STATUS_TOPIC)
    series = read_bag(bag, [twist_topic, status_topic])
    twists = series.get(twist_topic)
    frames: Counter[str] = Counter()
    if twists is not None:
        frames.update(msg.header.frame_id for msg in twists.messages)  # type: ignore[attr-defined]
    if frames:
        return frames
    statuses = series.get(status_topic)
    for msg in [] if statuses is None else statuses.messages:
        for status in msg.status:  # type: ignore[attr-defined]
            if status.name == "fps" and any(v.key == "source" and v.value == "teleop" for v in status.values):
                return frames
    return None


def summarize_teleop(
    label: str, times: np.ndarray, effector: np.ndarray, desired: np.ndarray, twists: Counter[str]
) -> TeleopSummary:
    """The section's figures from a run's effector and target samples on the program's time axis."""
    error = np.linalg.norm(effector - desired, axis=1)
    still = np.r_[False, np.all(np.diff(desired, axis=0) == 0.0, axis=1)]
    spans, rest_time, drift = 0, 0.0, float("nan")
    edges = np.flatnonzero(np.diff(np.r_[0, still.astype(np.int8), 0]))
    for start, end in zip(edges[::2], edges[1::2], strict=True):
        first = max(start - 1, 0)  # the sample before the first unchanged one is at rest too
        duration = float(times[end - 1] - times[first])
        if duration < REST_MIN:
            continue
        spans += 1
        rest_time += duration
        worst = float(error[first:end].max())
        drift = worst if np.isnan(drift) else max(drift, worst)
    return TeleopSummary(
        label, float(error.max()), float(np.sqrt(np.mean(error**2))), rest_time, spans, drift, twists
    )
