"""``cmt``: the correction block of the paper's Fig. 3, eq. (2) ``P* = R^T (P - Pc)``.

Subscribes (SENSOR QoS)
    ``fps/target`` (PoseStamped, ``world_frame``): the program point P; its
    orientation is not used.
    ``nav/pose`` (PoseStamped, ``world_frame``): the measured vehicle offset Pc;
    its orientation is not used, because the attitude comes from the gyros
    (as in the paper).
    ``gyro/imu`` (Imu, ``body_frame``): the measured R of eq. (4) as the
    quaternion (x, y, z, w) and the body rates (used to extrapolate).
    ``odom`` (nav_msgs/Odometry, ``header.frame_id`` = ``world_frame``,
    ``child_frame_id`` = ``body_frame``) instead, with ``vehicle_input``:
    ``odometry`` takes position, attitude and twist from it (the twist's body
    rates; the change of its velocity stands for the accelerometer, which
    Odometry lacks); ``odometry_imu`` takes only the position from it and the
    attitude from gyro/imu; ``pose_imu`` (default) is nav/pose + gyro/imu. The
    pose covariance's diagonal is the fix variance (unknown, <= 0: ``position_noise``).
    Every vehicle input is in z-up frames, or NED / FRD as ``world_convention``
    / ``body_convention`` say (converted by the fixed rotations of
    :mod:`uvm_correction.core.vehicle.frame_convention`; never inferred from a name).

Publishes
    ``cmt/target`` (PoseStamped, ``body_frame``, COMMAND QoS): P* [m], origin at
    the vehicle centre C, body axes (the arm's mount offset is IPK's business),
    orientation identity (``target_mode`` position) or, in ``pose`` mode, the
    fps/target's tool orientation corrected as ``R* = R^T R_target``,
    ``header.stamp`` = the stamp of the fps/target it corrects. With
    ``correction_enabled`` false, P* = P (the comparison run of the paper's
    Fig. 6; in pose mode the tool orientation uncorrected), still stamped and framed as body, and no vehicle
    measurements are needed.
    ``status`` (DiagnosticArray, STATE QoS): at 1 Hz and on change of level or message.
    Its value ``ready`` is ``yes`` once a target was published within the last
    :data:`READY_AGE` s (corrected, or with correction disabled), the estimator
    has settled (:data:`ESTIMATOR_SETTLE`, on the fixes' stamps), the fixes' noise
    is learned (20 difference samples: 2.2 s at 10 Hz) and the correction weight
    is not ramping (one that only follows the noise does not count), and
    ``cmt/target`` has a subscriber (:mod:`uvm_correction.ros.readiness`). The
    estimate's conditions stop holding the start :data:`READY_DEADLINE` s after
    the first fused fix (a warning names what was still unsettled); the others
    name their input.

Engaging (``engaged``, runtime): false holds the arm where it is: each target
gets the last published P* again (new stamp), so IPK and the plant stay put on
the moving vehicle. Turning it true again resumes the correction; the step
from the held P* to the corrected one is taken by IPK's rate limits (velocity
and acceleration from the last command, i.e. from where the arm is), so the
arm never jumps.

Vehicle state (``vehicle_state``)
    ``estimator`` (default): every nav/pose fix and gyro/imu sample goes into a
    :class:`~uvm_correction.core.vehicle.estimator.VehicleEstimator` (IMU-driven
    kinematics, fixes and orientation fused, late samples re-run, outliers
    gated), and each target is corrected with the estimator's smoothed output
    at the target's own stamp, predicted past the newest sample: the latency is
    compensated, the noise is not differentiated by the plant. The sensors' noise
    is learned from the samples (:mod:`uvm_correction.core.vehicle.noise_learning`:
    the fixes' per axis, the IMU's orientation, rate and force noise); a stated
    figure is its prior: ``position_noise`` [m] for nav/pose (PoseStamped carries
    none; 0, the default: nothing stated), the pose covariance of odom, the IMU's
    covariances (<= 0: nothing stated). A stated figure the data contradict by more
    than 3x for 3 s is warned about once, naming the parameter or topic field and
    the learned figure; the status carries both (``... noise stated``, ``... noise
    learned``, with the learned figure's std and sample count). ``sensor_preset``
    (a name under ``config/sensors``) sets both the fix noise and the estimator's
    tuning from the preset, as the offline simulator does. A target is not corrected while the estimator has
    no fix or IMU sample yet, or when its prediction reaches further than
    ``sensor_timeout`` past the newest sample (STALE).

    Never worse than no correction: with ``sigma`` the estimate's 3-D std at the
    target (position std and attitude std times the lever from C) and ``d`` the
    size of the correction ``|R^T (P - Pc) - P|``, the published target is
    ``P + w (R^T (P - Pc) - P)`` with ``w = d^2 / (d^2 + sigma^2)``, the weight
    that minimises the expected squared error (1 to 1e-3 when the estimate is
    good), changing by at most ``WEIGHT_RATE`` per second so that the target
    never jumps. Below ``WEIGHT_WARN`` the status is WARN with the numbers. The law is
    :mod:`uvm_correction.core.correction.law`, the one the offline simulator and the
    envelope apply too.

    ``interpolate``: the raw fixes and attitudes paired at the target stamp as
    described below (no estimation, no weighting): for exact, fast sensors and
    for replays that must reproduce a recorded pairing.

Pairing rule (``interpolate``, :class:`~uvm_correction.core.vehicle.sensor_sync.SensorSync`): every
target is paired with the measurements at its own header stamp t. Each
channel (nav position, gyro attitude) is interpolated when t is bracketed by
two of its samples (linear for Pc, slerp for R), else extrapolated from its
newest samples (Pc linearly from the last two, R by integrating the last body
rate) if t is at most ``max_extrapolation`` past the newest sample. A target
is not corrected, and nothing is published for it, when either channel has
no data or its newest sample is older than ``sensor_timeout`` relative to t
(status STALE, naming the topic; the ages are in the status values), or when
t lies beyond the extrapolation bound or before the kept history (status
WARN). Each case is logged as a throttled warning naming the topic and the
age of its newest sample. A stale sensor therefore stops the corrected
stream: no target is ever corrected with data older than the timeout.

Bad input is dropped with a warning naming topic, field and value, throttled
per topic, field and kind (:class:`~uvm_correction.core.vehicle.stamp_check.FaultLog`),
and the status is at least WARN, naming the topic, for :data:`FAULT_WINDOW`
after the last one. The checks, in order, on every input:

* ``header.frame_id`` empty or not the expected frame;
* NaN/Inf in any numeric field, used or not (an IMU's covariances included);
* the orientation quaternion (used on gyro/imu, checked on the poses too):
  zero, or a norm off 1 by more than
  :data:`~uvm_correction.core.vehicle.sensor_sync.QUATERNION_NORM_TOLERANCE`, is
  refused; a near-unit one is normalised and used (a throttled warning says so);
* gyro/imu only: an orientation covariance marked "not provided" (-1);
* ``header.stamp`` zero, more than ``max_stamp_future`` ahead of this node's
  clock, or not newer than the last accepted stamp of its topic
  (:class:`~uvm_correction.core.vehicle.stamp_check.StampCheck`).

No NaN is ever published: the message builders refuse one.
"""

from __future__ import annotations

import collections
import math
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from numpy.typing import ArrayLike
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu
from std_srvs.srv import Trigger

from uvm_correction.core.arm.description import TARGET_MODES
from uvm_correction.core.correction.law import CorrectionLaw
from uvm_correction.core.correction.transform import correct, correct_orientation
from uvm_correction.core.rotation import (
    matrix_from_quaternion,
    quaternion_product,
    quaternion_rotate,
    quaternion_rotate_inverse,
)
from uvm_correction.core.vehicle.estimator import Admission as EstimatorAdmission
from uvm_correction.core.vehicle.estimator import (
    EstimatorConfig,
    VehicleEstimator,
    VehicleState,
    loop_safe_angular_jerk_psd,
)
from uvm_correction.core.vehicle.frame_convention import BODY_CONVENTIONS, WORLD_CONVENTIONS, FrameConvention
from uvm_correction.core.vehicle.noise_learning import SETTLED_FIX_SAMPLES, DisagreementWatch, Learned
from uvm_correction.core.vehicle.sensor_model import (
    EXACT_VARIANCE,
    SensorParameterError,
    SensorParameters,
    load_sensor_preset,
)
from uvm_correction.core.vehicle.sensor_sync import ChannelResult, Failure, SensorSync, SyncResult
from uvm_correction.core.vehicle.stamp_check import DEFAULT_MAX_FUTURE, FaultLog, StampCheck
from uvm_correction.paths import config_dir
from uvm_correction.ros.conversions import (
    IDENTITY_QUATERNION,
    NS_PER_S,
    FieldProblem,
    frame_problem,
    imu_from_msg,
    non_finite_problem,
    odometry_from_msg,
    orientation_check,
    pose_from_msg,
    pose_to_msg,
    stamp_to_ns,
)
from uvm_correction.ros.params import ParameterError, ParameterSpec, ParameterValues, declare_parameters
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS
from uvm_correction.ros.readiness import READY_KEY, ready_text
from uvm_correction.ros.runtime import node_main
from uvm_correction.ros.status import REJECTED, InputState, StatusReporter

THROTTLE_S = 1.0
"""Least interval [s] between two warnings of the same kind."""

FAULT_WINDOW = 1.0
"""[s] the status stays at least WARN this long after a refused input."""

NO_IMU_YET = "no IMU sample yet"
"""The estimator's answer to a fix that comes before any IMU sample."""

READY_DEADLINE = 10.0
"""[s] after the first fused fix the estimate's settling, the noise learning and the weight's ramp no
longer hold the start (the chain then starts, and a warning names what was still unsettled)."""

NOISE_RESOLUTION = {"fix": 1e-4, "attitude": 1e-5, "rate": 1e-4}
"""[m], [rad], [rad/s] stated and learned std both below this are not compared (perfect sensors: through
the graph the exact gyro's fourth differences show 1-2e-5 rad/s, its timer-driven sampling's jitter)."""

ESTIMATOR_SETTLE = 1.0
"""[s] cmt reports ready once it has fused fixes for this long and the estimate's position std
after a fix fell by less than SETTLED_DROP over it: the estimator starts from an unknown velocity
and settles in ~0.1 s at 50 Hz fixes, in ~10 s with 4 Hz acoustic fixes."""
SETTLED_DROP = 0.1


ODOMETRY_FIRST_VARIANCE = 1.0
"""[m^2/s^4] the acceleration variance of an odom sample with no previous one to difference."""

Vector3 = tuple[float, float, float]
Quaternion4 = tuple[float, float, float, float]

HOLD_MAX_AGE = 0.5
"""[s] ``hold`` refuses an ipk/effector_pose older than this (node clock)."""

READY_AGE = 0.5
"""[s] cmt is ready while its last published target is at most this old (node clock)."""

STATUS_CHECK_PERIOD = 0.25
"""[s] how often the status is re-evaluated between messages (so a fault's WARN expires)."""

VEHICLE_INPUTS = ("pose_imu", "odometry", "odometry_imu")
"""``vehicle_input``: nav/pose + gyro/imu; odom alone; odom for the position, gyro/imu for the attitude."""

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec.world_frame("expected frame id of fps/target, nav/pose and odom"),
    ParameterSpec.body_frame(
        "expected frame id of gyro/imu and child frame id of odom; frame id of cmt/target"
    ),
    ParameterSpec(
        "vehicle_input",
        "pose_imu",
        "where the vehicle state comes from: pose_imu (nav/pose position, gyro/imu attitude and rates), "
        "odometry (odom, nav_msgs/Odometry: pose and twist), odometry_imu (odom position, gyro/imu attitude)",
        choices=VEHICLE_INPUTS,
        read_only=True,
    ),
    ParameterSpec(
        "world_convention",
        "enu",
        "convention of the vehicle inputs' world frame: enu (z up, used as is) or ned (converted to z up)",
        choices=WORLD_CONVENTIONS,
        read_only=True,
    ),
    ParameterSpec(
        "body_convention",
        "flu",
        "convention of the vehicle inputs' body frame: flu (z up, used as is) or frd (converted to z up)",
        choices=BODY_CONVENTIONS,
        read_only=True,
    ),
    ParameterSpec(
        "correction_enabled",
        True,
        "[bool] apply eq. (2); false publishes P* = P (comparison run without correction)",
    ),
    ParameterSpec(
        "vehicle_state",
        "estimator",
        "how the vehicle pose at a target's stamp is obtained: estimator (fused, predicted, weighted) or "
        "interpolate (raw samples paired at the stamp)",
        choices=("estimator", "interpolate"),
        read_only=True,
    ),
    ParameterSpec(
        "position_noise",
        0.0,
        "[m] std. dev. of the nav/pose fixes per axis as stated (PoseStamped carries no covariance): a "
        "prior of the noise the estimator learns from the fixes, left out while the data disagree by more "
        "than 3x (a warning names it); 0: nothing stated; estimator only",
        minimum=0.0,
        maximum=10.0,
        read_only=True,
    ),
    ParameterSpec(
        "sensor_preset",
        "",
        "sensor preset (config/sensors/<name>.yaml or a path): fix noise and estimator tuning from it",
        read_only=True,
    ),
    ParameterSpec(
        "blend_time",
        -1.0,
        "[s] time constant over which the estimator's jumps are blended into its output (-1: from the "
        "fix noise, see EstimatorConfig.for_sensors)",
        minimum=-1.0,
        maximum=1.0,
        read_only=True,
    ),
    ParameterSpec(
        "loop_safe_rate_tracker",
        False,
        "[bool] true on a vehicle the arm moves (a light ROV, arm_plant's free vehicle): the estimator's "
        "rate tracker kept within 1/latency of the IMU, else the correction rings through the arm's "
        "reaction and the late gyro (docs/world.md)",
        read_only=True,
    ),
    ParameterSpec(
        "engaged",
        True,
        "[bool] false holds the last published target (the arm stays put); true corrects again, "
        "ramped by ipk's limits",
    ),
    ParameterSpec(
        "sensor_timeout",
        0.2,
        "[s] nav/gyro data older than this relative to the target stamp is stale",
        minimum=1e-3,
        maximum=10.0,
    ),
    ParameterSpec(
        "max_extrapolation",
        0.05,
        "[s] how far past the newest nav/gyro sample the measurements may be extrapolated",
        minimum=0.0,
        maximum=1.0,
    ),
    ParameterSpec(
        "max_stamp_future",
        DEFAULT_MAX_FUTURE,
        "[s] an input whose header stamp is more than this ahead of the node's clock is refused",
        minimum=1e-3,
        maximum=60.0,
    ),
    ParameterSpec(
        "buffer_duration",
        2.0,
        "[s] history of nav/gyro samples kept for pairing",
        minimum=0.01,
        maximum=60.0,
        read_only=True,
    ),
    ParameterSpec(
        "target_mode",
        "position",
        "position: cmt/target's orientation is the identity; pose: the tool orientation R^T R_target [-]",
        choices=TARGET_MODES,
        read_only=True,
    ),
)

_STALE_FAILURES = (Failure.NO_DATA, Failure.STALE)
_REPAIR = "repaired|"


class Cmt(Node):
    """Corrects each program point for the vehicle's measured displacement."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("cmt", **node_kwargs)
        p = declare_parameters(self, PARAMETERS, on_change=self._on_parameters)
        self.correction_enabled = p.bool("correction_enabled")
        self.engaged = p.bool("engaged")
        self._held: np.ndarray | None = None
        self.pose_mode = p.str("target_mode") == "pose"
        self._tool = IDENTITY_QUATERNION
        """The current fps/target's world tool orientation (x, y, z, w)."""
        self._held_orientation = IDENTITY_QUATERNION
        self._last_output_ns: int | None = None
        self.world_frame = p.str("world_frame")
        self.body_frame = p.str("body_frame")
        self.sync = SensorSync(
            max_extrapolation=p.float("max_extrapolation"),
            timeout=p.float("sensor_timeout"),
            history=p.float("buffer_duration"),
        )
        self.counts = {
            "targets": 0,
            "published": 0,
            "not corrected": 0,
            "rejected input": 0,
            "repaired input": 0,
            "gated samples": 0,
        }
        self.use_estimator = p.str("vehicle_state") == "estimator"
        self.estimator, self._fix_variance = estimator_from_parameters(p)
        preset = p.str("sensor_preset")
        self._fix_source = (
            f"parameter sensor_preset ({preset}) position_noise" if preset else "parameter position_noise"
        )
        self.law = CorrectionLaw()
        """The correction law (core/correction/law.py): eq. (2) weighted by the estimate's certainty."""
        self._horizon_max = 0.0
        self._fix_stds: collections.deque[tuple[int, float]] = collections.deque()
        """(fix stamp [ns], position std [m] right after the fix) of the fused fixes, ~2 s of them."""
        self._last_std = (0.0, 0.0)
        self._first_fix_ns: int | None = None
        """Node clock [ns] of the first fix the estimator fused (READY_DEADLINE runs from it)."""
        self._deadline_warned = False
        self.noise_watch = DisagreementWatch()
        """Stated noise figures against the learned ones (warned about once each)."""
        self._stated: dict[str, tuple[str, float]] = {}
        """Per quantity (fix, attitude, rate) where its stated variance came from and the variance
        (the largest axis's) [m^2], [rad^2], [rad^2/s^2]; 0: nothing stated."""
        self.faults = FaultLog(self.get_logger().warning, throttle=THROTTLE_S)
        """Every warning this node logs goes through here (throttled per topic, field and kind)."""
        self._last_ages: dict[str, float | None] = {"position": None, "attitude": None}
        self._last_modes = ""
        self.vehicle_input = p.str("vehicle_input")
        self.convention = FrameConvention(p.str("world_convention"), p.str("body_convention"))
        self._previous_velocity: tuple[int, Vector3] | None = None
        """(stamp [ns], world velocity [m/s]) of the last odom sample, for its acceleration."""
        self._publisher = self.create_publisher(PoseStamped, "cmt/target", COMMAND_QOS)
        self._target_sub = self.create_subscription(PoseStamped, "fps/target", self._on_target, SENSOR_QOS)
        # Resolved names, kept: they name the inputs in every message, and in a composed process
        # the subscriptions may be served in-process with their DDS readers destroyed.
        self._target_topic = self._target_sub.topic_name
        if self.vehicle_input == "pose_imu":
            self._nav_topic = self.create_subscription(
                PoseStamped, "nav/pose", self._on_nav, SENSOR_QOS
            ).topic_name
        else:
            self._nav_topic = self.create_subscription(
                Odometry, "odom", self._on_odometry, SENSOR_QOS
            ).topic_name
        if self.vehicle_input == "odometry":
            self._gyro_topic = self._nav_topic  # the attitude comes from odom too
        else:
            self._gyro_topic = self.create_subscription(Imu, "gyro/imu", self._on_gyro, SENSOR_QOS).topic_name
        self._effector: tuple[int, Vector3, Quaternion4, int] | None = None
        """The newest ipk/effector_pose: (stamp [ns], body-frame position [m], orientation, received
        on the node clock [ns])."""
        self._hold: tuple[np.ndarray, Quaternion4] | None = None
        """While holding: the latched world position [m] and tool orientation of the effector."""
        self._effector_topic = self.create_subscription(
            PoseStamped, "ipk/effector_pose", self._on_effector, SENSOR_QOS
        ).topic_name
        self.create_service(Trigger, "cmt/hold", self._on_hold)
        self.create_service(Trigger, "cmt/release", self._on_release)
        self.create_service(Trigger, "cmt/resume", self._on_resume)
        self._topics = {"position": self._nav_topic, "attitude": self._gyro_topic}
        max_future = p.float("max_stamp_future")
        self.stamp_checks = {
            topic: StampCheck(topic, max_future)
            for topic in (self._target_topic, self._nav_topic, self._gyro_topic)
        }
        self.status = StatusReporter(self, self._status_values)
        waiting = f"waiting for {self._target_topic}"
        self.state = InputState(self.status, self.faults, FAULT_WINDOW, DiagnosticStatus.STALE, waiting)
        self.state.refresh()
        self.create_timer(STATUS_CHECK_PERIOD, self.state.refresh)
        self.get_logger().info(
            f"correcting {self._target_topic} -> {self._publisher.topic_name} "
            f"(correction {'enabled' if self.correction_enabled else 'disabled'})"
        )

    def _on_parameters(self, changed: ParameterValues) -> None:
        if "correction_enabled" in changed:
            self.correction_enabled = changed.bool("correction_enabled")
        if "engaged" in changed:
            self.engaged = changed.bool("engaged")
            state = "engaged: correcting" if self.engaged else "disengaged: holding the last target"
            self.get_logger().info(state)
        if "sensor_timeout" in changed:
            self.sync.timeout = changed.float("sensor_timeout")
        if "max_extrapolation" in changed:
            self.sync.max_extrapolation = changed.float("max_extrapolation")
        if "max_stamp_future" in changed:
            for check in self.stamp_checks.values():
                check.max_future = changed.float("max_stamp_future")

    # -- input --------------------------------------------------------------------------------

    def _reject(self, topic: str, kind: str, text: str) -> None:
        self.counts["rejected input"] += 1
        self.state.reject(topic, kind, text)

    def _admit(
        self,
        topic: str,
        msg: PoseStamped | Imu,
        frame: str,
        quaternion: np.ndarray,
        field: str,
        extra: FieldProblem | None = None,
    ) -> np.ndarray | None:
        """The unit orientation of an admissible message; None if refused (warning logged)."""
        problem = frame_problem(msg.header.frame_id, frame) or non_finite_problem(msg)
        if problem is not None:
            self._reject(topic, problem.field, problem.text(topic))
            return None
        orientation = orientation_check(quaternion, field)
        if orientation.quaternion is None:
            assert orientation.problem is not None
            self._reject(topic, f"{field} quaternion", orientation.problem.text(topic))
            return None
        if extra is not None:
            self._reject(topic, extra.field, extra.text(topic))
            return None
        verdict = self.stamp_checks[topic].check(stamp_to_ns(msg.header.stamp), self._now_ns())
        if verdict is not None:
            self._reject(topic, f"header.stamp {verdict.fault.name}", verdict.text)
            return None
        if orientation.problem is not None:
            self.counts["repaired input"] += 1
            self.faults.warn(f"{_REPAIR}{topic}|{field}", f"{orientation.problem.text(topic)}: used")
        return orientation.quaternion

    def _now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    def _on_nav(self, msg: PoseStamped) -> None:
        topic = self._nav_topic
        pose = pose_from_msg(msg)
        if self._admit(topic, msg, self.world_frame, pose.quaternion, "pose.orientation") is None:
            return
        x, y, z = pose.position.tolist()
        self._add_position(topic, pose.stamp_ns, self.convention.world_vector((x, y, z)), None)

    def _add_position(self, topic: str, stamp_ns: int, position: Vector3, variance: Vector3 | None) -> None:
        """A position fix of C (z-up world) into the estimator or the pairing buffer; ``variance``
        None: the ``position_noise`` / ``sensor_preset`` one."""
        if self.use_estimator:
            if variance is None:
                self._stated["fix"] = (self._fix_source, self._fix_variance)
            else:
                self._stated["fix"] = (f"{topic} pose.covariance", max(variance))
            fix = self.estimator.add_fix(
                stamp_ns, position, self._fix_variance if variance is None else variance
            )
            if fix.accepted:
                if self._first_fix_ns is None:
                    self._first_fix_ns = self._now_ns()
                self._track_settling(stamp_ns)
            self._estimated(topic, fix)
            return
        admission = self.sync.add_position(stamp_ns, np.array(position))
        if not admission.accepted:
            self._reject(topic, "header.stamp buffer", f"{topic}: field header.stamp: {admission.reason}")

    def _on_odometry(self, msg: Odometry) -> None:
        """odom: the position always; with ``vehicle_input`` odometry also the attitude, the body
        rates and, from the change of the twist's velocity, the acceleration (Odometry has none)."""
        topic = self._nav_topic
        odom = odometry_from_msg(msg)
        child = frame_problem(odom.child_frame_id, self.body_frame)
        extra = None if child is None else FieldProblem("child_frame_id", child.value, child.reason)
        quaternion = self._admit(
            topic, msg, self.world_frame, odom.quaternion, "pose.pose.orientation", extra
        )
        if quaternion is None:
            return
        c, stamp = self.convention, odom.stamp_ns
        px, py, pz = odom.position.tolist()
        vx, vy, vz = odom.position_variance.tolist()
        known = vx > 0.0 and vy > 0.0 and vz > 0.0
        variance = c.world_variances((vx, vy, vz)) if known else None
        if self.vehicle_input == "odometry":
            q, rates = self._attitude(quaternion, odom.angular_velocity)
            if self.use_estimator:
                lx, ly, lz = odom.linear_velocity.tolist()
                velocity = quaternion_rotate(q, c.body_vector((lx, ly, lz)))
                force, force_variance = self._odometry_force(
                    stamp, q, velocity, odom.linear_velocity_variance
                )
                ox, oy, oz = odom.orientation_variance.tolist()
                ax, ay, az = odom.angular_velocity_variance.tolist()
                self._stated["attitude"] = (f"{topic} pose.covariance (orientation)", max(ox, oy, oz, 0.0))
                self._stated["rate"] = (f"{topic} twist.covariance (angular)", max(ax, ay, az, 0.0))
                added = self.estimator.add_imu(
                    stamp, q, _variances((ox, oy, oz)), rates, _variances((ax, ay, az)), force, force_variance
                )
                self._estimated(topic, added)
            else:
                self._add_attitude(topic, stamp, q, rates)
        self._add_position(topic, stamp, c.world_vector((px, py, pz)), variance)

    def _odometry_force(
        self, stamp_ns: int, q: Quaternion4, velocity: Vector3, velocity_variance: np.ndarray
    ) -> tuple[Vector3, float]:
        """The specific force (body) an accelerometer would have read, from the change of the
        world velocity since the last odom sample, and its variance [m^2/s^4]; the first sample
        (or one after a gap of more than ``sensor_timeout``) gets none (ODOMETRY_FIRST_VARIANCE)."""
        previous, self._previous_velocity = self._previous_velocity, (stamp_ns, velocity)
        dt = 0.0 if previous is None else (stamp_ns - previous[0]) / NS_PER_S
        timeout = self.sync.timeout if self.sync.timeout is not None else math.inf
        if previous is None or not 0.0 < dt <= timeout:
            acceleration, variance = (0.0, 0.0, 0.0), ODOMETRY_FIRST_VARIANCE
        else:
            pv = previous[1]
            acceleration = (
                (velocity[0] - pv[0]) / dt,
                (velocity[1] - pv[1]) / dt,
                (velocity[2] - pv[2]) / dt,
            )
            variance = max(2.0 * float(np.max(velocity_variance)) / (dt * dt), EXACT_VARIANCE)
        gravity = self.estimator.config.gravity
        force = quaternion_rotate_inverse(q, (acceleration[0], acceleration[1], acceleration[2] + gravity))
        return force, variance

    def _on_gyro(self, msg: Imu) -> None:
        topic = self._gyro_topic
        imu = imu_from_msg(msg)
        extra = None
        if imu.orientation_covariance[0] == -1.0:
            extra = FieldProblem("orientation_covariance[0]", "-1.0", "orientation not provided")
        quaternion = self._admit(topic, msg, self.body_frame, imu.quaternion, "orientation", extra)
        if quaternion is None:
            return
        c = self.convention
        q, rates = self._attitude(quaternion, imu.angular_velocity)
        if self.use_estimator:
            fx, fy, fz = imu.linear_acceleration.tolist()
            self._stated["attitude"] = (
                f"{topic} orientation_covariance",
                max(float(np.max(_diagonal(imu.orientation_covariance))), 0.0),
            )
            self._stated["rate"] = (
                f"{topic} angular_velocity_covariance",
                max(float(np.max(_diagonal(imu.angular_velocity_covariance))), 0.0),
            )
            estimated = self.estimator.add_imu(
                imu.stamp_ns,
                q,
                _diagonal(imu.orientation_covariance),
                rates,
                _diagonal(imu.angular_velocity_covariance),
                c.body_vector((fx, fy, fz)),
                _diagonal(imu.linear_acceleration_covariance),
            )
            self._estimated(topic, estimated)
            return
        self._add_attitude(topic, imu.stamp_ns, q, rates)

    def _attitude(self, quaternion: np.ndarray, angular_velocity: np.ndarray) -> tuple[Quaternion4, Vector3]:
        """An input's orientation and body rates in this node's frames (``convention``)."""
        c = self.convention
        qx, qy, qz, qw = quaternion.tolist()
        wx, wy, wz = angular_velocity.tolist()
        return c.orientation((qx, qy, qz, qw)), c.body_vector((wx, wy, wz))

    def _add_attitude(self, topic: str, stamp_ns: int, q: Quaternion4, rates: Vector3) -> None:
        """An attitude sample for the raw pairing; one the buffer refuses is warned about."""
        admission = self.sync.add_attitude(stamp_ns, np.array(q), np.array(rates))
        if not admission.accepted:
            self._reject(topic, "header.stamp buffer", f"{topic}: field header.stamp: {admission.reason}")

    def _on_target(self, msg: PoseStamped) -> None:
        try:
            self._handle_target(msg)
        finally:  # counted once handled, whatever the outcome: the status shows targets against published
            self.counts["targets"] += 1

    def _handle_target(self, msg: PoseStamped) -> None:
        topic = self._target_topic
        target = pose_from_msg(msg)
        tool = self._admit(topic, msg, self.world_frame, target.quaternion, "pose.orientation")
        if tool is None:
            return
        self._tool = tool
        position = target.position
        if self._hold is not None:  # hold here: the latched world pose replaces the program's
            position = self._hold[0]
            self._tool = np.array(self._hold[1])
        if not self.engaged:
            if self._held is not None:
                self._publish(target.stamp_ns, self._held, "disengaged: holding the last target", held=True)
            else:
                self.state.set(DiagnosticStatus.WARN, "disengaged before any target: nothing to hold")
            return
        if not self.correction_enabled:
            self._publish(target.stamp_ns, position, "correction disabled: P* = P", vehicle=None)
            return
        vehicle = self._vehicle_at(target.stamp_ns, for_target=True)
        if not isinstance(vehicle, SyncResult):
            self._correct_estimated(target.stamp_ns, position, vehicle)
            return
        result = vehicle
        self._last_ages = {"position": result.position.age_s, "attitude": result.attitude.age_s}
        if result.estimate is None:
            self._not_corrected(target.stamp_ns, result.position, result.attitude)
            return
        corrected = correct(position, result.estimate.position, result.estimate.rotation())
        self._last_modes = (
            f"nav {result.estimate.position_mode.value}, gyro {result.estimate.attitude_mode.value}"
        )
        self._publish(target.stamp_ns, corrected, "correcting", vehicle=result.estimate.quaternion)

    # -- hold here ----------------------------------------------------------------------------

    def _on_effector(self, msg: PoseStamped) -> None:
        if msg.header.frame_id != self.body_frame or non_finite_problem(msg) is not None:
            self.faults.warn(
                f"{REJECTED}{self._effector_topic}|frame",
                f"{self._effector_topic}: frame {msg.header.frame_id!r} (expected {self.body_frame!r}) "
                "or a non-finite field: not used for hold",
            )
            return
        pose = pose_from_msg(msg)
        x, y, z = pose.position.tolist()
        qx, qy, qz, qw = pose.quaternion.tolist()
        self._effector = (pose.stamp_ns, (x, y, z), (qx, qy, qz, qw), self._now_ns())

    def _vehicle_at(self, stamp_ns: int, for_target: bool = False) -> VehicleState | SyncResult | None:
        """The vehicle at ``stamp_ns`` as ``vehicle_state`` says (the one place that chooses): the
        estimator's state (None before it is ready) or the pairing's result (its ``estimate`` None
        when a channel failed). ``for_target``: the estimator's blended output, which the targets'
        non-decreasing stamps advance; else its prediction, which changes nothing (a hold's older
        stamp would restart the blending)."""
        if not self.use_estimator:
            return self.sync.sample_at(stamp_ns)
        return self.estimator.output(stamp_ns) if for_target else self.estimator.estimate(stamp_ns)

    def _pose_of(self, vehicle: VehicleState | SyncResult | None) -> tuple[np.ndarray, Quaternion4] | None:
        """(position, orientation) of a :meth:`_vehicle_at` answer; None when it does not know the
        vehicle (refused by the same rules as a target's correction)."""
        if isinstance(vehicle, SyncResult):
            if vehicle.estimate is None:
                return None
            qx, qy, qz, qw = np.asarray(vehicle.estimate.quaternion, dtype=float).tolist()
            return np.asarray(vehicle.estimate.position, dtype=float), (qx, qy, qz, qw)
        if vehicle is None or self._unusable(vehicle):
            return None
        return np.asarray(vehicle.position), vehicle.quaternion

    def _unusable(self, state: VehicleState | None) -> str:
        """Why the estimator's ``state`` may not correct ("" when it may): none yet, or predicted
        further than ``sensor_timeout`` past its newest sample."""
        timeout = self.sync.timeout if self.sync.timeout is not None else math.inf
        if state is None:
            return "no fix and IMU sample yet"
        if state.horizon > timeout:
            return f"newest sample {state.horizon:.3f} s before the target (sensor_timeout {timeout:g} s)"
        return ""

    def _on_hold(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Latch the effector's current world pose as the target (the gripper stays put): its
        body-frame pose from the newest ipk/effector_pose (received within HOLD_MAX_AGE), the
        vehicle's at that pose's stamp."""
        effector = self._effector
        if effector is None:
            response.success, response.message = False, f"no {self._effector_topic} received: nothing to hold"
            return response
        age = (self._now_ns() - effector[3]) / NS_PER_S
        if age > HOLD_MAX_AGE:
            response.success = False
            response.message = (
                f"{self._effector_topic} is {age:.3f} s old (> {HOLD_MAX_AGE:g} s): not holding"
            )
            return response
        vehicle = self._pose_of(self._vehicle_at(effector[0]))
        if vehicle is None:
            response.success, response.message = (
                False,
                "vehicle state unknown at the effector's stamp: not holding",
            )
            return response
        position, q = vehicle
        world = position + np.asarray(quaternion_rotate(q, effector[1]))
        tool = quaternion_product(q, effector[2])
        self._hold = (world, tool)
        if not self.engaged:
            self.set_parameters([Parameter("engaged", value=True)])
        response.success = True
        where = ", ".join(f"{v:.4f}" for v in world.tolist())
        response.message = f"holding the effector at ({where}) m in {self.world_frame}"
        self.get_logger().info(response.message)
        return response

    def _on_release(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """End the hold without a jump: the arm stays where it is on the vehicle (disengaged)."""
        was_holding = self._hold is not None
        self._hold = None
        self.set_parameters([Parameter("engaged", value=False)])
        response.success = True
        response.message = (
            "released" if was_holding else "not holding"
        ) + ": the arm stays where it is on the vehicle (engaged false; engaged true resumes the program)"
        self.get_logger().info(response.message)
        return response

    def _on_resume(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """End the hold and correct fps/target again at once (``engaged`` true). Without a jump
        when fps/target is at the held point: in teleoperation after ``fps/teleop_engage``
        (the pilot's target restarts at the effector, which the hold kept there)."""
        was_holding = self._hold is not None
        self._hold = None
        if not self.engaged:
            self.set_parameters([Parameter("engaged", value=True)])
        response.success = True
        response.message = ("hold ended" if was_holding else "not holding") + ": correcting fps/target again"
        self.get_logger().info(response.message)
        return response

    def _estimated(self, topic: str, admission: EstimatorAdmission) -> None:
        """A sample the estimator refused: an outlier gated out is counted, anything else refused."""
        if admission.accepted or admission.reason == NO_IMU_YET:
            return  # a fix before the first IMU sample: nothing to fuse it with yet, not a fault
        if "gated" in admission.reason:
            self.counts["gated samples"] += 1
            self.faults.warn(
                f"gated|{topic}", f"{topic}: sample not used by the estimator: {admission.reason}"
            )
        else:
            self._reject(topic, "header.stamp estimator", f"{topic}: field header.stamp: {admission.reason}")

    def _track_settling(self, stamp_ns: int) -> None:
        state = self.estimator.estimate(stamp_ns)
        if state is None:
            return
        # on the fixes' own stamps: the filter's settling is a matter of the data it fused, not of when
        # they were delivered (a burst after a stall, a replay)
        if self._fix_stds and stamp_ns <= self._fix_stds[-1][0]:
            return  # a late fix: the newest state is still the one tracked
        self._fix_stds.append((stamp_ns, math.sqrt(sum(v * v for v in state.position_std))))
        while self._fix_stds and stamp_ns - self._fix_stds[0][0] > 2 * ESTIMATOR_SETTLE * NS_PER_S:
            self._fix_stds.popleft()

    def _settling(self) -> str:
        """Why the estimate is not settled yet ("" once it is): fixes for less than ESTIMATOR_SETTLE s,
        or its position std after a fix still falling by more than SETTLED_DROP per ESTIMATOR_SETTLE."""
        if not self._fix_stds:
            return "no fix fused yet"
        now, std_now = self._fix_stds[-1]
        window = ESTIMATOR_SETTLE * NS_PER_S
        older = [std for t, std in self._fix_stds if now - t >= window]
        if not older:
            return f"less than {ESTIMATOR_SETTLE:g} s of fixes"
        if std_now < (1.0 - SETTLED_DROP) * older[-1]:
            return f"position std {older[-1] * 1000:.1f} -> {std_now * 1000:.1f} mm in {ESTIMATOR_SETTLE:g} s"
        return ""

    def _unsettled(self) -> str:
        """What of the estimate is not settled yet ("" once all is): its std, the fixes' noise learned,
        the correction weight's ramp. A weight that only follows the noise does not count (ramping)."""
        reasons = []
        settling = self._settling()
        if settling:
            reasons.append(f"vehicle-state estimator settling: {settling}")
        fix = self.estimator.learned_noise().fix
        if fix is None or not fix.settled:
            samples = 0 if fix is None else fix.samples
            topic = self._nav_topic
            reasons.append(
                f"learning the noise of the {topic} fixes ({samples} of {SETTLED_FIX_SAMPLES} samples)"
            )
        weight = self.law.weight
        if weight.ramping():
            reasons.append(f"correction weight moving to {weight.target:.2f} (now {weight.weight:.2f})")
        return "; ".join(reasons)

    def _correct_estimated(self, stamp_ns: int, target: np.ndarray, state: VehicleState | None) -> None:
        """Eq. (2) with the estimator's vehicle ``state`` at the target stamp, weighted by its certainty."""
        why = self._unusable(state)
        if state is None or why:
            self.counts["not corrected"] += 1
            self.faults.warn(
                "not corrected|estimator",
                f"no cmt/target for the target stamped {stamp_ns / NS_PER_S:.3f} s: {self._nav_topic}, "
                f"{self._gyro_topic}: {why}",
            )
            self.state.set(DiagnosticStatus.STALE, f"vehicle state unknown ({why}): not correcting")
            return
        applied = self.law.apply(
            stamp_ns,
            target,
            np.asarray(state.position),
            matrix_from_quaternion(state.quaternion),
            state.position_std,
            state.attitude_std,
        )
        self._last_std = (
            math.sqrt(sum(v * v for v in state.position_std)),
            math.sqrt(sum(v * v for v in state.attitude_std)),
        )
        self._horizon_max = max(self._horizon_max, state.horizon)
        if applied.uncertain:
            message = (
                f"uncertain vehicle state: std {applied.sigma * 1000:.1f} mm against a correction of "
                f"{applied.correction * 1000:.1f} mm: correction weighted {applied.weight:.2f}"
            )
            self._publish(stamp_ns, applied.target, message, DiagnosticStatus.WARN, vehicle=state.quaternion)
        else:
            self._publish(stamp_ns, applied.target, "correcting", vehicle=state.quaternion)

    # -- output -------------------------------------------------------------------------------

    def _not_corrected(self, stamp_ns: int, position: ChannelResult, attitude: ChannelResult) -> None:
        self.counts["not corrected"] += 1
        failing = [(self._topics[name], c) for name, c in (("position", position), ("attitude", attitude))]
        failing = [(topic, c) for topic, c in failing if not c.ok]
        parts = []
        for topic, c in failing:
            age = "no data" if c.age_s is None else f"age {c.age_s:.3f} s"
            parts.append(f"{topic} ({age}): {c.reason}")
        topics = ", ".join(topic for topic, _ in failing)
        self.faults.warn(
            f"not corrected|{topics}",
            f"no cmt/target for the target stamped {stamp_ns / NS_PER_S:.3f} s: {'; '.join(parts)}",
        )
        stale = any(c.failure in _STALE_FAILURES for _, c in failing)
        if stale:
            self.state.set(
                DiagnosticStatus.STALE,
                f"{topics} stale or missing (sensor_timeout {self.sync.timeout:g} s): not correcting, "
                "no cmt/target published",
            )
        else:
            self.state.set(DiagnosticStatus.WARN, f"{topics} not usable at the target stamp: not correcting")

    def _publish(
        self,
        stamp_ns: int,
        position: np.ndarray,
        message: str,
        level: bytes = DiagnosticStatus.OK,
        *,
        vehicle: ArrayLike | None = None,
        held: bool = False,
    ) -> None:
        """Publish P*; in pose mode with the tool orientation corrected by ``vehicle`` (None: uncorrected)."""
        orientation = IDENTITY_QUATERNION
        if self.pose_mode:
            if held:
                orientation = self._held_orientation
            elif vehicle is None:
                orientation = self._tool
            else:
                orientation = correct_orientation(vehicle, self._tool)
        try:
            out = pose_to_msg(stamp_ns, self.body_frame, position, orientation)
        except ValueError as exc:
            self.faults.warn("not finite|cmt/target", f"cmt/target not published: {exc}")
            self.state.set(DiagnosticStatus.ERROR, "corrected target not finite")
            return
        self._publisher.publish(out)
        self.counts["published"] += 1
        self._held = position
        self._held_orientation = orientation
        self._last_output_ns = self._now_ns()
        self.state.set(level, message)

    def _status_values(self) -> dict[str, str]:
        values = {k: str(v) for k, v in self.counts.items()}
        values["correction_enabled"] = str(self.correction_enabled)
        values["engaged"] = str(self.engaged)
        hold = self._hold
        values["hold"] = (
            "no" if hold is None else "world ({:.4f}, {:.4f}, {:.4f}) m".format(*hold[0].tolist())
        )
        values[READY_KEY] = ready_text(self._not_ready())
        for name, topic in self._topics.items():
            age = self._last_ages[name]
            values[f"{topic} age at last target"] = "none" if age is None else f"{age:.4f} s"
        if self.use_estimator:
            values["vehicle state"] = "estimator"
            values["estimate position std [m]"] = f"{self._last_std[0]:.6f}"
            values["estimate attitude std [rad]"] = f"{self._last_std[1]:.6f}"
            values["correction weight"] = f"{self.law.weight.weight:.4f}"
            values.update(self._noise_values())
            values["longest prediction since last status [s]"] = f"{self._horizon_max:.4f}"
            self._horizon_max = 0.0
        else:
            values["pairing"] = self._last_modes or "none yet"
        rejection = self.state.last_rejection()
        if rejection is not None:
            values["last rejected input"] = rejection
        return values

    def _noise_values(self) -> dict[str, str]:
        """The learned noise with its uncertainty and the stated figures, for the status; each stated
        figure that disagrees with the data (noise_learning.DisagreementWatch) warned about once."""
        learned = self.estimator.learned_noise()
        values = {"blend time [s]": f"{self.estimator.blend_time:.4f}"}
        now = self._now_ns()
        for name, unit, figure in (
            ("fix", "m", learned.fix),
            ("attitude", "rad", learned.attitude),
            ("rate", "rad/s", learned.rate),
            ("force", "m/s^2", learned.force),
        ):
            values[f"{name} noise learned [{unit}]"] = _learned_text(figure)
            if name not in self._stated:
                continue
            source, variance = self._stated[name]
            values[f"{name} noise stated [{unit}]"] = (
                f"{math.sqrt(variance):.6g} ({source})" if variance > 0.0 else f"none ({source})"
            )
            ratio = self.noise_watch.check(name, variance, figure, NOISE_RESOLUTION[name], now)
            if ratio and figure is not None:
                self.get_logger().warning(
                    f"{source} states a {name} noise of {math.sqrt(variance):.3g} {unit}, the data show "
                    f"{_learned_text(figure)} ({ratio:.1f}x apart): the learned figure is used"
                )
        return values

    def _not_ready(self) -> str | None:
        """Why the chain should not start yet (None: ready)."""
        last = self._last_output_ns
        if last is None or (self._now_ns() - last) / NS_PER_S > READY_AGE:
            return f"no cmt/target published in the last {READY_AGE:g} s ({self.state.message})"
        if not self.engaged:
            return "disengaged"
        if self.use_estimator and self.correction_enabled:
            unsettled = self._unsettled()
            if unsettled:
                first = self._first_fix_ns
                if first is None or (self._now_ns() - first) / NS_PER_S < READY_DEADLINE:
                    return unsettled
                if not self._deadline_warned:
                    self._deadline_warned = True
                    self.get_logger().warning(
                        f"ready {READY_DEADLINE:g} s after the first {self._nav_topic} fix with {unsettled}"
                    )
        if self._publisher.get_subscription_count() == 0:
            return "no subscriber on cmt/target"
        return None


def _variances(values: Vector3) -> Vector3:
    """Per-axis variances; unknown (<= 0) as 0, which the estimator learns (noise_learning.py)."""
    return (max(values[0], 0.0), max(values[1], 0.0), max(values[2], 0.0))


def _diagonal(covariance: np.ndarray) -> tuple[float, float, float]:
    """The per-axis variances of a row-major 3x3 covariance; unknown (<= 0) as 0 (learned)."""
    return (max(float(covariance[0]), 0.0), max(float(covariance[4]), 0.0), max(float(covariance[8]), 0.0))


def _learned_text(figure: Learned | None) -> str:
    """A learned std per axis with its uncertainty, for the status and the warnings."""
    if figure is None:
        return "learning (too few samples)"
    x, y, z = figure.std
    u = max(figure.uncertainty)
    settled = "" if figure.settled else ", settling"
    return f"{x:.3g} {y:.3g} {z:.3g} +- {u:.2g} ({figure.samples} samples{settled})"


def estimator_from_parameters(values: ParameterValues) -> tuple[VehicleEstimator, float]:
    """The estimator and the fix variance [m^2] from ``sensor_preset`` or ``position_noise``."""
    preset = values.str("sensor_preset")
    if preset:
        try:
            sensors = load_sensor_preset(preset, config_dir())
        except (SensorParameterError, OSError, ValueError) as exc:
            raise ParameterError(f"parameter 'sensor_preset' = {preset!r}: {exc}") from None
    else:
        sensors = SensorParameters(position_noise=values.float("position_noise"))
    variance = sensors.position_noise**2  # 0: nothing stated, the estimator learns it
    blend = values.float("blend_time")
    changes: dict[str, float] = {"blend_time": blend} if blend >= 0.0 else {}
    if values.bool("loop_safe_rate_tracker"):
        changes["angular_jerk_psd"] = loop_safe_angular_jerk_psd(sensors, EstimatorConfig().angular_jerk_psd)
    return VehicleEstimator(EstimatorConfig.for_sensors(sensors, **changes)), variance


main = node_main(Cmt, "cmt")


if __name__ == "__main__":
    main()
