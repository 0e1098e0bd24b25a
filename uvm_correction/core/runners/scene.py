"""What the ``viz`` node draws, as plain numbers: path, effector trace, target, vehicle axes, arm, deviation.

ROS-free (the node turns each :class:`Shape` into a ``visualization_msgs/Marker``). All
points are in the world frame [m].

The scene, one :class:`Shape` per namespace
    ``path``: the program path ``(gx(y), y, gz(y))``, a line strip (:func:`path_points`);
    ``trace``: the effector's world positions over the last ``trace_duration`` seconds;
    ``target``: P(t), a sphere; ``effector``: P_k, a smaller sphere;
    ``vehicle``: the body frame's axes (x red, y green, z blue, ``axes_length`` long);
    ``arm``: a line from each link's origin to its child's, from the joint positions
    (:class:`~uvm_correction.core.arm.kinematic_tree.KinematicTree`), on the vehicle's pose;
    ``deviation``: an arrow from P(t) along ``P_k - P(t)``, ``deviation_scale`` times its
    length, shortened to ``max_arrow`` (the label says so);
    ``label``: text above the target, ``eps <value> mm (arrow x<scale>)``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.arm.kinematic_tree import KinematicTree, homogeneous
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.program.expression import Expression

FloatArray = NDArray[np.float64]
Color = tuple[float, float, float, float]

RED: Color = (0.9, 0.15, 0.15, 1.0)
GREEN: Color = (0.15, 0.8, 0.2, 1.0)
BLUE: Color = (0.2, 0.35, 0.95, 1.0)
PATH_COLOR: Color = (0.6, 0.6, 0.6, 1.0)
TRACE_COLOR: Color = (0.1, 0.6, 0.95, 1.0)
TARGET_COLOR: Color = (1.0, 0.6, 0.0, 1.0)
EFFECTOR_COLOR: Color = (0.1, 0.6, 0.95, 1.0)
ARM_COLOR: Color = (0.85, 0.85, 0.3, 1.0)
DEVIATION_COLOR: Color = (0.95, 0.1, 0.6, 1.0)
LABEL_COLOR: Color = (1.0, 1.0, 1.0, 1.0)
SHAPE_KINDS = ("line_strip", "line_list", "sphere", "arrow", "text")


@dataclass(frozen=True)
class Shape:
    """One marker: ``namespace`` (its id is 0), a kind of :data:`SHAPE_KINDS` and its geometry.

    ``points`` (N, 3) for lines and arrows (tail, head), one point (the centre) for
    spheres and text; ``width`` [m] is the line width, the sphere's diameter or the text
    height; ``colors`` (N, 4) colours each point of a line list (None: all ``color``).
    """

    namespace: str
    kind: str
    points: FloatArray
    color: Color
    width: float
    colors: FloatArray | None = None
    text: str = ""


def path_points(gx: Expression, gz: Expression, y0: float, length: float, count: int) -> FloatArray:
    """``count`` points of the program curve from ``y = y0`` to ``y0 + length`` (N, 3) [m]."""
    y = np.linspace(y0, y0 + length, max(2, count))
    return np.stack([np.asarray(gx(y), dtype=float), y, np.asarray(gz(y), dtype=float)], -1)


def arm_tree(arm: SerialArm) -> tuple[KinematicTree, FloatArray]:
    """The URDF tree of ``arm`` and its root link's pose in the body frame (4x4)."""
    if arm.urdf_path is None:
        raise ValueError("the arm has no URDF file to draw it from")
    tree = KinematicTree.from_urdf(arm.urdf_path)
    mount = homogeneous(np.array(arm.root_in_body.rotation), np.array(arm.root_in_body.translation))
    return tree, mount


@dataclass(frozen=True)
class SceneSettings:
    """The drawing's parameters (``viz`` node parameters of the same names)."""

    trace_duration: float = 5.0
    """[s] the effector's trace covers this much of the past."""
    deviation_scale: float = 100.0
    """[-] the deviation arrow is this many times longer than P_k - P(t)."""
    max_arrow: float = 0.5
    """[m] the arrow is never longer than this (the label then says it is clipped)."""
    axes_length: float = 0.3
    """[m] length of each of the vehicle's axes."""
    line_width: float = 0.01
    """[m] width of the trace, path and vehicle axes; the arm's lines are three times it."""


@dataclass
class ArmSample:
    """The world-side result of one scene update (also used by the TF output)."""

    stamp_ns: int
    body_pose: FloatArray
    """(4, 4) body frame in the world."""
    link_poses: dict[str, FloatArray]
    """Every link's pose in the world (4x4)."""
    effector: FloatArray
    target: FloatArray | None


@dataclass
class VizScene:
    """Keeps the trace and builds the shapes of the module text for each sample."""

    tree: KinematicTree
    root_in_body: FloatArray
    """(4, 4) the URDF root link's pose in the body frame (the arm's mount)."""
    tip_link: str
    path: FloatArray
    settings: SceneSettings = field(default_factory=SceneSettings)
    trace: deque[tuple[float, FloatArray]] = field(default_factory=deque)
    last: ArmSample | None = None

    def __post_init__(self) -> None:
        if self.tip_link not in self.tree.links:
            raise ValueError(f"tip link {self.tip_link!r} is not a link of the URDF ({self.tree.links})")

    def update(
        self,
        stamp_ns: int,
        positions: Mapping[str, float],
        vehicle_position: FloatArray,
        vehicle_rotation: FloatArray,
        target: FloatArray | None,
    ) -> ArmSample:
        """Place the arm at ``positions`` on the vehicle pose, add the effector to the trace."""
        body = homogeneous(
            np.asarray(vehicle_rotation, dtype=float), np.asarray(vehicle_position, dtype=float)
        )
        links = self.tree.poses(positions, body @ self.root_in_body)
        effector = links[self.tip_link][:3, 3].copy()
        t = stamp_ns * 1e-9
        self.trace.append((t, effector))
        while self.trace and self.trace[0][0] < t - self.settings.trace_duration:
            self.trace.popleft()
        self.last = ArmSample(stamp_ns, body, links, effector, None if target is None else np.asarray(target))
        return self.last

    def shapes(self, with_path: bool = True) -> list[Shape]:
        """The shapes of the last sample (none before the first); the path only if ``with_path``."""
        sample = self.last
        if sample is None:
            return []
        s = self.settings
        out: list[Shape] = []
        if with_path:
            out.append(Shape("path", "line_strip", self.path, PATH_COLOR, s.line_width))
        trace = (
            np.array([p for _, p in self.trace])
            if len(self.trace) > 1
            else np.repeat([sample.effector], 2, 0)
        )
        out.append(Shape("trace", "line_strip", trace, TRACE_COLOR, s.line_width))
        out.append(Shape("effector", "sphere", sample.effector[None, :], EFFECTOR_COLOR, 0.02))
        origin, axes = sample.body_pose[:3, 3], sample.body_pose[:3, :3]
        ends = [origin + s.axes_length * axes[:, i] for i in range(3)]
        out.append(
            Shape(
                "vehicle",
                "line_list",
                np.array([origin, ends[0], origin, ends[1], origin, ends[2]]),
                RED,
                2 * s.line_width,
                colors=np.array([RED, RED, GREEN, GREEN, BLUE, BLUE]),
            )
        )
        segments = []
        for joint in self.tree.joints:
            segments += [sample.link_poses[joint.parent][:3, 3], sample.link_poses[joint.child][:3, 3]]
        if segments:
            out.append(Shape("arm", "line_list", np.array(segments), ARM_COLOR, 3 * s.line_width))
        if sample.target is not None:
            out += self._target_shapes(sample.target, sample.effector)
        return out

    def _target_shapes(self, target: FloatArray, effector: FloatArray) -> list[Shape]:
        s = self.settings
        deviation = effector - target
        eps = float(np.linalg.norm(deviation))
        length = s.deviation_scale * eps
        clipped = length > s.max_arrow
        shown = min(length, s.max_arrow)
        head = target + (deviation / eps * shown if eps > 0.0 else np.zeros(3))
        label = f"eps {eps * 1e3:.3f} mm (arrow x{s.deviation_scale:g}{', clipped' if clipped else ''})"
        width = max(0.005, min(0.02, 0.2 * shown)) if math.isfinite(shown) else 0.005
        return [
            Shape("target", "sphere", target[None, :], TARGET_COLOR, 0.03),
            Shape("deviation", "arrow", np.array([target, head]), DEVIATION_COLOR, width),
            Shape(
                "label", "text", (target + np.array([0.0, 0.0, 0.08]))[None, :], LABEL_COLOR, 0.04, text=label
            ),
        ]
