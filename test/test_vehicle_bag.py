"""A dive recorded on the user's vehicle, replayed offline: the vehicle from a bag in place of a motion
law (sqlite3, MCAP and ROS 1 bags written here by rosbags' writers), the figures it gives, and what
the reading says about bad bags."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from dive_bags import DiveBag, write_dive_bag

from uvm_correction.bags.vehicle_bag import VehicleBagError, with_recording
from uvm_correction.core.runners.metrics import ErrorSummary
from uvm_correction.core.runners.scenario import (
    MeasurementModel,
    Scenario,
    ScenarioError,
    VehicleBagSpec,
    load_scenario,
)
from uvm_correction.core.runners.simulator import RunResult, simulate
from uvm_correction.core.vehicle.sensor_model import SensorParameters
from uvm_correction.paths import config_dir
from uvm_correction.tools.offline_sim import main

MM = 1e-3
PAPER_UNCORRECTED_MAX = 115.2 * MM


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The paper's motion at 50 Hz in NED / FRD, as sqlite3, MCAP and ROS 1; a faulty ROS 1 bag."""
    folder = tmp_path_factory.mktemp("dives")
    faults = DiveBag(nan_at=(10, 400), backwards_at=(300,), extra_topics={"/chatter": "std_msgs/msg/String"})
    return {
        "sqlite3": write_dive_bag(folder / "dive_db3", "sqlite3", DiveBag()),
        "mcap": write_dive_bag(folder / "dive_mcap", "mcap", DiveBag()),
        "ros1": write_dive_bag(folder / "dive.bag", "ros1", DiveBag()),
        "faulty": write_dive_bag(folder / "faulty.bag", "ros1", faults),
    }


def recorded(scenario: Scenario, bag: Path, **changes: Any) -> Scenario:
    spec = VehicleBagSpec(bag, "/odom", world_convention="ned", body_convention="frd")
    return with_recording(scenario.with_changes(vehicle_bag=replace(spec, **changes)))


@pytest.fixture(scope="module")
def runs(scenario: Scenario, bags: dict[str, Path]) -> dict[str, RunResult]:
    """The corrected run from each storage and the uncorrected one from sqlite3."""
    out = {storage: simulate(recorded(scenario, bags[storage])) for storage in ("sqlite3", "mcap", "ros1")}
    out["uncorrected"] = simulate(recorded(scenario, bags["sqlite3"]), corrected=False)
    return out


def test_a_bag_of_the_papers_motion_gives_the_papers_figures(runs: dict[str, RunResult]) -> None:
    uncorrected, corrected = runs["uncorrected"].point_summary(), runs["sqlite3"].point_summary()
    assert abs(uncorrected.maximum - PAPER_UNCORRECTED_MAX) <= 0.01 * PAPER_UNCORRECTED_MAX  # 115.24 mm
    assert corrected.maximum <= 0.05 * MM  # 0.0204 mm (the motion law gives 0.0150 mm)


def test_mcap_and_ros1_bags_of_the_same_content_give_the_same_run(runs: dict[str, RunResult]) -> None:
    for storage in ("mcap", "ros1"):
        assert np.max(np.abs(runs[storage].effector - runs["sqlite3"].effector)) <= 1e-9  # 0 measured


def test_the_smoothed_truth_is_the_recorded_motion(scenario: Scenario, bags: dict[str, Path]) -> None:
    recording = recorded(scenario, bags["sqlite3"])
    times = np.linspace(-1.0, 10.0, 2001)
    smoothed, law = recording.vehicle_motion.sample(times), scenario.vehicle_motion.sample(times)
    assert np.max(np.abs(smoothed.position - law.position)) <= 1e-6  # 0.16 um: exact 50 Hz fixes
    assert np.max(np.abs(smoothed.angles - law.angles)) <= 1e-6
    assert np.max(np.abs(smoothed.velocity - law.velocity)) <= 2e-4  # 37 um/s


@pytest.mark.parametrize("imu_topic", ["", "/mavros/imu/data"])
def test_a_pose_stamped_stream_stands_in_for_the_vehicle(
    scenario: Scenario, tmp_path: Path, imu_topic: str
) -> None:
    bag = write_dive_bag(tmp_path / "pose", "mcap", DiveBag(pose_stamped=True, imu_rate=100.0))
    corrected = simulate(recorded(scenario, bag, pose_topic="/pose", imu_topic=imu_topic)).point_summary()
    assert corrected.maximum <= (0.045 if imu_topic else 0.4) * MM  # 0.0150 mm with the IMU, 0.155 without


def test_noisy_fixes_at_10_hz_cost_what_the_same_sensors_cost_on_the_motion_law(
    scenario: Scenario, tmp_path: Path
) -> None:
    params = SensorParameters(nav_rate=10.0, gyro_rate=100.0, position_noise=0.002, seed=2)
    sensors = scenario.with_changes(measurement=MeasurementModel.from_sensors(params, estimator=True))
    law = simulate(sensors).point_summary()
    dive = DiveBag(rate=10.0, imu_rate=100.0, position_noise=0.002, seed=2)
    bag = write_dive_bag(tmp_path / "noisy", "sqlite3", dive)
    from_bag = simulate(recorded(sensors, bag, imu_topic="/mavros/imu/data")).point_summary()
    assert 0.8 <= from_bag.rms / law.rms <= 1.25  # 1.36 / 1.27 mm: 1.07 (seeds 1 and 3: 0.92, 1.06)


def test_the_report_counts_what_the_reading_skipped(
    bags: dict[str, Path], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    args = ["--vehicle-bag", str(bags["faulty"]), "--pose-topic", "odom", "--world-convention", "ned"]
    assert main([*args, "--body-convention", "frd", "--quiet", "--output", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "skipped: 2 /odom non-finite values, 1 /odom stamp not after the previous" in out
    assert "arm limits (envelope): the correction keeps up, none binds" in out
    assert "excursion over [0, 10] s: x 100.0, y 80.0, z 60.0 mm peak to peak" in out  # 2 x 50, 40, 30 mm
    assert "position peaks at 0.30 Hz" in out  # 2 rad/s; the 10 s window resolves 0.1 Hz
    assert "nan" not in out.lower()
    assert (tmp_path / "vehicle_spectrum.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["--pose-topic", "/nav"], "no topic /nav; the bag has: /chatter (std_msgs/msg/String), /odom"),
        (
            ["--pose-topic", "/chatter"],
            "topic /chatter carries std_msgs/msg/String, not nav_msgs/msg/Odometry",
        ),
        (["--pose-topic", "/odom", "--start", "8"], "topic /odom: empty window: the run needs t = -1.000 to"),
        (
            ["--pose-topic", "/odom", "--duration", "20"],
            "the topic has usable stamps from -6.000 to 10.500 s",
        ),
        (["--pose-topic", "/odom", "--imu-topic", "/chatter"], "topic /chatter carries std_msgs/msg/String"),
    ],
)
def test_a_bag_that_cannot_give_the_vehicle_exits_2_naming_bag_topic_and_fault(
    bags: dict[str, Path], capsys: pytest.CaptureFixture[str], args: list[str], said: str
) -> None:
    assert main(["--vehicle-bag", str(bags["faulty"]), "--no-plots", "--quiet", *args]) == 2
    err = capsys.readouterr().err
    assert f"vehicle bag {bags['faulty']}: " in err
    assert said in err


def test_a_missing_bag_is_named(scenario: Scenario, tmp_path: Path) -> None:
    with pytest.raises(VehicleBagError, match=r"vehicle bag .*nothing_here: no such file or folder"):
        recorded(scenario, tmp_path / "nothing_here")


def test_the_vehicle_bag_section_of_a_scenario(tmp_path: Path, bags: dict[str, Path]) -> None:
    data = yaml.safe_load((config_dir() / "paper_scenario.yaml").read_text())
    del data["vehicle_motion"]
    data["arm"]["urdf"] = str(config_dir() / "puma3.urdf")
    data["vehicle_bag"] = {
        "bag": str(bags["mcap"]),
        "pose_topic": "/odom",
        "world_convention": "ned",
        "body_convention": "frd",
        "start": 6.0,
        "duration": 4.0,
    }
    file = tmp_path / "dive.yaml"
    file.write_text(yaml.safe_dump(data))
    scenario = with_recording(load_scenario(file))
    assert scenario.duration == 4.0 and scenario.recording is not None
    assert "t = 0 at 6 s" in scenario.recording.source
    summary: ErrorSummary = simulate(scenario, corrected=False).point_summary()
    assert summary.maximum > 50 * MM  # the paper's vehicle, uncorrected, over 4 s
    with pytest.raises(ScenarioError, match="vehicle_bag: give either vehicle_motion or vehicle_bag"):
        load_scenario_from(tmp_path, {**data, "vehicle_motion": {}})
    with pytest.raises(ScenarioError, match=r"vehicle_bag.world_convention: 'nwu' is not one of enu, ned"):
        load_scenario_from(
            tmp_path, {**data, "vehicle_bag": {**data["vehicle_bag"], "world_convention": "nwu"}}
        )
    with pytest.raises(ScenarioError, match=r"vehicle_bag.topic: unknown key"):
        load_scenario_from(tmp_path, {**data, "vehicle_bag": {**data["vehicle_bag"], "topic": "/odom"}})
    with pytest.raises(ScenarioError, match=r"vehicle_bag: .* was not read"):
        simulate(load_scenario(file))


def load_scenario_from(folder: Path, data: dict[str, object]) -> Scenario:
    file = folder / "changed.yaml"
    file.write_text(yaml.safe_dump(data))
    return load_scenario(file)


def test_envelope_takes_a_recorded_vehicle_as_one_cell(
    bags: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    from uvm_correction.tools.envelope import main as envelope_main

    dive = ["--vehicle-bag", str(bags["sqlite3"]), "--pose-topic", "/odom", "--world-convention", "ned"]
    dive += ["--body-convention", "frd", "--quiet", "--no-plots", "--workers", "1"]
    assert envelope_main(dive) == 0
    out = capsys.readouterr().out
    assert "| 1 | 1 | 0.0204 | 0.0108 | yes | none | none |" in out  # offline_sim's corrected run: 0.0204
    assert "1 cells of scenario 'paper'" in out
    assert envelope_main([*dive, "--amplitude-scales", "1,2"]) == 2
    assert "--amplitude-scales: a recorded vehicle is taken as it was: 1 only" in capsys.readouterr().err
    assert envelope_main([*dive, "--sea", "jonswap"]) == 2
    assert "--sea jonswap: the vehicle is a recorded one already" in capsys.readouterr().err


def test_the_report_says_the_noise_the_fixes_show(scenario: Scenario, tmp_path: Path) -> None:
    from uvm_correction.reporting.dive import dive_lines

    dive = DiveBag(rate=10.0, imu_rate=100.0, position_noise=0.002, seed=2)
    bag = write_dive_bag(tmp_path / "noisy", "sqlite3", dive)
    recording = recorded(scenario, bag, imu_topic="/mavros/imu/data").recording
    assert recording is not None
    lines = "\n".join(dive_lines(recording, (0.0, 10.0)))
    assert "stated sensor noise: position 2.000 mm (the messages' covariances)" in lines
    shown = re.search(r"the fixes scatter about the smoothed poses by x (\S+), y (\S+), z (\S+) mm", lines)
    assert shown is not None
    assert all(1.6 <= float(v) <= 2.5 for v in shown.groups())  # 2.118, 2.101, 2.022 mm of 2 mm stated
