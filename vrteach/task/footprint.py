"""From a blob to a footprint on the table: completion of partly hidden parts, yaw, depth tops."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.calibration import Calibration, FloatArray
from vrteach.task.location import Blob, Depth, Image
from vrteach.world.layout import Layout

FIT_MM, FIT_RATIO = 2.5, 0.06
"""A measured footprint side within this (mm, or this fraction) of the described one fits;
beyond it the part is treated as partly hidden (or not this part)."""


def hidden_direction(
    blob: Blob,
    found: dict[str, list[Blob]],
    calibration: Calibration,
    z: float,
    centre: tuple[float, float],
    camera: bool = True,
) -> tuple[float, float] | None:
    """Unit table direction from the part towards what hides it: a touching blob, else
    the camera (``None`` instead with ``camera=False``)."""
    bx, by, bw, bh = blob.bbox
    best: tuple[float, Blob] | None = None
    for blobs in found.values():
        for other in blobs:
            if other is blob or other.area < 4 * 12:
                continue
            ox, oy, ow, oh = other.bbox
            if ox > bx + bw + 2 or bx > ox + ow + 2 or oy > by + bh + 2 or by > oy + oh + 2:
                continue
            # Touching in the image: a corner of either hull within a few pixels of (or
            # inside) the other.
            gap = min(_hull_gap(other.hull, blob.hull), _hull_gap(blob.hull, other.hull))
            if gap <= 3.0 and (best is None or other.area > best[1].area):
                best = (gap, other)
    if best is not None:
        # Towards where the nearer part touches this one (its contact with this blob,
        # mapped through this part's base plane; a tall occluder's centroid is far off).
        corners = best[1].hull
        d = np.linalg.norm(corners[:, None, :] - blob.hull[None, :, :], axis=2)
        contact = corners[d.min(axis=1) <= d.min() + 2.0].mean(axis=0)
        mine = np.asarray(blob.centroid)
        step = (contact - mine) / max(float(np.linalg.norm(contact - mine)), 1e-9)
        ends = calibration.to_plane([mine, mine + 5.0 * step], z)
        v = ends[1] - ends[0]
        n = float(np.linalg.norm(v))
        return (0.0, 0.0) if n < 1e-9 else (float(v[0] / n), float(v[1] / n))
    elif not camera:
        return None
    else:
        c = calibration.centre
        target = np.array([c[0], c[1]])
    v = np.asarray(target, np.float64) - np.asarray(centre, np.float64)
    n = float(np.linalg.norm(v))
    return (0.0, 0.0) if n < 1e-9 else (float(v[0] / n), float(v[1] / n))


WORN_PX = 4.0
"""A footprint this many pixels short along the line of sight, with nothing touching it, has
worn ends rather than a hidden side."""


def towards_camera(
    calibration: Calibration,
    centre: tuple[float, float],
    z: float,
    seen: tuple[float, float],
    want: tuple[float, float],
) -> tuple[float, float]:
    """Unit direction towards the camera's foot, or none when the shortfall is worn ends."""
    c = calibration.centre
    v = np.array([c[0] - centre[0], c[1] - centre[1]])
    v /= max(float(np.linalg.norm(v)), 1e-9)
    ends = calibration.project([(centre[0], centre[1], z), (centre[0] + v[0], centre[1] + v[1], z)])
    mm_px = 1.0 / max(float(np.linalg.norm(ends[1] - ends[0])), 1e-9)
    short = max(want[0] - seen[0], want[1] - seen[1])
    if short <= WORN_PX * mm_px:
        return (0.0, 0.0)
    return (float(v[0]), float(v[1]))


def tops_on_table(
    blobs: Sequence[Blob], tops: Sequence[float], calibration: Calibration, layout: Layout
) -> list[bool]:
    """Per blob, whether it, seen as the top face of a part ``top`` mm high, lies on the
    table (for any of ``tops``)."""
    if not blobs:
        return []
    w, d = layout.table_size
    on = np.zeros(len(blobs), bool)
    centroids = [b.centroid for b in blobs]
    for z in tops:
        xy = calibration.to_plane(centroids, z)
        on |= (np.abs(xy[:, 0]) <= w / 2) & (xy[:, 1] >= 0.0) & (xy[:, 1] <= d)
    return [bool(v) for v in on]


def _hull_gap(a: FloatArray, b: FloatArray) -> float:
    """The smallest distance from a corner of ``a`` to polygon ``b`` (0 inside it)."""
    poly = b.astype(np.float32).reshape(-1, 1, 2)
    d = [cv2.pointPolygonTest(poly, (float(x), float(y)), True) for x, y in a]
    return max(0.0, -max(d))


def is_short(seen: tuple[float, float], want: tuple[float, float]) -> bool:
    """Whether a measured footprint side is shorter than described beyond the fit."""
    return any(
        full - got > max(FIT_MM, FIT_RATIO * full) for got, full in zip(seen, want, strict=True)
    )


def complete_hidden(
    centre: tuple[float, float],
    yaw: float,
    seen: tuple[float, float],
    want: tuple[float, float],
    away: tuple[float, float],
    poly: npt.NDArray[Any],
) -> tuple[tuple[float, float], float, float, bool]:
    """The centre and size of a partly hidden footprint, kept on its visible sides."""
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    axes = (np.array([c, s]), np.array([-s, c]))
    rel = np.asarray(poly, np.float64).reshape(-1, 2)
    cx, cy = centre
    new = np.array([cx, cy])
    sizes = []
    sure = True
    for axis, got, full in zip(axes, seen, want, strict=True):
        proj = rel @ axis
        lo, hi = float(proj.min()), float(proj.max())
        if abs(got - full) <= max(FIT_MM, FIT_RATIO * full):
            sizes.append(got)
            continue
        if got > full:
            # Longer than described is no hiding: an outline grown at its edges (blur, a
            # darker neighbour) grows both sides alike, so its middle stays.
            sizes.append(full)
            continue
        toward = float(axis @ np.asarray(away))
        if abs(toward) < 0.3:
            sure = False
            mid = (lo + hi) / 2.0
        elif toward > 0:
            mid = lo + full / 2.0  # the hidden side is +axis: keep the low side
        else:
            mid = hi - full / 2.0
        cur = float(new @ axis)
        new = new + axis * (mid - cur)
        sizes.append(full)
    return (float(new[0]), float(new[1])), sizes[0], sizes[1], sure


def top_from_depth(
    blob: Blob, classes: Image, index: int, depth: Depth, calibration: Calibration
) -> float | None:
    """The height of the blob's top face from the depth image, or None with too few readings."""
    x, y, w, h = blob.bbox
    # Every other pixel of the blob's box is plenty for one height, and four times cheaper.
    rows, cols = slice(y, y + h, 2), slice(x, x + w, 2)
    d = depth[rows, cols]
    ok = (classes[rows, cols] == index) & (d > 0)
    # Table z of a pixel is linear in its depth: z = Cz + dz(u, v) * depth.
    z = calibration.ray_z_map()[rows, cols][ok] * d[ok] + np.float32(calibration.centre[2])
    if z.size < 5:
        return None
    # The top face is the highest flat patch: the mean of what lies near the top
    # (the 97th percentile, not the maximum, so that a few noisy readings do not count).
    k = int(0.97 * (z.size - 1))
    hi = float(np.partition(z, k)[k])
    return float(z[z >= hi - 4.0].mean())


def normal_yaw(
    angle: float, w: float, d: float, described: tuple[float, float, float]
) -> tuple[float, float, float]:
    """minAreaRect's angle and sides as a yaw in [-90, 90) with sides ordered as described."""
    # minAreaRect's angle is that of its first side (length w); a box's yaw is only known
    # modulo 180°, and modulo 90° when its footprint is square.
    yaw = angle
    dw, dd = described[0], described[1]
    elongated = max(dw, dd) > 1.2 * min(dw, dd)
    if elongated:
        if (w >= d) != (dw >= dd):
            yaw += 90.0
            w, d = d, w
        yaw = (yaw + 90.0) % 180.0 - 90.0
    else:
        while yaw > 45.0:
            yaw -= 90.0
            w, d = d, w
        while yaw <= -45.0:
            yaw += 90.0
            w, d = d, w
    if abs(yaw) < 1e-9:
        yaw = 0.0
    return yaw, w, d
