"""Input frame conventions: NED / FRD measurements turned into the z-up frames the nodes work in.

The nodes work in right-handed, z-up frames: the world frame z up (ENU in REP 103 / 105 terms,
or the paper's world frame) and the body frame z up (REP 103's forward-left-up ``base_link``, or
the paper's body frame). Marine stacks also publish in NED (world: x north, y east, z down) and
FRD (body: x forward, y right, z down). Which convention an input has is never guessed from its
frame name (two public packages define ``map_ned`` differently); it is a parameter
(``world_convention``: ``enu`` or ``ned``; ``body_convention``: ``flu`` or ``frd``), and the
standard fixed rotations convert:

* world, NED -> ENU: ``M = [[0, 1, 0], [1, 0, 0], [0, 0, -1]]`` (x and y swapped, z negated;
  a proper rotation, pi about (1, 1, 0) / sqrt(2)); ``p_enu = M p_ned``.
* body, FRD -> FLU: ``B = diag(1, -1, -1)`` (pi about x); ``v_flu = B v_frd`` for every body
  vector (rates, specific force, velocity).
* orientation (body to world): ``R = M R_in B`` (``B = B^T``), i.e. ``q = q_M q_in q_B``.
* per-axis variances: permuted as the axes are (``M`` swaps x and y; ``B`` keeps each axis).

``enu`` and ``flu`` mean "as is": no conversion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uvm_correction.core.rotation import quaternion_normalised, quaternion_product

WORLD_CONVENTIONS = ("enu", "ned")
BODY_CONVENTIONS = ("flu", "frd")

Vector3 = tuple[float, float, float]
Quaternion4 = tuple[float, float, float, float]

_HALF = math.sqrt(0.5)
NED_TO_ENU_QUATERNION: Quaternion4 = (_HALF, _HALF, 0.0, 0.0)
"""``M`` as a quaternion (x, y, z, w): pi about (1, 1, 0) / sqrt(2)."""
FRD_TO_FLU_QUATERNION: Quaternion4 = (1.0, 0.0, 0.0, 0.0)
"""``B`` as a quaternion: pi about x."""


@dataclass(frozen=True)
class FrameConvention:
    """The conversion of one input's world and body conventions to the nodes' z-up frames."""

    world: str = "enu"
    body: str = "flu"

    def __post_init__(self) -> None:
        if self.world not in WORLD_CONVENTIONS:
            raise ValueError(f"world convention must be one of {WORLD_CONVENTIONS}, got {self.world!r}")
        if self.body not in BODY_CONVENTIONS:
            raise ValueError(f"body convention must be one of {BODY_CONVENTIONS}, got {self.body!r}")

    @property
    def identity(self) -> bool:
        return self.world == "enu" and self.body == "flu"

    def world_vector(self, v: Vector3) -> Vector3:
        """A world-frame vector (a position, a velocity) in the z-up world frame."""
        return (v[1], v[0], -v[2]) if self.world == "ned" else v

    def world_variances(self, var: Vector3) -> Vector3:
        return (var[1], var[0], var[2]) if self.world == "ned" else var

    def body_vector(self, v: Vector3) -> Vector3:
        """A body-frame vector (body rates, specific force, velocity) in the z-up body frame."""
        return (v[0], -v[1], -v[2]) if self.body == "frd" else v

    def orientation(self, q: Quaternion4) -> Quaternion4:
        """The body-to-world orientation (x, y, z, w) between the z-up frames, ``q_M q q_B``."""
        if self.world == "ned":
            q = quaternion_product(NED_TO_ENU_QUATERNION, q)
        if self.body == "frd":
            q = quaternion_product(q, FRD_TO_FLU_QUATERNION)
        q = quaternion_normalised(q)
        return q if q[3] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])
