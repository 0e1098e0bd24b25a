"""arm_plant draws viz/markers and viz/eps from its own state at ``markers_rate``; 0 turns them off.

On simulated time (the harness of ``test_node_arm_plant.py``): every marker array is checked
against the plant's published joint state, truth and deviation of its stamp, the arm placed
by an independent forward kinematics (the arm model's, not the drawing's URDF tree).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from test_node_arm_plant import MOUNT, NAMESPACE, NS, ROTATION, TARGET_POINT, Graph, plant_graph
from visualization_msgs.msg import Marker, MarkerArray

from uvm_correction.core.arm.closed_form import ArmModel, default_urdf_path
from uvm_correction.core.correction.transform import uncorrect
from uvm_correction.ros.conversions import stamp_to_ns
from uvm_correction.ros.params import ParameterError
from uvm_correction.ros.qos import STATE_QOS
from uvm_correction.tools.graph_run import plant_draws

MARKERS, EPS = f"{NAMESPACE}/viz/markers", f"{NAMESPACE}/viz/eps"
RATE = 20.0  # [Hz] not the default, so the count shows the parameter is used
DURATION = 2.0  # [s] of simulated time


def _points(marker: Marker) -> np.ndarray:
    return np.array([(p.x, p.y, p.z) for p in marker.points])


def _listen(graph: Graph) -> tuple[list[MarkerArray], list[Float64]]:
    arrays: list[MarkerArray] = []
    eps: list[Float64] = []
    graph.probe.create_subscription(MarkerArray, MARKERS, arrays.append, STATE_QOS)
    graph.probe.create_subscription(Float64, EPS, eps.append, STATE_QOS)
    graph.wait(
        lambda: graph.node.count_subscribers(MARKERS) >= 1 and graph.node.count_subscribers(EPS) >= 1,
        "the probe's subscriptions to viz/markers and viz/eps",
    )
    return arrays, eps


def test_markers_follow_the_plants_state_at_the_set_rate() -> None:
    arm = ArmModel.from_urdf(default_urdf_path(), MOUNT)
    with plant_graph([Parameter("markers_rate", value=RATE)]) as graph:
        arrays, eps = _listen(graph)
        graph.advance(DURATION)
        counts = graph.node.counts
        graph.wait(lambda: len(arrays) >= counts["marker arrays"] > 0, "viz/markers from arm_plant")
        graph.wait(lambda: len(eps) >= counts["marker arrays"], "viz/eps from arm_plant")
        stamps = [stamp_to_ns(a.markers[0].header.stamp) for a in arrays]
        # 40 arrays in 2 s at 20 Hz (measured 40); one each 50 ms of plant time
        assert abs(len(arrays) - RATE * DURATION) <= 2, len(arrays)
        assert np.median(np.diff(stamps)) == pytest.approx(NS / RATE, abs=1e6)
        joints = {stamp_to_ns(s.header.stamp): np.array(s.position) for s in graph.states()}
        deviations = {stamp_to_ns(d.header.stamp): d.vector for d in graph.received["arm/deviation"]}
        checked = 0
        for array, stamp, value in zip(arrays, stamps, eps, strict=False):
            markers = {m.ns: m for m in array.markers}
            assert all(m.header.frame_id == "world" for m in markers.values())
            assert all(math.isfinite(c) for m in markers.values() for c in _points(m).ravel())
            if "target" not in markers:  # before the first deviation (target fresh)
                continue
            effector = uncorrect(arm.forward(joints[stamp]), graph.vehicle_position(stamp), ROTATION)
            sphere = markers["effector"].pose.position
            assert np.linalg.norm(np.array([sphere.x, sphere.y, sphere.z]) - effector) < 1e-9
            # the arm's line list ends at the tool link, placed by the URDF tree on the truth pose
            assert np.min(np.linalg.norm(_points(markers["arm"]) - effector, axis=1)) < 1e-9
            assert np.linalg.norm(_points(markers["vehicle"])[0] - graph.vehicle_position(stamp)) < 1e-9
            target = markers["target"].pose.position
            assert np.linalg.norm(np.array([target.x, target.y, target.z]) - TARGET_POINT) < 1e-12
            d = deviations[stamp]
            assert value.data == pytest.approx(math.hypot(d.x, d.y, d.z), abs=1e-9)
            checked += 1
        # measured: all 40 had a target (the first state already had a fresh P(t))
        assert checked >= len(arrays) - 2, f"only {checked} of {len(arrays)} arrays had a target"
        path = _points(next(a for a in arrays if any(m.ns == "path" for m in a.markers)).markers[0])
        assert np.max(np.abs(path[:, 0] - (0.3 * np.sin(7 * path[:, 1]) + 0.1))) < 1e-12


def test_markers_rate_zero_turns_the_markers_off() -> None:
    with plant_graph([Parameter("markers_rate", value=0.0)]) as graph:
        arrays: list[MarkerArray] = []
        graph.probe.create_subscription(MarkerArray, MARKERS, arrays.append, STATE_QOS)
        graph.advance(0.5)
        assert len(graph.states()) >= 45  # the plant runs (measured 51 states in 0.5 s)
        assert graph.node.markers is None and "marker arrays" not in graph.node.counts
        assert graph.node.count_publishers(MARKERS) == 0 and graph.node.count_publishers(EPS) == 0
        assert arrays == []


def test_a_path_that_is_not_finite_is_a_start_up_error_naming_the_parameter() -> None:
    bad = [Parameter("markers.gx", value="sqrt(y - 5)")]
    with pytest.raises(ParameterError, match=r"'markers.gx' = 'sqrt\(y - 5\)'.*not finite"), plant_graph(bad):
        pass


def test_graph_run_records_the_markers_when_the_plant_draws(tmp_path: Path) -> None:
    shipped = Path(__file__).resolve().parents[1] / "config" / "paper_graph.yaml"
    assert plant_draws(shipped, {})  # markers_rate 10 in the shipped file
    assert not plant_draws(shipped, {"markers_rate": "0.0"})  # --viz-node turns the plant's off
    off = tmp_path / "off.yaml"
    off.write_text("arm_plant:\n  ros__parameters:\n    markers_rate: 0.0\n")
    assert not plant_draws(off, {})
    unset = tmp_path / "unset.yaml"
    unset.write_text("arm_plant:\n  ros__parameters:\n    publish_rate: 100.0\n")
    assert plant_draws(unset, {})  # the node's default, 10 Hz
