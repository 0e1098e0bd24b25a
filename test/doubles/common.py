"""What both controller doubles share: the joints they own, a 100 Hz update, ``joint_states`` out.

Like a ros2_control stack, a double publishes ``joint_states`` (reliable, the system
default QoS of a joint_state_broadcaster) at its update rate with every joint it
knows: its controller's joints (prefixed names) and a jaw joint that no controller
here commands. Like the broadcaster, it fills an interface a joint lacks (effort)
with NaN.

What the controller's commands can meet instead of the doubles' own joints (``--servo``,
:class:`ServoJoints`): the arm's firmware servo (:mod:`uvm_correction.core.drives.servo`),
which takes the newest command the controller manager has written at its update rate, on
joints of a stated inertia integrated at 1 ms, as the real arms' joints are driven (issue 21).
"""

from __future__ import annotations

import argparse
import faulthandler
import math
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import uninstall_signal_handlers
from sensor_msgs.msg import JointState

from uvm_correction.core.drives.servo import JointServo, ServoLimits, ServoParameters

SYSTEM_DEFAULT_QOS = QoSProfile(depth=10)
"""Reliable, volatile, keep last 10: what rclcpp's SystemDefaultsQoS gives a controller on Fast DDS."""

SPIN_PERIOD = 0.05
"""[s] longest wait of the spin loop: how soon a stop request is seen."""

UPDATE_RATE = 100.0
"""[Hz] the controller manager's rate on the Reach arms."""

SERVO_STEP = 1e-3
"""[s] the joints' integration step (the servo's inner loop)."""
JOINT_INERTIA = 0.01
"""[kg m^2] each joint's inertia as its servo sees it: the order of a Reach-class link's about its axis."""
TORQUE_LIMIT = 9.0
"""[N m] each joint's torque limit (the Alpha 5 class URDF's effort)."""
MAX_CATCH_UP = 1.0
"""[s] of joint motion one update integrates at most (a stalled process skips the rest)."""


class ServoJoints:
    """Rigid joints on the arm's firmware servo, which samples the newest command at ``rate``.

    ``mode`` position or velocity (the controller's command interface); ``velocity_limit`` [rad/s]
    the servo's speed limit. :meth:`advance` moves the joints to a time [s] in 1 ms steps.
    """

    def __init__(self, q0: Sequence[float], *, mode: str, velocity_limit: float, rate: float) -> None:
        n = len(q0)
        unbounded = np.full(n, math.inf)
        self.servo = JointServo(
            ServoParameters(command_rate=rate, mode=mode),  # type: ignore[arg-type]
            ServoLimits(-unbounded, unbounded, np.full(n, velocity_limit), np.full(n, TORQUE_LIMIT)),
            np.full(n, JOINT_INERTIA),
            timestep=SERVO_STEP,
        )
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros(n)
        self.time: float | None = None

    def advance(self, time: float, command: Sequence[float] | None) -> None:
        if self.time is None or time - self.time > MAX_CATCH_UP:
            self.time = time  # the first update, or a stall passed over
            return
        while self.time + 0.5 * SERVO_STEP <= time:
            torque = self.servo.torque(self.time, self.q, self.qd, command)
            self.qd = self.qd + SERVO_STEP * torque / JOINT_INERTIA
            self.q = self.q + SERVO_STEP * self.qd
            self.time += SERVO_STEP


class ControllerDouble(Node):
    """Joints [rad] that a controller moves; ``joint_states`` published every update."""

    def __init__(
        self,
        node_name: str,
        joints: Sequence[str],
        *,
        initial: Sequence[float] | None = None,
        jaw_joint: str = "",
        rate: float = UPDATE_RATE,
        **node_kwargs: Any,
    ) -> None:
        super().__init__(node_name, **node_kwargs)
        self.joints = list(joints)
        self.q = [0.0] * len(self.joints) if initial is None else [float(v) for v in initial]
        self.qd = [0.0] * len(self.joints)
        if len(self.q) != len(self.joints):
            raise ValueError(f"initial has {len(self.q)} values for {len(self.joints)} joints")
        self.jaw_joint = jaw_joint
        self.rejected: list[str] = []
        """Error lines of the commands refused (a real controller logs them and ignores the command)."""
        self.published = 0
        self._states = self.create_publisher(JointState, "joint_states", SYSTEM_DEFAULT_QOS)
        self._last_ns: int | None = None
        self.create_timer(1.0 / rate, self._update)

    def reject(self, text: str) -> None:
        self.rejected.append(text)
        self.get_logger().error(text)

    def step(self, dt: float, now_ns: int) -> None:
        """Move the joints by ``dt`` [s] (override)."""

    def _update(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self._last_ns is not None:
            self.step((now - self._last_ns) * 1e-9, now)
        self._last_ns = now
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        names, q, qd = list(self.joints), list(self.q), list(self.qd)
        if self.jaw_joint:
            names, q, qd = [self.jaw_joint, *names], [0.01, *q], [0.0, *qd]  # jaws first: order is by name
        msg.name, msg.position, msg.velocity = names, q, qd
        msg.effort = [math.nan] * len(names)
        self._states.publish(msg)
        self.published += 1


def arguments(description: str, argv: Sequence[str] | None) -> tuple[argparse.Namespace, list[str]]:
    """A double's command line (``--name``, ``--joints``, ...); the rest, with argv[0], goes to rclpy."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--name", required=True, help="controller name: topics <name>/...")
    parser.add_argument("--joints", nargs="+", required=True, help="the controller's joints, in its order")
    parser.add_argument("--initial", nargs="*", type=float, default=None, help="initial positions [rad]")
    parser.add_argument("--jaw", default="", help="an extra joint published in joint_states")
    parser.add_argument("--interface", choices=("position", "velocity"), default="position")
    parser.add_argument("--servo", action="store_true", help="the joints on the arm's firmware servo")
    options, rest = parser.parse_known_args(argv)
    return options, [sys.argv[0], *rest]


def spin(node: Node) -> None:
    """Spin until SIGINT/SIGTERM, then a clean exit (code 0).

    rclpy's own signal handler shuts the context down from the signal, while the spin loop may
    be building a wait set on it (an RCLError, exit code 1). As the package's nodes do
    (:func:`uvm_correction.ros.runtime.run_nodes`), the signal here only sets a flag that the
    loop sees between callbacks. SIGUSR1 prints the threads' stacks (what graph_run sends
    before killing a process that did not stop)."""
    uninstall_signal_handlers()
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while not stop.is_set() and node.context.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
    except ExternalShutdownException:
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
