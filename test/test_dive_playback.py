"""A recorded dive made playable through the node graph (``graph_run --vehicle-bag``): what the playback
bag holds, the params file it goes with, and the bags ``cmt`` cannot take. No ROS: the graph itself is
test_graph_dive.py."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from dive_bags import EPOCH_NS, DiveBag, write_dive_bag

from uvm_correction.bags.bag_io import pose_series, read_bag
from uvm_correction.bags.dive_playback import GRAPH_LEAD, playback_params, write_playback_bag
from uvm_correction.bags.vehicle_bag import VehicleBagError, with_recording
from uvm_correction.core.runners.scenario import Scenario, VehicleBagSpec
from uvm_correction.core.vehicle.sensor_model import NS_PER_S
from uvm_correction.paths import config_file
from uvm_correction.tools.graph_run import main as graph_run_main

START = 6.0  # [s] the law's t = 0 after the bag's first message (DiveBag's default)
PLAYED = ("/fps/program_start", "/fps/target", "/odom", "/truth/imu", "/truth/vehicle_pose")


def dive(scenario: Scenario, bag: Path, **spec: object) -> Scenario:
    values: dict[str, object] = {"pose_topic": "/odom", "world_convention": "ned", "body_convention": "frd"}
    values.update(spec)
    return with_recording(scenario.with_changes(vehicle_bag=VehicleBagSpec(bag, **values)))  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def sources(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("dive_sources")
    return {
        "sqlite3": write_dive_bag(folder / "dive_db3", "sqlite3", DiveBag()),
        "ros1": write_dive_bag(folder / "dive.bag", "ros1", DiveBag()),
        "pose": write_dive_bag(folder / "pose_mcap", "mcap", DiveBag(pose_stamped=True, imu_rate=100.0)),
    }


def test_the_playback_holds_the_recorded_navigation_the_truth_and_the_program(
    scenario: Scenario, sources: dict[str, Path], tmp_path: Path
) -> None:
    recorded = dive(scenario, sources["sqlite3"])
    playback = write_playback_bag(recorded, tmp_path / "play")
    assert playback.topics == PLAYED
    assert (playback.vehicle_input, playback.world_frame, playback.body_frame) == (
        "odometry",
        "map_ned",
        "base_link_frd",
    )
    assert playback.origin_ns == EPOCH_NS + round(START * NS_PER_S)
    series = read_bag(playback.bag)
    odom = series["/odom"]
    odom_t = (np.array(odom.log_times_ns) - playback.origin_ns) / NS_PER_S
    # 50 Hz from 1 s before the graph's lead-in to the end of the bag (law time 10.5 s)
    assert playback.navigation == {"/odom": 726} and len(odom.messages) == 726
    assert odom_t[0] == pytest.approx(-GRAPH_LEAD - 1.0) and odom_t[-1] == pytest.approx(10.5)
    first: Any = odom.messages[0]  # a rosbags Odometry (read_bag types its messages as object)
    assert first.header.frame_id == "map_ned" and first.child_frame_id == "base_link_frd"
    truth_ns, truth_position, _ = pose_series(series["/truth/vehicle_pose"])
    truth_t = (truth_ns - playback.origin_ns) / NS_PER_S
    law = scenario.vehicle_motion.sample(truth_t)
    assert np.max(np.abs(truth_position - law.position)) <= 1e-6  # the smoothed poses: 0.16 um (z-up)
    assert truth_t[0] == pytest.approx(-GRAPH_LEAD - 1.0) and truth_t[-1] == pytest.approx(10.5)
    target_ns, target, _ = pose_series(series["/fps/target"])
    target_t = (target_ns - playback.origin_ns) / NS_PER_S
    program = scenario.trajectory().sample(target_t[target_t >= 0.0]).position
    assert np.max(np.abs(target[target_t >= 0.0] - program)) == 0.0
    assert np.all(target[target_t < 0.0] == program[0])  # the first point held before t = 0
    start: Any = series["/fps/program_start"].messages[0]  # a rosbags Time
    assert start.stamp.sec * NS_PER_S + start.stamp.nanosec == playback.origin_ns


def test_a_ros1_bag_plays_as_the_same_navigation(
    scenario: Scenario, sources: dict[str, Path], tmp_path: Path
) -> None:
    played = {
        storage: read_bag(write_playback_bag(dive(scenario, sources[storage]), tmp_path / storage).bag)
        for storage in ("sqlite3", "ros1")
    }
    for topic in PLAYED:
        ros2, ros1 = played["sqlite3"][topic], played["ros1"][topic]
        assert np.array_equal(ros1.log_times_ns, ros2.log_times_ns)
        assert str(ros1.messages) == str(ros2.messages)  # field by field, the ROS 1 header's seq dropped


def test_a_pose_stamped_stream_plays_with_its_imu(
    scenario: Scenario, sources: dict[str, Path], tmp_path: Path
) -> None:
    recorded = dive(scenario, sources["pose"], pose_topic="/pose", imu_topic="/mavros/imu/data")
    playback = write_playback_bag(recorded, tmp_path / "play")
    assert playback.vehicle_input == "pose_imu" and playback.body_frame == "base_link_frd"
    assert "/nav/pose" in playback.topics and "/gyro/imu" in playback.topics
    params = yaml.safe_load(
        playback_params(
            config_file("paper_graph.yaml"), playback, ("ned", "frd"), tmp_path / "p.yaml"
        ).read_text()
    )
    cmt = params["cmt"]["ros__parameters"]
    assert (cmt["vehicle_input"], cmt["world_convention"], cmt["body_convention"]) == (
        "pose_imu",
        "ned",
        "frd",
    )
    for node in ("cmt", "ipk", "arm_plant", "nav_gyro_sim", "viz"):
        values = params[node]["ros__parameters"]
        assert (values["world_frame"], values["body_frame"]) == ("map_ned", "base_link_frd")
    assert params["fps"]["ros__parameters"]["world_frame"] == "map_ned"
    assert params["ipk"]["ros__parameters"]["mount_position"] == [0.1, -0.2, 0.6]  # the rest as it was


def test_a_pose_stamped_stream_without_an_imu_is_refused_naming_why(
    scenario: Scenario, sources: dict[str, Path], tmp_path: Path
) -> None:
    recorded = dive(scenario, sources["pose"], pose_topic="/pose")
    with pytest.raises(VehicleBagError, match=r"pose_mcap: cmt takes nav_msgs/Odometry, or .* no IMU topic"):
        write_playback_bag(recorded, tmp_path / "play")


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["--pose-topic", "/nav"], "no topic /nav; the bag has: /odom (nav_msgs/msg/Odometry)"),
        (["--pose-topic", "/odom", "--start", "9"], "topic /odom: empty window"),
    ],
)
def test_graph_run_exits_2_on_a_bag_that_cannot_give_the_vehicle(
    sources: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], said: str
) -> None:
    code = graph_run_main(["--vehicle-bag", str(sources["sqlite3"]), "--output", str(tmp_path), *args])
    assert code == 2
    err = capsys.readouterr().err
    assert f"graph_run: vehicle bag {sources['sqlite3']}: " in err and said in err


def test_graph_run_exits_2_on_a_playback_rate_replay_cannot_take(
    sources: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--vehicle-bag", str(sources["sqlite3"]), "--pose-topic", "/odom", "--playback-rate", "0"]
    assert graph_run_main([*args, "--output", str(tmp_path)]) == 2
    assert "graph_run: --playback-rate must be in [0.001, 1000], got 0.0" in capsys.readouterr().err
