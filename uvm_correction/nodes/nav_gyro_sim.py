"""``nav_gyro_sim``: the navigation system and gyros (NS+H of the paper's Fig. 3), simulated.

Evaluates the vehicle's motion law (:class:`~uvm_correction.core.vehicle.motion.VehicleMotion`,
one sine series per coordinate, the paper's section 4 law by default) at the
scenario time ``t = stamp - start_time`` and publishes:

``nav/pose`` (PoseStamped, ``world_frame``, SENSOR QoS, ``nav_rate``)
    position = measured offset Pc of the vehicle centre C [m]. The orientation
    is the identity quaternion: in the paper the correction takes the attitude
    from the gyros, not from the navigation system, so ``cmt`` ignores it.
``gyro/imu`` (Imu, ``body_frame``, SENSOR QoS, ``gyro_rate``)
    orientation = measured R of eq. (4) (body to world) as (x, y, z, w);
    angular_velocity = body rates [rad/s]; linear_acceleration = specific
    force in the body frame, ``R^T (a - g)`` with ``g = (0, 0, -gravity)``
    (what an accelerometer reads: ``+gravity`` on body Z at rest) [m/s^2].
``truth/vehicle_pose`` (PoseStamped, ``world_frame``) and ``truth/imu`` (Imu, ``body_frame``)
    the same quantities without noise or latency, at ``truth_rate``, for the plant.
``status`` (DiagnosticArray, STATE QoS): 1 Hz and on change; its values count the
    messages published per topic (``<topic> published``). The totals are logged at
    shutdown (``published at shutdown: <topic> <count>, ...``), so a recording can be
    checked for losses.

Measurement model: :class:`~uvm_correction.core.vehicle.sensor_model.SensorModel`,
the same as the offline simulator's, fed the truth at each stamp. Its
parameters are this node's parameters of the same names (``nav_rate``,
``gyro_rate``, ``position_noise``, ``attitude_noise``, ``rate_noise``,
``acceleration_noise``, the bias and drift terms, ``position_fix`` dvl_ins or
usbl with its outliers, ``latency`` and ``latency_jitter``, ``nav_latency`` /
``gyro_latency`` (-1: ``latency``), ``seed``; units in
:class:`~uvm_correction.core.vehicle.sensor_model.SensorParameters`), or, with
``sensor_preset`` set (a name under ``config/sensors`` or a path), the preset's
values with this node's ``seed``. All off by default: the paper's perfect
sensors. A sample of measurement time t is stamped t and published at its
delivery time ``t + latency (+ jitter)``: each timer produces the sample of
``now - latency``, and a sample whose jitter puts it later is held until a
later tick of any of the node's timers. Truth is never noisy or late.

Covariances (row-major 3x3, diagonal): the variances the sensor model reports
for each sample (the white noise's; :data:`EXACT_VARIANCE` 1e-12 for a
noise-free quantity, because an all-zero covariance means "unknown" in
``sensor_msgs/Imu``); biases, drift and outliers are not in them, as a real
device does not know them.

Time origin: ``start_time`` [s] of ROS time; 0 means the node's clock at
start-up (or the first non-zero clock reading, with ``use_sim_time`` before
``/clock`` arrives). Before ``t = 0`` the motion law is evaluated at negative t
(the vehicle was already drifting). All stamps come from the node's clock.

With ``follow_program_start`` (and ``start_time`` 0) the origin is the
program's t = 0 that ``fps`` announces on ``fps/program_start`` once the chain
is ready. Until then the vehicle rests at the motion law's pose of
``t = -motion_lead`` (zero rates, the accelerometer reads gravity only); from
``t = -motion_lead`` it joins the law smoothly, position, velocity and
acceleration continuous (:func:`~uvm_correction.core.vehicle.motion.started_sample`:
a velocity step would be an impulse no accelerometer measures), and follows it
exactly from t = 0. With fps's ``start_margin`` equal to ``motion_lead`` the
start is the moment it is announced, so the pose never jumps and the arm and
the estimator have ``motion_lead`` seconds to take up the drift. The 2 s default keeps the
start's jerk small: a jerk of x over the lead grows as 1 / lead^3, and an estimator that
predicts 0.1 s ahead across t = 0 (latency 0.1 s) missed by 1.1 mm with a 1 s lead.
The status is ``ready: yes`` once the clock runs and ``nav/pose`` and ``gyro/imu`` have subscribers.

Truth source (``truth_source``)
    ``motion`` (default): the motion law above, and this node publishes ``truth/*``.
    ``topics``: the vehicle is simulated elsewhere (``arm_plant`` with ``engine: mujoco`` and
    ``vehicle: free`` publishes ``truth/vehicle_pose`` and ``truth/imu``); this node subscribes to
    them (SENSOR QoS, ``world_frame`` / ``body_frame``, in the paper's body axes), brings them to
    each sample's stamp (interpolated, or extrapolated from the newest two up to
    ``truth_max_extrapolation``) and passes them through the same sensor model. It publishes no
    truth of its own, and nothing before the first truth arrives; a truth message with a wrong
    frame, a NaN or a bad quaternion is dropped with a throttled warning naming topic and field,
    and a stamp with no truth near enough is skipped (the status says WARN and why). The
    motion-law parameters, ``start_time`` and ``follow_program_start`` are then unused.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from numpy.typing import NDArray
from rclpy.node import Node
from sensor_msgs.msg import Imu
from std_msgs.msg import Header

from uvm_correction.core.drives.plant import PointHistory, PoseHistory
from uvm_correction.core.rotation import (
    angles_from_quaternion,
    angular_velocity_body,
    quaternion_from_angles,
    quaternion_product,
    quaternion_rotate_inverse,
    rotation_matrix,
)
from uvm_correction.core.vehicle.motion import AXES, SineSeries, SineTerm, VehicleMotion, started_sample
from uvm_correction.core.vehicle.sensor_model import (
    SensorModel,
    SensorParameterError,
    SensorParameters,
    load_sensor_preset,
)
from uvm_correction.paths import config_dir
from uvm_correction.ros.conversions import (
    IDENTITY_QUATERNION,
    NS_PER_S,
    FieldProblem,
    frame_problem,
    imu_from_msg,
    imu_to_msg,
    non_finite_problem,
    odometry_to_msg,
    orientation_check,
    pose_from_msg,
    pose_to_msg,
    time_origin_ns,
)
from uvm_correction.ros.params import ParameterError, ParameterSpec, ParameterValues, declare_parameters
from uvm_correction.ros.qos import LATCHED_QOS, SENSOR_QOS
from uvm_correction.ros.readiness import PROGRAM_START_TOPIC, READY_KEY, ready_text
from uvm_correction.ros.runtime import node_main
from uvm_correction.ros.status import StatusReporter, log_published_at_shutdown

FloatArray = NDArray[np.float64]

EXACT_VARIANCE = 1e-12
"""Diagonal variance published for a noise-free quantity (all zeros would mean "unknown")."""

TRUTH_SOURCES = ("motion", "topics")
"""``truth_source``: this node's motion law, or the truth/* topics of a simulated vehicle (module text)."""
TRUTH_POSE_TOPIC, TRUTH_IMU_TOPIC = "truth/vehicle_pose", "truth/imu"
TRUTH_WARN_THROTTLE = 1.0
"""[s] least interval between two warnings about the truth topics."""

BODY_AXES = ("paper", "flu")
"""``body_axes``: the paper's right-forward-up body frame, or REP 103's forward-left-up."""

_AXIS_UNITS = {"x": "m", "y": "m", "z": "m", "alpha": "rad", "beta": "rad", "gamma": "rad"}


def _motion_specs() -> list[ParameterSpec]:
    paper = VehicleMotion.paper()
    specs: list[ParameterSpec] = []
    for axis, series in zip(AXES, paper.series(), strict=True):
        unit = _AXIS_UNITS[axis]
        prefix = f"motion.{axis}"
        what = f"{axis} = offset + sum(amplitude sin(angular_frequency t + phase))"
        lists = (
            ("amplitudes", [t.amplitude for t in series.terms], f"[{unit}] amplitudes of {what}"),
            (
                "angular_frequencies",
                [t.angular_frequency for t in series.terms],
                f"[rad/s] angular frequencies of {what}; one per amplitude",
            ),
            (
                "phases",
                [t.phase for t in series.terms],
                f"[rad] phases of {what}; one per amplitude, or empty for all 0",
            ),
        )
        specs += [
            ParameterSpec(f"{prefix}.{name}", default, text, read_only=True, list_type="float")
            for name, default, text in lists
        ]
        specs.append(
            ParameterSpec(
                f"{prefix}.offset", series.offset, f"[{unit}] constant offset of {what}", read_only=True
            )
        )
    return specs


PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec.world_frame("frame id of nav/pose, odom and truth/vehicle_pose"),
    ParameterSpec.body_frame("frame id of gyro/imu and truth/imu; child frame id of odom"),
    ParameterSpec(
        "nav_rate", 50.0, "[Hz] nav/pose publication rate", minimum=0.1, maximum=2000.0, read_only=True
    ),
    ParameterSpec(
        "gyro_rate", 200.0, "[Hz] gyro/imu publication rate", minimum=0.1, maximum=2000.0, read_only=True
    ),
    ParameterSpec(
        "truth_rate",
        200.0,
        "[Hz] truth/vehicle_pose and truth/imu publication rate",
        minimum=0.1,
        maximum=2000.0,
        read_only=True,
    ),
    ParameterSpec(
        "truth_source",
        "motion",
        "where the true vehicle state comes from: motion (this node's motion law; it publishes truth/*) "
        "or topics (truth/vehicle_pose and truth/imu of a simulated vehicle, e.g. arm_plant's free "
        "vehicle, sampled through the sensor model) [-]",
        choices=TRUTH_SOURCES,
        read_only=True,
    ),
    ParameterSpec(
        "truth_max_extrapolation",
        0.05,
        "[s] truth_source topics: a sample stamped further past the newest truth is skipped",
        minimum=1e-3,
        maximum=1.0,
        read_only=True,
    ),
    ParameterSpec(
        "start_time",
        0.0,
        "[s] ROS time of the scenario's t = 0 (0: the node's start)",
        minimum=0.0,
        read_only=True,
    ),
    ParameterSpec(
        "follow_program_start",
        False,
        "[bool] with start_time 0: t = 0 is the program start announced on fps/program_start; the vehicle "
        "rests until motion_lead before it",
        read_only=True,
    ),
    ParameterSpec(
        "motion_lead",
        2.0,
        "[s] with follow_program_start: the vehicle starts moving this long before the program's t = 0",
        minimum=0.0,
        maximum=60.0,
        read_only=True,
    ),
    ParameterSpec(
        "body_axes",
        "paper",
        "body frame axes of every body quantity: paper (right-forward-up) or flu (forward-left-up, REP 103)",
        choices=BODY_AXES,
        read_only=True,
    ),
    ParameterSpec(
        "publish_odometry",
        False,
        "[bool] also publish odom (nav_msgs/Odometry) at nav_rate: the nav/pose fix as position, the exact "
        "attitude and twist (a navigation solution's attitude is far better than its position)",
        read_only=True,
    ),
    ParameterSpec(
        "position_noise",
        0.0,
        "[m] std. dev. of the nav position noise per axis",
        minimum=0.0,
        maximum=10.0,
        read_only=True,
    ),
    ParameterSpec(
        "attitude_noise",
        0.0,
        "[rad] std. dev. of the gyro angle noise per angle",
        minimum=0.0,
        maximum=1.0,
        read_only=True,
    ),
    ParameterSpec(
        "rate_noise",
        0.0,
        "[rad/s] std. dev. of the gyro body-rate noise per axis",
        minimum=0.0,
        maximum=10.0,
        read_only=True,
    ),
    ParameterSpec(
        "latency",
        0.0,
        "[s] measurement delay: the sample of time t is published at t + latency, stamped t",
        minimum=0.0,
        maximum=10.0,
        read_only=True,
    ),
    ParameterSpec("seed", 1, "[-] seed of the measurement noise", minimum=0, read_only=True),
    ParameterSpec(
        "sensor_preset",
        "",
        "sensor preset (config/sensors/<name>.yaml or a path) replacing the sensor parameters but seed; "
        "empty: this node's parameters",
        read_only=True,
    ),
    *(
        ParameterSpec(name, default, description, minimum=0.0, read_only=True)
        for name, default, description in (
            ("acceleration_noise", 0.0, "[m/s^2] std. dev. of the specific-force noise per body axis"),
            ("gyro_bias", 0.0, "[rad/s] std. dev. of the gyro turn-on bias per axis"),
            ("gyro_bias_walk", 0.0, "[rad/s/sqrt(s)] gyro bias random walk"),
            ("accel_bias", 0.0, "[m/s^2] std. dev. of the accelerometer turn-on bias per axis"),
            ("accel_bias_walk", 0.0, "[m/s^2/sqrt(s)] accelerometer bias random walk"),
            ("position_drift_walk", 0.0, "[m/sqrt(s)] dvl_ins fixes: random-walk drift"),
            ("outlier_probability", 0.0, "[-] usbl fixes: probability of an outlier per fix"),
            ("outlier_magnitude", 0.0, "[m] usbl fixes: size of an outlier"),
            ("latency_jitter", 0.0, "[s] std. dev. of each sample's delivery delay"),
        )
    ),
    ParameterSpec(
        "position_fix",
        "dvl_ins",
        "kind of position fix: dvl_ins (smooth, drifting) or usbl (absolute, outliers)",
        choices=("dvl_ins", "usbl"),
        read_only=True,
    ),
    ParameterSpec(
        "nav_latency",
        -1.0,
        "[s] nav/pose's own delay (-1: latency)",
        minimum=-1.0,
        maximum=10.0,
        read_only=True,
    ),
    ParameterSpec(
        "gyro_latency",
        -1.0,
        "[s] gyro/imu's own delay (-1: latency)",
        minimum=-1.0,
        maximum=10.0,
        read_only=True,
    ),
    ParameterSpec(
        "gravity",
        9.81,
        "[m/s^2] gravity magnitude in the specific force",
        minimum=0.0,
        maximum=100.0,
        read_only=True,
    ),
    *_motion_specs(),
)


# --------------------------------------------------------------------------------------------
# Small pure functions.
# --------------------------------------------------------------------------------------------


def motion_from_parameters(values: ParameterValues) -> VehicleMotion:
    """The motion law from the ``motion.<axis>.*`` parameters; ParameterError on mismatched lists."""
    series: dict[str, SineSeries] = {}
    for axis in AXES:
        prefix = f"motion.{axis}"
        axis_values = values.section(f"{prefix}.")
        amplitudes = axis_values.floats("amplitudes")
        frequencies = axis_values.floats("angular_frequencies")
        phases = axis_values.floats("phases")
        if not phases:
            phases = [0.0] * len(amplitudes)
        if not (len(amplitudes) == len(frequencies) == len(phases)):
            raise ParameterError(
                f"parameters '{prefix}.amplitudes' ({len(amplitudes)}), '{prefix}.angular_frequencies' "
                f"({len(frequencies)}) and '{prefix}.phases' ({len(phases)}) must have the same length "
                "(phases may be empty)"
            )
        terms = tuple(SineTerm(a, w, p) for a, w, p in zip(amplitudes, frequencies, phases, strict=True))
        series[axis] = SineSeries(offset=axis_values.float("offset"), terms=terms)
    return VehicleMotion(**series)


def specific_force_body(rotation: FloatArray, acceleration_world: FloatArray, gravity: float) -> FloatArray:
    """Accelerometer reading ``R^T (a - g)``, ``g = (0, 0, -gravity)`` [m/s^2], in the body frame."""
    return np.asarray(rotation).T @ (np.asarray(acceleration_world) + np.array([0.0, 0.0, gravity]))


def sensors_from_parameters(values: ParameterValues) -> SensorParameters:
    """The sensor model's parameters: the preset's (with this node's seed) or this node's own."""
    preset = values.str("sensor_preset")
    try:
        if preset:
            return dataclasses.replace(load_sensor_preset(preset, config_dir()), seed=values.int("seed"))
        mapping = {name: values[name] for name in SensorParameters.names() if name in values}
        for name in ("nav_latency", "gyro_latency"):
            if values.float(name) < 0.0:
                mapping[name] = None
        return SensorParameters.from_mapping(mapping)
    except (SensorParameterError, OSError, ValueError) as exc:
        what = f"parameter 'sensor_preset' = {preset!r}" if preset else "sensor parameters"
        raise ParameterError(f"{what}: {exc}") from None


def variance_covariance(variance: tuple[float, float, float]) -> list[float]:
    """Row-major 3x3 diagonal covariance of per-axis variances (``EXACT_VARIANCE`` for 0)."""
    a, b, c = (v if v > 0.0 else EXACT_VARIANCE for v in variance)
    return [a, 0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, c]


def diagonal_covariance(std: float) -> FloatArray:
    """Row-major 3x3 diagonal covariance ``std**2`` (``EXACT_VARIANCE`` when std is 0)."""
    variance = std * std if std > 0.0 else EXACT_VARIANCE
    return np.diag([variance] * 3).reshape(-1)


class ExactReading(NamedTuple):
    """What the navigation system and the gyros would read at one stamp without noise."""

    position: FloatArray  # (3,) Pc in the world frame [m]
    angles: FloatArray  # (3,) (alpha, beta, gamma) [rad]
    quaternion: FloatArray  # (4,) of R (body to world), (x, y, z, w)
    rates: FloatArray  # (3,) body angular velocity [rad/s]
    force: FloatArray  # (3,) specific force in the body frame [m/s^2]
    velocity: FloatArray  # (3,) of C in the world frame [m/s]


def exact_reading(motion: VehicleMotion, t: float, gravity: float, *, lead: float = 0.0) -> ExactReading:
    """The noise-free readings at scenario time ``t`` [s] of the motion law, or with ``lead`` > 0 of
    the vehicle that rests until ``-lead`` and joins the law smoothly by t = 0
    (:func:`~uvm_correction.core.vehicle.motion.started_sample`)."""
    s = started_sample(motion, t, lead)
    angles = s.angles[0]
    alpha, beta, gamma = angles.tolist()  # floats: the rotation functions' plain-math path
    return ExactReading(
        position=s.position[0],
        angles=angles,
        quaternion=quaternion_from_angles(alpha, beta, gamma),
        rates=angular_velocity_body(angles, s.angle_rates[0]),
        force=specific_force_body(rotation_matrix(alpha, beta, gamma), s.acceleration[0], gravity),
        velocity=s.velocity[0],
    )


_FLU_FROM_PAPER = (0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5))
"""The forward-left-up body axes in the paper's right-forward-up ones: a quarter turn about z."""


def flu_reading(reading: ExactReading) -> ExactReading:
    """The same readings with the body frame forward-left-up (REP 103): ``R_flu = R Rz(pi/2)``,
    body vectors ``(y, -x, z)`` of the paper's; world quantities unchanged."""
    x, y, z, w = reading.quaternion.tolist()
    q = quaternion_product((x, y, z, w), _FLU_FROM_PAPER)

    def turned(v: FloatArray) -> FloatArray:
        return np.array([v[1], -v[0], v[2]])

    return reading._replace(quaternion=np.array(q), rates=turned(reading.rates), force=turned(reading.force))


# --------------------------------------------------------------------------------------------
# The node.
# --------------------------------------------------------------------------------------------


class NavGyroSim(Node):
    """Publishes simulated navigation and gyro measurements and the ground truth."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("nav_gyro_sim", **node_kwargs)
        p = declare_parameters(self, PARAMETERS)
        self.motion = motion_from_parameters(p)
        self.world_frame = p.str("world_frame")
        self.body_frame = p.str("body_frame")
        self._start_time = p.float("start_time")
        self._gravity = p.float("gravity")
        self.sensors = sensors_from_parameters(p)
        self._sensor_model = SensorModel(self.sensors)
        self._nav_delay_ns = round(self.sensors.nav_delay * NS_PER_S)
        self._gyro_delay_ns = round(self.sensors.gyro_delay * NS_PER_S)
        self._exact_cov = diagonal_covariance(0.0)
        self._due: list[tuple[int, int, Callable[[], None], str]] = []
        """Samples whose delivery time (jitter) is still ahead: (delivery, order, publish, topic)."""
        self._order = itertools.count()
        self.truth_source = p.str("truth_source")
        from_topics = self.truth_source == "topics"
        self._follow_start = p.bool("follow_program_start") and self._start_time <= 0.0 and not from_topics
        self._motion_lead = p.float("motion_lead")
        self.time_origin_ns: int | None = None
        if self._follow_start:
            self.create_subscription(Header, PROGRAM_START_TOPIC, self._on_program_start, LATCHED_QOS)
        else:
            self.time_origin_ns = time_origin_ns(self._start_time, self.get_clock().now().nanoseconds)
        self.counts = {"nav/pose": 0, "gyro/imu": 0}
        if not from_topics:
            self.counts.update({TRUTH_POSE_TOPIC: 0, TRUTH_IMU_TOPIC: 0})
        self._flu = p.str("body_axes") == "flu"
        self._odom_pub = None
        if p.bool("publish_odometry"):
            self._odom_pub = self.create_publisher(Odometry, "odom", SENSOR_QOS)
            self.counts["odom"] = 0
        self._last_reading: tuple[tuple[int, float], ExactReading] | None = None

        self._nav_pub = self.create_publisher(PoseStamped, "nav/pose", SENSOR_QOS)
        self._gyro_pub = self.create_publisher(Imu, "gyro/imu", SENSOR_QOS)
        self._truth_pose_pub: Any = None
        self._truth_imu_pub: Any = None
        self._truth_problem = ""
        """Why the newest sample could not be made from the truth topics ("" while it could)."""
        if from_topics:
            self._subscribe_truth(p.float("truth_max_extrapolation"))
        else:
            self._truth_pose_pub = self.create_publisher(PoseStamped, TRUTH_POSE_TOPIC, SENSOR_QOS)
            self._truth_imu_pub = self.create_publisher(Imu, TRUTH_IMU_TOPIC, SENSOR_QOS)
        self.status = StatusReporter(self, self._status_values)
        self._rates = {
            "nav_rate": self.sensors.nav_rate,
            "gyro_rate": self.sensors.gyro_rate,
            "truth_rate": p.float("truth_rate"),
        }
        self.create_timer(1.0 / self._rates["nav_rate"], self._on_nav_timer)
        self.create_timer(1.0 / self._rates["gyro_rate"], self._on_gyro_timer)
        if not from_topics:
            self.create_timer(1.0 / self._rates["truth_rate"], self._on_truth_timer)
        self.get_logger().info(
            f"publishing {self._nav_pub.topic_name} at {self._rates['nav_rate']:g} Hz, "
            f"{self._gyro_pub.topic_name} at {self._rates['gyro_rate']:g} Hz, truth at "
            f"{self._rates['truth_rate']:g} Hz; latency {self.sensors.nav_delay:g} / "
            f"{self.sensors.gyro_delay:g} s; sensor preset {p.str('sensor_preset') or 'none'}; "
            f"truth from {'the truth topics' if from_topics else 'the motion law'}"
        )

    # -- truth from topics (truth_source: topics) ---------------------------------------------

    def _subscribe_truth(self, max_extrapolation: float) -> None:
        self._truth_max_extrapolation = max_extrapolation
        self._truth_pose = PoseHistory(size=16, max_extrapolation=max_extrapolation)
        self._truth_rates = PointHistory(size=16, max_extrapolation=max_extrapolation)
        self._truth_force = PointHistory(size=16, max_extrapolation=max_extrapolation)
        self._truth_epoch_ns: int | None = None
        self.truth_refused = 0
        self._truth_pose_sub = self.create_subscription(
            PoseStamped, TRUTH_POSE_TOPIC, self._on_truth_pose, SENSOR_QOS
        )
        self._truth_imu_sub = self.create_subscription(Imu, TRUTH_IMU_TOPIC, self._on_truth_imu, SENSOR_QOS)

    def _truth_seconds(self, stamp_ns: int) -> float:
        """Seconds since the first truth stamp (small numbers keep the interpolation's resolution)."""
        if self._truth_epoch_ns is None:
            self._truth_epoch_ns = int(stamp_ns)
        return (int(stamp_ns) - self._truth_epoch_ns) / NS_PER_S

    def _refuse_truth(self, topic: str, problem: FieldProblem) -> None:
        self.truth_refused += 1
        self.get_logger().warning(
            f"rejected {problem.text(topic)}", throttle_duration_sec=TRUTH_WARN_THROTTLE
        )

    def _truth_admitted(self, topic: str, msg: Any, frame: str) -> bool:
        problem = frame_problem(msg.header.frame_id, frame) or non_finite_problem(msg)
        if problem is not None:
            self._refuse_truth(topic, problem)
            return False
        return True

    def _on_truth_pose(self, msg: PoseStamped) -> None:
        topic = self._truth_pose_sub.topic_name
        if not self._truth_admitted(topic, msg, self.world_frame):
            return
        pose = pose_from_msg(msg)
        check = orientation_check(pose.quaternion, "pose.orientation")
        if check.quaternion is None:
            assert check.problem is not None
            self._refuse_truth(topic, check.problem)
            return
        self._truth_pose.add(self._truth_seconds(pose.stamp_ns), pose.position, check.quaternion)

    def _on_truth_imu(self, msg: Imu) -> None:
        topic = self._truth_imu_sub.topic_name
        if not self._truth_admitted(topic, msg, self.body_frame):
            return
        imu = imu_from_msg(msg)
        t = self._truth_seconds(imu.stamp_ns)
        self._truth_rates.add(t, imu.angular_velocity)
        self._truth_force.add(t, imu.linear_acceleration)

    def _topic_reading(self, stamp_ns: int) -> ExactReading | None:
        """The truth topics brought to a stamp, in this node's body axes (None: no truth near it)."""
        t = self._truth_seconds(stamp_ns)
        bound = self._truth_max_extrapolation
        for name, history in (
            (self._truth_pose_sub.topic_name, self._truth_pose),
            (self._truth_imu_sub.topic_name, self._truth_rates),
        ):
            if not len(history):
                self._truth_problem = f"waiting for {name}"
                return None
            if t < history.earliest_time:  # before the first truth: never read backwards
                self._truth_problem = f"waiting for {name} (none yet at or before the stamp)"
                return None
            if t - history.latest_time > bound:
                self._truth_problem = f"{name} stale (none within truth_max_extrapolation of the stamp)"
                return None
        self._truth_problem = ""
        position, quaternion = self._truth_pose.at(t)
        angles = np.array([float(a) for a in angles_from_quaternion(quaternion)])
        reading = ExactReading(
            position=position,
            angles=angles,
            quaternion=quaternion,
            rates=self._truth_rates.at(t),
            force=self._truth_force.at(t),
            velocity=self._truth_pose.velocity(t),
        )
        return flu_reading(reading) if self._flu else reading

    # -- time ---------------------------------------------------------------------------------

    def scenario_time(self, stamp_ns: int) -> float:
        """t [s] of a stamp (-motion_lead, at rest, while the program start is not announced)."""
        if self.time_origin_ns is None:  # following the program start, not announced yet
            return -self._motion_lead
        t = (stamp_ns - self.time_origin_ns) / NS_PER_S
        return max(t, -self._motion_lead) if self._follow_start else t

    @property
    def _lead(self) -> float:
        """The smooth start's lead [s]: motion_lead when following the program start, else none."""
        return self._motion_lead if self._follow_start else 0.0

    def _on_program_start(self, msg: Header) -> None:
        origin = msg.stamp.sec * NS_PER_S + msg.stamp.nanosec
        if origin <= 0 or origin == self.time_origin_ns:
            return
        now = self.get_clock().now().nanoseconds
        before = self._position(now)
        moved = self.time_origin_ns is not None
        self.time_origin_ns = origin
        after = self._position(now)
        jump = 0.0 if before is None or after is None else float(np.linalg.norm(after - before))
        if moved or jump > 1e-3:
            self.get_logger().warning(
                f"program start {origin / NS_PER_S:.6f} s heard late or moved: the vehicle's position "
                f"jumps by {jump * 1000:.2f} mm"
            )
        self.get_logger().info(f"vehicle motion t = 0 at the program start, {origin / NS_PER_S:.6f} s")

    def _stamp(self, delay_ns: int) -> int | None:
        """Stamp of the sample to publish now (now - delay), or None before the clock runs."""
        now = self.get_clock().now().nanoseconds
        if self.time_origin_ns is None and not self._follow_start:
            self.time_origin_ns = time_origin_ns(self._start_time, now)
            if self.time_origin_ns is None:
                return None
        stamp = now - delay_ns
        return stamp if stamp > 0 else None

    def _reading(self, stamp_ns: int) -> ExactReading | None:
        """The exact readings at a stamp (None: no truth near it, truth_source topics). The last one is
        kept: under sim time the timers that fire on one clock tick ask for the same stamp (nav and
        gyro, and truth too without latency)."""
        t = self.scenario_time(stamp_ns)
        last = self._last_reading
        if last is not None and last[0] == (stamp_ns, t):
            return last[1]
        if self._truth_pose_pub is None:  # truth_source topics
            topic_reading = self._topic_reading(stamp_ns)
            if topic_reading is not None:
                self._last_reading = ((stamp_ns, t), topic_reading)
            return topic_reading
        reading = exact_reading(self.motion, t, self._gravity, lead=self._lead)
        if self._flu:
            reading = flu_reading(reading)
        self._last_reading = ((stamp_ns, t), reading)
        return reading

    def _position(self, stamp_ns: int) -> FloatArray | None:
        """Pc at a stamp: from the kept reading if it is of that stamp, else from the motion law
        alone (the rest of a reading would cost as much again); None: no truth near it."""
        t = self.scenario_time(stamp_ns)
        last = self._last_reading
        if last is not None and last[0] == (stamp_ns, t):
            return last[1].position
        if self._truth_pose_pub is None:  # truth_source topics
            reading = self._reading(stamp_ns)
            return None if reading is None else reading.position
        return started_sample(self.motion, t, self._lead).position[0]

    # -- publication --------------------------------------------------------------------------

    def _publish(self, publish: Callable[[], None], topic: str) -> None:
        try:
            publish()
        except ValueError as exc:  # a non-finite value: the builders refuse it
            self.get_logger().error(f"{topic} not published: {exc}", throttle_duration_sec=1.0)
            self.status.update(DiagnosticStatus.ERROR, f"{topic} not published: {exc}")
            return
        self.status.update(DiagnosticStatus.OK, "publishing")

    def _deliver(self, delivery_ns: int, publish: Callable[[], None], topic: str) -> None:
        """Publish now if the sample is due, else hold it; then publish every held sample now due."""
        heapq.heappush(self._due, (delivery_ns, next(self._order), publish, topic))
        now = self.get_clock().now().nanoseconds
        while self._due and self._due[0][0] <= now:
            _, _, due, due_topic = heapq.heappop(self._due)
            self._publish(due, due_topic)

    def _on_nav_timer(self) -> None:
        stamp = self._stamp(self._nav_delay_ns)
        if stamp is None:
            return
        position = self._position(stamp)
        if position is None:
            self.status.update(DiagnosticStatus.WARN, self._truth_problem)
            return
        x, y, z = position.tolist()
        fix = self._sensor_model.nav(stamp, (x, y, z))

        def publish() -> None:
            msg = pose_to_msg(stamp, self.world_frame, fix.position, IDENTITY_QUATERNION)
            self._nav_pub.publish(msg)
            self.counts["nav/pose"] += 1

        self._deliver(fix.delivery_ns, publish, "nav/pose")  # stamp + delay (+ jitter): now or later
        if self._odom_pub is not None:
            self._deliver(
                fix.delivery_ns, self._odometry_publisher(stamp, fix.position, fix.variance), "odom"
            )

    def _odometry_publisher(
        self, stamp: int, position: tuple[float, float, float], variance: tuple[float, float, float]
    ) -> Callable[[], None]:
        exact = self._reading(stamp)
        assert exact is not None  # the nav sample of this stamp was made from it
        q = exact.quaternion.tolist()
        vx, vy, vz = exact.velocity.tolist()
        velocity_body = quaternion_rotate_inverse((q[0], q[1], q[2], q[3]), (vx, vy, vz))
        pose_variance = [v if v > 0.0 else EXACT_VARIANCE for v in variance] + [EXACT_VARIANCE] * 3
        odom_pub = self._odom_pub
        assert odom_pub is not None

        def publish() -> None:
            msg = odometry_to_msg(
                stamp,
                self.world_frame,
                self.body_frame,
                position,
                q,
                velocity_body,
                exact.rates,
                pose_variance,
                [EXACT_VARIANCE] * 6,
            )
            odom_pub.publish(msg)
            self.counts["odom"] += 1

        return publish

    def _on_gyro_timer(self) -> None:
        stamp = self._stamp(self._gyro_delay_ns)
        if stamp is None:
            return
        exact = self._reading(stamp)
        if exact is None:
            self.status.update(DiagnosticStatus.WARN, self._truth_problem)
            return
        q = exact.quaternion.tolist()
        w = exact.rates.tolist()
        f = exact.force.tolist()
        sample = self._sensor_model.imu(
            stamp, (q[0], q[1], q[2], q[3]), (w[0], w[1], w[2]), (f[0], f[1], f[2])
        )

        def publish() -> None:
            msg = imu_to_msg(
                stamp,
                self.body_frame,
                sample.quaternion,
                sample.angular_velocity,
                sample.specific_force,
                variance_covariance(sample.orientation_variance),
                variance_covariance(sample.rate_variance),
                variance_covariance(sample.force_variance),
            )
            self._gyro_pub.publish(msg)
            self.counts["gyro/imu"] += 1

        self._deliver(sample.delivery_ns, publish, "gyro/imu")

    def _on_truth_timer(self) -> None:
        stamp = self._stamp(0)
        if stamp is None:
            return
        now = self.get_clock().now().nanoseconds
        while self._due and self._due[0][0] <= now:
            _, _, due, due_topic = heapq.heappop(self._due)
            self._publish(due, due_topic)
        exact = self._reading(stamp)
        assert exact is not None  # truth_source motion

        def publish() -> None:
            pose = pose_to_msg(stamp, self.world_frame, exact.position, exact.quaternion)
            imu = imu_to_msg(
                stamp,
                self.body_frame,
                exact.quaternion,
                exact.rates,
                exact.force,
                self._exact_cov,
                self._exact_cov,
                self._exact_cov,
            )
            assert self._truth_pose_pub is not None and self._truth_imu_pub is not None
            self._truth_pose_pub.publish(pose)
            self.counts["truth/vehicle_pose"] += 1
            self._truth_imu_pub.publish(imu)
            self.counts["truth/imu"] += 1

        self._publish(publish, "truth")

    def _status_values(self) -> dict[str, str]:
        values = {f"{k} published": str(v) for k, v in self.counts.items()}
        values.update({k: f"{v:g} Hz" for k, v in self._rates.items()})
        sensors = self.sensors
        values["latency (nav, gyro)"] = f"{sensors.nav_delay:g} s, {sensors.gyro_delay:g} s"
        values["noise (position, attitude, rate, acceleration)"] = (
            f"{sensors.position_noise:g} m, {sensors.attitude_noise:g} rad, {sensors.rate_noise:g} rad/s, "
            f"{sensors.acceleration_noise:g} m/s^2"
        )
        values["position fix"] = sensors.position_fix
        values["truth source"] = self.truth_source
        if self._truth_pose_pub is None:
            values["truth messages refused"] = str(self.truth_refused)
        now = self.get_clock().now().nanoseconds
        if self.time_origin_ns is not None:
            values["t"] = f"{(now - self.time_origin_ns) / NS_PER_S:.3f} s"
        values[READY_KEY] = ready_text(self._not_ready(now))
        return values

    def _not_ready(self, now_ns: int) -> str | None:
        """Why the chain should not start yet (None: ready)."""
        if now_ns <= 0 or sum(self.counts.values()) == 0:
            return self._truth_problem or "not publishing yet"
        unmatched = [p.topic_name for p in (self._nav_pub, self._gyro_pub) if p.get_subscription_count() == 0]
        if unmatched and self._odom_pub is not None and self._odom_pub.get_subscription_count() > 0:
            return None  # the vehicle state goes out on odom
        return f"no subscriber on {', '.join(unmatched)}" if unmatched else None

    def destroy_node(self) -> None:
        """Log the published totals (the last status may be up to a period old), then destroy the node."""
        publishers = {"nav/pose": self._nav_pub, "gyro/imu": self._gyro_pub}
        if self._truth_pose_pub is not None:
            publishers.update({TRUTH_POSE_TOPIC: self._truth_pose_pub, TRUTH_IMU_TOPIC: self._truth_imu_pub})
        if self._odom_pub is not None:
            publishers["odom"] = self._odom_pub
        log_published_at_shutdown(self, [(publishers[k], v) for k, v in self.counts.items()])
        super().destroy_node()


main = node_main(NavGyroSim, "nav_gyro_sim")


if __name__ == "__main__":
    main()
