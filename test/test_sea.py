"""The sea (core/world/sea.py): the drawn Hs, the Airy decay with depth, acceleration = d(velocity)/dt."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvm_correction.core.world.config import SeaState
from uvm_correction.core.world.sea import Sea


@pytest.mark.parametrize("spectrum", ["jonswap", "pierson_moskowitz"])
def test_the_components_carry_the_stated_significant_height(spectrum: str) -> None:
    sea = Sea(SeaState(significant_height=0.2, peak_period=5.0, spectrum=spectrum))
    # measured 0.1985 for both: the band [0.5, 3] wp leaves out the tails (0.8 % of Hs)
    assert sea.significant_height() == pytest.approx(0.2, rel=0.02)


def test_acceleration_is_the_time_derivative_of_the_velocity_and_waves_decay_with_depth() -> None:
    sea = Sea(SeaState(significant_height=0.5, peak_period=4.0, depth=3.0, current=(0.1, 0.0, 0.0), seed=3))
    point = np.array([0.2, -0.1, 0.0])
    h = 1e-5
    for t in (0.3, 1.7, 4.2):
        before, _ = sea.water_motion(point, t - h)
        after, _ = sea.water_motion(point, t + h)
        _, acceleration = sea.water_motion(point, t)
        assert np.allclose((after - before) / (2 * h), acceleration, atol=1e-6)
    # deeper water moves less: the orbital speed falls as exp(-k d)
    shallow = max(np.linalg.norm(sea.water_motion(point, t)[0] - sea.current) for t in np.arange(0, 20, 0.05))
    deep = np.array([0.2, -0.1, -5.0])
    deeper = max(np.linalg.norm(sea.water_motion(deep, t)[0] - sea.current) for t in np.arange(0, 20, 0.05))
    assert deeper < 0.5 * shallow
    # the single-component check of the reference notes: H 0.5 m, T 4 s, 3 m deep -> about 0.18 m/s
    k = (2 * math.pi / 4.0) ** 2 / 9.81
    assert math.pi * 0.5 / 4.0 * math.exp(-k * 3.0) == pytest.approx(0.18, abs=0.01)


def test_the_same_seed_gives_the_same_sea_and_calm_water_is_the_current() -> None:
    a = Sea(SeaState(significant_height=0.2, seed=5)).water_motion(np.zeros(3), 2.0)
    b = Sea(SeaState(significant_height=0.2, seed=5)).water_motion(np.zeros(3), 2.0)
    c = Sea(SeaState(significant_height=0.2, seed=6)).water_motion(np.zeros(3), 2.0)
    assert np.array_equal(a[0], b[0]) and not np.array_equal(a[0], c[0])
    calm = Sea(SeaState(current=(0.1, 0.2, 0.0))).water_motion(np.zeros(3), 1.0)
    assert np.array_equal(calm[0], [0.1, 0.2, 0.0]) and np.array_equal(calm[1], np.zeros(3))
