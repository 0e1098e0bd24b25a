"""The pilot's target: a twist integrated into a world-fixed pose P(t) (FPS in teleoperation).

A twist (linear [m/s], angular [rad/s]) arrives in one of three frames: the world, the
vehicle's body frame or the tool frame. It is kept in its own frame and turned into the
world at every step with the attitude of that instant, so that "forward" stays the
vehicle's forward while the vehicle yaws. The target's velocity moves towards the
commanded one within the acceleration limits (a vector limit: the direction of a change
is kept), its speed within the speed limits. A twist older than ``timeout`` counts as
zero: the target decelerates to rest within the acceleration limit and stays where it
stopped, world-fixed.

The workspace bound is a sphere (the arm's reach about its shoulder, less a margin) whose
centre is fixed in the body frame and so moves with the vehicle. Near its surface the
outward part of the velocity is braked so that the target comes to rest on the surface
(at most the linear acceleration limit); what is left of the twist slides the target
along it. Drift alone never moves the target: a target the vehicle carried outside the
sphere stays world-fixed, and only twists that bring it back inwards are followed (one that
does not stops it at once: the acceleration limit gives way to the bound).

Everything is plain floats and tuples, no ROS: the node only converts messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from uvm_correction.core.rotation import (
    Quaternion4,
    quaternion_exp,
    quaternion_normalised,
    quaternion_product,
    quaternion_rotate,
)

Vector3 = tuple[float, float, float]
ZERO: Vector3 = (0.0, 0.0, 0.0)


class TwistFrame(Enum):
    """The frame a twist is expressed in (MoveIt Servo's ``header.frame_id`` convention)."""

    WORLD = "world"
    BODY = "body"
    TOOL = "tool"


class Limit(Enum):
    """Which limit shaped the target at the last step (the status names it)."""

    NONE = "none"
    SPEED = "linear speed"
    ANGULAR_SPEED = "angular speed"
    WORKSPACE = "workspace"


@dataclass(frozen=True)
class TeleopLimits:
    """Limits of the target [SI]; the workspace centre is in the body frame (origin C)."""

    max_linear_speed: float = 0.1
    max_linear_acceleration: float = 0.2
    max_angular_speed: float = 0.5
    max_angular_acceleration: float = 1.0
    timeout: float = 0.1
    workspace_center: Vector3 = (0.1, -0.2, 0.65)
    workspace_radius: float = 0.85

    def __post_init__(self) -> None:
        for name in (
            "max_linear_speed",
            "max_linear_acceleration",
            "max_angular_speed",
            "max_angular_acceleration",
            "timeout",
            "workspace_radius",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} = {value!r}: expected a finite value > 0")
        if not all(math.isfinite(v) for v in self.workspace_center) or len(self.workspace_center) != 3:
            raise ValueError(f"workspace_center = {self.workspace_center!r}: expected 3 finite values [m]")


@dataclass(frozen=True)
class Twist:
    """A pilot's command: linear [m/s] and angular [rad/s] velocity in ``frame``, received at ``time`` [s]."""

    frame: TwistFrame
    linear: Vector3
    angular: Vector3
    time: float

    def __post_init__(self) -> None:
        values = (*self.linear, *self.angular, self.time)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"twist not finite: linear {self.linear}, angular {self.angular}")


@dataclass
class TeleopTarget:
    """The integrated world pose of the pilot's target; :meth:`advance` steps it to a time [s]."""

    limits: TeleopLimits
    position: Vector3
    orientation: Quaternion4
    time: float
    velocity: Vector3 = ZERO
    angular_velocity: Vector3 = ZERO
    twist: Twist | None = None
    limit: Limit = Limit.NONE
    workspace_stops: int = 0
    """Steps at which the workspace bound braked the target."""
    _at_boundary: bool = field(default=False, repr=False)

    def command(self, twist: Twist) -> None:
        """The newest twist (replaces the previous one)."""
        self.twist = twist

    def fresh(self, time: float) -> bool:
        """Whether a twist newer than the time-out is in force at ``time``."""
        twist = self.twist
        return twist is not None and time - twist.time <= self.limits.timeout

    def at_rest(self) -> bool:
        return self.velocity == ZERO and self.angular_velocity == ZERO

    def advance(
        self,
        time: float,
        vehicle_position: Vector3,
        vehicle_attitude: Quaternion4,
        tool: Quaternion4 | None = None,
    ) -> None:
        """Step to ``time`` [s] with the vehicle's pose at that time (body-to-world) and the tool's
        world orientation (None: the target's own). A time not after the last one changes nothing."""
        dt = time - self.time
        if not dt > 0.0:
            return
        self.time = time
        linear, angular = self._commanded_world(time, vehicle_attitude, tool or self.orientation)
        lim = self.limits
        self.limit = Limit.NONE
        if _norm(angular) > lim.max_angular_speed:
            self.limit = Limit.ANGULAR_SPEED
        if _norm(linear) > lim.max_linear_speed:
            self.limit = Limit.SPEED
        linear = _clip_norm(linear, lim.max_linear_speed)
        angular = _clip_norm(angular, lim.max_angular_speed)
        velocity = _step_towards(self.velocity, linear, lim.max_linear_acceleration * dt)
        velocity = self._braked(velocity, dt, vehicle_position, vehicle_attitude)
        average = _scale(_add(self.velocity, velocity), 0.5)
        self.position = self._inside(
            _add(self.position, _scale(average, dt)), vehicle_position, vehicle_attitude
        )
        self.velocity = _snap(velocity)
        omega = _step_towards(self.angular_velocity, angular, lim.max_angular_acceleration * dt)
        mean_omega = _scale(_add(self.angular_velocity, omega), 0.5 * dt)
        turn = quaternion_exp(*mean_omega)
        self.orientation = quaternion_normalised(quaternion_product(turn, self.orientation))
        self.angular_velocity = _snap(omega)

    def _commanded_world(
        self, time: float, attitude: Quaternion4, tool: Quaternion4
    ) -> tuple[Vector3, Vector3]:
        """The twist in force, in the world frame (zero when there is none or it timed out)."""
        twist = self.twist
        if twist is None or not self.fresh(time):
            return ZERO, ZERO
        if twist.frame is TwistFrame.WORLD:
            return twist.linear, twist.angular
        rotation = attitude if twist.frame is TwistFrame.BODY else tool
        return quaternion_rotate(rotation, twist.linear), quaternion_rotate(rotation, twist.angular)

    def workspace_center_world(self, vehicle_position: Vector3, vehicle_attitude: Quaternion4) -> Vector3:
        return _add(vehicle_position, quaternion_rotate(vehicle_attitude, self.limits.workspace_center))

    def _braked(
        self, velocity: Vector3, dt: float, vehicle_position: Vector3, attitude: Quaternion4
    ) -> Vector3:
        """``velocity`` with its outward part limited so that the target stops on the sphere."""
        center = self.workspace_center_world(vehicle_position, attitude)
        offset = _sub(self.position, center)
        distance = _norm(offset)
        if distance < 1e-12:
            return velocity
        normal = _scale(offset, 1.0 / distance)
        outward = _dot(velocity, normal)
        if outward <= 0.0:
            self._at_boundary = False
            return velocity
        room = self.limits.workspace_radius - distance
        if room < -1e-9:  # carried outside by the drift: only a way back in is followed
            self.limit = Limit.WORKSPACE
            self.workspace_stops += 1
            self._at_boundary = True
            return ZERO
        # The largest outward speed v after this step from which the acceleration limit a still stops
        # the target in the room left after the step's travel (trapezoid: (v_old + v) dt / 2):
        # v^2 = 2 a (room - (v_old + v) dt / 2).
        a = self.limits.max_linear_acceleration
        before = max(0.0, _dot(self.velocity, normal))
        left = max(0.0, room - 0.5 * before * dt)
        allowed = 0.5 * (math.sqrt((a * dt) ** 2 + 8.0 * a * left) - a * dt)
        if outward <= allowed:
            return velocity
        self.limit = Limit.WORKSPACE
        self.workspace_stops += 1
        self._at_boundary = True
        return _add(velocity, _scale(normal, max(allowed, 0.0) - outward))

    def _inside(self, position: Vector3, vehicle_position: Vector3, attitude: Quaternion4) -> Vector3:
        """``position`` pulled back radially to the sphere, or to the old distance when the target
        was outside already: a step along the surface would creep outwards (second order) otherwise."""
        center = self.workspace_center_world(vehicle_position, attitude)
        offset = _sub(position, center)
        distance = _norm(offset)
        bound = max(self.limits.workspace_radius, _norm(_sub(self.position, center)))
        if distance <= bound:
            return position
        return _add(center, _scale(offset, bound / distance))

    @property
    def at_boundary(self) -> bool:
        """Whether the workspace bound held the target back at the last step."""
        return self._at_boundary


@dataclass(frozen=True)
class Blend:
    """A jump-free hand-over from a pose ``start`` to a moving reference: ``start + s (reference - start)``
    with ``s`` a smoothstep from 0 at ``time`` to 1 after ``duration`` [s] (zero velocity added at both
    ends). :meth:`for_distance` picks a duration within a speed and an acceleration limit."""

    start: Vector3
    time: float
    duration: float

    @staticmethod
    def for_distance(
        start: Vector3, distance: float, time: float, max_speed: float, max_acceleration: float
    ) -> Blend:
        # smoothstep's peak rate is 1.5 / duration, its peak second derivative 6 / duration^2
        duration = max(0.5, 1.5 * distance / max_speed, math.sqrt(6.0 * distance / max_acceleration))
        return Blend(start, time, duration)

    def weight(self, time: float) -> float:
        s = min(max((time - self.time) / self.duration, 0.0), 1.0)
        return s * s * (3.0 - 2.0 * s)

    def done(self, time: float) -> bool:
        return time >= self.time + self.duration

    def at(self, time: float, reference: Vector3) -> Vector3:
        s = self.weight(time)
        return _add(self.start, _scale(_sub(reference, self.start), s))


def effector_in_world(
    vehicle_position: Vector3,
    vehicle_attitude: Quaternion4,
    body_position: Vector3,
    body_orientation: Quaternion4,
) -> tuple[Vector3, Quaternion4]:
    """The effector's world pose from its body-frame pose (ipk/effector_pose) and the vehicle's."""
    position = _add(vehicle_position, quaternion_rotate(vehicle_attitude, body_position))
    return position, quaternion_normalised(quaternion_product(vehicle_attitude, body_orientation))


def _add(a: Vector3, b: Vector3) -> Vector3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a: Vector3, b: Vector3) -> Vector3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _scale(a: Vector3, k: float) -> Vector3:
    return (a[0] * k, a[1] * k, a[2] * k)


def _dot(a: Vector3, b: Vector3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _norm(a: Vector3) -> float:
    return math.sqrt(_dot(a, a))


def _clip_norm(a: Vector3, limit: float) -> Vector3:
    n = _norm(a)
    return a if n <= limit else _scale(a, limit / n)


def _step_towards(current: Vector3, wanted: Vector3, max_change: float) -> Vector3:
    """``wanted``, or the point ``max_change`` from ``current`` towards it."""
    change = _sub(wanted, current)
    n = _norm(change)
    if n <= max_change:
        return wanted
    return _add(current, _scale(change, max_change / n))


def _snap(a: Vector3, tiny: float = 1e-12) -> Vector3:
    """Exactly zero below ``tiny``: a target at rest is exactly at rest (world-fixed to the bit)."""
    return ZERO if _norm(a) < tiny else a
