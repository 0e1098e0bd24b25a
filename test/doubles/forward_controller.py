"""A ``forward_command_controller`` double: position- or velocity-controlled joints at 100 Hz.

Subscribes ``<name>/commands`` (``std_msgs/Float64MultiArray``, reliable system default
QoS) in the order of its ``joints``; refuses a command of the wrong length with an
error line, as the real controller does, and holds the last command for ever (no
time-out). Each joint follows a position command with a first-order lag of ``lag`` [s] and
at most its velocity limit, and integrates a velocity command within the same limit. With
``servo`` (``--servo``) the command goes instead to the arm's firmware servo
(:class:`doubles.common.ServoJoints`, position or velocity mode as the interface), which takes
the newest at the 100 Hz update, within the joints' velocity limit. Not the default: the
integration example's figures are the lag model's. Through the servo (a quiet machine) it
measured eps_max 4.44 mm, median 2.40 mm with the example's ``command_lead`` (0.012 s, the lag
model's delay); the servo has none of that lag: 2.31 / 0.89 mm at 0.004 s, 4.37 / 0.75 mm at 0;
the maximum is the asynchronous 100 Hz commands aliasing in the servo's 100 Hz samples (5.4 and
5.9 mm at a load average of 5 to 7). Run it alone::

    python test/doubles/forward_controller.py --name forward_position_controller \\
        --joints alpha_axis_e alpha_axis_d alpha_axis_c alpha_axis_b --jaw alpha_axis_a
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from std_msgs.msg import Float64MultiArray

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from doubles.common import SYSTEM_DEFAULT_QOS, UPDATE_RATE, ControllerDouble, ServoJoints, arguments, spin

LAG = 0.005
"""[s] time constant of each joint's position loop without the servo."""
VELOCITY_LIMIT = 2.0
"""[rad/s] each joint's velocity limit."""


class ForwardControllerDouble(ControllerDouble):
    """The joints follow the last accepted command (module text)."""

    def __init__(
        self,
        name: str,
        joints: Sequence[str],
        *,
        interface: str = "position",
        servo: bool = False,
        lag: float = LAG,
        velocity_limit: float = VELOCITY_LIMIT,
        **kwargs: Any,
    ) -> None:
        super().__init__(f"{name}_double", joints, **kwargs)
        if interface not in ("position", "velocity"):
            raise ValueError(f"interface must be position or velocity, got {interface!r}")
        self.interface = interface
        self.velocity_limit = velocity_limit
        self.lag = lag
        self.servo = (
            ServoJoints(self.q, mode=interface, velocity_limit=velocity_limit, rate=UPDATE_RATE)
            if servo
            else None
        )
        self._epoch_ns: int | None = None
        self.commands: list[list[float]] = []
        """Every accepted command, in arrival order."""
        self.command: list[float] | None = None
        self.subscription = self.create_subscription(
            Float64MultiArray, f"{name}/commands", self._on_command, SYSTEM_DEFAULT_QOS
        )

    def _on_command(self, msg: Float64MultiArray) -> None:
        data = [float(v) for v in msg.data]
        if len(data) != len(self.joints):
            self.reject(
                f"{self.subscription.topic_name}: command size ({len(data)}) does not match the number of "
                f"joints ({len(self.joints)}): ignored"
            )
            return
        self.commands.append(data)
        self.command = data

    def step(self, dt: float, now_ns: int) -> None:
        if self.servo is not None:
            if self._epoch_ns is None:
                self._epoch_ns = now_ns
            self.servo.advance((now_ns - self._epoch_ns) * 1e-9, self.command)
            self.q, self.qd = self.servo.q.tolist(), self.servo.qd.tolist()
            return
        if self.command is None or dt <= 0.0:
            return
        limit = self.velocity_limit
        for j, target in enumerate(self.command):
            if self.interface == "position":
                rate = (target - self.q[j]) * (1.0 - math.exp(-dt / self.lag)) / dt
            else:
                rate = target
            self.qd[j] = max(-limit, min(limit, rate))
            self.q[j] += self.qd[j] * dt


def main(argv: Sequence[str] | None = None) -> None:
    options, ros_args = arguments(__doc__.splitlines()[0], argv)
    rclpy.init(args=ros_args)
    spin(
        ForwardControllerDouble(
            options.name,
            options.joints,
            interface=options.interface,
            servo=options.servo,
            initial=options.initial,
            jaw_joint=options.jaw,
        )
    )


if __name__ == "__main__":
    main()
