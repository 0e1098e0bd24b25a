"""The shipped bags, read back with mcap + mcap_ros2: markers all run long, and bag_viz's transforms
put the effector link where the plant's arm/effector_pose says, computed here from the transforms alone."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from uvm_correction.bags.bag_viz import BagVizError, add_visualisation, arm_frames
from uvm_correction.paths import config_file

ROOT = Path(__file__).resolve().parents[1]
BAGS = {name: ROOT / "bags" / name for name in ("paper_corrected", "paper_uncorrected")}
MARKER_RATE = 10.0  # [Hz] viz rate in config/paper_graph.yaml
PROGRAM = 10.0  # [s] the shipped run's program


def _messages(bag: Path, topics: set[str]) -> dict[str, list[tuple[int, Any]]]:
    """{topic: [(log time ns, decoded message)]} of the bag's MCAP file."""
    out: dict[str, list[tuple[int, Any]]] = {t: [] for t in topics}
    (mcap_file,) = bag.glob("*.mcap")
    with mcap_file.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=sorted(topics)):
            out[channel.topic].append((message.log_time, decoded))
    return out


def _stamp(msg: Any) -> int:
    """The header stamp [ns] of a stamped message or of a Header itself."""
    stamp = getattr(msg, "header", msg).stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _matrix(transform: Any) -> np.ndarray:
    """4x4 of a geometry_msgs/Transform, written out here rather than taken from the package."""
    t, q = transform.translation, transform.rotation
    x, y, z, w = q.x, q.y, q.z, q.w
    out = np.eye(4)
    out[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    out[:3, 3] = [t.x, t.y, t.z]
    return out


@pytest.mark.parametrize("name", sorted(BAGS))
def test_shipped_bag_has_markers_at_the_stated_rate_for_the_whole_run(name: str) -> None:
    data = _messages(BAGS[name], {"/viz/markers", "/fps/program_start"})
    markers = np.array([t for t, _ in data["/viz/markers"]], dtype=np.int64)
    assert len(markers) > 0, f"{name}: no /viz/markers"
    t0 = _stamp(data["/fps/program_start"][0][1])
    # the whole run: from before the program's t = 0 (measured 2.5-3.6 s before) to its 10 s end
    assert markers[0] < t0 and markers[-1] > t0 + PROGRAM * 1e9
    span = (markers[-1] - markers[0]) / 1e9
    rate = (len(markers) - 1) / span
    assert rate == pytest.approx(MARKER_RATE, rel=0.05)  # measured 10.0 Hz
    assert np.max(np.diff(markers)) / 1e9 < 0.3  # no hole; measured worst gap 0.1-0.12 s
    namespaces = {m.ns for m in data["/viz/markers"][len(markers) // 2][1].markers}
    assert {"trace", "vehicle", "arm", "target", "deviation", "effector"} <= namespaces


@pytest.mark.parametrize("name", sorted(BAGS))
def test_bag_viz_transforms_put_the_effector_link_on_arm_effector_pose(name: str, tmp_path: Path) -> None:
    out = tmp_path / name
    added = add_visualisation(BAGS[name], arm_frames(config_file("paper_graph.yaml")), out)
    assert added.samples > 1000
    data = _messages(out, {"/tf", "/tf_static", "/robot_description", "/arm/effector_pose"})
    assert len(data["/robot_description"]) == 1 and "<robot" in data["/robot_description"][0][1].data
    edges: dict[str, tuple[str, np.ndarray]] = {}
    for _, msg in data["/tf_static"]:
        for tf in msg.transforms:
            edges[tf.child_frame_id] = (tf.header.frame_id, _matrix(tf.transform))
    dynamic = {_stamp(msg.transforms[0]): msg for _, msg in data["/tf"]}
    errors = []
    for _, pose in data["/arm/effector_pose"]:
        msg = dynamic.get(_stamp(pose))
        if msg is None:
            continue
        frame_edges = dict(edges)
        for tf in msg.transforms:
            frame_edges[tf.child_frame_id] = (tf.header.frame_id, _matrix(tf.transform))
        frame, chain = "effector", np.eye(4)
        while frame != "world":
            parent, matrix = frame_edges[frame]
            chain, frame = matrix @ chain, parent
        p = pose.pose.position
        errors.append(np.linalg.norm(chain[:3, 3] - [p.x, p.y, p.z]))
    assert len(errors) > 0.95 * len(data["/arm/effector_pose"]), "effector poses without a /tf at their stamp"
    # The target. Measured worst: 0.094 mm corrected, 0.83 mm uncorrected at the plant's first effector
    # pose, where the plant extrapolates a truth that has just started to accelerate; bag_viz interpolates.
    assert max(errors) < 1e-3
    assert float(np.median(errors)) < 6e-5  # measured median 4.5 um corrected, 18 um uncorrected


def test_bag_viz_names_what_it_cannot_use(tmp_path: Path) -> None:
    from uvm_correction.bags.bag_viz import build_messages

    frames = arm_frames(config_file("paper_graph.yaml"))
    with pytest.raises(BagVizError, match=str(tmp_path)):
        build_messages(tmp_path, frames)
    with pytest.raises(BagVizError, match="exists already"):
        add_visualisation(BAGS["paper_corrected"], frames, tmp_path)
