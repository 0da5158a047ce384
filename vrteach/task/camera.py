"""The synthetic camera: renders a task layout as a colour (and depth) image with ground truth.

Parts are drawn as the boxes their layout gives (footprint ``size`` w × d at
``position``, height h, turned by ``yaw``) in a flat matte colour per named
colour, on a table, by ray casting with a pinhole camera (``K [R|t]``) and
then, when the camera has one, through OpenCV's Brown–Conrady lens
distortion. A hole's bore and a ring's hole are dark discs on the top face.
To make the images honest test material for the locator the renderer varies
what a real cell varies: a directional lamp from any azimuth (shading the
faces, casting soft shadows onto the table), overall gain, colour casts,
vignetting, a brightness gradient, a textured (wood-grained) table, ArUco
fiducials lying on it, distractor objects of other colours and look-alike
materials (:data:`MATERIALS`), lens blur, sensor noise, JPEG artefacts and
anti-aliased edges (supersampling). :meth:`Lighting.hostile` and
:func:`hostile_cell` draw all of it from one seed; every variation comes from
the seed, so a seed reproduces an image exactly.

The optional depth image holds, per pixel, the camera-frame z of the surface
seen (mm, ``uint16``, 0 = no reading) with Gaussian noise — what a
structured-light sensor registered to the colour camera reports.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.calibration import Calibration, Fiducial, FloatArray, look_at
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

MATERIALS: dict[str, tuple[int, int, int]] = {
    "cardboard": (75, 120, 165),
    "dark-cardboard": (45, 70, 100),
    "pale-wood": (120, 165, 200),
    "pink": (185, 165, 235),
    "olive": (50, 105, 115),
    "grey-plastic": (125, 128, 130),
    "teal": (150, 140, 40),
    "magenta-foam": (170, 60, 190),
}
"""BGR colour of distractor materials: look-alikes (cardboard beside orange, olive beside
yellow, pink beside red: the same hue, much less saturated) and colours no part has."""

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
    distortion: tuple[float, ...] = ()
    """OpenCV's ``k1, k2, p1, p2, k3`` (empty: none)."""

    def calibration(self) -> Calibration:
        """The exact calibration of this camera (with its lens distortion)."""
        k = np.array(
            [
                [self.focal, 0.0, (self.width - 1) / 2.0],
                [0.0, self.focal, (self.height - 1) / 2.0],
                [0.0, 0.0, 1.0],
            ]
        )
        r, t = look_at(self.position, self.target)
        dist = self.distortion or None
        return Calibration.from_camera(k, r, t, (self.width, self.height), dist)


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
    vignetting: float = 0.0
    """Relative brightness lost at the image corners (radial, quadratic)."""
    blur: float = 0.0
    """Lens blur: Gaussian sigma in pixels (0 = none)."""
    jpeg: int = 0
    """JPEG quality the image is compressed with (0 = none)."""
    penumbra: float = 0.0
    """Soft shadow edges: Gaussian sigma of the shadow's edge in pixels."""
    table: tuple[float, float, float] = TABLE_BGR
    """The table's BGR colour under neutral light."""
    grain: float = 0.0
    """Wood-grain contrast of the table texture (relative)."""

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

    @classmethod
    def hostile(cls, rng: np.random.Generator) -> Lighting:
        """A hard but real cell: lamp at any azimuth 40–75° up, red/blue casts of ±20 %,
        gain 0.8–1.2, vignetting up to 35 %, soft shadows, blur, noise, JPEG 70–95 and a
        wood-grained tinted table."""
        elevation = math.radians(rng.uniform(40.0, 75.0))
        azimuth = rng.uniform(0.0, 2.0 * math.pi)
        direction = (
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        )
        cast = float(rng.uniform(-0.2, 0.2))
        beige = float(rng.uniform(0.0, 1.0))
        table = (
            float(150.0 - 35.0 * beige + rng.uniform(-5, 5)),
            float(155.0 - 5.0 * beige + rng.uniform(-5, 5)),
            float(160.0 + 15.0 * beige + rng.uniform(-5, 5)),
        )
        return cls(
            direction=direction,
            ambient=float(rng.uniform(0.3, 0.5)),
            gain=float(rng.uniform(0.8, 1.2)),
            tint=(1.0 - cast, 1.0 + float(rng.uniform(-0.05, 0.05)), 1.0 + cast),
            gradient=(float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.1, 0.1))),
            shadow=float(rng.uniform(0.3, 0.55)),
            noise=float(rng.uniform(1.5, 4.5)),
            vignetting=float(rng.uniform(0.0, 0.35)),
            blur=float(rng.uniform(0.0, 0.9)),
            jpeg=int(rng.integers(70, 96)),
            penumbra=float(rng.uniform(0.5, 4.0)),
            table=table,
            grain=float(rng.uniform(0.0, 0.08)),
        )

    def to_json(self) -> dict[str, object]:
        """Every parameter, rounded, as a JSON-ready mapping."""
        out: dict[str, object] = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if isinstance(value, tuple):
                out[name] = [round(float(v), 6) for v in value]
            elif isinstance(value, float):
                out[name] = round(value, 6)
            else:
                out[name] = value
        return out


@dataclass(frozen=True)
class Rendered:
    """A rendered cell: BGR image, optional depth (mm, uint16), the calibration and the truth."""

    image: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.uint16] | None
    calibration: Calibration
    truth: Layout
    lighting: Lighting = field(default_factory=Lighting)
    visible: dict[str, float] = field(default_factory=dict)
    """Per part name, the fraction of its silhouette the camera sees (others hide the rest)."""
    distractors: tuple[PartSpec, ...] = ()
    """Objects that are not parts (their ``color`` is a :data:`MATERIALS` or colour name)."""

    def to_json(self) -> dict[str, object]:
        """Sizes, the calibration, the lighting and the ground-truth parts (not the pixels)."""
        return {
            "image_size": [int(self.image.shape[1]), int(self.image.shape[0])],
            "depth": self.depth is not None,
            "calibration": self.calibration.to_json(),
            "lighting": self.lighting.to_json(),
            "truth": [
                {**_part_json(p), "visible": round(self.visible.get(p.name, 1.0), 4)}
                for p in self.truth.parts
            ],
            "distractors": [_part_json(p) for p in self.distractors],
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
    fiducials: Sequence[Fiducial] = (),
    distractors: Sequence[PartSpec] = (),
) -> Rendered:
    """Render ``layout`` as the camera sees it; ``seed`` fixes lighting and noise.

    ``fiducials`` are ArUco markers printed on the table (they go into the
    returned calibration); ``distractors`` are boxes that are not parts, drawn
    in a :data:`MATERIALS` or :data:`ALBEDO` colour.
    """
    cam = camera or CameraSpec()
    rng = np.random.default_rng(seed)
    light = lighting or Lighting.random(rng)
    calib = cam.calibration().with_extras(table_color=light.table, fiducials=fiducials)
    ss = max(1, int(supersample))
    # With a lens the ideal (pinhole) picture must reach beyond the frame: render a canvas
    # with a margin and let the distortion pull it in.
    margin = _margin(calib) if calib.distorted else 0
    cw, ch = cam.width + 2 * margin, cam.height + 2 * margin
    k = calib.camera_matrix.copy()
    k[0, 2] += margin
    k[1, 2] += margin
    ideal = Calibration(k, calib.rotation, calib.translation, (cw, ch))
    w, h = cw * ss, ch * ss
    # Sample positions in native pixel coordinates (pixel centres are integers).
    us = (np.arange(w, dtype=np.float64) + 0.5) / ss - 0.5
    vs = (np.arange(h, dtype=np.float64) + 0.5) / ss - 0.5
    m = ideal.rotation.T @ np.linalg.inv(k)  # pixel (u, v, 1) -> table ray with camera-z = 1
    centre = ideal.centre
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
    if light.grain > 0:
        phase = rng.uniform(0, 2 * np.pi)
        wiggle = np.sin(np.nan_to_num(ty, posinf=0.0, neginf=0.0) / 37.0 + phase) * 6.0
        grain = np.sin(np.nan_to_num(tx, posinf=0.0, neginf=0.0) / 2.3 + wiggle)
        grain_f = (1.0 + light.grain * grain).astype(np.float32)
    else:
        grain_f = np.ones((h, w), np.float32)
    lit_table = 0.55 + 0.45 * max(lvec[2], 0.0)
    img = np.empty((h, w, 3), np.float32)
    for c in range(3):
        base = np.where(on_table, light.table[c] * grain_f, FLOOR_BGR[c]).astype(np.float32)
        img[..., c] = (base + texture) * lit_table
    for f in fiducials:
        _draw_fiducial(f, tx, ty, img, lit_table)
    zbuf = t_table.astype(np.float64)
    ids = np.full((h, w), -1, np.int16)

    boxes = list(layout.parts) + list(distractors)
    shadow = np.zeros((h, w), np.uint8)
    for part in boxes:
        _shadow_polygon(part, lvec, ideal, ss, shadow)
    shade_f = shadow.astype(np.float32)
    if light.penumbra > 0:
        shade_f = np.asarray(cv2.GaussianBlur(shade_f, (0, 0), light.penumbra * ss), np.float32)
    img *= (1.0 - light.shadow * shade_f)[..., None]

    for i, part in enumerate(boxes):
        albedo = ALBEDO.get(part.color) or MATERIALS.get(part.color) or ALBEDO["grey"]
        _draw_box(part, ideal, m, centre, us, vs, lvec, light, img, zbuf, ss, albedo, ids, i)
    visible = _visibility(layout.parts, ideal, ss, ids)

    small = np.asarray(cv2.resize(img, (cw, ch), interpolation=cv2.INTER_AREA), np.float32)
    zsmall: npt.NDArray[np.float64] | None = None
    if depth:
        z = zbuf.reshape(ch, ss, cw, ss)
        finite = np.isfinite(z)
        zsum = np.where(finite, z, 0.0).sum(axis=(1, 3))
        count = finite.sum(axis=(1, 3))
        with np.errstate(invalid="ignore", divide="ignore"):
            zsmall = np.where(count == ss * ss, zsum / np.maximum(count, 1), 0.0)
    if margin:
        mapx, mapy = _distortion_maps(calib, margin)
        small = np.asarray(cv2.remap(small, mapx, mapy, cv2.INTER_LINEAR), np.float32)
        if zsmall is not None:
            zsmall = np.asarray(
                cv2.remap(zsmall.astype(np.float32), mapx, mapy, cv2.INTER_NEAREST), np.float64
            )

    # The lens and the sensor: vignetting, the light gradient, gain, cast, blur, noise, JPEG.
    gx = np.linspace(-1.0, 1.0, cam.width, dtype=np.float32)[None, :]
    gy = np.linspace(-1.0, 1.0, cam.height, dtype=np.float32)[:, None]
    field_gain = 1.0 + gx * light.gradient[0] + gy * light.gradient[1]
    field_gain = field_gain * (1.0 - light.vignetting * (gx * gx + gy * gy) / 2.0)
    field_gain = field_gain * light.gain
    for c in range(3):
        small[..., c] *= field_gain * light.tint[c]
    if light.blur > 0:
        small = np.asarray(cv2.GaussianBlur(small, (0, 0), light.blur), np.float32)
    small += rng.normal(0.0, light.noise, small.shape).astype(np.float32)
    image = np.clip(np.rint(small), 0, 255).astype(np.uint8)
    if light.jpeg:
        ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, light.jpeg])
        if ok:
            image = np.asarray(cv2.imdecode(buf, cv2.IMREAD_COLOR), np.uint8)

    depth_img: npt.NDArray[np.uint16] | None = None
    if zsmall is not None:
        zmean = zsmall + rng.normal(0.0, light.depth_noise, zsmall.shape) * (zsmall > 0)
        depth_img = np.clip(np.rint(zmean), 0, 65535).astype(np.uint16)
    return Rendered(image, depth_img, calib, layout, light, visible, tuple(distractors))


def _margin(calib: Calibration) -> int:
    w, h = calib.image_size
    edge = [(x, y) for x in np.linspace(0, w - 1, 9) for y in (0.0, h - 1.0)]
    edge += [(x, y) for x in (0.0, w - 1.0) for y in np.linspace(0, h - 1, 9)]
    ideal = calib.undistort(edge)
    over = max(
        float(-ideal[:, 0].min()),
        float(ideal[:, 0].max() - (w - 1)),
        float(-ideal[:, 1].min()),
        float(ideal[:, 1].max() - (h - 1)),
        0.0,
    )
    return math.ceil(over) + 4


def _distortion_maps(
    calib: Calibration, margin: int
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    w, h = calib.image_size
    grid = np.stack(np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64)), -1)
    ideal = calib.undistort(grid.reshape(-1, 2)).reshape(h, w, 2) + margin
    return ideal[..., 0].astype(np.float32), ideal[..., 1].astype(np.float32)


def _draw_fiducial(
    f: Fiducial,
    tx: FloatArray,
    ty: FloatArray,
    img: npt.NDArray[np.float32],
    lit: float,
) -> None:
    bits = _marker_bits(f.id)
    n = bits.shape[0]
    c, s = math.cos(math.radians(f.yaw)), math.sin(math.radians(f.yaw))
    dx, dy = tx - f.center[0], ty - f.center[1]
    with np.errstate(invalid="ignore"):
        lx = c * dx + s * dy
        ly = -s * dx + c * dy
    half = f.size / 2.0
    border = half * 1.5
    paper = (np.abs(lx) <= border) & (np.abs(ly) <= border)
    if not paper.any():
        return
    img[paper] = np.float32(235.0 * lit)
    inside = (np.abs(lx) < half) & (np.abs(ly) < half)
    col = np.clip(((lx + half) / f.size * n).astype(np.int64, copy=False), 0, n - 1)
    row = np.clip(((half - ly) / f.size * n).astype(np.int64, copy=False), 0, n - 1)
    dark = inside & (bits[row, col] == 0)
    img[dark] = np.float32(25.0 * lit)


def _marker_bits(marker: int) -> npt.NDArray[np.uint8]:
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    return np.asarray(cv2.aruco.generateImageMarker(dictionary, int(marker), 6), np.uint8)


def _visibility(
    parts: Sequence[PartSpec], calib: Calibration, ss: int, ids: npt.NDArray[np.int16]
) -> dict[str, float]:
    out: dict[str, float] = {}
    for i, part in enumerate(parts):
        uv = calib.project(box_corners(part))
        hull = cv2.convexHull(((uv + 0.5) * ss - 0.5).astype(np.float32))
        mask = np.zeros(ids.shape, np.uint8)
        cv2.fillConvexPoly(mask, np.rint(hull * 16).astype(np.int32), 1, shift=4)
        total = int(mask.sum())
        seen = int(np.count_nonzero(ids == i))
        frac = 1.0 if total == 0 else min(1.0, seen / total)
        # The base decides the footprint: points of it hidden by *another* object (not by
        # the part itself) count as much as area.
        base = box_corners(part)[:4]
        ring = np.concatenate(
            [base + (base[[1, 2, 3, 0]] - base) * t for t in np.linspace(0, 1, 6)[:-1]]
        )
        ring[:, 2] = 0.5
        buv = np.rint((calib.project(ring) + 0.5) * ss - 0.5).astype(np.int64)
        h, w = ids.shape
        ok = (buv[:, 0] >= 0) & (buv[:, 0] < w) & (buv[:, 1] >= 0) & (buv[:, 1] < h)
        if ok.any():
            hit = ids[buv[ok, 1], buv[ok, 0]]
            hidden = float(np.mean((hit >= 0) & (hit != i)))
            frac = min(frac, 1.0 - hidden)
        out[part.name] = frac
    return out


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
    albedo: tuple[int, int, int],
    ids: npt.NDArray[np.int16],
    index: int,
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
    bore = _bore(part)
    if bore > 0:
        # A bore or a ring's hole: dark inside, seen on the top face as a disc.
        top = (face_axis == 2) & (sign > 0)
        px = o[None, None, :] + dl * tnear[..., None]
        inside = top & (px[..., 0] ** 2 + px[..., 1] ** 2 <= (bore / 2.0) ** 2)
        shade = np.where(inside, shade * np.float32(0.12), shade)
    region = img[y0:y1, x0:x1]
    for ch in range(3):
        region[..., ch] = np.where(hit, albedo[ch] * shade, region[..., ch])
    zbuf[y0:y1, x0:x1] = np.where(hit, tnear, zbuf[y0:y1, x0:x1])
    ids[y0:y1, x0:x1] = np.where(hit, np.int16(index), ids[y0:y1, x0:x1])


def _bore(part: PartSpec) -> float:
    """The diameter of a part's dark opening seen from above (0 = none)."""
    for name in ("bore", "inner"):
        value = part.attr(name)
        if value:
            return float(value[0])
    if part.kind == "ring":
        return 0.5 * min(part.size[:2])
    return 0.0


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
    per_color: int = 2,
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
        if used_colors.get(color, 0) >= per_color:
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
