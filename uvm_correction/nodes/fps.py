"""``fps``: forms the program trajectory P(t) of eq. (1) (the paper's FPS block).

Publishes ``fps/target`` (PoseStamped, ``world_frame``, SENSOR QoS) at ``rate``:
the position is the program point ``(gx(y), y, gz(y))`` [m] with
``ydot = v(t) / Phi(y)`` integrated by
:class:`~uvm_correction.core.program.trajectory.TrajectoryIntegrator` (RK4, steps of
at most ``max_step``); the orientation is the tool's fixed world orientation
``orientation_rpy`` (fixed-axis roll-pitch-yaw [rad]; identity by default), used by
the arm in ``pose`` mode. The speed v(t) ramps smoothly from 0 to ``speed`` over
``ramp_time`` (:meth:`~uvm_correction.core.program.trajectory.SpeedProfile.ramped`).
``status`` (DiagnosticArray) at 1 Hz and on change; its value ``fps/target published``
counts the messages published. The total is logged at shutdown
(``published at shutdown: <topic> <count>``), so a recording can be checked for losses.

``gx`` and ``gz`` are expressions in ``y`` (see
:mod:`uvm_correction.core.program.expression`); a refused or non-finite expression
at ``y0`` is a start-up failure naming the parameter (exit code 2).

Time: ``t = stamp - t0``. Before t = 0 the first point (y = y0) is held. t0 is,
in this order of precedence:

* ``start_time`` [s] of ROS time, when it is not 0 (a fixed, agreed start);
* with ``wait_for`` naming nodes: the moment every one of them has reported
  ``ready: yes`` in its ``status`` (:mod:`uvm_correction.ros.readiness`) for
  ``READY_HOLD`` (0.5 s) without a break and with a status no older than 2.5 s,
  plus ``start_margin``. Until then the first point is held and the status says
  which node is not ready and why; after ``ready_timeout`` it turns ERROR
  and an error naming those nodes is logged (every ``ready_timeout``), and
  the wait goes on. The service ``fps/start`` (``std_srvs/Trigger``) starts
  the program at once (plus ``start_margin``) whoever is not ready;
* otherwise the node's start (the first non-zero clock reading).

t0 is published once, latched, on ``fps/program_start`` (``std_msgs/Header``,
stamp = t0, frame = ``world_frame``), so that the simulator and a recorder
see it whenever they start. Each stamp is
the node clock's time of the timer event; if the clock goes back (a restarted
simulation), the integration restarts from y0 at t = 0. A ``start_time`` far
in the past is caught up at the first tick (RK4 from t = 0), which takes time.

Teleoperation (``source`` teleop, runtime): P(t) is the pilot's instead of the program's.
``fps/twist`` (geometry_msgs/TwistStamped, MoveIt Servo's conventions: ``header.frame_id``
is ``world_frame``, ``body_frame`` or ``tool_frame``) is integrated into a world-fixed
target within speed, acceleration and workspace limits
(:mod:`uvm_correction.core.program.teleop`, :mod:`uvm_correction.ros.teleop_source`);
body and tool twists are turned into the world with the vehicle's attitude of the moment
(``nav/pose`` + ``gyro/imu``). Teleoperation engages at the program's t = 0 at the first
point the chain held the arm on before it (once the effector is there), on a switch of
``source`` to teleop and on ``fps/teleop_engage`` (``std_srvs/Trigger``, which also switches
``source``) at the effector's world pose (``ipk/effector_pose`` and the vehicle's pose at its
stamp), so the arm does not jump (docs/teleop.md). A switch back to ``program`` hands the
target over to the path point with a smoothstep blend within ``max_linear_speed`` and
``max_linear_acceleration``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from uvm_correction.core.arm.description import quaternion_from_rpy
from uvm_correction.core.program.expression import ExpressionError, compile_expression
from uvm_correction.core.program.teleop import Blend, Vector3
from uvm_correction.core.program.trajectory import (
    DEFAULT_MAX_STEP,
    PAPER_GX,
    PAPER_GZ,
    ProgramTrajectory,
    SpeedProfile,
    TrajectoryIntegrator,
)
from uvm_correction.core.rotation import Quaternion4
from uvm_correction.core.vehicle.stamp_check import FaultLog
from uvm_correction.ros.conversions import NS_PER_S, pose_to_msg, time_origin_ns, worse_level
from uvm_correction.ros.params import (
    ParameterError,
    ParameterSpec,
    ParameterValues,
    declare_parameters,
    rpy_spec,
)
from uvm_correction.ros.qos import LATCHED_QOS, SENSOR_QOS
from uvm_correction.ros.readiness import PROGRAM_START_TOPIC, READY_HOLD, ReadinessWatcher
from uvm_correction.ros.runtime import node_main
from uvm_correction.ros.status import REJECTED, StatusReporter, log_published_at_shutdown
from uvm_correction.ros.teleop_source import PARAMETERS as TELEOP_PARAMETERS
from uvm_correction.ros.teleop_source import THROTTLE_S, TeleopSource

SOURCES = ("program", "teleop")
FAULT_WINDOW = 1.0
"""[s] the status stays at least WARN this long after a refused twist."""

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec.world_frame("frame id of fps/target"),
    ParameterSpec(
        "rate", 200.0, "[Hz] fps/target publication rate", minimum=0.1, maximum=2000.0, read_only=True
    ),
    ParameterSpec("gx", PAPER_GX, "[m] path x = gx(y), an expression in y [m]", read_only=True),
    ParameterSpec("gz", PAPER_GZ, "[m] path z = gz(y), an expression in y [m]", read_only=True),
    ParameterSpec("y0", 0.0, "[m] path parameter (world y) of the first point", read_only=True),
    ParameterSpec(
        "speed", 0.1, "[m/s] speed along the path after the ramp", minimum=0.0, maximum=10.0, read_only=True
    ),
    ParameterSpec(
        "ramp_time",
        1.0,
        "[s] duration of the smooth start from rest (0: no ramp)",
        minimum=0.0,
        read_only=True,
    ),
    ParameterSpec(
        "start_time",
        0.0,
        "[s] ROS time of the scenario's t = 0 (0: when the wait_for nodes are ready, or the node's start)",
        minimum=0.0,
        read_only=True,
    ),
    ParameterSpec(
        "wait_for",
        [],
        "node names whose status must say 'ready: yes' before the program starts (empty: start at once)",
        read_only=True,
        list_type="str",
    ),
    ParameterSpec(
        "start_margin",
        2.0,
        "[s] from the moment the wait_for nodes are ready (or fps/start) to the program's t = 0",
        minimum=0.0,
        maximum=60.0,
        read_only=True,
    ),
    ParameterSpec(
        "ready_timeout",
        60.0,
        "[s] waiting longer than this for the wait_for nodes turns the status ERROR and logs who is missing",
        minimum=0.1,
        read_only=True,
    ),
    ParameterSpec(
        "max_step",
        DEFAULT_MAX_STEP,
        "[s] largest RK4 step of the path parameter y(t)",
        minimum=1e-6,
        maximum=0.1,
        read_only=True,
    ),
    rpy_spec(
        "orientation_rpy",
        "[rad] the tool's fixed world orientation (pose mode), roll-pitch-yaw about fixed axes",
    ),
    ParameterSpec(
        "source",
        "program",
        "where P(t) comes from: program (the path gx, gz) or teleop (fps/twist integrated from the "
        "effector's world pose); may be changed at runtime",
        choices=SOURCES,
    ),
    *TELEOP_PARAMETERS,
)


def trajectory_from_parameters(values: ParameterValues) -> ProgramTrajectory:
    """The program trajectory; an unusable expression raises ParameterError naming its parameter."""
    y0 = values.float("y0")
    expressions = {}
    for name in ("gx", "gz"):
        text = values.str(name)
        try:
            expression = compile_expression(text, "y")
            expression.check_finite([y0])
        except ExpressionError as exc:
            raise ParameterError(f"parameter '{name}' = {text!r}: {exc}") from None
        expressions[name] = expression
    speed = SpeedProfile.ramped(values.float("speed"), values.float("ramp_time"))
    return ProgramTrajectory(expressions["gx"], expressions["gz"], speed, y0)


class Fps(Node):
    """Publishes the program point P(t) in the world frame."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("fps", **node_kwargs)
        p = declare_parameters(self, PARAMETERS, on_change=self._on_parameters)
        self.trajectory = trajectory_from_parameters(p)
        self.world_frame = p.str("world_frame")
        rpy = p.floats("orientation_rpy")
        if len(rpy) != 3:
            raise ParameterError(f"parameter 'orientation_rpy' = {rpy}: expected 3 values [rad]")
        self.orientation = quaternion_from_rpy(rpy)
        self._start_time = p.float("start_time")
        self._max_step = p.float("max_step")
        self._integrator = TrajectoryIntegrator(self.trajectory, 0.0, self._max_step)
        self._start_point = self.trajectory.point(self.trajectory.y0)
        self._start_margin_ns = round(p.float("start_margin") * NS_PER_S)
        self._ready_timeout = p.float("ready_timeout")
        wait_for = [] if self._start_time > 0.0 else p.strings("wait_for")
        self.readiness = ReadinessWatcher(self, wait_for)
        self.waiting: dict[str, str] = {}
        self._wait_started_ns: int | None = None
        self._ready_since_ns: int | None = None
        self._wait_reported_ns: int | None = None
        self._start_pub = self.create_publisher(Header, PROGRAM_START_TOPIC, LATCHED_QOS)
        self.create_service(Trigger, "fps/start", self._on_start_request)
        self.time_origin_ns: int | None = None
        if not self.readiness.names:
            self._set_origin(time_origin_ns(self._start_time, self.get_clock().now().nanoseconds))
        self.published = 0
        self._last_t: float | None = None
        self._last_y = self.trajectory.y0
        self._publisher = self.create_publisher(PoseStamped, "fps/target", SENSOR_QOS)
        self.source = p.str("source")
        self.faults = FaultLog(self.get_logger().warning, throttle=THROTTLE_S)
        self.teleop = TeleopSource(self, p, self.world_frame, self.faults)
        self._engage_pending = False
        self._engage_since_ns: int | None = None
        self._held_first_point = False
        """Whether the first point was published before t = 0 (teleop then engages at it)."""
        self._blend: Blend | None = None
        self._blend_pending = False
        self._last_position: Vector3 = (
            float(self._start_point[0]),
            float(self._start_point[1]),
            float(self._start_point[2]),
        )
        qx, qy, qz, qw = (float(v) for v in self.orientation)
        self._last_orientation: Quaternion4 = (qx, qy, qz, qw)
        if self.source == "teleop":
            self.teleop.subscribe()
        self.create_service(Trigger, "fps/teleop_engage", self._on_teleop_engage)
        self.status = StatusReporter(self, self._status_values)
        rate = p.float("rate")
        self.create_timer(1.0 / rate, self._on_timer)
        self.get_logger().info(
            f"publishing {self._publisher.topic_name} at {rate:g} Hz: x = {self.trajectory.gx.text}, "
            f"z = {self.trajectory.gz.text}, y0 = {self.trajectory.y0:g} m, speed {p['speed']} m/s"
        )

    def _on_parameters(self, changed: ParameterValues) -> None:
        self.teleop.set_parameters(changed)
        if "source" in changed and changed.str("source") != self.source:
            self._switch(changed.str("source"))

    def _switch(self, source: str) -> None:
        """Change the source at the next tick: teleop engages at the effector, program blends in."""
        self.source = source
        if source == "teleop":
            self.teleop.subscribe()
            self._engage_pending = True
            self._blend = None
        else:
            self.teleop.release()
            self._blend = None
            self._engage_pending = False
            self._blend_pending = True
        self.get_logger().info(f"source: {source}")

    def _on_teleop_engage(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """``fps/teleop_engage``: teleoperate from where the effector is now (switching ``source``)."""
        if self.time_origin_ns is None:
            response.success = False
            response.message = "the program has not started (t = 0 not set): teleop engages at t = 0"
            return response
        if self.source != "teleop":
            self.set_parameters([Parameter("source", value="teleop")])
        self._engage_pending = True
        found = self.teleop.effector_world()
        response.success = True
        response.message = (
            f"engaging at the last target: {found}"
            if isinstance(found, str)
            else "engaging at the effector ({:.4f}, {:.4f}, {:.4f}) m".format(*found[0])
        )
        return response

    def scenario_time(self, stamp_ns: int) -> float:
        """t [s] of a stamp (requires a time origin)."""
        assert self.time_origin_ns is not None
        return (stamp_ns - self.time_origin_ns) / NS_PER_S

    def _set_origin(self, origin_ns: int | None) -> None:
        """Fix t0 (once) and announce it on fps/program_start."""
        if origin_ns is None or self.time_origin_ns is not None:
            return
        self.time_origin_ns = origin_ns
        header = Header(frame_id=self.world_frame)
        header.stamp.sec, header.stamp.nanosec = divmod(origin_ns, NS_PER_S)
        self._start_pub.publish(header)
        self.get_logger().info(f"program t = 0 at ROS time {origin_ns / NS_PER_S:.6f} s")

    def _on_start_request(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """``fps/start``: start now (plus start_margin), whoever is not ready."""
        now = self.get_clock().now().nanoseconds
        if self.time_origin_ns is not None:
            response.success = False
            response.message = f"already started: t = 0 at {self.time_origin_ns / NS_PER_S:.6f} s"
        elif now <= 0:
            response.success = False
            response.message = "the clock does not run yet"
        else:
            waiting = self.readiness.describe(self.waiting) or "none"
            origin = now + self._start_margin_ns
            self._set_origin(origin)
            response.success = True
            response.message = f"starting at {origin / NS_PER_S:.6f} s; not ready: {waiting}"
            self.get_logger().warning(f"started on request; not ready then: {waiting}")
        return response

    def _wait_for_chain(self, now: int) -> None:
        """Before t0 is known: start once every wait_for node is ready; say who is not."""
        self.waiting = self.readiness.not_ready()
        if not self.waiting:
            if self._ready_since_ns is None:
                self._ready_since_ns = now
            if (now - self._ready_since_ns) / NS_PER_S >= READY_HOLD:
                self._set_origin(now + self._start_margin_ns)
            return
        self._ready_since_ns = None
        if self._wait_started_ns is None:
            self._wait_started_ns = self._wait_reported_ns = now
        described = self.readiness.describe(self.waiting)
        waited = (now - self._wait_started_ns) / NS_PER_S
        if waited > self._ready_timeout:
            assert self._wait_reported_ns is not None
            if (now - self._wait_reported_ns) / NS_PER_S > self._ready_timeout:
                self._wait_reported_ns = now
                self.get_logger().error(f"program not started after {waited:.1f} s: not ready: {described}")
            self.status.update(
                DiagnosticStatus.ERROR, f"not started after {waited:.0f} s: not ready: {described}"
            )
        else:
            self.status.update(DiagnosticStatus.STALE, f"holding the first point: waiting for {described}")

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self.time_origin_ns is None:
            if now <= 0:
                return
            if not self.readiness.names:
                self._set_origin(time_origin_ns(self._start_time, now))
            else:
                self._wait_for_chain(now)
        t = None if self.time_origin_ns is None else self.scenario_time(now)
        orientation = self.orientation
        level = DiagnosticStatus.OK
        if t is None or t < 0.0:
            position = self._start_point
            message = "holding the first point until t = 0"
            self._held_first_point = True
        elif self.source == "teleop":
            if self.teleop.target is None or self._engage_pending:
                if self._engage_since_ns is None:
                    self._engage_since_ns = now
                # At the program's t = 0 the chain has held the first point: the effector is there and
                # teleop starts there; on a switch or fps/teleop_engage it starts at the effector.
                at_target = self._held_first_point and not self._engage_pending
                if self.teleop.engage(
                    now, self._last_position, self._last_orientation, self._engage_since_ns, at_target
                ):
                    self._engage_pending, self._engage_since_ns = False, None
                    self._held_first_point = False
            if self.teleop.target is None or self._engage_pending:  # waiting for the effector's pose
                position, orientation = np.array(self._last_position), np.array(self._last_orientation)
            else:
                try:
                    teleop_position, teleop_orientation = self.teleop.step(now)
                except ValueError as exc:
                    self.get_logger().error(f"fps/target not published: {exc}", throttle_duration_sec=1.0)
                    self.status.update(DiagnosticStatus.ERROR, str(exc))
                    return
                position, orientation = np.array(teleop_position), np.array(teleop_orientation)
            level, message = self._teleop_state()
        else:
            if t < self._integrator.time:
                back_from = self._integrator.time
                self.get_logger().warning(
                    f"clock went back from t = {back_from:.3f} s to {t:.3f} s: restarting the path"
                )
                self._integrator = TrajectoryIntegrator(self.trajectory, 0.0, self._max_step)
            self._last_y, position, _, _ = self._integrator.advance_to(t)
            message = "publishing"
            position = self._blended(t, position)
        try:
            msg = pose_to_msg(now, self.world_frame, position, orientation)
        except ValueError as exc:
            self.get_logger().error(f"fps/target not published at t = {t}: {exc}", throttle_duration_sec=1.0)
            self.status.update(DiagnosticStatus.ERROR, f"path point not finite at t = {t}")
            return
        self._publisher.publish(msg)
        self.published += 1
        self._last_t = t
        self._last_position = (float(position[0]), float(position[1]), float(position[2]))
        qx, qy, qz, qw = (float(v) for v in orientation)
        self._last_orientation = (qx, qy, qz, qw)
        if self.time_origin_ns is not None:
            self.status.update(level, message)

    def _blended(self, t: float, point: np.ndarray) -> np.ndarray:
        """The program point, reached from the teleop target by a blend after a switch to program."""
        path = (float(point[0]), float(point[1]), float(point[2]))
        if self._blend_pending:
            self._blend_pending = False
            distance = sum((a - b) ** 2 for a, b in zip(path, self._last_position, strict=True)) ** 0.5
            limits = self.teleop.limits
            self._blend = Blend.for_distance(
                self._last_position, distance, t, limits.max_linear_speed, limits.max_linear_acceleration
            )
            self.get_logger().info(f"back to the program: {distance:.4f} m in {self._blend.duration:.2f} s")
        if self._blend is None:
            return point
        if self._blend.done(t):
            self._blend = None
            return point
        return np.array(self._blend.at(t, path))

    def _teleop_state(self) -> tuple[bytes, str]:
        """The teleop source's level and message, at least WARN while twists were refused."""
        level, message = self.teleop.level, self.teleop.message
        if self.faults.active(FAULT_WINDOW, REJECTED):
            level = worse_level(level, DiagnosticStatus.WARN)
            message = f"{message}; twists refused in the last {FAULT_WINDOW:g} s"
        return level, message

    def _status_values(self) -> dict[str, str]:
        values = {
            "published": str(self.published),
            "fps/target published": str(self.published),
            "y": f"{self._last_y:.6f} m",
        }
        if self._last_t is not None:
            values["t"] = f"{self._last_t:.3f} s"
        values["source"] = self.source
        if self.source == "teleop" or self.teleop.engaged_at is not None:
            values.update(self.teleop.status_values())
            recent = self.faults.active(FAULT_WINDOW, REJECTED)
            if recent:
                values["last refused twist"] = self.faults.last_text(recent[0])
        if self.time_origin_ns is not None:
            values["program start"] = f"{self.time_origin_ns / NS_PER_S:.6f} s"
        elif self.waiting:
            values["not ready"] = self.readiness.describe(self.waiting)
        return values

    def destroy_node(self) -> None:
        """Log the published total (the last status may be up to a period old), then destroy the node."""
        log_published_at_shutdown(self, [(self._publisher, self.published)])
        super().destroy_node()


main = node_main(Fps, "fps")


if __name__ == "__main__":
    main()
