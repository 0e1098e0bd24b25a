"""The arm's load as feedforward on the paper's CS, for a drive whose joints carry the real arm.

The builtin plant is the paper's decoupled W(s) per joint: the arm's links never load the motor
(its inverse dynamics is only reported), so the CS's model inverse ``u* = (q*' + T1 q*'') / k``
is the whole plant's inverse. On a physics engine the motor's torque ``N km / Ra u`` drives the
rotor's reflected inertia and back-EMF damping (W(s): exactly what ``u*`` inverts) *and* the
links: their inertia (for puma3 1.3-1.5 kg m^2 on the waist and shoulder, more than the rotor's
1 kg m^2), the Coriolis terms, the base's acceleration and the water. Without a term for them
that load is a disturbance against the CS's position stiffness only (396 N m/rad).

:class:`LoadFeedforward` adds that term the way a computed-torque feedforward does: the
package's own inverse dynamics (:func:`~uvm_correction.core.arm.dynamics.inverse_dynamics`) on
the CS's reference ``(q*, q*', q*'')`` and the vehicle's motion, divided by the motor's torque
per volt, added to the wrapped CS's voltage (clipped to the supply again). It uses the reference,
not the measured state, so it adds no feedback path and leaves the loop's poles where the CS
puts them. The model's terms are chosen by ``model`` (:data:`LOAD_MODELS`): ``rigid`` is the
rigid body with its net weight (``buoyancy_ratio``: the links' displaced mass over mass, as the
engine's gravity compensation); ``drag`` adds the package's strip-theory drag
(:class:`~uvm_correction.core.arm.dynamics.WaterProperties`, its added mass left out: the
engine's fluid model has no added-mass inertia); ``water`` adds that added mass too.

The integral (``integral=True``, with the feedforward CS)
    What no model of the water gives exactly (the engine's ellipsoid drag and lift against the
    package's strip theory: on puma3's waist 0.21 N m RMS in the engine, 0.11 N m in the model,
    0.115 N m RMS apart) stays a disturbance at the vehicle's and the path's frequencies, 1 to
    2.5 rad/s. Against it the PD CS has only its stiffness, ``e/d = 1 / (J (s + p)^2)``. The CS
    with an integral, placed by the paper CS's own rule (every pole of the exact discrete loop on
    W(s) at ``exp(-bandwidth h)``, now three: :func:`place_triple_pole`), has
    ``e/d = s / (J (s + p)^3)``: ``omega / p`` of the PD's at ``omega``, a tenth at 2 rad/s for
    the CS's 20 rad/s. The same structure as the arm firmware's servo
    (:mod:`~uvm_correction.core.drives.servo`, triple pole and integral). The feedforward is the
    CS's own (``FeedforwardControl.feedforward``); the sum is frozen while the voltage is clipped.
    (A PI corner a decade below the bandwidth on the PD's gains, the station keeping's rule, was
    measured worse: 0.34 against 0.30 mm; its slow pole sits in the disturbance's band.)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.arm.dynamics import BaseMotion, WaterProperties, inverse_dynamics
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.drives.actuator import ActuatorParameters, discretize, joint_array
from uvm_correction.core.drives.control import Controller, FeedforwardControl, Reference
from uvm_correction.core.drives.engine_plant import PaperMotorDrive

FloatArray = NDArray[np.float64]

LOAD_UPDATE_PERIOD = 10e-3
"""[s] the load torque is recomputed at this period (on the reference of that tick) and held between:
the load moves at the vehicle's and the path's frequencies (1 to 2.5 rad/s), so 100 Hz loses next to
nothing (paper_engine_scenario.yaml offline: 0.0370 mm; 0.0363 mm at 5 ms, 0.0365 mm at every 1 ms
tick) and the model's inverse dynamics (0.2 ms with the drag, as much as the rest of a 1 kHz plant
step) costs a tenth.
The same in the offline runner and in ``arm_plant``."""

LOAD_MODELS = ("none", "rigid", "drag", "water")
"""The load models: none; the rigid body (inertia, Coriolis, the base's motion, net weight); and the
package's strip-theory drag; and its added mass too."""


def place_triple_pole(params: ActuatorParameters, period: float, bandwidth: float) -> FloatArray:
    """``(Kp, Kd, Ki)`` [V/rad, V s/rad, V/(rad s)] putting the three poles of the exact discrete loop
    of W(s) with the integral ``z_{k+1} = z_k + h (q* - q)`` at ``exp(-bandwidth h)`` (Ackermann)."""
    a2, b2 = discretize(params, period)
    a = np.zeros((3, 3))
    a[:2, :2] = a2
    a[2] = (-period, 0.0, 1.0)
    b = np.array([b2[0], b2[1], 0.0])
    controllability = np.column_stack([b, a @ b, a @ a @ b])
    pole = np.exp(-bandwidth * period)
    shifted = a - pole * np.eye(3)
    gains = np.linalg.solve(controllability, np.eye(3))[2] @ (shifted @ shifted @ shifted)
    return np.array([gains[0], gains[1], -gains[2]])


class LoadFeedforward:
    """A :class:`~uvm_correction.core.drives.control.Controller`: ``controller``'s voltage plus the
    arm's load torque over ``torque_per_volt`` (module text). ``base()`` gives the vehicle's motion
    at the tick being computed; ``gravity`` [m/s^2] the world's, z up."""

    def __init__(
        self,
        controller: Controller,
        arm: SerialArm,
        torque_per_volt: FloatArray,
        voltage_limit: FloatArray,
        base: Callable[[], BaseMotion],
        *,
        model: str = "rigid",
        buoyancy_ratio: float = 1.0,
        gravity: float = 9.81,
        integral: bool = False,
        actuators: tuple[ActuatorParameters, ...] = (),
        update_every: int = 1,
    ) -> None:
        self.controller = controller
        self.arm = arm
        self.torque_per_volt = np.asarray(torque_per_volt, dtype=float)
        self.voltage_limit = np.asarray(voltage_limit, dtype=float)
        self.base = base
        if model not in LOAD_MODELS:
            raise ValueError(f"load model {model!r} is not one of {', '.join(LOAD_MODELS)}")
        self.model = model
        # The package's water model: its drag, and its added mass with "water" only.
        self.water = WaterProperties(
            gravity=gravity,
            transverse_added_mass_coefficient=1.0 if model == "water" else 0.0,
            buoyancy=False,
        )
        # The links' weight less their buoyancy (gravcomp in the engine): the net gravity the model sees.
        self._gravity = np.array([0.0, 0.0, -(1.0 - buoyancy_ratio) * gravity])
        self.integral = integral
        if integral:
            if not isinstance(controller, FeedforwardControl):
                raise ValueError("the CS's integral goes with the feedforward CS (control.law: feedforward)")
            if len(actuators) != arm.dof:
                raise ValueError(f"the integral needs one actuator per joint, got {len(actuators)}")
            gains = np.array(
                [place_triple_pole(p, controller.period, controller.bandwidth) for p in actuators]
            )
            self.gains: FloatArray = gains
            """(joints, 3): each joint's ``Kp, Kd, Ki`` (the integral's placement)."""
            self._gain_columns = tuple(gains.T.copy())
        self._period = controller.period if isinstance(controller, FeedforwardControl) else 0.0
        self._error_integral: FloatArray = np.zeros(arm.dof)
        self.load_torque: FloatArray = np.zeros(arm.dof)
        self._load_voltage: FloatArray = np.zeros(arm.dof)
        """[N m] the model's load torque of the last call."""
        self.saturated: NDArray[np.bool_] = np.zeros(arm.dof, dtype=bool)
        if update_every < 1:
            raise ValueError(f"update_every must be at least 1 tick, got {update_every}")
        self.update_every = update_every
        """The load torque is recomputed every this many calls (ticks) and held between."""
        self._calls = 0

    def voltage(self, reference: Reference, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        q, w = np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)
        error = reference.position - q
        if self.integral:
            assert isinstance(self.controller, FeedforwardControl)
            kp, kd, ki = self._gain_columns
            u = (
                self.controller.feedforward(reference)
                + kp * error
                + kd * (reference.velocity - w)
                + ki * self._error_integral
            )
        else:
            u = np.asarray(self.controller.voltage(reference, q, w), dtype=float)
        due = self._calls % self.update_every == 0
        self._calls += 1
        if self.model == "none" or not due:
            tau = self.load_torque
        else:
            tau = inverse_dynamics(
                self.arm,
                reference.position,
                reference.velocity,
                reference.acceleration,
                self.base(),
                None if self.model == "rigid" else self.water,
                gravity=self._gravity,
            )
            self.load_torque = tau
            self._load_voltage = tau / self.torque_per_volt
        total = u + self._load_voltage
        self.saturated = np.abs(total) > self.voltage_limit
        if self.integral and not self.saturated.any():  # anti-windup: frozen while clipped
            self._error_integral += error * self._period
        clipped: FloatArray = np.minimum(np.maximum(total, -self.voltage_limit), self.voltage_limit)
        return clipped


WrappedController = TypeVar("WrappedController", bound=Controller)


def paper_engine_controller(
    controller: WrappedController,
    arm: SerialArm,
    actuators: Sequence[ActuatorParameters],
    base: Callable[[], BaseMotion],
    *,
    model: str,
    integral: bool,
    buoyancy_ratio: float,
    gravity: float,
    period: float,
) -> WrappedController | LoadFeedforward:
    """The paper drive's CS on a physics engine: ``controller`` (the scenario's or node's CS), with
    the load feedforward of ``model`` and, for the feedforward CS, the integral, unless ``model`` is
    ``none`` and ``integral`` false (the paper's CS as it is). The one construction the offline
    runner (``world.load_feedforward`` / ``world.cs_integral`` scenario keys) and ``arm_plant``
    (the parameters of the same names) share; ``base()`` gives the vehicle's motion at the tick
    being computed (the world's :meth:`~uvm_correction.core.world.mujoco_world.MujocoWorld.base_motion`);
    ``period`` [s] the control period (one call a tick): the load is recomputed every
    :data:`LOAD_UPDATE_PERIOD`."""
    if model == "none" and not integral:
        return controller
    motor = PaperMotorDrive(actuators)
    return LoadFeedforward(
        controller,
        arm,
        motor.torque_per_volt,
        joint_array(actuators, "voltage_limit"),
        base,
        model=model,
        buoyancy_ratio=buoyancy_ratio,
        gravity=gravity,
        integral=integral and isinstance(controller, FeedforwardControl),
        actuators=tuple(actuators),
        update_every=max(1, round(LOAD_UPDATE_PERIOD / period)),
    )
