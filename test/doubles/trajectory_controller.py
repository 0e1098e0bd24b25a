"""A JointTrajectoryController double: follows one-point trajectories at 100 Hz.

Subscribes ``<name>/joint_trajectory`` (``trajectory_msgs/JointTrajectory``, reliable
system default QoS). A trajectory names its joints in any order, each one of the
controller's ``joints``, and every point has one position per name; else it is
refused with an error line. A zero header stamp starts it on receipt, another stamp
at that time. A new trajectory replaces the current one: the joints go from where
they are, linearly, to each point, reaching it at its ``time_from_start``, and stay
at the last point (no command time-out): the joints are set on the trajectory. With ``servo``
True, the trajectory's position at each 100 Hz update is instead the command of the arm's
firmware servo (:class:`doubles.common.ServoJoints`), which moves the joints; not the
default: through it the mavros/JTC integration example measured (a quiet machine) eps_max
3.10 mm, median 2.19 mm with the example's ``command_lead`` (0.027 s), 1.62 / 0.90 mm at 0.020 s,
1.85 / 1.05 mm at 0.012 s, and once 10.8 mm (median 1.04 mm) at 0.018 s; 25 mm (median 2.9 mm) at
a load average of 5 to 7; against 0.9 to 1.3 mm with the joints on the trajectory (the 100 Hz
samples of a trajectory restarted at every command alias in the servo's first-order hold). Run it alone::

    python test/doubles/trajectory_controller.py --name joint_trajectory_controller \\
        --joints alpha_axis_e alpha_axis_d alpha_axis_c alpha_axis_b --jaw alpha_axis_a
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from trajectory_msgs.msg import JointTrajectory

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from doubles.common import SYSTEM_DEFAULT_QOS, UPDATE_RATE, ControllerDouble, ServoJoints, arguments, spin

VELOCITY_LIMIT = 2.0
"""[rad/s] the servo's speed limit of each joint."""


class TrajectoryControllerDouble(ControllerDouble):
    """The joints interpolate to the points of the newest accepted trajectory (module text)."""

    def __init__(self, name: str, joints: Sequence[str], *, servo: bool = False, **kwargs: Any) -> None:
        super().__init__(f"{name}_double", joints, **kwargs)
        self.trajectories: list[JointTrajectory] = []
        """Every accepted trajectory, in arrival order."""
        self._segments: list[tuple[int, list[float]]] = []  # (reach at [ns], positions in joint order)
        self._start_q = list(self.q)
        self._start_ns = 0
        self.servo = (
            ServoJoints(self.q, mode="position", velocity_limit=VELOCITY_LIMIT, rate=UPDATE_RATE)
            if servo
            else None
        )
        self._epoch_ns: int | None = None
        self.subscription = self.create_subscription(
            JointTrajectory, f"{name}/joint_trajectory", self._on_trajectory, SYSTEM_DEFAULT_QOS
        )

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        topic = self.subscription.topic_name
        names = list(msg.joint_names)
        if sorted(names) != sorted(self.joints):
            self.reject(f"{topic}: joints {names} do not match the controller's {self.joints}: ignored")
            return
        if not msg.points or any(len(p.positions) != len(names) for p in msg.points):
            self.reject(f"{topic}: each point needs {len(names)} positions: ignored")
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        now = self.get_clock().now().nanoseconds
        start = stamp or now
        order = [names.index(j) for j in self.joints]
        segments = [
            (
                start + p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec,
                [float(p.positions[i]) for i in order],
            )
            for p in msg.points
        ]
        # Where the joints are at receipt: the current trajectory at that instant, not at the last
        # update, so that the motion does not depend on when a command falls between two updates.
        here = self._position_at(now)
        self._segments = segments
        self._start_q, self._start_ns = here, start
        self.trajectories.append(msg)

    def _position_at(self, now_ns: int) -> list[float]:
        before_q, before_ns = self._start_q, self._start_ns
        for reach_ns, target in self._segments:
            if now_ns < reach_ns:
                s = max(0.0, (now_ns - before_ns) / max(1, reach_ns - before_ns))
                return [a + s * (b - a) for a, b in zip(before_q, target, strict=True)]
            before_q, before_ns = target, reach_ns
        return list(self._segments[-1][1]) if self._segments else list(self.q)

    def step(self, dt: float, now_ns: int) -> None:
        if self.servo is None:
            previous = list(self.q)
            self.q = self._position_at(now_ns)
            if dt > 0.0:
                self.qd = [(b - a) / dt for a, b in zip(previous, self.q, strict=True)]
            return
        if self._epoch_ns is None:
            self._epoch_ns = now_ns
        command = self._position_at(now_ns) if self._segments else None
        self.servo.advance((now_ns - self._epoch_ns) * 1e-9, command)
        self.q, self.qd = self.servo.q.tolist(), self.servo.qd.tolist()


def main(argv: Sequence[str] | None = None) -> None:
    options, ros_args = arguments(__doc__.splitlines()[0], argv)
    rclpy.init(args=ros_args)
    spin(
        TrajectoryControllerDouble(
            options.name, options.joints, initial=options.initial, jaw_joint=options.jaw, servo=options.servo
        )
    )


if __name__ == "__main__":
    main()
