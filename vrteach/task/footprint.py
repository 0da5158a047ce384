"""From a blob to a footprint on the table: completion of partly hidden parts, yaw, depth tops."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.calibration import Calibration, FloatArray
from vrteach.task.circle_fit import SHRINK_PRIOR, CircleFit, fit_circle, mm_per_px
from vrteach.task.location import Blob, Depth, Image
from vrteach.world.layout import Layout, PartSpec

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


ROUND_KINDS = frozenset({"peg", "pole", "ring"})
"""Kinds whose footprint is a disc (upright cylinders): measured by :mod:`circle_fit`."""


def is_round(part: PartSpec) -> bool:
    """Whether the part's footprint is a disc: a round kind with equal sides."""
    w, d = part.size[0], part.size[1]
    return part.kind in ROUND_KINDS and abs(w - d) <= 0.02 * max(w, d)


BOX_FILL = 0.9
"""An outline of a round kind's size filling this much of its rectangle is a box's (a
square peg): a disc fills π/4 of it."""


def box_like(poly: npt.NDArray[Any], size: tuple[float, float, float]) -> bool:
    """Whether a round kind's outline is a square prism's: the described sides, full."""
    pts = np.asarray(poly, np.float32).reshape(-1, 1, 2)
    (_cx, _cy), (w, d), _angle = cv2.minAreaRect(pts)
    fill = float(cv2.contourArea(pts)) / max(float(w * d), 1e-6)
    sides = sorted((float(w), float(d)))
    return fill >= BOX_FILL and all(
        abs(got - want) <= max(FIT_MM, FIT_RATIO * want)
        for got, want in zip(sides, sorted(size[:2]), strict=True)
    )


@dataclass(frozen=True, slots=True)
class RoundFootprint:
    """A round part's footprint: where, how much of it was seen, and what to say."""

    centre: tuple[float, float]
    diameter: float
    """Measured across its outline where seen (the described one when partly hidden)."""
    visible: float
    poly: npt.NDArray[Any]
    """The outline the circle was fitted to."""
    note: str | None
    score: float
    """How well the cylinder explains the blob in the image: the share of its silhouette
    covered less three times the share of the blob outside it."""
    mm_per_px: float


GROWN_PX, BEYOND_PX = -0.5, 3.0
"""An outline more than half a pixel outside its disc all round is grown (blur, a
neighbour's mixed edge); reaching more than three pixels beyond it on one side is something
else's (a shadow, a neighbour's edge) or a misfit."""

OUTSIDE = 0.15
"""A blob with more than this share outside its fitted cylinder's silhouette is flagged."""

MIN_SEEN = 0.85
"""A round part with less of its silhouette seen than this is reported partly hidden."""


def round_footprint(
    blob_hull: npt.NDArray[Any],
    planes: tuple[npt.NDArray[Any], npt.NDArray[Any], npt.NDArray[Any]],
    diameter: float,
    calibration: Calibration,
    bottom: float,
    top_z: float,
) -> RoundFootprint | None:
    """The disc of ``diameter`` fitted to the blob's outline on the table.

    ``planes`` are the blob's outline as the two-plane footprint, mapped through the top
    plane and through the bottom plane. The two-plane footprint is the disc when the whole
    silhouette is seen; when only the top face reads as the part (a white part's shaded
    sides), or its base or its top is hidden, the top or the bottom plane's outline holds an
    arc of it instead. Each fit is checked in the image: the cylinder it puts on the table,
    projected, must hold the blob (what is seen of a part lies inside its silhouette), and
    the share of that silhouette the blob covers is the part's visible fraction. ``None``
    when no outline has an arc of the disc."""
    radius = diameter / 2.0
    hull = np.asarray(blob_hull, np.float32).reshape(-1, 1, 2)
    hull_area = float(cv2.contourArea(hull))
    best: tuple[float, CircleFit, npt.NDArray[Any], float, int, float] | None = None
    first = np.asarray(planes[0], np.float64).reshape(-1, 2)
    middle = (float(first[:, 0].mean()), float(first[:, 1].mean()))
    scales = {z: mm_per_px(calibration, middle, z) for z in (bottom, top_z)}
    for which, (poly, z) in enumerate(zip(planes, (bottom, top_z, bottom), strict=True)):
        pts = np.asarray(poly, np.float64).reshape(-1, 2)
        if len(pts) < 3:
            continue
        fit = fit_circle(pts, radius, scales[z])
        if fit is None:
            continue
        covered, outside = _in_image(calibration, fit, radius, bottom, top_z, hull, hull_area)
        score = covered - 3.0 * outside - (0.1 if which else 0.0)
        if best is None or score > best[0] + 1e-9:
            best = (score, fit, pts, covered, which, outside)
        if which == 0 and covered >= 0.7 and outside <= 0.1:
            # Most of the blob is this cylinder's silhouette: the other outlines are for
            # a two-plane footprint that is not the disc's.
            break
    if best is None:
        return None
    score, fit, pts, visible, which, outside = best
    visible = min(visible, 1.0)
    centre = fit.centre
    if which == 0:
        # The diameter of the disc of the outline's area.
        across = 2.0 * math.sqrt(float(cv2.contourArea(pts.astype(np.float32))) / math.pi)
    else:
        across = diameter - 2.0 * (fit.shrink_px - SHRINK_PRIOR) * fit.mm_per_px
    off = abs(across - diameter) > max(FIT_MM, FIT_RATIO * diameter)
    note = None
    if fit.shrink_px < GROWN_PX and off and across > diameter:
        if which == 0:
            # Grown all round (blur, a darker neighbour) grows every side alike: its
            # middle stays.
            m = cv2.moments(pts.astype(np.float32))
            if m["m00"] > 0:
                centre = (m["m10"] / m["m00"], m["m01"] / m["m00"])
        note = (
            f"its outline measured {across:.1f} mm across, larger than described "
            f"({diameter:.1f} mm): placed at its middle (uncertain)"
        )
    elif outside > OUTSIDE:
        note = (
            f"{100 * outside:.0f} % of its blob lies outside the silhouette of a cylinder "
            f"{diameter:.1f} mm across and {top_z - bottom:.1f} mm high: is this blob really "
            "this part?"
        )
    elif visible < MIN_SEEN:
        arc = ("its visible arc", "its top face", "its base")[which]
        note = (
            f"partly hidden: about {100 * visible:.0f} % of its silhouette seen; placed by a "
            f"circle of its described diameter {diameter:.1f} mm fitted to {arc}"
            + (" (uncertain)" if fit.seen < 0.5 or which else "")
        )
    elif which == 0 and fit.beyond_px > BEYOND_PX and fit.seen < 0.9:
        note = (
            f"its outline reaches {fit.beyond_px * fit.mm_per_px:.1f} mm beyond the circle "
            "fitted to the rest of it (a shadow or a neighbour's edge?): placed by the rest "
            "(uncertain)"
        )
    if visible < MIN_SEEN or fit.shrink_px < GROWN_PX:
        across = diameter
    return RoundFootprint(centre, round(across, 3), visible, pts, note, score, fit.mm_per_px)


def _in_image(
    calibration: Calibration,
    fit: CircleFit,
    radius: float,
    bottom: float,
    top_z: float,
    hull: npt.NDArray[np.float32],
    hull_area: float,
) -> tuple[float, float]:
    """The share of the fitted cylinder's silhouette the blob covers, and the share of the
    blob outside it."""
    t = np.arange(24) * (2.0 * math.pi / 24)
    # Half a pixel in: the blob's hull runs through its outermost pixels' centres.
    r = max(radius - 0.5 * fit.mm_per_px, 0.1)
    ring = np.column_stack([fit.centre[0] + r * np.cos(t), fit.centre[1] + r * np.sin(t)])
    return silhouette_agreement(calibration, ring, bottom, top_z, hull, hull_area)


def box_corners(
    centre: tuple[float, float], yaw: float, w: float, d: float, inset: float = 0.0
) -> npt.NDArray[np.float64]:
    """The four corners of a footprint rectangle, each side moved ``inset`` mm in."""
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    hw, hd = max(w / 2 - inset, 0.05), max(d / 2 - inset, 0.05)
    local = np.array([[-hw, -hd], [hw, -hd], [hw, hd], [-hw, hd]])
    out: npt.NDArray[np.float64] = local @ np.array([[c, s], [-s, c]]) + np.asarray(centre)
    return out


def silhouette_agreement(
    calibration: Calibration,
    outline: npt.NDArray[Any],
    bottom: float,
    top_z: float,
    hull: npt.NDArray[np.float32],
    hull_area: float,
) -> tuple[float, float]:
    """For an upright prism on the footprint ``outline`` ((N, 2) mm) from ``bottom`` to
    ``top_z``: the share of its silhouette the blob's ``hull`` covers, and the share of the
    blob outside it."""
    pts = np.vstack([np.column_stack([outline, np.full(len(outline), z)]) for z in (bottom, top_z)])
    shape = cv2.convexHull(calibration.project(pts).astype(np.float32))
    area = float(cv2.contourArea(shape))
    if area <= 0 or hull_area <= 0:
        return 0.0, 1.0
    both, _ = cv2.intersectConvexConvex(shape, hull)
    return float(both) / area, max(0.0, 1.0 - float(both) / hull_area)


DISC_MARGIN = 0.25
"""How much worse than the box the disc may explain a round kind's blob and still be taken."""


def prefer_disc(
    calibration: Calibration,
    disc: RoundFootprint,
    box: tuple[tuple[float, float], float, float, float],
    bottom: float,
    top_z: float,
    blob_hull: npt.NDArray[Any],
) -> bool:
    """Whether the disc explains the blob at least as well as the box measured for the
    same part (``centre, yaw, w, d``): a round kind may be a square prism (a square peg)."""
    hull = np.asarray(blob_hull, np.float32).reshape(-1, 1, 2)
    hull_area = float(cv2.contourArea(hull))
    centre, yaw, w, d = box
    inset = 0.5 * disc.mm_per_px
    covered, outside = silhouette_agreement(
        calibration, box_corners(centre, yaw, w, d, inset), bottom, top_z, hull, hull_area
    )
    # A box put round a disc's blob covers less of its silhouette but holds what grew out
    # of the disc (a bloom, a neighbour's edge); a disc in a square prism's blob leaves its
    # corners out, which costs three times as much.
    return disc.score >= covered - 3.0 * outside - DISC_MARGIN
