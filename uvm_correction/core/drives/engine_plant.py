"""The arm plant with its joints in a physics engine (issue 21): drive torques in, joint state out.

:class:`EngineArmPlant` is an :class:`~uvm_correction.core.drives.plant.ArmPlant` whose grid
step does not integrate the decoupled W(s) joints itself: the drive turns the step's command
into joint torques, the engine takes one timestep with them (the arm's coupled dynamics, the
water, the vehicle), and the joints' state is read back from the engine. Everything else is
the builtin plant's, unchanged: the fixed grid, the command queue (each command enters at its
stamp), hold and restart, :meth:`~ArmPlant.horizon`, the reference limiter, the counters.

The engine is anything with the joint side of the world's contract (:class:`JointEngine`:
``reset(q0)``, ``step(torque)``, ``joint_positions()``, ``joint_velocities()``), so this module
stays below :mod:`uvm_correction.core.world` and is tested with a plain rigid-joint engine.
``before_step(t)`` is called at the start of each grid step with the step's grid time, before the
drive: where a caller sets a prescribed vehicle's state (``set_vehicle_state``), which the paper
drive's load feedforward then reads (``base_motion``) for the same step.

Drives
    ``paper``: the paper's CS and W(s) motor (:class:`PaperMotorDrive`). The control law's
    voltage, clipped to the supply and to the drive's speed and acceleration windows exactly as
    the builtin plant does, becomes the motor's torque on the joint ``N km / Ra u``; the
    motor's other two terms, the rotor's reflected inertia ``N^2 J`` and the back-EMF damping
    ``N^2 km kw / Ra``, are the engine's joint armature and damping
    (:meth:`PaperMotorDrive.joint_armature`, :meth:`PaperMotorDrive.joint_damping`: the world
    is built with them). With the arm's own load small against ``N^2 J`` this is W(s); what
    the load adds is now the engine's coupled dynamics, not neglected.
    ``servo``: the arm's firmware servo (:class:`~uvm_correction.core.drives.servo.JointServo`),
    fed at each of its command ticks the command stream brought to the tick's time: the
    reference estimator's fit of the commands whose stamp (plus ``command_delay``) the step has
    reached, evaluated at the tick (what a trajectory controller on the host sends at its
    update, each command taken at its stamp so the run depends on the command stream only;
    extrapolated at most one command period past the newest command).
    ``servo_sampling="newest"`` forwards the newest such command instead, as a driver that
    passes on what it last received: the arm then lags by the phase between the command stamps
    and the bus ticks, up to one command period (6 ms measured through the graph, 0.3 mm of
    eps on the free vehicle in the shipped sea). The plant's hold rules stand (no fresh command
    within ``command_timeout``: holding); the state's reference is the servo's setpoint. A held
    plant gives the servo no new command, so it holds the last one, as an arm's firmware does.

Outputs: :meth:`~ArmPlant.state` as the builtin plant's (``acceleration``: the engine's joint
velocity change over the last step over h; ``voltage``: the paper drive's, zeros with the
servo) and :attr:`EngineArmPlant.torque`, the drive's torque over the last step [N m].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.drives.actuator import ActuatorParameters, joint_array
from uvm_correction.core.drives.control import Controller, Reference
from uvm_correction.core.drives.plant import ArmPlant, HoldReason, PlantLimits
from uvm_correction.core.drives.servo import JointServo

FloatArray = NDArray[np.float64]

DRIVES = ("paper", "servo")
"""The ``drive`` choices of the plant on the engine (``arm_plant`` parameter, scenario ``world.drive``)."""
SERVO_SAMPLINGS = ("stream", "newest")
"""What the servo is fed at its ticks (module text): the stream at the tick's time, or the newest command."""


class JointEngine(Protocol):
    """The joint side of the physics world's contract (``MujocoWorld``)."""

    def reset(self, q0: ArrayLike) -> None: ...

    def step(self, joint_torque: ArrayLike) -> None: ...

    def joint_positions(self) -> FloatArray: ...

    def joint_velocities(self) -> FloatArray: ...


class PaperMotorDrive:
    """The paper's geared DC motor as torque on an engine's joint (module text, "Drives")."""

    def __init__(self, params: Sequence[ActuatorParameters]) -> None:
        self.params = tuple(params)
        n = joint_array(self.params, "gear_ratio")
        km = joint_array(self.params, "torque_constant")
        kw = joint_array(self.params, "back_emf_constant")
        ra = joint_array(self.params, "resistance")
        rotor = joint_array(self.params, "rotor_inertia")
        self.torque_per_volt: FloatArray = n * km / ra
        """[N m/V] ``N km / Ra``: the joint torque of one volt at standstill."""
        self.joint_armature: FloatArray = n * n * rotor
        """[kg m^2] ``N^2 J``: the rotor's inertia seen at the joint (the engine's joint armature)."""
        self.joint_damping: FloatArray = n * n * km * kw / ra
        """[N m s/rad] ``N^2 km kw / Ra``: the back-EMF's damping (the engine's joint damping)."""

    def torque(self, voltage: FloatArray) -> FloatArray:
        """[N m] the motor's torque for the applied voltage (the back-EMF is the engine's damping)."""
        return self.torque_per_volt * voltage


class EngineArmPlant(ArmPlant):
    """:class:`ArmPlant` on a physics engine (module text). ``drive``: a :class:`PaperMotorDrive`
    (with ``controller``, the paper's CS) or a :class:`~uvm_correction.core.drives.servo.JointServo`."""

    def __init__(
        self,
        controller: Controller,
        engine: JointEngine,
        drive: PaperMotorDrive | JointServo,
        *,
        before_step: Callable[[float], None] | None = None,
        period: float = 1e-3,
        actuator: ActuatorParameters | Sequence[ActuatorParameters] | None = None,
        limits: PlantLimits | None = None,
        joints: int = 3,
        initial_position: ArrayLike | None = None,
        start_time: float | None = None,
        command_timeout: float = 0.1,
        max_age: float = 1.0,
        max_lead: float = 1.0,
        estimator_window: int = 5,
        estimator_degree: int = 2,
        command_delay: float = 0.0,
        servo_sampling: str = "stream",
    ) -> None:
        if servo_sampling not in SERVO_SAMPLINGS:
            raise ValueError(f"servo_sampling must be one of {SERVO_SAMPLINGS}, got {servo_sampling!r}")
        self.servo_sampling = servo_sampling
        self.engine = engine
        self.drive = drive
        self.before_step = before_step
        self.torque: FloatArray = np.zeros(joints)
        """[N m] the drive's joint torques over the last step."""
        self.engine_resets = 0
        """Times the engine was reset (the first state, a restart, a stall passed over)."""
        self._newest_command: FloatArray | None = None
        self._no_voltage = np.zeros(joints)
        super().__init__(
            controller,
            period=period,
            actuator=actuator,
            limits=limits,
            joints=joints,
            initial_position=initial_position,
            start_time=start_time,
            command_timeout=command_timeout,
            max_age=max_age,
            max_lead=max_lead,
            estimator_window=estimator_window,
            estimator_degree=estimator_degree,
            command_delay=command_delay,
        )
        if isinstance(drive, JointServo) and drive.joints != self.joints:
            raise ValueError(f"the servo drives {drive.joints} joints, the plant has {self.joints}")

    @property
    def drive_name(self) -> str:
        return "servo" if isinstance(self.drive, JointServo) else "paper"

    def _reset_engine(self, position: FloatArray) -> None:
        self.engine.reset(position)
        self.engine_resets += 1
        if isinstance(self.drive, JointServo):
            self.drive.reset(position)
            self._newest_command = None

    def _set_initial(self, position: ArrayLike) -> None:
        super()._set_initial(position)
        assert self._q is not None
        self._reset_engine(self._q)

    def _rest_at_reference(self, reason: object) -> None:
        super()._rest_at_reference(reason)  # type: ignore[arg-type]
        assert self._q is not None
        # The joints come to rest where they are: the engine starts again from there, at rest.
        self._reset_engine(self._q)

    def _take_due_commands(self, now: float) -> None:
        """The servo's share of :meth:`ArmPlant._current_reference`: the queued commands the step at
        ``now`` has reached enter the estimator (the newest is kept as well), and the hold state;
        the fit is evaluated only where the servo samples (module text), not at every step."""
        due = now - self.command_delay
        newest = self._take_queued(due)
        if newest is not None:
            self._newest_command = newest
        if math.isfinite(self._applied_stamp) and due <= self._applied_stamp + self.command_timeout:
            self._held = None
            self.hold_reason = HoldReason.NONE
        elif self._held is None or self.hold_reason is HoldReason.STALL:
            assert self._q is not None
            self._hold(self._q, HoldReason.TIMEOUT)

    def _servo_command(self, now: float) -> FloatArray | None:
        """What the servo is fed at ``now`` (None: nothing new; it holds its sample)."""
        assert isinstance(self.drive, JointServo)
        if self.holding or self._newest_command is None or not self.drive.samples_at(now):
            return None
        if self.servo_sampling == "newest":
            return self._newest_command
        # Extrapolated at most one command period past the newest command: a stream that stops
        # leaves the arm where it was heading one period on, at rest, not moving on for the
        # whole command_timeout.
        reached = self._applied_stamp + self.command_delay + self.drive.params.command_period
        return self.estimator.reference(min(now, reached)).position

    def _step(self) -> None:
        """One grid step: the drive's torques, one engine step, the joints' state read back."""
        assert self._q is not None
        now = self.time
        h = self.period
        if self.before_step is not None:  # first: a drive may read the vehicle's state at ``now``
            self.before_step(now)
        if isinstance(self.drive, JointServo):
            self._take_due_commands(now)
            torque = self.drive.torque(now, self._q, self._qd, self._servo_command(now))
            applied = self._no_voltage
            setpoint = self.drive.setpoint
            reference = Reference.hold(self._q if setpoint is None else setpoint)
        else:
            reference = self._current_reference(now)
            voltages = np.asarray(self.controller.voltage(reference, self._q, self._qd), dtype=float)
            applied = self._windowed(voltages)
            torque = self.drive.torque(applied)
        self.engine.step(torque)
        q = np.asarray(self.engine.joint_positions(), dtype=float)
        qd = np.asarray(self.engine.joint_velocities(), dtype=float)
        self._qdd = (qd - self._qd) / h
        self._q, self._qd = q.copy(), qd.copy()
        self._u = applied
        self.torque = np.asarray(torque, dtype=float).copy()
        self._reference = reference
        self._k += 1
        self.steps += 1

    def _windowed(self, voltages: FloatArray) -> FloatArray:
        """The builtin plant's voltage clipping (supply, then speed and acceleration windows)."""
        applied = []
        for constants, qd, u in zip(self._step_constants, self._qd.tolist(), voltages.tolist(), strict=True):
            speed_voltage, acceleration_t1 = constants.speed_voltage, constants.acceleration_t1
            k, limit = constants.gain, constants.voltage_limit
            u = min(max(u, -limit), limit) if math.isfinite(u) else 0.0
            windowed = min(max(u, -speed_voltage), speed_voltage)
            windowed = min(max(windowed, (qd - acceleration_t1) / k), (qd + acceleration_t1) / k)
            self.drive_limit_events += windowed != u
            applied.append(min(max(windowed, -limit), limit))
        return np.array(applied)
