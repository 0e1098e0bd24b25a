"""``arm_plant``: control system, actuators and arm (CS + actuators + arm of the paper's Fig. 3), simulated.

Topics
    in  ``ipk/joint_command`` (JointState, COMMAND QoS): q* [rad], stamped with
        the time of the desired point it encodes; matched to the URDF's joints
        by name (an empty name list means URDF order).
    in  ``truth/vehicle_pose`` (PoseStamped, ``world_frame``, SENSOR QoS): the
        true Pc and R, for the effector's world position and the inverse dynamics.
    in  ``truth/imu`` (Imu, ``body_frame``, SENSOR QoS): true body angular
        velocity and specific force ``f = R^T (a - g)``, ``g = (0, 0, -9.81)``
        m/s^2, for the inverse dynamics (its orientation is checked, not used:
        the pose carries R).
    in  ``fps/target`` (PoseStamped, ``world_frame``, SENSOR QoS): P(t).
    out ``joint_states`` (JointState, STATE QoS): q, q' and the joint torques
        [N m] of :func:`~uvm_correction.core.arm.dynamics.inverse_dynamics` (rigid
        body on the moving base plus water); stamp = the plant's grid time.
    out ``arm/effector_pose`` (PoseStamped, ``world_frame``, STATE QoS):
        ``P_k = Pc + R DK(q)`` with the truth pose brought to the plant's time;
        orientation = the effector frame's world orientation ``R R_eff(q)``.
    out ``arm/deviation`` (Vector3Stamped, ``world_frame``, STATE QoS):
        ``P_k - P(t)``; its norm is eps.
    out ``viz/markers`` (MarkerArray, ``world_frame``, STATE QoS) and ``viz/eps``
        (Float64, |P_k - P(t)| [m]) at ``markers_rate`` (0: off): the scene of the
        ``viz`` node (:mod:`uvm_correction.ros.markers`, parameters ``markers.*``) drawn
        from the newest published state, see "Markers".
    out ``status`` (DiagnosticArray, STATE QoS): 1 Hz and on change.

Markers
    A timer of its own at ``markers_rate`` (10 Hz) draws the newest published state: its
    joints, the truth pose and P(t) as brought to its time for ``arm/effector_pose`` and
    ``arm/deviation`` (no subscription of its own, nothing on the 1 ms physics path but
    keeping references). No state with a fresh truth, no markers; no fresh P(t), no target,
    arrow or eps. ``bench/bench_viz.py --plant`` measures the cost against ``markers_rate`` 0.

Timing
    The physics runs in :class:`~uvm_correction.core.drives.plant.ArmPlant` on the
    fixed grid of ``period`` (1 ms): a timer at ``publish_rate`` calls
    ``plant.advance_to(now)``, which takes every 1 ms step up to ``now``, then
    the node publishes. Callback jitter therefore never changes the physics,
    only how many steps one callback takes; a stall longer than 1 s is passed
    over at rest (``skipped steps`` in the status) instead of blocking.
    Measured on the development machine (rclpy, SingleThreadedExecutor, 5 s,
    one plant step ~0.15 ms then, ~0.03 ms since the plant steps its joints on
    floats): a 1 ms timer fired 976 times/s (2.4 % of ticks
    missed, 99th percentile interval 1.9 ms, worst 8 ms) for 47 % of a core; a
    5 ms timer fired 200 times/s (99th percentile 6.4 ms, worst 9 ms) for 22 %
    of a core; with catch-up both took exactly 1000 steps/s and the state
    published lags ``now`` by less than one period. So the coarse timer is kept.
    A tick that comes late publishes the grid state at every publish period it
    passed (up to ``MAX_CATCH_UP``), so the published stream keeps its rate
    while the process is starved of CPU. It steps only as far as the commands
    taken allow (``command_wait``, :meth:`~uvm_correction.core.drives.plant.ArmPlant.horizon`):
    the commands that waited in the queue during the stall are taken first.

Latency compensation
    Each q* enters the plant's reference estimator at its header stamp (not at
    its arrival), and the plant evaluates the estimator's fit at its own grid
    time, extrapolating up to ``command_timeout`` past the newest stamp. The
    command stream's delay through FPS -> CMT -> IPK -> here is thereby
    predicted away instead of showing as a lag of the arm.

Stale command (:mod:`uvm_correction.core.drives.plant`, "Hold")
    A gap longer than ``command_timeout`` makes the plant hold: the reference
    brakes within the joint limits and stays where it stops (no jump, and the
    last command is not extrapolated further nor replayed); the status says
    ``HOLDING`` and why. A late command stamped before the hold does not end
    it. When fresh commands return, the reference goes on from them, through
    the plant's reference limiter: never a step beyond the velocity and
    acceleration limits.

Joint limits
    Position and velocity limits from the URDF, acceleration from
    ``acceleration_limit`` (the URDF format has none), enforced in
    :class:`~uvm_correction.core.drives.plant.ArmPlant` on the reference and on the
    drive: ``joint_states`` never leave them. Each grid state is published
    once (a tick that took no step publishes nothing).

World-side samples at the publish time (the plant's grid time t)
    truth pose: interpolated between the bracketing samples, or linearly
    extrapolated from the newest two (slerp for the rotation); P(t) from
    ``fps/target`` likewise (usually extrapolated by the transport delay,
    under 1 ms of motion). Base velocity = slope of the truth positions, base
    angular acceleration = slope of the IMU's angular velocity.

Stale truth: never extrapolated beyond ``max_extrapolation``
    When the newest truth/vehicle_pose is older than ``max_extrapolation`` at
    t (or there is none), ``arm/effector_pose`` and ``arm/deviation`` are not
    published at all (silence rather than a pose that is not the arm's), and
    the status is WARN ``degraded`` naming the topic; ``joint_states`` go on,
    their torques for a still base with the last known attitude. A stale
    ``fps/target`` stops ``arm/deviation`` only; a stale ``truth/imu`` leaves
    the torques for a still base. Publishing resumes with the next fresh sample.

Input checks (every subscription; each refusal is a warning naming topic,
field and value, throttled per topic and field, see
:class:`~uvm_correction.core.vehicle.stamp_check.FaultLog`)
    - NaN or Inf in any numeric field;
    - frame id: ``world_frame`` for truth/vehicle_pose and fps/target,
      ``body_frame`` for truth/imu, empty for ipk/joint_command (joint space
      has no frame);
    - quaternions (the pose orientations; the IMU's unless its covariance
      marks it "not provided", -1): a norm within
      :data:`~uvm_correction.core.vehicle.sensor_sync.QUATERNION_NORM_TOLERANCE` of 1
      is normalised (with a warning unless it is off by rounding only), any
      other (zero included) is refused;
    - ipk/joint_command: names must be the arm's joints, each once, in any
      order (an empty list means URDF order); position must have one value per
      joint, velocity and effort none or one per joint;
    - header stamp (:class:`~uvm_correction.core.vehicle.stamp_check.StampCheck`, one
      per topic): zero, more than ``max_stamp_future`` ahead of this node's
      clock, or not newer than the last accepted one on that topic;
    - commands the plant refuses (more than 1 s behind its time).

Status (``status``, level and message)
    OK ``tracking``; WARN ``HOLDING: <why>`` (no fresh command, restart);
    WARN ``degraded: <why>`` (stale or missing truth, target or IMU; bad input
    refused within the last second); both joined by ``; ``; WARN ``waiting
    for ipk/joint_command`` before any state; ERROR when the torques cannot
    be computed. Numbers (ages, counts) are in the values, so the message
    changes only with the condition.

Clock going back (a restarted simulation, a bag replayed in a loop)
    A clock reading more than 0.5 s before the previous one restarts the
    plant's grid (joints kept, at rest, holding), clears the truth, IMU and
    target histories and resets every topic's stamp check, so the new epoch's
    messages are not refused as out of order. A smaller step back only
    pauses the grid until the clock catches up.

Readiness (status value ``ready``, :mod:`uvm_correction.ros.readiness`)
    ``yes`` while the plant runs on fresh commands (not holding) and every
    joint is within ``ready_tolerance`` of its reference: the arm holds what
    it is commanded, not in a transient. ``fps`` starts the program only then.
    The default 0.01 rad is above what noisy navigation keeps the reference
    moving by at rest (3 mrad measured with the dvl_ins preset) and far below
    a start-up transient (0.1 rad and more).

Initial state: ``initial_positions`` or, if empty, the first accepted command
(at rest); nothing is published on ``joint_states`` before. Never NaN: the
message builders refuse non-finite values.

Physics engine (``engine: mujoco``, issue 21; the builtin plant above is the default and unchanged)
    The arm is loaded from the same ``urdf`` / ``base_link`` / ``tip_link`` / ``joints`` / mount
    parameters by MuJoCo's parser, mounted on a vehicle body in water
    (:class:`~uvm_correction.core.world.mujoco_world.MujocoWorld`, its parameters ``world.*``
    mirroring the scenario's ``world:`` section), and stepped at ``period`` inside the same
    fixed grid (:class:`~uvm_correction.core.drives.engine_plant.EngineArmPlant`: the commands,
    hold, horizon and catch-up as above). ``drive: paper``: the CS's voltage as the paper
    motor's torque, its rotor inertia and back-EMF the engine's joint armature and damping;
    ``drive: servo``: the arm's firmware servo (``world.servo_*``: command rate, bandwidth, the
    URDF's velocity and effort limits, or ``world.servo_torque_limits``), gains from each joint's
    inertia in the engine at ``initial_positions`` (else at the joints' zero, clipped).
    ``joint_states`` carry the engine's q, q' and the drive's torques; ``arm/effector_pose``
    is the engine's effector (its own kinematics, in the body frame, placed by the truth pose).
    The engine's effector against this package's FK is checked at every publication: the
    worst gap is the status value ``engine FK gap [m]``, logged at start and WARN above
    :data:`FK_GAP_LIMIT`.

    ``vehicle: prescribed``: before each step the vehicle body is put on ``truth/vehicle_pose``
    (with ``truth/imu``'s rates and specific force) brought to the step's time; stale truth
    leaves it still at its last pose. ``vehicle: free``: Fossen's vehicle in the sea with
    station keeping; the node does not subscribe to ``truth/*`` but publishes them (SENSOR QoS,
    at each published state, stamped with the grid time) for ``nav_gyro_sim``'s
    ``truth_source: topics``, and needs ``initial_positions`` (the world steps from the start,
    before any command, so that the navigation and thus the commands can begin). Thrust at a
    limit for longer than ``world.station_keeping.saturation_warning`` is WARN ``degraded``;
    a world the engine cannot build (a URDF MuJoCo cannot load, a link without inertia, a
    mount inside the hull, a bad world value) is a start-up error naming the input, and an
    engine step that fails is ERROR ``engine stopped`` with nothing further published.

Runtime parameters: ``command_timeout``, ``max_extrapolation`` and
``max_stamp_future`` may be changed while running; an invalid value is refused
and the old one kept. The others are read-only.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from numpy.typing import NDArray
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from uvm_correction.core.arm.closed_form import DEFAULT_ACCELERATION_LIMIT
from uvm_correction.core.arm.dynamics import BaseMotion, WaterProperties, inverse_dynamics
from uvm_correction.core.correction.transform import uncorrect
from uvm_correction.core.drives.actuator import (
    ACTUATOR_FIELDS,
    ActuatorParameters,
    ActuatorValueError,
    actuators_per_joint,
)
from uvm_correction.core.drives.control import Controller, FeedforwardControl, ProportionalControl
from uvm_correction.core.drives.engine_plant import EngineArmPlant, PaperMotorDrive
from uvm_correction.core.drives.plant import (
    ArmPlant,
    HoldReason,
    PlantLimits,
    PlantState,
    PointHistory,
    PoseHistory,
)
from uvm_correction.core.drives.servo import JointServo, ServoLimits, joint_inertia
from uvm_correction.core.rotation import canonical_quaternion, matrix_from_quaternion
from uvm_correction.core.vehicle.stamp_check import DEFAULT_MAX_FUTURE, FaultLog, StampCheck
from uvm_correction.ros.arm_params import ARM_PARAMETERS, arm_description, node_arm
from uvm_correction.ros.conversions import (
    NS_PER_S,
    FieldProblem,
    frame_problem,
    imu_from_msg,
    imu_to_msg,
    joint_state_to_msg,
    non_finite_problem,
    ns_to_stamp,
    orientation_check,
    pose_from_msg,
    pose_to_msg,
    require_finite,
    stamp_to_ns,
)
from uvm_correction.ros.markers import MarkerOutput, scene_from_parameters, scene_parameters
from uvm_correction.ros.params import ParameterError, ParameterSpec, ParameterValues, declare_parameters
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS
from uvm_correction.ros.readiness import READY_KEY, ready_text
from uvm_correction.ros.runtime import node_main
from uvm_correction.ros.status import StatusReporter
from uvm_correction.ros.world_params import WORLD_PARAMETERS, per_joint_values, servo_parameters, world_config

FloatArray = NDArray[np.float64]

CONTROL_LAWS = ("feedforward", "proportional")
COMMAND, TRUTH_POSE, TRUTH_IMU, TARGET = "ipk/joint_command", "truth/vehicle_pose", "truth/imu", "fps/target"
INPUTS = (COMMAND, TRUTH_POSE, TRUTH_IMU, TARGET)
"""The subscribed topics (relative names), in the order of the module text."""
CLOCK_JUMP_BACK = 0.5
"""[s] a clock going back by more than this restarts the plant."""
MAX_COMMAND_AGE = 1.0
"""[s] a command stamped further behind the plant's time is refused as stale."""
MAX_CATCH_UP = 1.0
"""[s] of physics one timer callback integrates at most; the rest of a longer stall is skipped at rest."""
WARN_THROTTLE = 1.0
"""[s] least interval between two warnings of one kind (topic and field)."""
REJECTION_MEMORY = 1.0
"""[s] a refused input keeps the status degraded this long."""
MARKERS_CPU_KEY = "markers CPU [s]"
"""Status value: CPU time spent drawing the markers since the start."""
MARKERS_PREFIX = "markers."
"""Prefix of the drawing's parameters (the ``viz`` node's names without it)."""
FK_GAP_LIMIT = 1e-9
"""[m] the engine's effector may differ from this package's FK by this much (issue 21's target)."""
EXACT_VARIANCE = 1e-12
"""Diagonal variance of the free vehicle's truth/imu (all zeros would mean "unknown")."""
AGE_TOLERANCE = 1e-6
"""[s] rounding allowed when an age is compared with max_extrapolation (grid and stamp arithmetic)."""

PARAMETERS = (
    ParameterSpec(
        "period", 0.001, "plant and control-system period h [s]", minimum=1e-4, maximum=0.05, read_only=True
    ),
    ParameterSpec(
        "publish_rate",
        200.0,
        "rate of the integration timer and of joint_states, arm/effector_pose, arm/deviation [Hz]",
        minimum=1.0,
        maximum=1000.0,
        read_only=True,
    ),
    ParameterSpec(
        "control_law",
        "feedforward",
        "CS: feedforward (model inverse + state feedback) or proportional (u = kp e) [-]",
        choices=CONTROL_LAWS,
        read_only=True,
    ),
    ParameterSpec(
        "proportional_gain",
        10.0,
        "kp of the proportional CS [V/rad]",
        minimum=1e-3,
        maximum=1e4,
        read_only=True,
    ),
    ParameterSpec(
        "feedforward_bandwidth",
        20.0,
        "natural frequency of the feedforward CS's critically damped feedback loop [rad/s]",
        minimum=0.1,
        maximum=500.0,
        read_only=True,
    ),
    ParameterSpec(
        "voltage_limit", 48.0, "motor voltage limit [V]", minimum=0.1, maximum=1000.0, read_only=True
    ),
    *(
        ParameterSpec(
            f"actuator.{name}",
            [],
            f"{text}, 1 value or 1 per joint; empty = {default} ({unit})",
            minimum=0.0,
            read_only=True,
            list_type="float",
        )
        for name, text, default, unit in (
            ("resistance", "armature resistance", "0.2", "Ohm"),
            ("back_emf_constant", "back-EMF constant", "0.02", "V s/rad"),
            ("torque_constant", "torque constant", "0.02", "N m/A"),
            ("rotor_inertia", "rotor inertia", "1e-4", "kg m^2"),
            ("gear_ratio", "gear ratio (motor turns per joint turn)", "100", "-"),
            ("voltage_limit", "motor voltage limit per joint", "voltage_limit", "V"),
        )
    ),
    ParameterSpec(
        "acceleration_limit",
        DEFAULT_ACCELERATION_LIMIT,
        "joint acceleration limit of every joint, for the reference and the drive; "
        "the URDF has no such field [rad/s^2]",
        minimum=0.1,
        maximum=1e4,
        read_only=True,
    ),
    *ARM_PARAMETERS,
    ParameterSpec(
        "initial_positions",
        [],
        "initial joint positions [rad]; empty = the first command, holding still until then",
        minimum=-10.0,
        maximum=10.0,
        read_only=True,
        list_type="float",
    ),
    ParameterSpec(
        "command_timeout",
        0.1,
        "reference extrapolation bound past the newest command; beyond it the arm holds [s]",
        minimum=1e-3,
        maximum=1.0,
    ),
    ParameterSpec(
        "command_wait",
        0.0,
        "the simulated arm waits up to this (at most command_timeout) for joint commands that its "
        "process has not taken yet (a stall of the simulation) instead of extrapolating past "
        "them; 0: it follows its clock only [s]",
        minimum=0.0,
        maximum=1.0,
    ),
    ParameterSpec(
        "command_delay",
        0.0,
        "each joint command enters the reference at its stamp + this: with every command arriving "
        "within it, the arm's motion depends on the command stream only, not on arrival times [s]",
        minimum=0.0,
        maximum=0.2,
        read_only=True,
    ),
    ParameterSpec(
        "reference_degree",
        2,
        "degree of the reference estimator's polynomial: 3 follows q*'' of clean 100 Hz commands "
        "without lag (10x smaller eps on the paper's scenario, bench/gap_analysis.py; "
        "config/paper_graph.yaml uses it); 2 amplifies noise in q* less [-]",
        minimum=2,
        maximum=3,
        read_only=True,
    ),
    ParameterSpec(
        "reference_window",
        5,
        "joint commands in the reference estimator's least-squares fit of q*, q*', q*'' [-]",
        minimum=3,
        maximum=100,
        read_only=True,
    ),
    ParameterSpec(
        "max_extrapolation",
        0.1,
        "bound of the extrapolation of the truth pose and of P(t) past their newest sample; "
        "older samples are stale and arm/effector_pose, arm/deviation are not published [s]",
        minimum=1e-3,
        maximum=1.0,
    ),
    ParameterSpec(
        "max_stamp_future",
        DEFAULT_MAX_FUTURE,
        "an input stamped further ahead of this node's clock is refused [s]",
        minimum=1e-3,
        maximum=10.0,
    ),
    ParameterSpec(
        "ready_tolerance",
        0.01,
        "[rad] ready (status) only while every joint is within this of its reference",
        minimum=0.0,
        maximum=1.0,
    ),
    ParameterSpec(
        "markers_rate",
        10.0,
        "rate of viz/markers and viz/eps drawn from the plant's state; 0 = off [Hz]",
        minimum=0.0,
        maximum=60.0,
        read_only=True,
    ),
    *scene_parameters(MARKERS_PREFIX),
    *WORLD_PARAMETERS,
    ParameterSpec.world_frame("frame id of world-frame topics [-]"),
    ParameterSpec.body_frame("frame id of body-frame topics [-]"),
)


def place_prescribed_vehicle(
    world: Any,
    position: FloatArray,
    quaternion: FloatArray,
    velocity_world: FloatArray,
    angular_velocity_body: FloatArray,
    acceleration_world: FloatArray,
    angular_acceleration_body: FloatArray,
) -> None:
    """What ``MujocoWorld.set_vehicle_state`` does with given accelerations, without its input checks.

    Called before every 1 ms engine step with values from this node's truth histories, which
    hold only finite samples and unit quaternions (checked on arrival): the checks (a rotation
    matrix's orthogonality, six vectors) cost 120 us of the step's CPU, four times the engine's
    own step. ``test_node_arm_plant_engine.py`` holds it to ``set_vehicle_state``'s effect.
    """
    x, y, z, w = quaternion.tolist()
    world._prescribed = (  # the world's own state for the next step, as set_vehicle_state sets it
        position,
        np.array([w, x, y, z]),  # MuJoCo's order
        velocity_world,
        angular_velocity_body,
        acceleration_world,
        angular_acceleration_body,
    )


def rotation_to_quaternion(rotation: FloatArray) -> FloatArray:
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix."""
    coeffs = np.array(pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs(), dtype=float)
    result: FloatArray = canonical_quaternion(coeffs / np.linalg.norm(coeffs))
    return result


@dataclass
class InputStream:
    """One subscribed topic: its resolved name, stamp check and counters."""

    name: str
    stamps: StampCheck
    received: int = 0
    rejected: int = 0
    last_rejected: float = -math.inf
    """time.monotonic() of the last refusal."""


def joint_actuators(values: ParameterValues, joints: int) -> tuple[ActuatorParameters, ...]:
    """Each joint's motor from the ``actuator.*`` parameters (one value or one per joint, empty = the
    paper's motor; ``actuator.voltage_limit`` empty = ``voltage_limit``); ParameterError names the one."""
    given: dict[str, list[float]] = {name: values.floats(f"actuator.{name}") for name in ACTUATOR_FIELDS}
    try:
        return actuators_per_joint(given, joints, {"voltage_limit": values.float("voltage_limit")})
    except ActuatorValueError as exc:
        name = f"actuator.{exc.field}" if exc.field else "actuator"
        shown = given.get(exc.field, "") if exc.field else {k: v for k, v in given.items() if v}
        raise ParameterError(f"parameter '{name}' = {shown}: {exc}") from None


class ArmPlantNode(Node):
    """Integrates CS + actuators on a fixed grid and publishes the arm's state (module text)."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("arm_plant", **node_kwargs)
        p = declare_parameters(self, PARAMETERS, on_change=self._on_parameters)
        self.arm = node_arm(self, p)
        self.joint_names = list(self.arm.joint_names)
        self.world_frame = p.str("world_frame")
        self.body_frame = p.str("body_frame")
        period = p.float("period")
        self.joint_actuators = joint_actuators(p, len(self.joint_names))
        self.actuator = self.joint_actuators[0]
        controller: Controller
        self.control_law = p.str("control_law")
        if self.control_law == "proportional":
            controller = ProportionalControl(p.float("proportional_gain"), self.joint_actuators)
        else:
            bandwidth = p.float("feedforward_bandwidth")
            controller = FeedforwardControl(self.joint_actuators, period, bandwidth)
        initial = p.floats("initial_positions")
        if initial and len(initial) != len(self.joint_names):
            raise ParameterError(
                f"parameter 'initial_positions' = {initial}: "
                f"expected {len(self.joint_names)} values [rad] or none"
            )
        window, degree = p.int("reference_window"), p.int("reference_degree")
        if window < degree + 1:
            raise ParameterError(
                f"parameter 'reference_window' = {window}: must be at least "
                f"reference_degree + 1 = {degree + 1}"
            )
        urdf = self.arm.limits
        self.limits = PlantLimits(
            urdf.lower,
            urdf.upper,
            urdf.velocity,
            np.full(len(self.joint_names), p.float("acceleration_limit")),
        )
        command_timeout = p.float("command_timeout")
        if p.float("command_delay") >= command_timeout:
            raise ParameterError(
                f"parameter 'command_delay' = {p['command_delay']}: must be less than "
                f"command_timeout = {command_timeout} s"
            )
        plant_options: dict[str, Any] = dict(
            period=period,
            actuator=self.joint_actuators,
            limits=self.limits,
            joints=len(self.joint_names),
            initial_position=initial or None,
            command_timeout=command_timeout,
            max_age=max(MAX_COMMAND_AGE, command_timeout),
            estimator_window=window,
            estimator_degree=degree,
            command_delay=p.float("command_delay"),
        )
        self.engine = p.str("engine")
        self.vehicle = p.str("vehicle")
        self.drive = p.str("drive") if self.engine == "mujoco" else "paper"
        self.world: Any = None
        """The :class:`~uvm_correction.core.world.mujoco_world.MujocoWorld` (engine mujoco), else None."""
        self.fk_gap = 0.0
        """[m] the worst |engine's effector - this package's FK| so far (engine mujoco)."""
        self._engine_error = ""
        self.plant: ArmPlant
        if self.engine == "mujoco":
            self.world, drive = self._engine_world(p, period, initial)
            before_step = self._prescribe_vehicle if self.vehicle == "prescribed" else None
            self.plant = EngineArmPlant(
                controller, self.world, drive, before_step=before_step, **plant_options
            )
        else:
            self.plant = ArmPlant(controller, **plant_options)
        self.max_catch_up_steps = max(1, round(MAX_CATCH_UP / period))
        self.command_wait = p.float("command_wait")
        self.behind = 0.0
        """[s] the longest the plant waited behind its clock for commands since the last status."""
        self.max_extrapolation = p.float("max_extrapolation")
        self.ready_tolerance = p.float("ready_tolerance")
        self.truth = PoseHistory(max_extrapolation=self.max_extrapolation)
        self.body_rates = PointHistory(max_extrapolation=self.max_extrapolation)
        self.specific_force = PointHistory(max_extrapolation=self.max_extrapolation)
        self.desired = PointHistory(max_extrapolation=self.max_extrapolation)
        self.water = WaterProperties()
        self._gravity = np.array([0.0, 0.0, -self.water.gravity])
        self.warnings = FaultLog(self.get_logger().warning, throttle=WARN_THROTTLE, keep=200)
        self._epoch_ns: int | None = None
        self._last_clock_ns: int | None = None
        self.counts = {"ticks": 0, "published": 0, "effector poses": 0, "deviations": 0, "clock jumps": 0}
        """published = joint_states messages."""
        self._published_time: float | None = None
        self.last_tick_ns: int | None = None
        """This node's clock at its last integration tick [ns] (None before the first)."""
        self.last_deviation = math.nan
        self.worst_interval = 0.0
        self._last_tick: float | None = None
        self._effort_error = ""
        self.fresh = {TRUTH_POSE: False, TRUTH_IMU: False, TARGET: False}
        """Per world-side input: its newest sample within max_extrapolation at the last publish."""
        self.markers: MarkerOutput | None = None
        self.markers_cpu = 0.0
        """[s] CPU time of this thread in the marker ticks so far (status; bench/bench_viz.py --plant)."""
        self._drawn: tuple[int, FloatArray, FloatArray, FloatArray, FloatArray | None] | None = None
        """(stamp [ns], q, truth position, rotation, P(t) or None) of the newest published state with
        a fresh truth, what the markers draw; None when the newest had no fresh truth."""

        self._joint_pub = self.create_publisher(JointState, "joint_states", STATE_QOS)
        self._pose_pub = self.create_publisher(PoseStamped, "arm/effector_pose", STATE_QOS)
        self._deviation_pub = self.create_publisher(Vector3Stamped, "arm/deviation", STATE_QOS)
        max_future = p.float("max_stamp_future")
        self.inputs: dict[str, InputStream] = {}
        self._truth_pubs: tuple[Any, Any] | None = None
        if self.world is not None and self.vehicle == "free":
            # The engine's vehicle is the truth: published for nav_gyro_sim, not subscribed to.
            self._truth_pubs = (
                self.create_publisher(PoseStamped, TRUTH_POSE, SENSOR_QOS),
                self.create_publisher(Imu, TRUTH_IMU, SENSOR_QOS),
            )
            self.counts["truth published"] = 0
            for topic, publisher in zip((TRUTH_POSE, TRUTH_IMU), self._truth_pubs, strict=True):
                self.inputs[topic] = InputStream(
                    publisher.topic_name, StampCheck(publisher.topic_name, max_future)
                )
        for topic, kind, callback, qos in (
            (COMMAND, JointState, self._on_command, COMMAND_QOS),
            (TRUTH_POSE, PoseStamped, self._on_truth_pose, SENSOR_QOS),
            (TRUTH_IMU, Imu, self._on_truth_imu, SENSOR_QOS),
            (TARGET, PoseStamped, self._on_desired, SENSOR_QOS),
        ):
            if topic in self.inputs:
                continue
            name = self.create_subscription(kind, topic, callback, qos).topic_name
            self.inputs[topic] = InputStream(name, StampCheck(name, max_future))
        self.inputs = {topic: self.inputs[topic] for topic in INPUTS}
        self.status = StatusReporter(self, self._status_values)
        self.status.update(DiagnosticStatus.WARN, f"waiting for {self.inputs[COMMAND].name}")
        self.timer_period = max(period, 1.0 / p.float("publish_rate"))
        self.create_timer(self.timer_period, self._on_timer)
        self.markers = self._marker_output(p)
        self.get_logger().info(
            f"{self.control_law} CS, h = {period * 1e3:g} ms, "
            f"publishing every {self.timer_period * 1e3:g} ms; joints {self.joint_names}"
        )
        if self.world is not None:
            self.fk_gap = self.world.fk_gap(self.arm)
            self.get_logger().info(
                f"engine mujoco: {self.vehicle} vehicle, {self.drive} drive; the engine's effector against "
                f"this package's FK at the start: {self.fk_gap:.3g} m"
            )

    # -- physics engine (engine: mujoco) --------------------------------------------------------

    def _engine_world(
        self, p: ParameterValues, period: float, initial: list[float]
    ) -> tuple[Any, PaperMotorDrive | JointServo]:
        """The MuJoCo world of the parameters and the drive on its joints (module text); a world the
        engine cannot build is a ParameterError naming the input."""
        from uvm_correction.core.world.config import JointDrive
        from uvm_correction.core.world.mujoco_world import MujocoWorld

        if self.vehicle == "free" and not initial:
            raise ParameterError(
                "parameter 'initial_positions' = []: vehicle free needs the arm's start pose (the world "
                "runs, and publishes the vehicle's truth, before the first command)"
            )
        motor = PaperMotorDrive(self.joint_actuators)
        joint_drive = JointDrive()
        if self.drive == "paper":
            joint_drive = JointDrive(
                armature=tuple(motor.joint_armature.tolist()), damping=tuple(motor.joint_damping.tolist())
            )
        config = world_config(p, arm_description(p), timestep=period, drive=joint_drive)
        try:
            world = MujocoWorld(config)
        except ValueError as exc:
            raise ParameterError(f"engine mujoco: the world cannot be built: {exc}") from None
        start = np.clip(
            np.array(initial or np.zeros(len(self.joint_names))), self.limits.lower, self.limits.upper
        )
        world.reset(start)
        if self.drive == "paper":
            return world, motor
        return world, self._servo(p, world, period)

    def _servo(self, p: ParameterValues, world: Any, period: float) -> JointServo:
        import mujoco

        urdf = self.arm.limits
        effort = np.asarray(urdf.effort, dtype=float)
        if not p.floats("world.servo_torque_limits") and not np.all(effort > 0.0):
            raise ParameterError(
                f"parameter 'world.servo_torque_limits' = []: the URDF gives no effort limit for "
                f"{[n for n, e in zip(self.joint_names, effort.tolist(), strict=True) if not e > 0.0]}"
            )
        torque = per_joint_values(p, "world.servo_torque_limits", effort.tolist())
        model = world.model
        mass_matrix = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, world.data, mass_matrix)
        dofs = world.built.dof_index
        try:
            inertia = joint_inertia(mass_matrix[np.ix_(dofs, dofs)])
        except ValueError as exc:
            raise ParameterError(
                f"parameter 'urdf': the servo's gains need each joint's inertia: {exc}"
            ) from None
        limits = ServoLimits(urdf.lower, urdf.upper, urdf.velocity, np.array(torque))
        return JointServo(servo_parameters(p), limits, inertia, timestep=period)

    def _prescribe_vehicle(self, t: float) -> None:
        """Before an engine step at ``t``: the vehicle body on the truth brought to ``t`` (module text)."""
        if not len(self.truth):
            return
        zero = np.zeros(3)
        if not self._covers(self.truth, t):
            position, quaternion = self.truth.at(self.truth.latest_time)
            place_prescribed_vehicle(self.world, position, quaternion, zero, zero, zero, zero)
            return
        position, quaternion = self.truth.at(t)
        if not self._covers(self.body_rates, t):
            place_prescribed_vehicle(
                self.world, position, quaternion, self.truth.velocity(t), zero, zero, zero
            )
            return
        rotation = matrix_from_quaternion(quaternion)
        place_prescribed_vehicle(
            self.world,
            position,
            quaternion,
            self.truth.velocity(t),
            self.body_rates.at(t),
            rotation @ self.specific_force.at(t) + self._gravity,
            self.body_rates.rate(t),
        )

    def _record_free_vehicle(self, t: float) -> None:
        """The engine's vehicle at grid time ``t`` into the truth histories and out on truth/*."""
        assert self._truth_pubs is not None
        position, rotation = self.world.vehicle_pose()
        _, angular_velocity = self.world.vehicle_twist()
        force = self.world.vehicle_specific_force_body()
        quaternion = rotation_to_quaternion(rotation)
        self.truth.add(t, position, quaternion)
        self.body_rates.add(t, angular_velocity)
        self.specific_force.add(t, force)
        stamp_ns = self._stamp_ns(t)
        covariance = np.eye(3).reshape(-1) * EXACT_VARIANCE
        self._truth_pubs[0].publish(pose_to_msg(stamp_ns, self.world_frame, position, quaternion))
        self._truth_pubs[1].publish(
            imu_to_msg(
                stamp_ns,
                self.body_frame,
                quaternion,
                angular_velocity,
                force,
                covariance,
                covariance,
                covariance,
            )
        )
        self.counts["truth published"] += 1

    def _marker_output(self, p: ParameterValues) -> MarkerOutput | None:
        """The markers' publishers and their timer at ``markers_rate`` (None: 0, or an arm that cannot be
        drawn, warned); a bad ``markers.*`` value is a ParameterError naming it."""
        rate = p.float("markers_rate")
        if rate <= 0.0:
            return None
        try:
            scene = scene_from_parameters(p, self.arm, MARKERS_PREFIX)
        except ParameterError:
            raise
        except ValueError as exc:
            self.get_logger().warning(f"viz/markers off: the arm cannot be drawn ({exc})")
            return None
        output = MarkerOutput(self, scene, self.world_frame, self.warnings.warn)
        self.counts["marker arrays"] = 0
        self.create_timer(1.0 / rate, self._on_markers_timer)
        return output

    def _on_markers_timer(self) -> None:
        drawn, output = self._drawn, self.markers
        if drawn is None or output is None:
            return
        start = time.thread_time()
        stamp_ns, q, position, rotation, target = drawn
        positions = dict(zip(self.joint_names, q.tolist(), strict=True))
        if output.draw(stamp_ns, positions, position, rotation, target) is not None:
            self.counts["marker arrays"] += 1
        self.markers_cpu += time.thread_time() - start

    def _on_parameters(self, changed: ParameterValues) -> None:
        """Apply accepted runtime changes (the refused ones never reach here)."""
        if "max_stamp_future" in changed:
            for stream in self.inputs.values():
                stream.stamps.max_future = changed.float("max_stamp_future")
        if "command_timeout" in changed:
            try:
                self.plant.set_command_timeout(changed.float("command_timeout"))
            except ValueError as exc:
                self.get_logger().error(
                    f"parameter 'command_timeout' not applied ({exc}); "
                    f"the plant keeps {self.plant.command_timeout} s"
                )
        if "max_extrapolation" in changed:
            self.max_extrapolation = changed.float("max_extrapolation")
            self.truth.max_extrapolation = self.max_extrapolation
            for history in (self.body_rates, self.specific_force, self.desired):
                history.max_extrapolation = self.max_extrapolation
        if "ready_tolerance" in changed:
            self.ready_tolerance = changed.float("ready_tolerance")

    # -- time ---------------------------------------------------------------------------------

    def _seconds(self, stamp_ns: int) -> float:
        """Seconds since the node's epoch (the first stamp or clock reading it saw)."""
        if self._epoch_ns is None:
            self._epoch_ns = int(stamp_ns)
        return (int(stamp_ns) - self._epoch_ns) / NS_PER_S

    def _stamp_ns(self, seconds: float) -> int:
        assert self._epoch_ns is not None
        return self._epoch_ns + round(seconds * NS_PER_S)

    def _clock_ns(self) -> int:
        """This node's clock [ns] (0 before a sim clock runs); a jump back restarts (module text)."""
        now_ns = int(self.get_clock().now().nanoseconds)
        if now_ns <= 0:
            return 0
        last = self._last_clock_ns
        if last is not None and now_ns < last - round(CLOCK_JUMP_BACK * NS_PER_S):
            self._restart(now_ns, last)
        self._last_clock_ns = now_ns
        return now_ns

    def _restart(self, now_ns: int, last_ns: int) -> None:
        self.counts["clock jumps"] += 1
        self.warnings.warn(
            "clock",
            f"clock went back by {(last_ns - now_ns) / NS_PER_S:.3f} s (to {now_ns / NS_PER_S:.3f} s): "
            "plant restarted, input histories cleared, stamp checks reset",
        )
        if self.plant.started:
            self.plant.restart(self._seconds(now_ns))
        self._published_time = None
        self._drawn = None
        if self.markers is not None:
            self.markers.reset()
        for history in (self.truth, self.body_rates, self.specific_force, self.desired):
            history.clear()
        for stream in self.inputs.values():
            stream.stamps.reset()

    # -- inputs -------------------------------------------------------------------------------

    def _reject(self, stream: InputStream, problem: FieldProblem | str) -> None:
        """Count a refused message and warn, naming topic, field and value (throttled per field)."""
        stream.rejected += 1
        stream.last_rejected = time.monotonic()
        if isinstance(problem, FieldProblem):
            field, text = problem.field, problem.text(stream.name)
        else:  # a StampCheck text: "<topic>: field header.stamp = ..."
            field, text = "header.stamp", problem
        self.warnings.warn(f"{stream.name} {field.split('[')[0]}", f"rejected {text}")

    def _admitted(self, stream: InputStream, msg: Any, frame: str) -> bool:
        """Frame id and finiteness, the checks every input shares."""
        stream.received += 1
        problem = frame_problem(msg.header.frame_id, frame) or non_finite_problem(msg)
        if problem is not None:
            self._reject(stream, problem)
            return False
        return True

    def _unit(self, stream: InputStream, field: str, quaternion: FloatArray) -> FloatArray | None:
        """``quaternion`` normalised if its norm is near 1 (with a warning if it was off), else None."""
        check = orientation_check(quaternion, field)
        if check.quaternion is None:
            assert check.problem is not None
            self._reject(stream, check.problem)
            return None
        if check.problem is not None:
            self.warnings.warn(
                f"{stream.name} {field} normalised", f"accepted {check.problem.text(stream.name)}"
            )
        result: FloatArray = np.asarray(check.quaternion, dtype=float)
        return result

    def _stamp_ok(self, stream: InputStream, stamp_ns: int) -> bool:
        problem = stream.stamps.problem(stamp_ns, self._clock_ns() or None)
        if problem is None:
            return True
        self._reject(stream, problem)
        return False

    def _joint_order(self, stream: InputStream, msg: JointState) -> Sequence[int] | None:
        """Index of each URDF joint in ``msg``, or None (refused: names or lengths do not fit the arm)."""
        names, joints = list(msg.name), self.joint_names
        urdf_order = not names or names == joints  # the usual case: nothing to search
        reason = ""
        if not urdf_order:
            unknown = [n for n in names if n not in joints]
            twice = [n for i, n in enumerate(names) if n in names[:i]]
            missing = [j for j in joints if j not in names]
            if unknown:
                reason = f"{unknown[0]!r} is not a joint of the arm {joints}"
            elif twice:
                reason = f"{twice[0]!r} appears more than once"
            elif missing:
                reason = f"missing {missing}"
        if reason:
            self._reject(stream, FieldProblem("name", repr(names), reason))
            return None
        expected = len(names) if names else len(joints)
        for field in ("position", "velocity", "effort"):
            count = len(getattr(msg, field))
            if (field == "position" or count) and count != expected:
                values = [float(v) for v in getattr(msg, field)]
                per = "names" if names else "joints of the arm (no names)"
                self._reject(
                    stream, FieldProblem(field, repr(values), f"{count} values for {expected} {per}")
                )
                return None
        return range(len(joints)) if urdf_order else [names.index(j) for j in joints]

    def _on_command(self, msg: JointState) -> None:
        stream = self.inputs[COMMAND]
        if not self._admitted(stream, msg, ""):
            return
        order = self._joint_order(stream, msg)
        if order is None:
            return
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if not self._stamp_ok(stream, stamp_ns):
            return
        position = msg.position
        first = not self.plant.initialized
        result = self.plant.command(self._seconds(stamp_ns), [position[i] for i in order])
        if first and result.accepted:
            pairs = zip(self.joint_names, order, strict=True)
            joints = ", ".join(f"{name} {position[i]!r}" for name, i in pairs)
            self.get_logger().info(
                f"the joints start at rest on the first command, stamped {stamp_ns} ns: {joints} rad"
            )
        if not result.accepted:
            plant_time = (
                f"{self._stamp_ns(self.plant.time) / NS_PER_S:.6f} s" if self.plant.started else "not started"
            )
            value = f"{stamp_ns / NS_PER_S:.9f} s"
            self._reject(
                stream, FieldProblem("header.stamp", value, f"{result.value}; plant time {plant_time}")
            )

    def _on_truth_pose(self, msg: PoseStamped) -> None:
        stream = self.inputs[TRUTH_POSE]
        if not self._admitted(stream, msg, self.world_frame):
            return
        pose = pose_from_msg(msg)
        quaternion = self._unit(stream, "pose.orientation", pose.quaternion)
        if quaternion is None or not self._stamp_ok(stream, pose.stamp_ns):
            return
        self.truth.add(self._seconds(pose.stamp_ns), pose.position, quaternion)

    def _on_truth_imu(self, msg: Imu) -> None:
        stream = self.inputs[TRUTH_IMU]
        if not self._admitted(stream, msg, self.body_frame):
            return
        imu = imu_from_msg(msg)
        provided = imu.orientation_covariance[0] != -1.0
        if provided and self._unit(stream, "orientation", imu.quaternion) is None:
            return
        if not self._stamp_ok(stream, imu.stamp_ns):
            return
        t = self._seconds(imu.stamp_ns)
        self.body_rates.add(t, imu.angular_velocity)
        self.specific_force.add(t, imu.linear_acceleration)

    def _on_desired(self, msg: PoseStamped) -> None:
        stream = self.inputs[TARGET]
        if not self._admitted(stream, msg, self.world_frame):
            return
        pose = pose_from_msg(msg)
        if self._unit(stream, "pose.orientation", pose.quaternion) is None:
            return
        if not self._stamp_ok(stream, pose.stamp_ns):
            return
        self.desired.add(self._seconds(pose.stamp_ns), pose.position)

    # -- integration and output ---------------------------------------------------------------

    def _on_timer(self) -> None:
        if self.world is None:
            self._advance_and_publish()
            return
        if self._engine_error:
            return
        try:
            self._advance_and_publish()
        except ValueError as exc:  # the engine's state or an input went non-finite
            self._engine_error = str(exc)
            self.get_logger().error(f"engine stopped: {exc}")
            self.status.update(DiagnosticStatus.ERROR, f"engine stopped: {exc}")

    def _advance_and_publish(self) -> None:
        now_ns = self._clock_ns()
        if now_ns <= 0:  # simulated time before the first /clock
            return
        now = self._seconds(now_ns)
        self.counts["ticks"] += 1
        self.last_tick_ns = now_ns
        if self._last_tick is not None:
            self.worst_interval = max(self.worst_interval, now - self._last_tick)
        self._last_tick = now
        # Physics goes only as far as the commands it needs have been taken (core/drives/plant.py,
        # "Waiting for late commands"): a stall of this process does not extrapolate past them.
        horizon = self.plant.horizon(now, min(self.command_wait, self.plant.command_timeout))
        self.behind = max(self.behind, now - horizon)
        if self.plant.initialized and self.plant.started and self._published_time is None:
            # The state it starts in (at rest on its first command, or the joints kept across a
            # restart) comes first, however late this tick is.
            self._publish_new_state()
        last = self._published_time
        if self.plant.initialized and last is not None and horizon - last <= MAX_CATCH_UP:
            # A late tick publishes the state of every publish period it passed, not only the newest:
            # what is recorded does not depend on how the process was scheduled.
            boundary = last + self.timer_period
            while boundary < horizon - 0.5 * self.plant.period:
                self.plant.advance_to(boundary)
                self._publish_new_state()
                boundary += self.timer_period
        self.plant.advance_to(horizon, max_steps=self.max_catch_up_steps)
        self._publish_new_state()
        self._update_status()

    def _engine_efforts(self) -> FloatArray:
        assert isinstance(self.plant, EngineArmPlant)
        return self.plant.torque.copy()

    def _engine_effector(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The engine's effector in the body frame, checked against this package's FK (module text)."""
        effector_body, tool_rotation = self.world.effector_pose_body()
        own, _ = self.arm.forward_pose(q)
        gap = float(np.linalg.norm(effector_body - own))
        if not gap <= self.fk_gap:
            self.fk_gap = gap if math.isfinite(gap) else math.inf
        return np.asarray(effector_body, dtype=float), np.asarray(tool_rotation, dtype=float)

    def _publish_new_state(self) -> None:
        if self.plant.initialized and self.plant.time != self._published_time:  # each state once
            self._published_time = self.plant.time
            self._publish()

    def _age(self, latest: float, t: float) -> float:
        """Age [s] at ``t`` of a history's newest sample (inf when empty)."""
        return t - latest if math.isfinite(latest) else math.inf

    def _covers(self, history: PointHistory | PoseHistory, t: float) -> bool:
        """A history is fresh at ``t``: its newest sample recent enough and one at or before ``t``
        (a state older than every sample, the plant's first, is not read backwards from them)."""
        return self._age(history.latest_time, t) <= self.max_extrapolation + AGE_TOLERANCE and (
            history.earliest_time <= t + AGE_TOLERANCE
        )

    def _base_motion(self, t: float, rotation: FloatArray) -> BaseMotion:
        """The truth's base motion at ``t``; a still base when the truth or the IMU is stale."""
        if not (self.fresh[TRUTH_POSE] and self.fresh[TRUTH_IMU]):
            return BaseMotion(rotation=rotation)
        gravity = np.array([0.0, 0.0, -self.water.gravity])
        return BaseMotion(
            rotation=rotation,
            angular_velocity=self.body_rates.at(t),
            angular_acceleration=self.body_rates.rate(t),
            linear_velocity=self.truth.velocity(t),
            linear_acceleration=rotation @ self.specific_force.at(t) + gravity,
        )

    def _efforts(self, state: PlantState, rotation: FloatArray) -> FloatArray | None:
        if not self.arm.has_inertials:  # kinematics only (warned at start-up): no torques
            return None
        try:
            tau = inverse_dynamics(
                self.arm,
                state.position,
                state.velocity,
                state.acceleration,
                self._base_motion(state.time, rotation),
                self.water,
            )
            require_finite("effort", tau)
        except ValueError as exc:
            self._effort_error = str(exc)
            self.warnings.warn("effort", f"joint torques not computed: {exc}")
            return None
        self._effort_error = ""
        return np.asarray(tau, dtype=float)

    def _publish(self) -> None:
        state = self.plant.state()
        t = state.time
        stamp_ns = self._stamp_ns(t)
        if self._truth_pubs is not None:
            self._record_free_vehicle(t)
        self.fresh[TRUTH_POSE] = self._covers(self.truth, t)
        self.fresh[TRUTH_IMU] = self._covers(self.body_rates, t)
        self.fresh[TARGET] = self._covers(self.desired, t)
        if len(self.truth):
            # A stale truth is read at its newest sample: the last known attitude, never extrapolated.
            position, quaternion = self.truth.at(t if self.fresh[TRUTH_POSE] else self.truth.latest_time)
            rotation = matrix_from_quaternion(quaternion)
        else:
            position, rotation = np.zeros(3), np.eye(3)
        efforts = self._efforts(state, rotation) if self.world is None else self._engine_efforts()
        try:
            self._joint_pub.publish(
                joint_state_to_msg(stamp_ns, self.joint_names, state.position, state.velocity, efforts)
            )
            self.counts["published"] += 1
            self._drawn = None
            if not self.fresh[TRUTH_POSE]:
                return
            if self.world is None:
                effector_body, tool_rotation = self.arm.forward_pose(state.position)
            else:
                effector_body, tool_rotation = self._engine_effector(state.position)
            effector_rotation = rotation @ tool_rotation
            effector = uncorrect(effector_body, position, rotation)
            self._pose_pub.publish(
                pose_to_msg(stamp_ns, self.world_frame, effector, rotation_to_quaternion(effector_rotation))
            )
            self.counts["effector poses"] += 1
            if not self.fresh[TARGET]:
                self._drawn = (stamp_ns, state.position, position, rotation, None)
                return
            target = self.desired.at(t)
            deviation = effector - target
            require_finite("vector", deviation)
            self._drawn = (stamp_ns, state.position, position, rotation, target)
            msg = Vector3Stamped()
            msg.header.stamp = ns_to_stamp(stamp_ns)
            msg.header.frame_id = self.world_frame
            msg.vector.x, msg.vector.y, msg.vector.z = (float(v) for v in deviation)
            self._deviation_pub.publish(msg)
            self.counts["deviations"] += 1
            self.last_deviation = float(np.linalg.norm(deviation))
        except ValueError as exc:
            self.warnings.warn("publish", f"state not published: {exc}")

    # -- status -------------------------------------------------------------------------------

    def hold_text(self) -> str:
        """Why the plant holds, naming the command topic."""
        command = self.inputs[COMMAND].name
        return {
            HoldReason.NONE: "",
            HoldReason.NO_COMMAND: f"no {command} yet (holding initial_positions)",
            HoldReason.TIMEOUT: f"{command} stale (none within command_timeout)",
            HoldReason.RESTART: f"clock went back, plant restarted; waiting for a fresh {command}",
            HoldReason.STALL: "a stall longer than 1 s passed over at rest",
        }[self.plant.hold_reason]

    def degradations(self) -> list[str]:
        """What the outputs lack now, one clause per cause."""
        name = {topic: stream.name for topic, stream in self.inputs.items()}
        out = []
        if not self.fresh[TRUTH_POSE]:
            state = "stale (older than max_extrapolation)" if len(self.truth) else "not received"
            out.append(f"{name[TRUTH_POSE]} {state}: arm/effector_pose and arm/deviation not published")
        elif not self.fresh[TARGET]:
            state = "stale (older than max_extrapolation)" if len(self.desired) else "not received"
            out.append(f"{name[TARGET]} {state}: arm/deviation not published")
        if not self.fresh[TRUTH_IMU]:
            state = "stale" if len(self.body_rates) else "not received"
            out.append(f"{name[TRUTH_IMU]} {state}: joint torques for a still base")
        recent = time.monotonic() - REJECTION_MEMORY
        out += [f"refusing bad input on {s.name}" for s in self.inputs.values() if s.last_rejected > recent]
        if self.world is not None:
            if self.fk_gap > FK_GAP_LIMIT:
                out.append(f"the engine's effector is off this package's FK by more than {FK_GAP_LIMIT:g} m")
            limit = self.world.config.station_keeping.saturation_warning
            if self.vehicle == "free" and self.world.thrust_saturated_for() > limit:
                out.append(
                    f"thrust saturated for more than {limit:g} s: station keeping cannot hold the set pose"
                )
        return out

    def _update_status(self) -> None:
        plant = self.plant
        if self._engine_error:
            level, message = DiagnosticStatus.ERROR, f"engine stopped: {self._engine_error}"
        elif not plant.initialized:
            level, message = DiagnosticStatus.WARN, f"waiting for {self.inputs[COMMAND].name}"
        elif self._effort_error:
            level, message = DiagnosticStatus.ERROR, "joint torques not computed"
        else:
            parts = [f"HOLDING: {self.hold_text()}"] if plant.holding else []
            degraded = self.degradations()
            if degraded:
                parts.append("degraded: " + "; ".join(degraded))
            level = DiagnosticStatus.WARN if parts else DiagnosticStatus.OK
            message = "; ".join(parts) if parts else "tracking"
        self.status.update(level, message)

    def _status_values(self) -> dict[str, str]:
        plant = self.plant
        values = {k: str(v) for k, v in self.counts.items()}
        for stream in self.inputs.values():
            values[f"{stream.name} received"] = str(stream.received)
            values[f"{stream.name} refused"] = str(stream.rejected)
        values.update({f"refused by the plant ({r.name.lower()})": str(n) for r, n in plant.refused.items()})
        values["accepted commands"] = str(plant.accepted)
        values["hold reason"] = plant.hold_reason.name.lower()
        values["control law"] = self.control_law
        values["engine"] = self.engine
        if self.world is not None:
            values["vehicle"] = self.vehicle
            values["drive"] = self.drive
            values["engine FK gap [m]"] = f"{self.fk_gap:.3g}"
            if self.vehicle == "free":
                values["thrust saturated for [s]"] = f"{self.world.thrust_saturated_for():.3f}"
                position, _ = self.world.vehicle_pose()
                values["vehicle position [m]"] = " ".join(f"{v:.4f}" for v in position.tolist())
        values["steps"] = str(plant.steps)
        values["skipped steps"] = str(plant.skipped_steps)
        values["limit events"] = str(plant.limit_events)
        values["drive limit events"] = str(plant.drive_limit_events)
        values["reference limiter engagements"] = str(plant.limiter.engagements)
        values["voltage clips"] = str(plant.actuator.clip_count)
        values["suppressed warnings"] = str(self.warnings.suppressed)
        values["worst timer interval [s]"] = f"{self.worst_interval:.6f}"
        values["longest wait for commands [s]"] = f"{self.behind:.6f}"
        self.behind = 0.0
        values["deviation [m]"] = f"{self.last_deviation:.6g}"
        if self.markers is not None:
            values[MARKERS_CPU_KEY] = f"{self.markers_cpu:.6f}"
        if plant.started:
            t = plant.time
            values["command age [s]"] = f"{self._age(plant.latest_stamp, t):.6g}"
            values["truth age [s]"] = f"{self._age(self.truth.latest_time, t):.6g}"
        error = None
        if plant.initialized:
            state = plant.state()
            error = float(np.max(np.abs(state.reference.position - state.position)))
            values["tracking error [rad]"] = f"{error:.3g}"
        values[READY_KEY] = ready_text(self._not_ready(error))
        self.worst_interval = 0.0
        return values

    def _not_ready(self, tracking_error: float | None) -> str | None:
        """Why the chain should not start yet (None: ready)."""
        if tracking_error is None:
            return f"waiting for {self.inputs[COMMAND].name}"
        if self.plant.holding:
            return f"holding: {self.hold_text()}"
        if tracking_error > self.ready_tolerance:
            return f"tracking error {tracking_error:.3g} rad > ready_tolerance {self.ready_tolerance:g} rad"
        return None


main = node_main(ArmPlantNode, "arm_plant")


if __name__ == "__main__":
    main()
