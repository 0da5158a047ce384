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


Poly = list[tuple[float, float]]


def _corners(box: Box) -> Poly:
    # Plain floats: for four corners Python arithmetic is far quicker than numpy.
    c, s = math.cos(math.radians(box.yaw)), math.sin(math.radians(box.yaw))
    hw, hd = box.w / 2.0, box.d / 2.0
    x, y = box.x, box.y
    return [
        (x + c * -hw - s * -hd, y + s * -hw + c * -hd),
        (x + c * hw - s * -hd, y + s * hw + c * -hd),
        (x + c * hw - s * hd, y + s * hw + c * hd),
        (x + c * -hw - s * hd, y + s * -hw + c * hd),
    ]


def _radius(box: Box) -> float:
    return math.hypot(box.w, box.d) / 2.0


def _aligned(a: Box, b: Box) -> tuple[float, float, float, float] | None:
    """When the footprints' edges are parallel (yaws differ by a multiple of 90°): the
    centre offset of ``a`` in ``b``'s frame and the summed half extents; else ``None``."""
    rel = (a.yaw - b.yaw) % 90.0
    if min(rel, 90.0 - rel) > 1e-9:
        return None
    quarter = round((a.yaw - b.yaw) / 90.0) % 2
    aw, ad = (a.d, a.w) if quarter else (a.w, a.d)
    c, s = math.cos(math.radians(b.yaw)), math.sin(math.radians(b.yaw))
    dx, dy = a.x - b.x, a.y - b.y
    return (c * dx + s * dy, -s * dx + c * dy, (aw + b.w) / 2.0, (ad + b.d) / 2.0)


def polygon_area(poly: Array | Poly) -> float:
    """Area of a simple polygon given as ``(n, 2)`` vertices (shoelace)."""
    pts = [(float(p[0]), float(p[1])) for p in poly]
    n = len(pts)
    if n < 3:
        return 0.0
    total = 0.0
    for i in range(n):
        x0, y0 = pts[i]
        x1, y1 = pts[(i + 1) % n]
        total += x0 * y1 - x1 * y0
    return abs(total) / 2.0


def clip_convex(subject: Array | Poly, clip: Array | Poly) -> Array:
    """Sutherland–Hodgman: the part of convex ``subject`` inside convex ``clip`` (both CCW)."""
    out = _clip(
        [(float(p[0]), float(p[1])) for p in subject], [(float(p[0]), float(p[1])) for p in clip]
    )
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def _clip(subject: Poly, clip: Poly) -> Poly:
    out = subject
    n = len(clip)
    for i in range(n):
        if not out:
            break
        ax, ay = clip[i]
        bx, by = clip[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        points = out
        out = []
        m = len(points)
        for j in range(m):
            px, py = points[j]
            qx, qy = points[(j + 1) % m]
            sp = ex * (py - ay) - ey * (px - ax)
            sq = ex * (qy - ay) - ey * (qx - ax)
            if sp >= 0:
                out.append((px, py))
            if (sp >= 0) != (sq >= 0):
                t = sp / (sp - sq)
                out.append((px + t * (qx - px), py + t * (qy - py)))
    return out


def overlap_area(a: Box, b: Box) -> float:
    """Area (mm²) shared by two boxes' footprints."""
    if math.hypot(a.x - b.x, a.y - b.y) >= _radius(a) + _radius(b):
        return 0.0
    fast = _aligned(a, b)
    if fast is not None:
        # Parallel rectangles: the overlap is a rectangle.
        lx, ly, hx, hy = fast
        aw, ad = hx - b.w / 2.0, hy - b.d / 2.0
        ox = min(lx + aw, b.w / 2.0) - max(lx - aw, -b.w / 2.0)
        oy = min(ly + ad, b.d / 2.0) - max(ly - ad, -b.d / 2.0)
        return max(ox, 0.0) * max(oy, 0.0)
    return polygon_area(_clip(_corners(a), _corners(b)))


def _sat(ca: Poly, cb: Poly) -> float:
    best = math.inf
    for poly in (ca, cb):
        for i in range(2):
            x0, y0 = poly[i]
            x1, y1 = poly[i + 1]
            nx, ny = y0 - y1, x1 - x0
            length = math.hypot(nx, ny)
            nx, ny = nx / length, ny / length
            pa = [px * nx + py * ny for px, py in ca]
            pb = [px * nx + py * ny for px, py in cb]
            depth = min(max(pa) - min(pb), max(pb) - min(pa))
            if depth < best:
                best = depth
    return best


def footprint_penetration(a: Box, b: Box) -> float:
    """Separating-axis depth of two footprints: > 0 overlap depth, ≤ 0 minus the gap along
    the best separating axis (a lower bound of the true gap)."""
    fast = _aligned(a, b)
    if fast is not None:
        lx, ly, hx, hy = fast
        return min(hx - abs(lx), hy - abs(ly))
    return _sat(_corners(a), _corners(b))


def _segment_point_distance(
    px: float, py: float, a: tuple[float, float], b: tuple[float, float]
) -> float:
    abx, aby = b[0] - a[0], b[1] - a[1]
    denom = abx * abx + aby * aby
    t = ((px - a[0]) * abx + (py - a[1]) * aby) / denom if denom > 1e-12 else 0.0
    t = min(max(t, 0.0), 1.0)
    return math.hypot(px - (a[0] + t * abx), py - (a[1] + t * aby))


def footprint_distance(a: Box, b: Box) -> float:
    """Euclidean gap between two footprints (0 when they touch or overlap)."""
    fast = _aligned(a, b)
    if fast is not None:
        lx, ly, hx, hy = fast
        return math.hypot(max(abs(lx) - hx, 0.0), max(abs(ly) - hy, 0.0))
    ca, cb = _corners(a), _corners(b)
    if _sat(ca, cb) >= 0.0:
        return 0.0
    best = math.inf
    for poly, other in ((ca, cb), (cb, ca)):
        for px, py in poly:
            for i in range(4):
                d = _segment_point_distance(px, py, other[i], other[(i + 1) % 4])
                if d < best:
                    best = d
    return best


def interval_gap(a0: float, a1: float, b0: float, b1: float) -> float:
    """Gap between intervals ``[a0, a1]`` and ``[b0, b1]`` (negative: overlap depth)."""
    return max(a0 - b1, b0 - a1)


def box_distance(a: Box, b: Box) -> float:
    """Euclidean gap between two boxes (0 when they touch or overlap)."""
    dz = max(0.0, interval_gap(a.z0, a.z1, b.z0, b.z1))
    dxy = footprint_distance(a, b)
    return math.hypot(dxy, dz)


def boxes_within(a: Box, b: Box, limit: float) -> bool:
    """Whether two boxes are at most ``limit`` apart (a quick test first)."""
    far = math.hypot(a.x - b.x, a.y - b.y) - _radius(a) - _radius(b)
    dz = interval_gap(a.z0, a.z1, b.z0, b.z1)
    if far > limit or dz > limit:
        return False
    # The separating-axis gap is a lower bound of the true gap.
    gap = -footprint_penetration(a, b)
    if gap > 0.0 and math.hypot(gap, max(dz, 0.0)) > limit:
        return False
    return box_distance(a, b) <= limit


def box_penetration(a: Box, b: Box) -> float:
    """How deep two boxes interpenetrate (mm, the smaller of footprint and z overlap);
    ≤ 0 when they are apart or only touch."""
    dz = -interval_gap(a.z0, a.z1, b.z0, b.z1)
    if dz <= 0.0:
        return dz
    if math.hypot(a.x - b.x, a.y - b.y) >= _radius(a) + _radius(b):
        return min(dz, -1.0)
    return min(footprint_penetration(a, b), dz)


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
