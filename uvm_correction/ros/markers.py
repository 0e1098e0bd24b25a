"""The scene of :mod:`uvm_correction.core.runners.scene` as ``viz/markers`` and ``viz/eps``, for any node.

Shared by the ``viz`` node (an arm it does not simulate: it subscribes to the arm's state)
and ``arm_plant`` (which holds the state already and draws it from a timer of its own).
:func:`scene_parameters` are the drawing's parameters, under a prefix (``viz``: none,
``arm_plant``: ``markers.``); :class:`MarkerOutput` places the arm, builds the markers and
publishes them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from rclpy.node import Node
from std_msgs.msg import ColorRGBA, Float64
from visualization_msgs.msg import Marker, MarkerArray

from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.program.expression import ExpressionError, compile_expression
from uvm_correction.core.program.trajectory import PAPER_GX, PAPER_GZ
from uvm_correction.core.runners.scene import ArmSample, SceneSettings, Shape, VizScene, arm_tree, path_points
from uvm_correction.ros.conversions import ns_to_stamp
from uvm_correction.ros.params import ParameterError, ParameterSpec, ParameterValues
from uvm_correction.ros.qos import STATE_QOS

MARKERS_TOPIC = "viz/markers"
EPS_TOPIC = "viz/eps"
PATH_EVERY = 1.0
"""[s] period of re-sending the path marker (markers persist until replaced)."""


def scene_parameters(prefix: str = "") -> tuple[ParameterSpec, ...]:
    """The drawing's parameters, each named ``prefix + name``."""
    return tuple(
        ParameterSpec(prefix + name, default, text, minimum=low, maximum=high, read_only=True)
        for name, default, text, low, high in (
            ("trace_duration", 5.0, "the effector's trace covers this much of the past [s]", 0.0, 120.0),
            ("deviation_scale", 100.0, "the deviation arrow is this many times P_k - P(t) [-]", 1.0, 1e6),
            (
                "deviation_max_length",
                0.5,
                "longest deviation arrow drawn (label says clipped) [m]",
                0.01,
                10.0,
            ),
            ("axes_length", 0.3, "length of the vehicle's axes [m]", 0.01, 10.0),
            ("gx", PAPER_GX, "path x = gx(y) as fps's, for the path marker [m]", None, None),
            ("gz", PAPER_GZ, "path z = gz(y) as fps's, for the path marker [m]", None, None),
            ("y0", 0.0, "path parameter of the first point, as fps's [m]", None, None),
            ("path_length", 1.0, "the path marker runs from y0 to y0 + this [m]", 0.0, 100.0),
            ("path_points", 200, "points of the path marker [-]", 2, 10000),
        )
    )


def scene_from_parameters(values: ParameterValues, arm: SerialArm, prefix: str = "") -> VizScene:
    """The scene of ``arm`` from :func:`scene_parameters`' values; ParameterError names a bad one
    (a path that does not compile or is not finite); ValueError for an arm without a URDF."""
    p = values.section(prefix)
    tree, mount = arm_tree(arm)
    try:
        gx, gz = (compile_expression(p.str(k), "y") for k in ("gx", "gz"))
    except ExpressionError as exc:
        raise ParameterError(f"parameter '{prefix}gx'/'{prefix}gz': {exc}") from None
    path = path_points(gx, gz, p.float("y0"), p.float("path_length"), p.int("path_points"))
    if not np.all(np.isfinite(path)):
        raise ParameterError(
            f"parameters '{prefix}gx' = {p['gx']!r}, '{prefix}gz' = {p['gz']!r}: the path is not finite"
        )
    settings = SceneSettings(
        trace_duration=p.float("trace_duration"),
        deviation_scale=p.float("deviation_scale"),
        max_arrow=p.float("deviation_max_length"),
        axes_length=p.float("axes_length"),
    )
    return VizScene(tree, mount, arm.effector_frame, path, settings)


def _color(rgba: Any) -> ColorRGBA:
    return ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


_KIND = {
    "line_strip": Marker.LINE_STRIP,
    "line_list": Marker.LINE_LIST,
    "sphere": Marker.SPHERE,
    "arrow": Marker.ARROW,
    "text": Marker.TEXT_VIEW_FACING,
}


def marker_from_shape(shape: Shape, frame: str, stamp_ns: int) -> Marker:
    """The Marker of one shape (id 0 in its namespace; persists until replaced)."""
    marker = Marker()
    marker.header.stamp = ns_to_stamp(stamp_ns)
    marker.header.frame_id = frame
    marker.ns = shape.namespace
    marker.id = 0
    marker.type = _KIND[shape.kind]
    marker.action = Marker.ADD
    marker.pose.orientation.w = 1.0
    marker.color = _color(shape.color)
    w = float(shape.width)
    if shape.kind in ("sphere", "text"):
        x, y, z = (float(v) for v in shape.points[0])
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = x, y, z
        marker.scale.x = marker.scale.y = marker.scale.z = w
        marker.text = shape.text
        return marker
    if shape.kind == "arrow":
        marker.scale.x, marker.scale.y, marker.scale.z = w, 2.0 * w, 0.0
    else:
        marker.scale.x = w
    marker.points = [Point(x=x, y=y, z=z) for x, y, z in shape.points.tolist()]
    if shape.colors is not None:
        marker.colors = [_color(c) for c in shape.colors]
    return marker


class MarkerOutput:
    """Publishers of ``viz/markers`` and ``viz/eps`` on ``node`` and the scene they draw."""

    def __init__(
        self, node: Node, scene: VizScene, world_frame: str, warn: Callable[[str, str], object]
    ) -> None:
        self.scene = scene
        self.world_frame = world_frame
        self._warn = warn
        """(kind, text): a throttled warning (:class:`~uvm_correction.core.vehicle.stamp_check.FaultLog`)."""
        self.arrays = 0
        """MarkerArrays published."""
        self._last_path_ns = -math.inf
        self._markers = node.create_publisher(MarkerArray, MARKERS_TOPIC, STATE_QOS)
        self._eps = node.create_publisher(Float64, EPS_TOPIC, STATE_QOS)

    def reset(self) -> None:
        """Forget the trace and resend the path (a clock that went back starts a new epoch)."""
        self.scene.trace.clear()
        self._last_path_ns = -math.inf

    def draw(
        self,
        stamp_ns: int,
        positions: Mapping[str, float],
        vehicle_position: np.ndarray,
        vehicle_rotation: np.ndarray,
        target: np.ndarray | None,
    ) -> ArmSample | None:
        """Place the arm (joint ``positions`` [rad] on the vehicle's world pose), publish the markers
        and, with a ``target``, eps; the sample, or None when a shape was not finite (warned)."""
        sample = self.scene.update(stamp_ns, positions, vehicle_position, vehicle_rotation, target)
        with_path = stamp_ns - self._last_path_ns >= PATH_EVERY * 1e9 or stamp_ns < self._last_path_ns
        shapes = self.scene.shapes(with_path=with_path)
        if not all(np.all(np.isfinite(s.points)) for s in shapes):
            self._warn("markers", "markers not published: a shape is not finite")
            return None
        if with_path:
            self._last_path_ns = stamp_ns
        self._markers.publish(
            MarkerArray(markers=[marker_from_shape(s, self.world_frame, stamp_ns) for s in shapes])
        )
        self.arrays += 1
        if target is not None:
            self._eps.publish(Float64(data=float(np.linalg.norm(sample.effector - target))))
        return sample
