"""Geometry of the scene: upright boxes turned about z (numpy).

Every solid in the teaching scene — a part, a gripper finger — is a *box*:
a rectangle footprint (centre, width along its own x, depth along its own y,
yaw in degrees about z) extruded from ``z0`` to ``z1``. Boxes never tilt, so
3-D questions split into a 2-D question about convex footprints and a 1-D
question about z intervals. All lengths are millimetres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Box:
    """An upright box: footprint centre ``(x, y)``, size ``(w, d)``, ``yaw``°, z from z0 to z1."""

    x: float
    y: float
    z0: float
    z1: float
    w: float
    d: float
    yaw: float = 0.0

    @property
    def height(self) -> float:
        """``z1 - z0``."""
        return self.z1 - self.z0

    @property
    def centre(self) -> Vec3:
        """The box's centre point."""
        return (self.x, self.y, (self.z0 + self.z1) / 2.0)

    def corners(self) -> Array:
        """The footprint's four corners, counter-clockwise, shape ``(4, 2)``."""
        return rect_corners(self.x, self.y, self.w, self.d, self.yaw)

    def grown(self, margin: float) -> Box:
        """The box enlarged by ``margin`` on every side (footprint and z)."""
        return Box(
            self.x,
            self.y,
            self.z0 - margin,
            self.z1 + margin,
            self.w + 2 * margin,
            self.d + 2 * margin,
            self.yaw,
        )


def rect_corners(x: float, y: float, w: float, d: float, yaw: float) -> Array:
    """Corners of a ``w`` × ``d`` rectangle centred at ``(x, y)`` turned by ``yaw``°."""
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    hw, hd = w / 2.0, d / 2.0
    local = np.array([[-hw, -hd], [hw, -hd], [hw, hd], [-hw, hd]])
    rot = np.array([[c, -s], [s, c]])
    out: Array = local @ rot.T + np.array([x, y])
    return out


def polygon_area(poly: Array) -> float:
    """Area of a simple polygon given as ``(n, 2)`` vertices (shoelace)."""
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


def clip_convex(subject: Array, clip: Array) -> Array:
    """Sutherland–Hodgman: the part of convex ``subject`` inside convex ``clip`` (both CCW)."""
    out = [tuple(p) for p in subject]
    n = len(clip)
    for i in range(n):
        if not out:
            break
        ax, ay = clip[i]
        bx, by = clip[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        points = out
        out = []
        for j in range(len(points)):
            px, py = points[j]
            qx, qy = points[(j + 1) % len(points)]
            sp = ex * (py - ay) - ey * (px - ax)
            sq = ex * (qy - ay) - ey * (qx - ax)
            if sp >= 0:
                out.append((px, py))
            if (sp >= 0) != (sq >= 0):
                t = sp / (sp - sq)
                out.append((px + t * (qx - px), py + t * (qy - py)))
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def overlap_area(a: Box, b: Box) -> float:
    """Area (mm²) shared by two boxes' footprints."""
    return polygon_area(clip_convex(a.corners(), b.corners()))


def _axes(corners: Array) -> Array:
    edges = np.roll(corners, -1, axis=0) - corners
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    out: Array = normals[:2] / lengths[:2]
    return out


def footprint_penetration(a: Box, b: Box) -> float:
    """Separating-axis depth of two footprints: > 0 overlap depth, ≤ 0 minus the gap along
    the best separating axis (a lower bound of the true gap)."""
    ca, cb = a.corners(), b.corners()
    best = math.inf
    for axis in np.concatenate([_axes(ca), _axes(cb)]):
        pa, pb = ca @ axis, cb @ axis
        depth = min(pa.max() - pb.min(), pb.max() - pa.min())
        best = min(best, float(depth))
    return best


def _segment_point_distance(p: Array, a: Array, b: Array) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def footprint_distance(a: Box, b: Box) -> float:
    """Euclidean gap between two footprints (0 when they touch or overlap)."""
    if footprint_penetration(a, b) >= 0.0:
        return 0.0
    ca, cb = a.corners(), b.corners()
    best = math.inf
    for poly, other in ((ca, cb), (cb, ca)):
        for p in poly:
            for i in range(4):
                best = min(best, _segment_point_distance(p, other[i], other[(i + 1) % 4]))
    return best


def interval_gap(a0: float, a1: float, b0: float, b1: float) -> float:
    """Gap between intervals ``[a0, a1]`` and ``[b0, b1]`` (negative: overlap depth)."""
    return max(a0 - b1, b0 - a1)


def box_distance(a: Box, b: Box) -> float:
    """Euclidean gap between two boxes (0 when they touch or overlap)."""
    dxy = footprint_distance(a, b)
    dz = max(0.0, interval_gap(a.z0, a.z1, b.z0, b.z1))
    return math.hypot(dxy, dz)


def box_penetration(a: Box, b: Box) -> float:
    """How deep two boxes interpenetrate (mm, the smaller of footprint and z overlap);
    ≤ 0 when they are apart or only touch."""
    return min(footprint_penetration(a, b), -interval_gap(a.z0, a.z1, b.z0, b.z1))


def to_local(box: Box, x: float, y: float) -> tuple[float, float]:
    """A table-frame point in the box's own footprint frame (origin at its centre)."""
    c, s = math.cos(math.radians(box.yaw)), math.sin(math.radians(box.yaw))
    dx, dy = x - box.x, y - box.y
    return (c * dx + s * dy, -s * dx + c * dy)


def point_box_distance(point: Vec3, box: Box) -> float:
    """Euclidean distance from a point to a box (0 inside)."""
    lx, ly = to_local(box, point[0], point[1])
    dx = max(abs(lx) - box.w / 2.0, 0.0)
    dy = max(abs(ly) - box.d / 2.0, 0.0)
    dz = max(box.z0 - point[2], point[2] - box.z1, 0.0)
    return math.sqrt(dx * dx + dy * dy + dz * dz)


def rotate_xy(x: float, y: float, degrees: float) -> tuple[float, float]:
    """``(x, y)`` turned by ``degrees`` about the origin."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return (c * x - s * y, s * x + c * y)


def wrap_degrees(angle: float) -> float:
    """An angle in degrees wrapped to ``(-180, 180]``."""
    a = math.fmod(angle + 180.0, 360.0)
    if a <= 0.0:
        a += 360.0
    return a - 180.0
