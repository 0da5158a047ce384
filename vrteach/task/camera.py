"""The synthetic camera: renders a task layout as a colour (and depth) image with ground truth.

Parts are drawn as the boxes their layout gives (footprint ``size`` w × d at
``position``, height h, turned by ``yaw``) in a flat matte colour per named
colour, on a grey table, by ray casting with a pinhole camera (``K [R|t]``,
no distortion). To make the images honest test material for the locator the
renderer varies what a real cell varies: a directional light from a random
direction above the table (shading the faces, casting shadows onto the
table), overall brightness and colour temperature, a brightness gradient
across the image, sensor noise, and anti-aliased edges (supersampling).
Every variation comes from one seed, so a seed reproduces an image exactly.

The optional depth image holds, per pixel, the camera-frame z of the surface
seen (mm, ``uint16``, 0 = no reading) with Gaussian noise — what a
structured-light sensor registered to the colour camera reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.calibration import Calibration, FloatArray, look_at
from vrteach.world.layout import Layout, PartSpec

ALBEDO: dict[str, tuple[int, int, int]] = {
    "red": (40, 40, 210),
    "orange": (20, 120, 230),
    "yellow": (30, 210, 230),
    "green": (50, 170, 40),
    "cyan": (200, 190, 30),
    "blue": (200, 80, 30),
    "purple": (170, 40, 120),
    "magenta": (180, 40, 200),
    "white": (220, 220, 220),
    "black": (35, 35, 35),
    "grey": (128, 128, 128),
}
"""BGR colour of each named colour under white light, full intensity."""

TABLE_BGR = (150.0, 155.0, 160.0)
FLOOR_BGR = (60.0, 62.0, 66.0)


@dataclass(frozen=True, slots=True)
class CameraSpec:
    """Where the camera is and what it is like (640×480, ~850 mm above the table, tilted)."""

    width: int = 640
    height: int = 480
    focal: float = 760.0
    """Focal length in pixels (square pixels, principal point at the image centre)."""
    position: tuple[float, float, float] = (0.0, -280.0, 850.0)
    target: tuple[float, float, float] = (0.0, 270.0, 0.0)

    def calibration(self) -> Calibration:
        """The exact calibration of this camera."""
        k = np.array(
            [
                [self.focal, 0.0, (self.width - 1) / 2.0],
                [0.0, self.focal, (self.height - 1) / 2.0],
                [0.0, 0.0, 1.0],
            ]
        )
        r, t = look_at(self.position, self.target)
        return Calibration.from_camera(k, r, t, (self.width, self.height))


@dataclass(frozen=True, slots=True)
class Lighting:
    """The light and the sensor for one image (all drawn from the seed by :meth:`random`)."""

    direction: tuple[float, float, float] = (0.3, -0.4, 0.87)
    """Unit vector from the table towards the light."""
    ambient: float = 0.4
    gain: float = 1.0
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Per-channel (BGR) colour-temperature factors."""
    gradient: tuple[float, float] = (0.0, 0.0)
    """Relative brightness change from the image centre to its right / bottom edge."""
    shadow: float = 0.45
    """Fraction of the light a shadow on the table removes."""
    noise: float = 2.5
    """Standard deviation of the colour noise (grey levels)."""
    depth_noise: float = 0.8
    """Standard deviation of the depth noise (mm)."""

    @classmethod
    def random(cls, rng: np.random.Generator) -> Lighting:
        """A plausible cell lighting: light 50–80° above the table, ±25 % brightness."""
        elevation = math.radians(rng.uniform(50.0, 80.0))
        azimuth = rng.uniform(0.0, 2.0 * math.pi)
        direction = (
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        )
        warm = rng.uniform(-0.05, 0.05)
        return cls(
            direction=direction,
            ambient=float(rng.uniform(0.35, 0.5)),
            gain=float(rng.uniform(0.75, 1.25)),
            tint=(1.0 - warm, 1.0, 1.0 + warm),
            gradient=(float(rng.uniform(-0.15, 0.15)), float(rng.uniform(-0.15, 0.15))),
            shadow=float(rng.uniform(0.3, 0.55)),
            noise=float(rng.uniform(1.5, 4.0)),
        )


@dataclass(frozen=True)
class Rendered:
    """A rendered cell: BGR image, optional depth (mm, uint16), the calibration and the truth."""

    image: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.uint16] | None
    calibration: Calibration
    truth: Layout
    lighting: Lighting = field(default_factory=Lighting)

    def to_json(self) -> dict[str, object]:
        """Sizes, the calibration, the lighting and the ground-truth parts (not the pixels)."""
        return {
            "image_size": [int(self.image.shape[1]), int(self.image.shape[0])],
            "depth": self.depth is not None,
            "calibration": self.calibration.to_json(),
            "lighting": {
                "direction": [round(v, 6) for v in self.lighting.direction],
                "ambient": round(self.lighting.ambient, 6),
                "gain": round(self.lighting.gain, 6),
            },
            "truth": [_part_json(p) for p in self.truth.parts],
        }

    def __str__(self) -> str:
        h, w = self.image.shape[:2]
        names = ", ".join(p.name for p in self.truth.parts)
        return f"rendered {w}x{h} cell of {self.truth.name!r} ({names})"


def _part_json(p: PartSpec) -> dict[str, object]:
    return {
        "kind": p.kind,
        "color": p.color,
        "position": [round(v, 3) for v in p.position],
        "size": [round(v, 3) for v in p.size],
        "yaw": round(p.yaw, 3),
    }


def render_cell(
    layout: Layout,
    camera: CameraSpec | None = None,
    seed: int = 0,
    *,
    lighting: Lighting | None = None,
    depth: bool = True,
    supersample: int = 3,
) -> Rendered:
    """Render ``layout`` as the camera sees it; ``seed`` fixes lighting and noise."""
    cam = camera or CameraSpec()
    rng = np.random.default_rng(seed)
    light = lighting or Lighting.random(rng)
    calib = cam.calibration()
    ss = max(1, int(supersample))
    w, h = cam.width * ss, cam.height * ss
    # Sample positions in native pixel coordinates (pixel centres are integers).
    us = (np.arange(w, dtype=np.float64) + 0.5) / ss - 0.5
    vs = (np.arange(h, dtype=np.float64) + 0.5) / ss - 0.5
    k_inv = np.linalg.inv(calib.camera_matrix)
    m = calib.rotation.T @ k_inv  # pixel (u, v, 1) -> table-frame ray with camera-z = 1
    centre = calib.centre
    lvec = np.asarray(light.direction, dtype=np.float64)
    lvec /= np.linalg.norm(lvec)

    # The table plane everywhere first.
    dz = m[2, 0] * us[None, :] + m[2, 1] * vs[:, None] + m[2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_table = np.where(dz < -1e-12, -centre[2] / dz, np.inf)
    tx = centre[0] + t_table * (m[0, 0] * us[None, :] + m[0, 1] * vs[:, None] + m[0, 2])
    ty = centre[1] + t_table * (m[1, 0] * us[None, :] + m[1, 1] * vs[:, None] + m[1, 2])
    half_w = layout.table_size[0] / 2.0
    on_table = (np.abs(tx) <= half_w) & (ty >= 0.0) & (ty <= layout.table_size[1])
    texture = rng.normal(0.0, 1.0, (h // (4 * ss) + 2, w // (4 * ss) + 2)).astype(np.float32)
    texture = _upsample(texture, w, h) * 4.0
    lit_table = 0.55 + 0.45 * max(lvec[2], 0.0)
    img = np.empty((h, w, 3), np.float32)
    for ch in range(3):
        base = np.where(on_table, TABLE_BGR[ch], FLOOR_BGR[ch]).astype(np.float32)
        img[..., ch] = (base + texture) * lit_table
    zbuf = t_table.astype(np.float64)

    shadow = np.zeros((h, w), np.uint8)
    for part in layout.parts:
        _shadow_polygon(part, lvec, calib, ss, shadow)
    img[shadow > 0] *= 1.0 - light.shadow

    for part in layout.parts:
        _draw_box(part, calib, m, centre, us, vs, lvec, light, img, zbuf, ss)

    # Light level, colour temperature and the brightness gradient.
    gx = np.linspace(-1.0, 1.0, w, dtype=np.float32)[None, :] * light.gradient[0]
    gy = np.linspace(-1.0, 1.0, h, dtype=np.float32)[:, None] * light.gradient[1]
    field_gain = (1.0 + gx + gy) * light.gain
    for ch in range(3):
        img[..., ch] *= field_gain * light.tint[ch]

    small = np.asarray(
        cv2.resize(img, (cam.width, cam.height), interpolation=cv2.INTER_AREA), np.float32
    )
    small += rng.normal(0.0, light.noise, small.shape).astype(np.float32)
    image = np.clip(np.rint(small), 0, 255).astype(np.uint8)

    depth_img: npt.NDArray[np.uint16] | None = None
    if depth:
        z = zbuf.reshape(cam.height, ss, cam.width, ss)
        finite = np.isfinite(z)
        zsum = np.where(finite, z, 0.0).sum(axis=(1, 3))
        count = finite.sum(axis=(1, 3))
        with np.errstate(invalid="ignore", divide="ignore"):
            zmean = np.where(count == ss * ss, zsum / np.maximum(count, 1), 0.0)
        zmean = zmean + rng.normal(0.0, light.depth_noise, zmean.shape) * (zmean > 0)
        depth_img = np.clip(np.rint(zmean), 0, 65535).astype(np.uint16)
    return Rendered(image, depth_img, calib, layout, light)


def _upsample(a: npt.NDArray[np.float32], w: int, h: int) -> npt.NDArray[np.float32]:

    return np.asarray(cv2.resize(a, (w, h), interpolation=cv2.INTER_CUBIC), np.float32)


def box_corners(part: PartSpec) -> FloatArray:
    """The 8 corners ``(8, 3)`` of a part's box in the table frame."""
    x, y, z = part.position
    sw, sd, sh = part.size
    c, s = math.cos(math.radians(part.yaw)), math.sin(math.radians(part.yaw))
    out = []
    for dzv in (0.0, sh):
        for lx, ly in ((-sw / 2, -sd / 2), (sw / 2, -sd / 2), (sw / 2, sd / 2), (-sw / 2, sd / 2)):
            out.append((x + c * lx - s * ly, y + s * lx + c * ly, z + dzv))
    return np.asarray(out, dtype=np.float64)


def _shadow_polygon(
    part: PartSpec, lvec: FloatArray, calib: Calibration, ss: int, mask: npt.NDArray[np.uint8]
) -> None:

    if lvec[2] <= 1e-6:
        return
    corners = box_corners(part)
    ground = corners - np.outer(corners[:, 2] / lvec[2], lvec)
    ground[:, 2] = 0.0
    uv = calib.project(ground)
    hull = cv2.convexHull(((uv + 0.5) * ss - 0.5).astype(np.float32))
    pts = np.rint(hull * 16).astype(np.int32)
    cv2.fillConvexPoly(mask, pts, 1, lineType=cv2.LINE_8, shift=4)


def _draw_box(
    part: PartSpec,
    calib: Calibration,
    m: FloatArray,
    centre: FloatArray,
    us: FloatArray,
    vs: FloatArray,
    lvec: FloatArray,
    light: Lighting,
    img: npt.NDArray[np.float32],
    zbuf: npt.NDArray[np.float64],
    ss: int,
) -> None:
    h, w = zbuf.shape
    uv = calib.project(box_corners(part))
    if not np.all(np.isfinite(uv)):
        return
    x0 = max(math.floor((uv[:, 0].min() + 0.5) * ss) - 1, 0)
    x1 = min(math.ceil((uv[:, 0].max() + 0.5) * ss) + 1, w)
    y0 = max(math.floor((uv[:, 1].min() + 0.5) * ss) - 1, 0)
    y1 = min(math.ceil((uv[:, 1].max() + 0.5) * ss) + 1, h)
    if x0 >= x1 or y0 >= y1:
        return
    uu, vv = np.meshgrid(us[x0:x1], vs[y0:y1])
    d = np.stack([m[i, 0] * uu + m[i, 1] * vv + m[i, 2] for i in range(3)], axis=-1)
    # Into the box's own frame: centre of the footprint at the origin, axes along the box.
    yaw = math.radians(part.yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # table -> box
    o = rot @ (centre - np.asarray(part.position, dtype=np.float64))
    dl = d @ rot.T
    half = np.array([part.size[0] / 2, part.size[1] / 2, part.size[2] / 2])
    o = o - np.array([0.0, 0.0, half[2]])
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dl
        t1 = (-half - o) * inv
        t2 = (half - o) * inv
    tmin = np.minimum(t1, t2)
    tmax = np.maximum(t1, t2)
    tnear = np.nanmax(tmin, axis=-1)
    tfar = np.nanmin(tmax, axis=-1)
    face_axis = np.nanargmax(tmin, axis=-1)
    hit = (tnear <= tfar) & (tnear > 0) & (tnear < zbuf[y0:y1, x0:x1])
    if not hit.any():
        return
    # Outward normal of the face hit, back in the table frame.
    sign = -np.sign(np.take_along_axis(dl, face_axis[..., None], axis=-1)[..., 0])
    normals_local = np.zeros(dl.shape)
    np.put_along_axis(normals_local, face_axis[..., None], sign[..., None], axis=-1)
    normals = normals_local @ rot  # box -> table (rot is orthonormal)
    diffuse = np.clip(normals @ lvec, 0.0, None)
    shade = (light.ambient + (1.0 - light.ambient) * diffuse).astype(np.float32)
    albedo = ALBEDO.get(part.color, ALBEDO["grey"])
    region = img[y0:y1, x0:x1]
    for ch in range(3):
        region[..., ch] = np.where(hit, albedo[ch] * shade, region[..., ch])
    zbuf[y0:y1, x0:x1] = np.where(hit, tnear, zbuf[y0:y1, x0:x1])


def truth_json(layout: Layout) -> list[dict[str, Any]]:
    """The ground-truth parts of a rendered layout as JSON-ready mappings."""
    return [_part_json(p) for p in layout.parts]


KINDS: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "block": ((30.0, 60.0), (25.0, 50.0)),
    "peg": ((16.0, 24.0), (40.0, 70.0)),
    "pole": ((16.0, 24.0), (90.0, 130.0)),
    "ring": ((40.0, 60.0), (8.0, 14.0)),
    "hole": ((50.0, 70.0), (25.0, 35.0)),
}
"""Random part sizes: (footprint side range, height range) in mm, per kind."""


def random_camera(rng: np.random.Generator) -> CameraSpec:
    """An ordinary cell camera: 700–900 mm above the table, looking down at 20–40° off vertical."""
    height = float(rng.uniform(700.0, 900.0))
    tilt = math.radians(rng.uniform(20.0, 40.0))
    target_y = float(rng.uniform(250.0, 290.0))
    back = height * math.tan(tilt)
    side = float(rng.uniform(-80.0, 80.0))
    dist = math.hypot(height, back)
    return CameraSpec(
        focal=float(dist * 0.72),
        position=(side, target_y - back, height),
        target=(side * 0.3, target_y, 0.0),
    )


def random_layout(
    rng: np.random.Generator,
    n_parts: int,
    camera: CameraSpec | None = None,
    *,
    colors: tuple[str, ...] = ("red", "orange", "yellow", "green", "cyan", "blue", "purple"),
    name: str = "random-cell",
) -> Layout:
    """``n_parts`` parts of random kinds, sizes and yaws standing apart on the table.

    Parts are kept apart in the image as well (no part hides another), so every
    one can be located; names are unique (kind, colour) pairs.
    """
    cam = camera or CameraSpec()
    calib = cam.calibration()
    pairs = [(k, c) for c in colors for k in KINDS]
    order = rng.permutation(len(pairs))
    parts: list[PartSpec] = []
    boxes: list[tuple[float, float, float, float]] = []
    used_colors: dict[str, int] = {}
    for idx in order:
        if len(parts) == n_parts:
            break
        kind, color = pairs[int(idx)]
        if used_colors.get(color, 0) >= 2:
            continue
        (side_lo, side_hi), (h_lo, h_hi) = KINDS[kind]
        for _ in range(200):
            w = float(rng.uniform(side_lo, side_hi))
            d = w if kind in ("peg", "pole", "ring") else float(rng.uniform(side_lo, side_hi))
            h = float(rng.uniform(h_lo, h_hi))
            x = float(rng.uniform(-250.0, 250.0))
            y = float(rng.uniform(120.0, 380.0))
            yaw = float(rng.uniform(-40.0, 40.0))
            p = PartSpec(
                kind,
                color,
                (round(x, 1), round(y, 1), 0.0),
                (round(w, 1), round(d, 1), round(h, 1)),
                round(yaw, 1),
            )
            uv = calib.project(box_corners(p))
            box = (uv[:, 0].min() - 6, uv[:, 1].min() - 6, uv[:, 0].max() + 6, uv[:, 1].max() + 6)
            inside = (
                box[0] > 2 and box[1] > 2 and box[2] < cam.width - 2 and box[3] < cam.height - 2
            )
            if inside and all(
                box[2] < b[0] or b[2] < box[0] or box[3] < b[1] or b[3] < box[1] for b in boxes
            ):
                parts.append(p)
                boxes.append(box)
                used_colors[color] = used_colors.get(color, 0) + 1
                break
    return Layout(name, tuple(parts))
