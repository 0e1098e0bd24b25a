"""``fps`` in teleoperation: the pilot's ``fps/twist`` in, the world-fixed target out.

The ROS side of :mod:`uvm_correction.core.program.teleop`: the subscriptions (made when
teleoperation first engages, so a program-only ``fps`` costs nothing), the checks of each
twist, the vehicle state (``nav/pose`` + ``gyro/imu``, paired at a stamp by
:class:`~uvm_correction.core.vehicle.sensor_sync.SensorSync`) and the effector
(``ipk/effector_pose``) that engagement starts from.

A twist is refused, with a rate-limited warning naming topic and field, and the twist in
force is dropped (the target decelerates to rest and holds), when: ``header.frame_id`` is
none of ``world_frame``, ``body_frame``, ``tool_frame``; a field is NaN or Inf;
``header.stamp`` is zero, more than ``max_stamp_future`` ahead of the node's clock, more
than ``max_stamp_age`` behind it, or not newer than the last accepted twist's.
"""

from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu

from uvm_correction.core.program.teleop import (
    Limit,
    TeleopLimits,
    TeleopTarget,
    Twist,
    TwistFrame,
    Vector3,
    effector_in_world,
)
from uvm_correction.core.rotation import Quaternion4
from uvm_correction.core.vehicle.sensor_sync import SensorSync
from uvm_correction.core.vehicle.stamp_check import DEFAULT_MAX_FUTURE, FaultLog, StampCheck, seconds_text
from uvm_correction.ros.conversions import (
    NS_PER_S,
    frame_problem,
    imu_from_msg,
    non_finite_problem,
    orientation_check,
    pose_from_msg,
    stamp_to_ns,
)
from uvm_correction.ros.params import ParameterError, ParameterSpec, ParameterValues
from uvm_correction.ros.qos import SENSOR_QOS, keep_last
from uvm_correction.ros.status import REJECTED

TWIST_TOPIC = "fps/twist"
TWIST_QOS = keep_last(10, best_effort=True, transient_local=False)
"""Best effort matches a reliable publisher (teleop_twist_joy's default) and a best-effort one."""
VEHICLE_TIMEOUT = 0.5
"""[s] nav/gyro samples older than this (relative to the node's clock) are stale: the target holds."""
EFFECTOR_MAX_AGE = 0.5
"""[s] engagement starts from an ipk/effector_pose received at most this long ago, else from the
last published target."""
ENGAGE_WAIT = 1.0
"""[s] how long engagement waits for an effector pose and the vehicle state (100 samples at 100 Hz)."""
AT_TARGET_TOLERANCE = 0.02
"""[m] engagement at the program's first point warns when the effector is further than this from
it (as fps sees it through nav/pose: a DVL-aided INS's raw fixes are a few mm off cmt's estimate)."""
THROTTLE_S = 1.0
"""[s] least interval between two warnings of one kind."""

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec.body_frame("frame id of gyro/imu and of body-frame twists on fps/twist (teleop)"),
    ParameterSpec(
        "tool_frame", "tool", "frame id of tool-frame twists on fps/twist (teleop)", read_only=True
    ),
    ParameterSpec(
        "teleop_timeout",
        0.1,
        "[s] with no twist for this long the target decelerates to rest and holds (teleop)",
        minimum=0.001,
        maximum=10.0,
    ),
    ParameterSpec(
        "max_linear_speed", 0.1, "[m/s] the target's speed limit (teleop)", minimum=1e-4, maximum=10.0
    ),
    ParameterSpec(
        "max_linear_acceleration",
        0.2,
        "[m/s^2] the target's acceleration limit (teleop)",
        minimum=1e-4,
        maximum=100.0,
    ),
    ParameterSpec(
        "max_angular_speed", 0.5, "[rad/s] the tool's turn-rate limit (teleop)", minimum=1e-4, maximum=20.0
    ),
    ParameterSpec(
        "max_angular_acceleration",
        1.0,
        "[rad/s^2] the tool's angular acceleration limit (teleop)",
        minimum=1e-4,
        maximum=200.0,
    ),
    ParameterSpec(
        "workspace_center",
        [0.1, -0.2, 0.65],
        "[m] centre of the workspace sphere in the body frame (the paper arm's shoulder) (teleop)",
        minimum=-10.0,
        maximum=10.0,
        read_only=True,
    ),
    ParameterSpec(
        "workspace_radius",
        0.85,
        "[m] radius of the workspace sphere: the arm's reach (1.0 m) less a margin for the drift (teleop)",
        minimum=1e-3,
        maximum=20.0,
        read_only=True,
    ),
    ParameterSpec(
        "max_stamp_future",
        DEFAULT_MAX_FUTURE,
        "[s] a twist stamped more than this ahead of the node's clock is refused (teleop)",
        minimum=1e-3,
        maximum=60.0,
    ),
    ParameterSpec(
        "max_stamp_age",
        1.0,
        "[s] a twist stamped more than this behind the node's clock is refused (teleop)",
        minimum=1e-3,
        maximum=60.0,
    ),
)


def limits_from_parameters(values: ParameterValues) -> TeleopLimits:
    center = values.floats("workspace_center")
    if len(center) != 3:
        raise ParameterError(f"parameter 'workspace_center' = {center}: expected 3 values [m]")
    return TeleopLimits(
        max_linear_speed=values.float("max_linear_speed"),
        max_linear_acceleration=values.float("max_linear_acceleration"),
        max_angular_speed=values.float("max_angular_speed"),
        max_angular_acceleration=values.float("max_angular_acceleration"),
        timeout=values.float("teleop_timeout"),
        workspace_center=(center[0], center[1], center[2]),
        workspace_radius=values.float("workspace_radius"),
    )


class TeleopSource:
    """The pilot's target for ``fps``: :meth:`engage` at the effector, :meth:`step` every tick."""

    def __init__(self, node: Node, values: ParameterValues, world_frame: str, faults: FaultLog) -> None:
        self._node = node
        self.limits = limits_from_parameters(values)
        self.world_frame = world_frame
        self.body_frame = values.str("body_frame")
        self.tool_frame = values.str("tool_frame")
        self.frames = {
            self.world_frame: TwistFrame.WORLD,
            self.body_frame: TwistFrame.BODY,
            self.tool_frame: TwistFrame.TOOL,
        }
        if len(self.frames) != 3:
            raise ParameterError(
                f"parameters 'world_frame', 'body_frame', 'tool_frame' = {world_frame!r}, "
                f"{self.body_frame!r}, {self.tool_frame!r}: the three twist frames must differ"
            )
        self.max_stamp_age = values.float("max_stamp_age")
        self.stamp_check = StampCheck(TWIST_TOPIC, values.float("max_stamp_future"))
        self.faults = faults
        # Extrapolation up to the time-out: slow, late fixes (a DVL-aided INS at 10 Hz, 50 ms late) are
        # bridged rather than holding the target.
        self.sync = SensorSync(max_extrapolation=VEHICLE_TIMEOUT, timeout=VEHICLE_TIMEOUT, history=2.0)
        self.target: TeleopTarget | None = None
        self.counts = {"twists received": 0, "twists refused": 0}
        self.level, self.message = DiagnosticStatus.OK, "teleop not engaged"
        self._effector: tuple[int, Vector3, Quaternion4, int] | None = None
        """Newest ipk/effector_pose: (stamp [ns], body position, body orientation, received [ns])."""
        self._subscribed = False
        self.engaged_at: Vector3 | None = None

    # -- parameters and subscriptions ---------------------------------------------------------

    def set_parameters(self, changed: ParameterValues) -> None:
        """Runtime changes of the limits and stamp bounds."""
        fields = {
            "teleop_timeout": "timeout",
            "max_linear_speed": "max_linear_speed",
            "max_linear_acceleration": "max_linear_acceleration",
            "max_angular_speed": "max_angular_speed",
            "max_angular_acceleration": "max_angular_acceleration",
        }
        updates = {fields[name]: changed.float(name) for name in changed if name in fields}
        if updates:
            current = {f: getattr(self.limits, f) for f in TeleopLimits.__dataclass_fields__}
            self.limits = TeleopLimits(**{**current, **updates})
            if self.target is not None:
                self.target.limits = self.limits
        if "max_stamp_future" in changed:
            self.stamp_check.max_future = changed.float("max_stamp_future")
        if "max_stamp_age" in changed:
            self.max_stamp_age = changed.float("max_stamp_age")

    def subscribe(self) -> None:
        """The pilot's, the vehicle's and the effector's topics (once)."""
        if self._subscribed:
            return
        self._subscribed = True
        node = self._node
        self.twist_topic = self.stamp_check.stream = node.create_subscription(
            TwistStamped, TWIST_TOPIC, self._on_twist, TWIST_QOS
        ).topic_name
        self.nav_topic = node.create_subscription(
            PoseStamped, "nav/pose", self._on_nav, SENSOR_QOS
        ).topic_name
        self.gyro_topic = node.create_subscription(Imu, "gyro/imu", self._on_gyro, SENSOR_QOS).topic_name
        self.effector_topic = node.create_subscription(
            PoseStamped, "ipk/effector_pose", self._on_effector, SENSOR_QOS
        ).topic_name

    # -- input --------------------------------------------------------------------------------

    def _now_ns(self) -> int:
        return int(self._node.get_clock().now().nanoseconds)

    def _refuse(self, field: str, text: str) -> None:
        self.counts["twists refused"] += 1
        self.faults.warn(f"{REJECTED}{self.twist_topic}|{field}", f"{text}: twist refused, the target holds")
        if self.target is not None:
            self.target.twist = None  # the twist in force is dropped: the target comes to rest

    def _on_twist(self, msg: TwistStamped) -> None:
        self.counts["twists received"] += 1
        topic = self.twist_topic
        frame = self.frames.get(msg.header.frame_id)
        if frame is None:
            expected = ", ".join(repr(name) for name in self.frames)
            self._refuse(
                "header.frame_id",
                f"{topic}: field header.frame_id = {msg.header.frame_id!r}: expected one of {expected}",
            )
            return
        problem = non_finite_problem(msg)
        if problem is not None:
            self._refuse(problem.field, problem.text(topic))
            return
        now = self._now_ns()
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp > 0 and (now - stamp) / NS_PER_S > self.max_stamp_age:
            self._refuse(
                "header.stamp old",
                f"{topic}: field header.stamp = {seconds_text(stamp)} is {(now - stamp) / NS_PER_S:.3f} s "
                f"behind this node's clock (limit max_stamp_age {self.max_stamp_age:g} s)",
            )
            return
        verdict = self.stamp_check.check(stamp, now)
        if verdict is not None:
            self._refuse(f"header.stamp {verdict.fault.name}", verdict.text)
            return
        if self.target is None:
            return  # not engaged: nothing to move
        t = msg.twist
        self.target.command(
            Twist(
                frame,
                (t.linear.x, t.linear.y, t.linear.z),
                (t.angular.x, t.angular.y, t.angular.z),
                now / NS_PER_S,
            )
        )

    def _on_nav(self, msg: PoseStamped) -> None:
        if frame_problem(msg.header.frame_id, self.world_frame) or non_finite_problem(msg):
            self.faults.warn(
                f"{REJECTED}{self.nav_topic}|teleop", f"{self.nav_topic}: frame or value refused"
            )
            return
        pose = pose_from_msg(msg)
        self.sync.add_position(pose.stamp_ns, pose.position)

    def _on_gyro(self, msg: Imu) -> None:
        if frame_problem(msg.header.frame_id, self.body_frame) or non_finite_problem(msg):
            self.faults.warn(
                f"{REJECTED}{self.gyro_topic}|teleop", f"{self.gyro_topic}: frame or value refused"
            )
            return
        imu = imu_from_msg(msg)
        checked = orientation_check(imu.quaternion, "orientation")
        if checked.quaternion is None:
            return
        self.sync.add_attitude(imu.stamp_ns, checked.quaternion, imu.angular_velocity)

    def _on_effector(self, msg: PoseStamped) -> None:
        if msg.header.frame_id != self.body_frame or non_finite_problem(msg) is not None:
            return
        pose = pose_from_msg(msg)
        x, y, z = pose.position.tolist()
        qx, qy, qz, qw = pose.quaternion.tolist()
        self._effector = (pose.stamp_ns, (x, y, z), (qx, qy, qz, qw), self._now_ns())

    # -- the target ---------------------------------------------------------------------------

    def _vehicle(self, stamp_ns: int) -> tuple[Vector3, Quaternion4] | None:
        result = self.sync.sample_at(stamp_ns)
        if result.estimate is None:
            return None
        px, py, pz = result.estimate.position.tolist()
        qx, qy, qz, qw = result.estimate.quaternion.tolist()
        return (px, py, pz), (qx, qy, qz, qw)

    def effector_world(self) -> tuple[Vector3, Quaternion4] | str:
        """The effector's world pose from the newest ipk/effector_pose, or why there is none."""
        effector = self._effector
        if effector is None:
            return f"no {self.effector_topic} received"
        age = (self._now_ns() - effector[3]) / NS_PER_S
        if age > EFFECTOR_MAX_AGE:
            return f"{self.effector_topic} is {age:.3f} s old (> {EFFECTOR_MAX_AGE:g} s)"
        vehicle = self._vehicle(effector[0])
        if vehicle is None:
            return f"vehicle state unknown at the effector's stamp ({self.nav_topic}, {self.gyro_topic})"
        return effector_in_world(vehicle[0], vehicle[1], effector[1], effector[2])

    def engage(
        self,
        now_ns: int,
        position: Vector3,
        orientation: Quaternion4,
        since_ns: int,
        at_target: bool = False,
    ) -> bool:
        """Start teleoperation at the effector's world pose; True once engaged. Without an effector
        pose or vehicle state it waits (False) up to ENGAGE_WAIT from ``since_ns``, then starts at
        the given pose (the last target) with a WARN. ``at_target``: start at the given pose at once
        (the program's first point, which the chain held the arm on: starting there keeps the world
        point cmt corrects to, free of fps's raw nav/pose noise; a WARN when the effector is further
        than AT_TARGET_TOLERANCE from it)."""
        found = self.effector_world()
        if at_target:
            if isinstance(found, str):
                text, level = f"teleop engaged at the first point ({found})", DiagnosticStatus.WARN
            else:
                off = math.dist(found[0], position)
                text = f"teleop engaged at the first point, the effector {off * 1e3:.1f} mm from it"
                level = DiagnosticStatus.OK
                if off > AT_TARGET_TOLERANCE:  # the arm still on its way, or the correction disabled
                    text += f" (> {AT_TARGET_TOLERANCE * 1e3:g} mm: not there yet)"
                    level = DiagnosticStatus.WARN
            return self._start(now_ns, (position, orientation), text, level)
        if isinstance(found, str):
            if (now_ns - since_ns) / NS_PER_S < ENGAGE_WAIT:
                self.level, self.message = DiagnosticStatus.STALE, f"teleop engaging: {found}"
                return False
            text = f"{found}: teleop started at the last target"
            return self._start(now_ns, (position, orientation), text, DiagnosticStatus.WARN)
        return self._start(now_ns, found, "teleop engaged at the effector", DiagnosticStatus.OK)

    def _start(self, now_ns: int, start: tuple[Vector3, Quaternion4], text: str, level: bytes) -> bool:
        self.target = TeleopTarget(self.limits, start[0], start[1], now_ns / NS_PER_S)
        self.engaged_at = start[0]
        where = ", ".join(f"{v:.4f}" for v in start[0])
        self.level, self.message = level, f"{text} ({where}) m in {self.world_frame}"
        self._node.get_logger().info(self.message)
        return True

    def release(self) -> None:
        self.target = None
        self.message = "teleop not engaged"

    def step(self, now_ns: int) -> tuple[Vector3, Quaternion4]:
        """The target at ``now_ns``; it holds (and the status says why) without a vehicle state."""
        target = self.target
        assert target is not None, "step before engage"
        vehicle = self._vehicle(now_ns)
        if vehicle is None:
            target.twist = None
            target.velocity = target.angular_velocity = (0.0, 0.0, 0.0)
            target.time = now_ns / NS_PER_S
            self.level = DiagnosticStatus.STALE
            self.message = f"vehicle state unknown ({self.nav_topic}, {self.gyro_topic}): target holds"
            return target.position, target.orientation
        tool = self.effector_world()
        target.advance(now_ns / NS_PER_S, vehicle[0], vehicle[1], None if isinstance(tool, str) else tool[1])
        if not all(math.isfinite(v) for v in (*target.position, *target.orientation)):
            raise ValueError(f"teleop target not finite: {target.position}, {target.orientation}")
        if target.limit is Limit.WORKSPACE:
            self.level = DiagnosticStatus.WARN
            self.message = (
                f"limit workspace: target held on the sphere of {self.limits.workspace_radius:g} m about "
                f"the body point {list(self.limits.workspace_center)}"
            )
            self.faults.warn("limit|workspace", f"fps: {self.message}")
        elif target.limit is not Limit.NONE:
            self.level, self.message = DiagnosticStatus.OK, f"teleop: {target.limit.value} limited"
        else:
            moving = target.fresh(now_ns / NS_PER_S) or not target.at_rest()
            self.level, self.message = DiagnosticStatus.OK, "teleop: moving" if moving else "teleop: holding"
        return target.position, target.orientation

    def status_values(self) -> dict[str, Any]:
        values: dict[str, Any] = {k: str(v) for k, v in self.counts.items()}
        target = self.target
        if target is not None:
            values["teleop target [m]"] = "({:.4f}, {:.4f}, {:.4f})".format(*target.position)
            values["teleop velocity [m/s]"] = "({:.4f}, {:.4f}, {:.4f})".format(*target.velocity)
            values["teleop limit"] = target.limit.value
            values["workspace stops"] = str(target.workspace_stops)
            twist = target.twist
            values["twist frame"] = "none" if twist is None else twist.frame.value
        if self.engaged_at is not None:
            values["engaged at [m]"] = "({:.4f}, {:.4f}, {:.4f})".format(*self.engaged_at)
        return values
