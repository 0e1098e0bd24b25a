"""The paper drive's CS on the engine (core/drives/load_feedforward.py): the one construction the
offline runner and arm_plant share, and the load's update period."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uvm_correction.core.arm.dynamics import BaseMotion
from uvm_correction.core.drives.control import FeedforwardControl, Reference
from uvm_correction.core.drives.load_feedforward import (
    LOAD_UPDATE_PERIOD,
    LoadFeedforward,
    paper_engine_controller,
)
from uvm_correction.core.runners.scenario import load_scenario
from uvm_correction.core.runners.simulator import load_arm, make_controller

CONFIG = Path(__file__).resolve().parents[1] / "config"
PERIOD = 1e-3


def _controller(model: str, integral: bool) -> FeedforwardControl | LoadFeedforward:
    scenario = load_scenario(CONFIG / "paper_engine_scenario.yaml")
    actuators = scenario.joint_actuators(3)
    cs = make_controller(scenario, actuators)
    assert isinstance(cs, FeedforwardControl), "the paper engine scenario's CS is the feedforward one"
    return paper_engine_controller(
        cs,
        load_arm(scenario),
        actuators,
        BaseMotion.still,
        model=model,
        integral=integral,
        buoyancy_ratio=1.0,
        gravity=9.81,
        period=PERIOD,
    )


def test_no_load_and_no_integral_is_the_papers_cs_itself() -> None:
    assert isinstance(_controller("none", False), FeedforwardControl)


def test_the_load_is_recomputed_every_update_period_and_held_between() -> None:
    controller = _controller("drag", True)
    assert isinstance(controller, LoadFeedforward)
    assert controller.integral and controller.update_every == round(LOAD_UPDATE_PERIOD / PERIOD) == 10
    q = np.array([0.1, 1.9, -2.2])
    torques = []
    for k in range(21):
        t = k * PERIOD
        reference = Reference(q + 0.3 * t, np.full(3, 0.3), np.full(3, 2.0 * t + 1.0))
        u = controller.voltage(reference, reference.position, reference.velocity)
        assert np.all(np.isfinite(u))
        torques.append(controller.load_torque.copy())
    changes = [k for k in range(1, 21) if not np.array_equal(torques[k], torques[k - 1])]
    assert changes == [10, 20]  # recomputed at ticks 0, 10, 20 only
    assert np.abs(torques[10] - torques[0]).max() > 0.0


def test_an_update_below_one_tick_is_refused() -> None:
    controller = _controller("rigid", False)
    assert isinstance(controller, LoadFeedforward)
    with pytest.raises(ValueError, match="update_every"):
        LoadFeedforward(
            controller.controller,
            controller.arm,
            controller.torque_per_volt,
            controller.voltage_limit,
            BaseMotion.still,
            update_every=0,
        )
