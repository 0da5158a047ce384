"""An independent camera-cell renderer, written from the documented formats alone.

It shares no code with ``vrteach.task.camera`` or ``vrteach.task.cells``: it is a second
opinion on what a camera sees, so that the locator is tested on cells it was not written to
agree with (the way ``tests/strict_rvm1.py`` is a second RV-M1). What it reads from the docs
(docs/task.md): the table frame (origin at the middle of the near edge, x right, y away,
z up, mm), the layout's parts (a part's ``position`` is the centre of its footprint at its
bottom; ``size`` is x, y, z before ``yaw``), the kinds' geometry (block: a box; peg and pole:
upright cylinders; ring: a cylinder with a through hole of diameter ``inner``, else half its
size; hole: a box with a blind round ``bore`` from its top), the calibration file
``vrteach-calibration/1`` (``camera_matrix``, OpenCV's ``distortion`` ``k1 k2 p1 p2 k3``,
``rotation``/``translation`` table→camera, ``table_color`` BGR under neutral light,
``fiducials`` as ArUco 4×4_50 markers with a white border a quarter of their side).

How it differs from the project's renderer, on purpose:

* per-pixel ray casting of the real solids (cylinders, boxes, rings with see-through holes,
  blind bores) by interval arithmetic (constructive solid geometry), 2×2 supersampled;
* Lambert + Blinn–Phong specular + a hemisphere ambient, ambient occlusion at every contact
  with the table and inside bores, an area lamp (a disc, eight samples) whose soft shadows
  are traced per pixel against every solid;
* a procedural table texture (wood grain, woven fabric or speckled laminate) of a grey,
  beige, pale-wood or blue-grey colour, a darker floor beyond the table;
* the lens by inverse mapping: every image pixel is undistorted (OpenCV's model, iterated)
  into its ray, with k1 in [−0.38, 0.22] and k2, k3, p1, p2 too;
* a camera pipeline: a coloured lamp, cos⁴-like vignetting, optical blur, an RGGB Bayer
  mosaic with shot and read noise at 12 bits, OpenCV's demosaicing, an auto white balance
  that is off by up to ±18 % in R and B, auto-exposure with a gain error of 0.8–1.2, sRGB
  gamma, JPEG with 4:2:0 chroma subsampling (``cv2.imencode``);
* cameras 45–70° below the horizontal from any azimuth, any focal length 560–860 px, an
  off-centre principal point, a roll of a few degrees;
* eight parts of eight colours, touching pairs, parts partly hidden behind a tall part or a
  distractor, distractors of cardboard, pale wood, skin, dark brown and off-palette plastics.

Seeded and deterministic: :func:`render` of the same seed gives the same bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.calibration import Calibration
from vrteach.world.layout import Layout, PartSpec

F32 = npt.NDArray[np.float32]
BIG = np.float32(1e30)
W, H = 640, 480
SS = 2
"""Supersampling factor per axis."""
LAMP_SAMPLES = 8

COLOURS: dict[str, tuple[int, int, int]] = {
    # Typical moulded-plastic colours, sRGB (R, G, B).
    "red": (200, 30, 35),
    "orange": (240, 120, 20),
    "yellow": (245, 205, 30),
    "green": (30, 140, 60),
    "blue": (25, 70, 170),
    "purple": (110, 45, 150),
    "white": (235, 235, 230),
    "black": (30, 30, 32),
}
MATERIALS: dict[str, tuple[int, int, int]] = {
    "cardboard": (170, 130, 90),
    "pale wood": (205, 170, 120),
    "skin": (225, 172, 140),
    "dark brown": (101, 67, 33),
    "teal": (0, 128, 128),
    "pink": (255, 150, 180),
    "grey plastic": (128, 128, 128),
}
TABLES: dict[str, tuple[int, int, int]] = {
    "grey": (150, 150, 148),
    "beige": (190, 170, 140),
    "pale wood": (196, 172, 135),
    "blue-grey": (140, 150, 160),
}


def _linear(srgb: tuple[int, int, int]) -> npt.NDArray[np.float64]:
    c = np.asarray(srgb, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _srgb(lin: npt.NDArray[Any]) -> npt.NDArray[Any]:
    c = np.clip(lin, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


@dataclass(frozen=True)
class Solid:
    """An upright solid on the table: a box or an elliptic cylinder, maybe with a hole or bore."""

    shape: str
    """``"box"`` or ``"cylinder"``."""
    centre: tuple[float, float]
    half: tuple[float, float]
    """Half sizes (box) or semi-axes (cylinder) along its own x and y."""
    height: float
    yaw: float
    albedo: tuple[float, float, float]
    """Linear RGB."""
    hole: float = 0.0
    """Radius of a through hole along its axis (a ring)."""
    bore: float = 0.0
    """Radius of a blind bore from its top (a hole part)."""
    bore_depth: float = 0.0
    specular: float = 0.06
    shininess: float = 40.0
    name: str | None = None
    """The part's name; ``None`` for a distractor."""
    material: str = ""

    @property
    def radius(self) -> float:
        """Radius of a circle round its footprint."""
        return math.hypot(*self.half) if self.shape == "box" else max(self.half)


@dataclass(frozen=True)
class Cell:
    """A rendered cell: the image, the calibration file's data and the truth."""

    image: npt.NDArray[np.uint8]
    calibration_json: dict[str, Any]
    layout: Layout
    """The parts as the locator expects them (kind, colour, size) at their true places."""
    visible: dict[str, float]
    """Per part name, the fraction of its silhouette the camera sees."""
    distractors: tuple[Solid, ...]
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def calibration(self) -> Calibration:
        """The calibration, read through the project's documented loader."""
        return Calibration.from_json(self.calibration_json)


# -- camera ------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Camera:
    k: npt.NDArray[np.float64]
    dist: npt.NDArray[np.float64]
    """k1, k2, p1, p2, k3."""
    r: npt.NDArray[np.float64]
    t: npt.NDArray[np.float64]

    @property
    def centre(self) -> npt.NDArray[np.float64]:
        out: npt.NDArray[np.float64] = -self.r.T @ self.t
        return out

    def project(self, pts: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Table points (N, 3) to distorted pixels (N, 2)."""
        c = pts @ self.r.T + self.t
        x, y = c[:, 0] / c[:, 2], c[:, 1] / c[:, 2]
        k1, k2, p1, p2, k3 = self.dist
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2**3
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        fx, fy, cx, cy = self.k[0, 0], self.k[1, 1], self.k[0, 2], self.k[1, 2]
        return np.column_stack([fx * xd + cx, fy * yd + cy])

    def rays(self) -> tuple[F32, F32, F32]:
        """The table-frame direction of every supersampled pixel, by inverting the lens."""
        off = (np.arange(SS) + 0.5) / SS - 0.5
        u = (np.arange(W)[:, None] + off[None, :]).ravel()
        v = (np.arange(H)[:, None] + off[None, :]).ravel()
        # The lens is inverted exactly on every fourth ray and interpolated (bilinear, exact
        # weights) in between: the map is smooth, the error far below 0.01 px.
        step = 4
        cu = np.append(u[::step], u[0] + len(u) // step * step * (u[1] - u[0]))
        cv = np.append(v[::step], v[0] + len(v) // step * step * (v[1] - v[0]))
        coarse = self.rays_at(*np.meshgrid(cu, cv))
        iu, iv = np.arange(len(u)), np.arange(len(v))
        ku, fu = iu // step, ((iu % step) / step)[None, :]
        kv, fv = iv // step, ((iv % step) / step)[:, None]
        out = []
        for c in coarse:
            rows = c[:, ku] * (1 - fu) + c[:, ku + 1] * fu
            out.append((rows[kv, :] * (1 - fv) + rows[kv + 1, :] * fv).astype(np.float32))
        return (out[0], out[1], out[2])

    def rays_at(self, uu: Any, vv: Any) -> tuple[F32, F32, F32]:
        """The table-frame direction through distorted pixels ``(uu, vv)``."""
        fx, fy, cx, cy = self.k[0, 0], self.k[1, 1], self.k[0, 2], self.k[1, 2]
        xd, yd = (uu - cx) / fx, (vv - cy) / fy
        k1, k2, p1, p2, k3 = self.dist
        x, y = xd.copy(), yd.copy()
        for _ in range(30):
            r2 = x * x + y * y
            radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2**3
            dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            x, y = (xd - dx) / radial, (yd - dy) / radial
        rt = self.r.T
        d = [rt[i, 0] * x + rt[i, 1] * y + rt[i, 2] for i in range(3)]
        # Unit length, so that interpolating them keeps a ray's direction.
        norm = np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        d = [c / norm for c in d]
        return (d[0].astype(np.float32), d[1].astype(np.float32), d[2].astype(np.float32))


def _look_at(
    eye: npt.NDArray[np.float64], target: npt.NDArray[np.float64], roll: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    c, s = math.cos(roll), math.sin(roll)
    right, down = c * right + s * down, -s * right + c * down
    r = np.vstack([right, down, fwd])
    return r, -r @ eye


def _lens(rng: np.random.Generator, f: float) -> npt.NDArray[np.float64]:
    corner = math.hypot(W / 2, H / 2) / f * 1.15
    while True:
        dist = np.array(
            [
                rng.uniform(-0.38, 0.22),
                rng.uniform(-0.08, 0.16),
                rng.uniform(-0.0015, 0.0015),
                rng.uniform(-0.0015, 0.0015),
                rng.uniform(-0.04, 0.04),
            ]
        )
        r = np.linspace(0.0, corner, 200)
        rd = r * (1 + dist[0] * r**2 + dist[1] * r**4 + dist[4] * r**6)
        if np.all(np.diff(rd) > 0.3 * (r[1] - r[0])):  # invertible over the whole image
            return dist


def _camera(rng: np.random.Generator, table: tuple[float, float]) -> _Camera:
    w, d = table
    f = rng.uniform(560.0, 860.0)
    k = np.array(
        [[f, 0, 319.5 + rng.uniform(-8, 8)], [0, f, 239.5 + rng.uniform(-6, 6)], [0, 0, 1.0]]
    )
    dist = _lens(rng, f)
    elev = math.radians(rng.uniform(45.0, 70.0))
    azim = rng.uniform(0.0, 2 * math.pi)
    roll = math.radians(rng.uniform(-4.0, 4.0))
    target = np.array([rng.uniform(-25, 25), d / 2 + rng.uniform(-25, 25), 0.0])
    toward = np.array([math.cos(azim) * math.cos(elev), math.sin(azim) * math.cos(elev)])
    edge = np.array(
        [(x, y, 0.0) for x in np.linspace(-w / 2 - 20, w / 2 + 20, 9) for y in (-20, d + 20)]
        + [(x, y, 0.0) for x in (-w / 2 - 20, w / 2 + 20) for y in np.linspace(-20, d + 20, 9)]
    )
    lo, hi = 200.0, 6000.0
    for _ in range(40):  # the nearest camera that sees the whole table and a margin
        dd = (lo + hi) / 2
        eye = target + dd * np.array([toward[0], toward[1], math.sin(elev)])
        r, t = _look_at(eye, target, roll)
        cam = _Camera(k, dist, r, t)
        z = (edge @ r.T + t)[:, 2]
        px = cam.project(edge)
        ok = bool(np.all(z > 0)) and bool(
            np.all((px[:, 0] > 6) & (px[:, 0] < W - 7) & (px[:, 1] > 6) & (px[:, 1] < H - 7))
        )
        lo, hi = (lo, dd) if ok else (dd, hi)
    dd = hi * rng.uniform(1.0, 1.12)
    eye = target + dd * np.array([toward[0], toward[1], math.sin(elev)])
    r, t = _look_at(eye, target, roll)
    return _Camera(k, dist, r, t)


# -- geometry ------------------------------------------------------------------------------

Vec3s = tuple[Any, Any, Any]


def _slab(o: Any, d: Any, lo: float, hi: float) -> tuple[Any, Any]:
    inv = 1.0 / np.where(np.abs(d) < 1e-9, np.float32(1e-9), d)
    t1, t2 = (lo - o) * inv, (hi - o) * inv
    return np.minimum(t1, t2), np.maximum(t1, t2)


def _convex(
    shape: str, a: float, b: float, z0: float, z1: float, o: Vec3s, d: Vec3s, normals: bool
) -> tuple[Any, Any, Vec3s | None, Vec3s | None]:
    """Entry and exit of a ray through a box or an elliptic cylinder (local frame)."""
    zn, zf = _slab(o[2], d[2], z0, z1)
    if shape == "box":
        xn, xf = _slab(o[0], d[0], -a, a)
        yn, yf = _slab(o[1], d[1], -b, b)
        tn = np.maximum(np.maximum(xn, yn), zn)
        tf = np.minimum(np.minimum(xf, yf), zf)
        ok = tn <= tf
        tn, tf = np.where(ok, tn, BIG), np.where(ok, tf, -BIG)
        if not normals:
            return tn, tf, None, None
        ex, ey = tn == xn, (tn == yn) & (tn != xn)
        ez = ~ex & ~ey
        fx, fy = tf == xf, (tf == yf) & (tf != xf)
        fz = ~fx & ~fy
        sx, sy, sz = np.sign(d[0]), np.sign(d[1]), np.sign(d[2])
        return tn, tf, (-sx * ex, -sy * ey, -sz * ez), (sx * fx, sy * fy, sz * fz)
    ox, oy = o[0] / a, o[1] / b
    dx, dy = d[0] / a, d[1] / b
    qa = dx * dx + dy * dy
    qb = 2 * (ox * dx + oy * dy)
    qc = ox * ox + oy * oy - 1
    disc = qb * qb - 4 * qa * qc
    flat = qa < 1e-12
    sq = np.sqrt(np.maximum(disc, 0))
    qa2 = np.where(flat, 1.0, 2 * qa)
    sn = np.where(flat, np.where(qc <= 0, -BIG, BIG), (-qb - sq) / qa2)
    sf = np.where(flat, np.where(qc <= 0, BIG, -BIG), (-qb + sq) / qa2)
    hit = flat | (disc >= 0)
    tn, tf = np.maximum(sn, zn), np.minimum(sf, zf)
    ok = hit & (tn <= tf)
    tn, tf = np.where(ok, tn, BIG), np.where(ok, tf, -BIG)
    if not normals:
        return tn, tf, None, None

    def side(t: Any, cap: Any, sign: Any) -> Vec3s:
        t = np.where(np.abs(t) < BIG, t, 0)
        px, py = o[0] + d[0] * t, o[1] + d[1] * t
        nx, ny = px / (a * a), py / (b * b)
        norm = np.sqrt(nx * nx + ny * ny) + 1e-12
        return (
            np.where(cap, 0.0, nx / norm),
            np.where(cap, 0.0, ny / norm),
            np.where(cap, sign, 0.0),
        )

    sz = np.sign(d[2])
    return tn, tf, side(tn, zn >= sn, -sz), side(tf, zf <= sf, sz)


def _intervals(
    s: Solid, o: Vec3s, d: Vec3s, normals: bool = True
) -> tuple[Any, Any, Vec3s | None, Any, Any, Vec3s | None]:
    """The (up to two) intervals of a ray inside a solid, with outward normals at their starts."""
    c, sn = math.cos(math.radians(s.yaw)), math.sin(math.radians(s.yaw))
    ox, oy = o[0] - s.centre[0], o[1] - s.centre[1]
    lo = (c * ox + sn * oy, -sn * ox + c * oy, o[2])
    ld = (c * d[0] + sn * d[1], -sn * d[0] + c * d[1], d[2])
    an, af, na, _ = _convex(s.shape, *s.half, 0.0, s.height, lo, ld, normals)
    if s.hole > 0:
        bn, bf, _, nb = _convex("cylinder", s.hole, s.hole, -1.0, s.height + 1, lo, ld, normals)
    elif s.bore > 0:
        z0 = s.height - s.bore_depth
        bn, bf, _, nb = _convex("cylinder", s.bore, s.bore, z0, s.height + 1, lo, ld, normals)
    else:
        return an, af, _world(na, c, sn), BIG, -BIG, None
    valid_a = an < BIG
    valid_b = bn < BIG
    ok1 = valid_a & (~valid_b | (an < bn))
    s1 = np.where(ok1, an, BIG)
    e1 = np.where(ok1, np.minimum(af, np.where(valid_b, bn, BIG)), -BIG)
    ok2 = valid_a & valid_b & (bf < af) & (bf > an)
    s2 = np.where(ok2, bf, BIG)
    e2 = np.where(ok2, af, -BIG)
    n2 = None if nb is None else (-nb[0], -nb[1], -nb[2])
    return s1, e1, _world(na, c, sn), s2, e2, _world(n2, c, sn)


def _world(n: Vec3s | None, c: float, s: float) -> Vec3s | None:
    if n is None:
        return None
    return (c * n[0] - s * n[1], s * n[0] + c * n[1], n[2])


def _outline(s: Solid) -> npt.NDArray[np.float64]:
    """Points on a solid's bounding box (table frame), for image bounding rectangles."""
    r = s.radius
    g = np.linspace(-r, r, 5)
    pts = [(s.centre[0] + x, s.centre[1] + y, z) for x in g for y in g for z in (0.0, s.height)]
    return np.asarray(pts)


def _rect(px: npt.NDArray[np.float64], margin: int) -> tuple[int, int, int, int] | None:
    """Supersampled rows and columns of the pixels' bounding rectangle, clipped."""
    c0 = math.floor(px[:, 0].min()) - margin
    c1 = math.ceil(px[:, 0].max()) + margin
    r0 = math.floor(px[:, 1].min()) - margin
    r1 = math.ceil(px[:, 1].max()) + margin
    c0, c1, r0, r1 = max(c0, 0), min(c1, W), max(r0, 0), min(r1, H)
    if c0 >= c1 or r0 >= r1:
        return None
    return r0 * SS, r1 * SS, c0 * SS, c1 * SS


# -- textures ------------------------------------------------------------------------------


def _noise(rng: np.random.Generator, shape: tuple[int, int], cell: float) -> F32:
    """Smooth value noise in [-1, 1] with features ``cell`` texels apart."""
    gh, gw = int(shape[0] / cell) + 3, int(shape[1] / cell) + 3
    grid = rng.uniform(-1.0, 1.0, (gh, gw)).astype(np.float32)
    big = cv2.resize(grid, (int(gw * cell), int(gh * cell)), interpolation=cv2.INTER_CUBIC)
    return np.asarray(big[: shape[0], : shape[1]], np.float32)


TEX = 0.5
"""Texture resolution, mm per texel."""


def _table_texture(rng: np.random.Generator, kind: str, size: tuple[int, int]) -> F32:
    """A brightness multiplier around 1 over the table (rows: y, columns: x)."""
    h, w = size
    if kind == "wood":
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        ang = rng.uniform(-0.3, 0.3)
        along = xx * math.sin(ang) + yy * math.cos(ang)
        warp = 14.0 * _noise(rng, size, 160.0) + 3.0 * _noise(rng, size, 30.0)
        period = rng.uniform(9.0, 20.0) / TEX
        rings = np.sin(2 * np.pi * (along + warp / TEX) / period)
        grain = _noise(rng, size, 3.0)
        return 1 + 0.07 * rings + 0.035 * grain + 0.03 * _noise(rng, size, 80.0)
    if kind == "fabric":
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        period = rng.uniform(2.5, 4.0) / TEX
        weave = np.sin(2 * np.pi * xx / period) * np.sin(2 * np.pi * yy / period)
        return 1 + 0.05 * weave + 0.04 * _noise(rng, size, 4.0) + 0.04 * _noise(rng, size, 60.0)
    speckle = rng.normal(0.0, 1.0, size).astype(np.float32)
    return 1 + 0.04 * speckle + 0.03 * _noise(rng, size, 8.0) + 0.03 * _noise(rng, size, 90.0)


def _marker_bits(marker_id: int) -> npt.NDArray[np.uint8]:
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    return np.asarray(cv2.aruco.generateImageMarker(dictionary, marker_id, 6), np.uint8)


# -- the scene -----------------------------------------------------------------------------

KINDS = ("block", "peg", "hole", "ring", "pole")


def _part(rng: np.random.Generator, kind: str, colour: str, tall: bool = False) -> dict[str, Any]:
    """A part's kind-specific geometry (sizes in mm), not yet placed."""
    if kind == "block":
        w, d = rng.uniform(30, 60), rng.uniform(30, 60)
        return {"shape": "box", "size": (w, d, rng.uniform(20, 50))}
    if kind == "peg":
        dia = rng.uniform(16, 28)
        return {"shape": "cylinder", "size": (dia, dia, rng.uniform(30, 60))}
    if kind == "pole":
        dia = rng.uniform(16, 24)
        h = rng.uniform(110, 150) if tall else rng.uniform(80, 140)
        return {"shape": "cylinder", "size": (dia, dia, h)}
    if kind == "ring":
        dia = rng.uniform(36, 60)
        return {
            "shape": "cylinder",
            "size": (dia, dia, rng.uniform(8, 15)),
            "inner": dia * rng.uniform(0.42, 0.6),
        }
    side = rng.uniform(50, 70)
    h = rng.uniform(25, 40)
    return {
        "shape": "box",
        "size": (side, side * rng.uniform(0.9, 1.1), h),
        "bore": rng.uniform(16, min(26, side - 20)),
        "bore_depth": h * rng.uniform(0.6, 0.9),
    }


def _extent(shape: str, size: tuple[float, float, float], axis: int) -> float:
    return size[axis] / 2


def _fits(
    centre: tuple[float, float],
    radius: float,
    placed: list[tuple[tuple[float, float], float]],
    table: tuple[float, float],
    keep_out: list[tuple[float, float, float]],
    gap: float,
    skip: int = -1,
) -> bool:
    x, y = centre
    w, d = table
    if not (-w / 2 + radius + 8 <= x <= w / 2 - radius - 8 and radius + 8 <= y <= d - radius - 8):
        return False
    for i, ((px, py), pr) in enumerate(placed):
        if i != skip and math.hypot(x - px, y - py) < radius + pr + gap:
            return False
    return all(math.hypot(x - fx, y - fy) >= radius + fr for fx, fy, fr in keep_out)


def _scene(
    rng: np.random.Generator, table: tuple[float, float], cam: _Camera, fid: list[dict[str, Any]]
) -> tuple[list[dict[str, Any]], list[Solid], dict[str, Any]]:
    """Eight parts (one per colour, random kinds) placed with touching pairs, occlusions and
    distractors, and the distractors' solids."""
    colours = list(COLOURS)
    rng.shuffle(colours)
    keep_out = [(f["center"][0], f["center"][1], f["size"] * 1.1) for f in fid]
    n_touch = int(rng.integers(0, 3))
    n_hide = int(rng.integers(0, 3))
    hiders = set(colours[:n_hide])
    hidden_targets = colours[n_hide : 2 * n_hide]
    parts: list[dict[str, Any]] = []
    for c in colours:
        if c in hiders:
            kind = "pole" if rng.random() < 0.7 else "block"
        elif c in hidden_targets:
            kind = str(rng.choice(["block", "ring", "hole", "peg"]))
        else:
            kind = str(rng.choice(KINDS))
        geo = _part(rng, kind, c, tall=c in hiders)
        if c in hiders and kind == "block":
            geo["size"] = (geo["size"][0], geo["size"][1], rng.uniform(90, 130))
        if c in hidden_targets:
            geo["size"] = (geo["size"][0], geo["size"][1], min(geo["size"][2], 35.0))
        parts.append({"kind": kind, "color": c, "yaw": rng.uniform(-90, 90), **geo})
    placed: list[tuple[tuple[float, float], float]] = []
    foot = cam.centre[:2]

    def radius(p: dict[str, Any]) -> float:
        w, d = p["size"][0], p["size"][1]
        return math.hypot(w, d) / 2 if p["shape"] == "box" else max(w, d) / 2

    def drop(p: dict[str, Any], gap: float = 12.0) -> None:
        for _ in range(2000):
            xy = (rng.uniform(-table[0] / 2, table[0] / 2), rng.uniform(0, table[1]))
            if _fits(xy, radius(p), placed, table, keep_out, gap):
                p["xy"] = xy
                placed.append((xy, radius(p)))
                return
        raise RuntimeError("no room for a part")

    info: dict[str, Any] = {"touching": [], "hidden": []}
    order = [p for p in parts if p["color"] in hidden_targets]
    order += [p for p in parts if p["color"] not in hidden_targets and p["color"] not in hiders]
    for p in order:
        drop(p)
    by_colour = {p["color"]: p for p in parts}
    for hider, target in zip(sorted(hiders), hidden_targets, strict=True):
        h, t = by_colour[hider], by_colour[target]
        tx, ty = t["xy"]
        u = np.array([foot[0] - tx, foot[1] - ty])
        u /= np.linalg.norm(u)
        for _ in range(200):
            ang = rng.uniform(-0.5, 0.5)
            v = np.array(
                [
                    u[0] * math.cos(ang) - u[1] * math.sin(ang),
                    u[0] * math.sin(ang) + u[1] * math.cos(ang),
                ]
            )
            dist = radius(t) + radius(h) + rng.uniform(1.0, 22.0)
            xy = (tx + v[0] * dist, ty + v[1] * dist)
            if _fits(xy, radius(h), placed, table, keep_out, 1.0, skip=order.index(t)):
                h["xy"] = xy
                placed.append((xy, radius(h)))
                info["hidden"].append((target, hider))
                break
        else:
            drop(h)
    # Touching pairs: move a free part flush against another's face (same yaw).
    free = [p for p in order if p["color"] not in hidden_targets]
    rng.shuffle(free)
    for a, b in zip(free[0 : 2 * n_touch : 2], free[1 : 2 * n_touch : 2], strict=False):
        idx_b = next(i for i, p in enumerate(placed) if p[0] == b["xy"])
        for _ in range(50):
            axis = int(rng.integers(0, 2))
            sign = 1 if rng.random() < 0.5 else -1
            dist = _extent(a["shape"], a["size"], axis) + _extent(b["shape"], b["size"], axis)
            dist += rng.uniform(0.0, 0.6)
            lateral = rng.uniform(-0.3, 0.3) * min(a["size"][1 - axis], b["size"][1 - axis])
            local = [0.0, 0.0]
            local[axis] = sign * dist
            local[1 - axis] = lateral
            c, s = math.cos(math.radians(a["yaw"])), math.sin(math.radians(a["yaw"]))
            xy = (
                a["xy"][0] + c * local[0] - s * local[1],
                a["xy"][1] + s * local[0] + c * local[1],
            )
            others = [q for i, q in enumerate(placed) if i != idx_b and q[0] != a["xy"]]
            if _fits(xy, radius(b), others, table, keep_out, 6.0):
                b["xy"], b["yaw"] = xy, a["yaw"]
                placed[idx_b] = (xy, radius(b))
                info["touching"].append((a["color"], b["color"]))
                break
    # Distractors: look-alike materials and off-palette plastics, some beside parts.
    solids: list[Solid] = []
    names = list(MATERIALS)
    for _ in range(int(rng.integers(2, 6))):
        mat = str(rng.choice(names))
        shape = "cylinder" if mat == "skin" or rng.random() < 0.25 else "box"
        if shape == "box":
            size = (rng.uniform(35, 90), rng.uniform(30, 80), rng.uniform(15, 70))
        else:
            dia = rng.uniform(16, 40)
            size = (dia, dia, rng.uniform(12, 40))
        r = math.hypot(size[0], size[1]) / 2 if shape == "box" else size[0] / 2
        beside = rng.random() < 0.6
        for _ in range(400):
            if beside:
                q = parts[int(rng.integers(0, len(parts)))]
                ang = rng.uniform(0, 2 * math.pi)
                dist = radius(q) + r + rng.uniform(2.0, 15.0)
                xy = (q["xy"][0] + dist * math.cos(ang), q["xy"][1] + dist * math.sin(ang))
            else:
                xy = (rng.uniform(-table[0] / 2, table[0] / 2), rng.uniform(0, table[1]))
            if _fits(xy, r, placed, table, keep_out, 2.0):
                placed.append((xy, r))
                lin = _linear(MATERIALS[mat]) * rng.uniform(0.9, 1.1, 3)
                solids.append(
                    Solid(
                        shape,
                        xy,
                        (size[0] / 2, size[1] / 2),
                        size[2],
                        rng.uniform(-90, 90),
                        (float(lin[0]), float(lin[1]), float(lin[2])),
                        specular=0.0 if mat in ("cardboard", "pale wood") else 0.05,
                        shininess=12.0,
                        material=mat,
                    )
                )
                break
    return parts, solids, info


def _part_solid(rng: np.random.Generator, p: dict[str, Any]) -> Solid:
    lin = _linear(COLOURS[p["color"]]) * rng.uniform(0.9, 1.1, 3)
    w, d, h = p["size"]
    return Solid(
        p["shape"],
        p["xy"],
        (w / 2, d / 2),
        h,
        p["yaw"],
        (float(lin[0]), float(lin[1]), float(lin[2])),
        hole=p.get("inner", 0.0) / 2,
        bore=p.get("bore", 0.0) / 2,
        bore_depth=p.get("bore_depth", 0.0),
        specular=rng.uniform(0.03, 0.12),
        shininess=rng.uniform(20, 80),
        name=f"{p['kind']} {p['color']}",
        material="plastic",
    )


def _spec(p: dict[str, Any]) -> PartSpec:
    attrs: tuple[tuple[str, tuple[float, ...]], ...] = ()
    if "inner" in p:
        attrs = (("inner", (round(p["inner"], 2),)),)
    if "bore" in p:
        attrs = (("bore", (round(p["bore"], 2),)),)
    return PartSpec(
        p["kind"],
        p["color"],
        (float(p["xy"][0]), float(p["xy"][1]), 0.0),
        tuple(float(v) for v in p["size"]),  # type: ignore[arg-type]
        float(p["yaw"]),
        attrs,
    )


# -- rendering -----------------------------------------------------------------------------


def render(seed: int, *, pose: str | None = None) -> Cell:
    """One seeded cell. ``pose``: ``"given"`` (the calibration has the pose) or
    ``"fiducials"`` (intrinsics only: the locator must find the markers); random when
    ``None``."""
    rng = np.random.default_rng([0x16, 0x1DE9, seed])
    table = (float(rng.uniform(540, 680)), float(rng.uniform(360, 440)))
    cam = _camera(rng, table)
    drawn = "given" if rng.random() < 0.5 else "fiducials"
    pose = pose or drawn
    w, d = table
    fid = []
    ids = rng.choice(50, 4, replace=False)
    for i, (sx, sy) in enumerate([(-1, 0), (1, 0), (1, 1), (-1, 1)]):
        size = float(rng.uniform(45, 65))
        inset = size * 0.75 + rng.uniform(6, 20)
        fid.append(
            {
                "id": int(ids[i]),
                "center": [sx * (w / 2 - inset), inset if sy == 0 else d - inset],
                "size": round(size, 2),
                "yaw": round(float(rng.uniform(-180, 180)), 2),
            }
        )
    parts, distractors, info = _scene(rng, table, cam, fid)
    solids = [_part_solid(rng, p) for p in parts] + distractors
    tex_kind = str(rng.choice(["wood", "fabric", "laminate"]))
    table_name = str(rng.choice(list(TABLES)))
    table_lin = _linear(TABLES[table_name]) * rng.uniform(0.95, 1.05, 3)
    # The lamp: a disc above the table at any azimuth, of a warm or cold colour.
    l_az = rng.uniform(0, 2 * math.pi)
    l_el = math.radians(rng.uniform(35, 78))
    l_dist = rng.uniform(900, 1600)
    l_centre = np.array(
        [
            math.cos(l_az) * math.cos(l_el) * l_dist,
            d / 2 + math.sin(l_az) * math.cos(l_el) * l_dist,
            math.sin(l_el) * l_dist,
        ]
    )
    l_radius = rng.uniform(30, 160)
    temp = rng.uniform(-1, 1)  # warm (+) to cold (-)
    lamp_col = np.array([1 + 0.22 * temp, 1.0, 1 - 0.25 * temp])
    ambient = rng.uniform(0.25, 0.55)
    sky = np.array([0.95, 1.0, 1.08]) * lamp_col
    img_lin, vis, table_mask = _shade(
        rng,
        cam,
        solids,
        fid,
        table,
        table_lin,
        tex_kind,
        l_centre,
        l_radius,
        lamp_col,
        ambient,
        sky,
    )
    # Neutral reference of the table: what a photograph under white light would show.
    table_ref = table_lin * (
        ambient * 1.0
        + max(0.0, l_centre[2] / np.linalg.norm(l_centre - np.array([0.0, d / 2, 0.0])))
    )
    image, camera_params = _sensor(rng, img_lin, table_mask, table_ref, lamp_col)
    visible = {s.name: vis[i] for i, s in enumerate(solids) if s.name is not None}
    calib: dict[str, Any] = {
        "format": "vrteach-calibration/1",
        "image_size": [W, H],
        "camera_matrix": cam.k.tolist(),
        "distortion": cam.dist.tolist(),
        "fiducials": fid,
        "table_color": camera_params.pop("table_bgr"),
    }
    if pose == "given":
        calib["rotation"] = cam.r.tolist()
        calib["translation"] = cam.t.tolist()
    layout = Layout(f"indep-{seed}", tuple(_spec(p) for p in parts), table_size=table)
    params = {
        "pose": pose,
        "table": table_name,
        "texture": tex_kind,
        "camera_elevation": None,
        "lamp_radius": round(l_radius, 1),
        "warmth": round(temp, 2),
        **info,
        **camera_params,
    }
    c = cam.centre
    params["camera_elevation"] = round(
        math.degrees(math.atan2(c[2], math.hypot(c[0], c[1] - d / 2))), 1
    )
    return Cell(image, calib, layout, visible, tuple(distractors), params)


def _shade(
    rng: np.random.Generator,
    cam: _Camera,
    solids: list[Solid],
    fid: list[dict[str, Any]],
    table: tuple[float, float],
    table_lin: npt.NDArray[np.float64],
    tex_kind: str,
    l_centre: npt.NDArray[np.float64],
    l_radius: float,
    lamp_col: npt.NDArray[np.float64],
    ambient: float,
    sky: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], list[float], npt.NDArray[np.bool_]]:
    """Linear RGB radiance at 640×480, each part's visible fraction, the table's pixels."""
    w, d = table
    dx, dy, dz = cam.rays()
    eye = cam.centre.astype(np.float32)
    hs, ws = dx.shape
    # The table plane (and the floor beyond it) at z = 0.
    t_best = np.where(dz < 0, -eye[2] / np.where(dz < 0, dz, -1), BIG).astype(np.float32)
    ids = np.full((hs, ws), -1, np.int16)
    nx = np.zeros((hs, ws), np.float32)
    ny = np.zeros((hs, ws), np.float32)
    nz = np.ones((hs, ws), np.float32)
    solo = np.zeros(len(solids))
    rects = []
    for k, s in enumerate(solids):
        rect = _rect(cam.project(_outline(s)), 4)
        rects.append(rect)
        if rect is None:
            continue
        r0, r1, c0, c1 = rect
        sub = (slice(r0, r1), slice(c0, c1))
        o = (eye[0], eye[1], eye[2])
        s1, _e1, n1, s2, _e2, n2 = _intervals(s, o, (dx[sub], dy[sub], dz[sub]))
        assert n1 is not None
        first = s1 < BIG
        t = np.where(first, s1, s2)
        hit = t < BIG
        solo[k] = float(hit.sum())
        n = n1 if n2 is None else tuple(np.where(first, a, b) for a, b in zip(n1, n2, strict=True))
        closer = hit & (t < t_best[sub])
        t_best[sub] = np.where(closer, t, t_best[sub])
        ids[sub] = np.where(closer, k, ids[sub])
        nx[sub] = np.where(closer, n[0], nx[sub])
        ny[sub] = np.where(closer, n[1], ny[sub])
        nz[sub] = np.where(closer, n[2], nz[sub])
    visible = [
        float((ids == k).sum()) / solo[k] if solo[k] > 0 else 0.0 for k in range(len(solids))
    ]
    px = eye[0] + dx * t_best
    py = eye[1] + dy * t_best
    pz = np.where(ids < 0, 0.0, eye[2] + dz * t_best).astype(np.float32)
    on_plane = ids < 0
    on_table = on_plane & (np.abs(px) <= w / 2) & (py >= 0) & (py <= d)
    # Albedo: the textured table, its fiducials, the floor, the solids.
    x0, y0 = -w / 2 - 80, -80.0
    th, tw = int((d + 160) / TEX), int((w + 160) / TEX)
    tex = _table_texture(rng, tex_kind, (th, tw))
    floor_tex = 1 + 0.15 * _noise(rng, (th, tw), 20.0)
    mx = ((px - x0) / TEX).astype(np.float32)
    my = ((py - y0) / TEX).astype(np.float32)
    t_val = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    f_val = cv2.remap(floor_tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    albedo = np.empty((hs, ws, 3), np.float32)
    floor_lin = np.array([0.05, 0.05, 0.055])
    for ch in range(3):
        albedo[..., ch] = np.where(on_table, table_lin[ch] * t_val, floor_lin[ch] * f_val)
    paper, ink = 0.80, 0.03
    spec_k = np.where(on_table, 0.02, 0.0).astype(np.float32)
    shin = np.full((hs, ws), 10.0, np.float32)
    for f in fid:
        bits = _marker_bits(f["id"])
        size = f["size"]
        c, s = math.cos(math.radians(f["yaw"])), math.sin(math.radians(f["yaw"]))
        lx = c * (px - f["center"][0]) + s * (py - f["center"][1])
        ly = -s * (px - f["center"][0]) + c * (py - f["center"][1])
        white = on_plane & (np.abs(lx) <= 0.75 * size) & (np.abs(ly) <= 0.75 * size)
        inside = white & (np.abs(lx) < size / 2) & (np.abs(ly) < size / 2)
        col = np.clip(((lx + size / 2) / size * 6).astype(np.int32), 0, 5)
        row = np.clip(((size / 2 - ly) / size * 6).astype(np.int32), 0, 5)
        dark = inside & (bits[row, col] < 128)
        val = np.where(dark, ink, paper).astype(np.float32)
        for ch in range(3):
            albedo[..., ch] = np.where(white, val, albedo[..., ch])
        spec_k = np.where(white, 0.008, spec_k)
    for k, s in enumerate(solids):
        mask = ids == k
        if not mask.any():
            continue
        base = np.asarray(s.albedo, np.float32)
        if s.material in ("cardboard", "pale wood"):
            grain = 1 + 0.06 * np.sin(0.8 * (px + 0.3 * py) + 0.2 * pz) * np.sin(0.13 * pz + py)
        else:
            grain = np.ones_like(px)
        for ch in range(3):
            albedo[..., ch] = np.where(mask, base[ch] * grain, albedo[..., ch])
        spec_k = np.where(mask, s.specular, spec_k)
        shin = np.where(mask, s.shininess, shin)
    # Ambient occlusion: contacts with the table, the lower part of side faces, bores.
    ao = np.ones((hs, ws), np.float32)
    ao_k, ao_scale = rng.uniform(0.3, 0.55), rng.uniform(3.0, 9.0)
    for k, s in enumerate(solids):
        rect = _rect(
            cam.project(
                _outline(
                    Solid(
                        s.shape,
                        s.centre,
                        tuple(v + 3 * ao_scale for v in s.half),  # type: ignore[arg-type]
                        0.0,
                        s.yaw,
                        s.albedo,
                    )
                )
            ),
            2,
        )
        if rect is None:
            continue
        sub = (slice(rect[0], rect[1]), slice(rect[2], rect[3]))
        c, sn = math.cos(math.radians(s.yaw)), math.sin(math.radians(s.yaw))
        qx = c * (px[sub] - s.centre[0]) + sn * (py[sub] - s.centre[1])
        qy = -sn * (px[sub] - s.centre[0]) + c * (py[sub] - s.centre[1])
        if s.shape == "box":
            ex, ey = np.maximum(np.abs(qx) - s.half[0], 0), np.maximum(np.abs(qy) - s.half[1], 0)
            dist = np.sqrt(ex * ex + ey * ey)
        else:
            rr = np.sqrt((qx / s.half[0]) ** 2 + (qy / s.half[1]) ** 2)
            dist = np.maximum(rr - 1, 0) * min(s.half)
        plane = ids[sub] < 0
        ao[sub] *= np.where(plane, 1 - ao_k * np.exp(-dist / ao_scale), 1.0)
        mine = ids[sub] == k
        side = mine & (np.abs(nz[sub]) < 0.5)
        lz = pz[sub]
        ao[sub] *= np.where(side, 1 - 0.6 * ao_k * np.exp(-lz / ao_scale), 1.0)
        radial = np.sqrt(qx * qx + qy * qy)
        cavity = s.hole if s.hole > 0 else s.bore
        if cavity > 0:
            inner = mine & (radial < cavity + 0.05) & (lz < s.height - 0.05)
            depth = s.height - lz
            ao[sub] *= np.where(inner, 0.25 + 0.75 * np.exp(-depth / cavity), 1.0)
    # Soft shadows from the area lamp, traced per pixel against every solid.
    ang = (np.arange(LAMP_SAMPLES) + rng.uniform(0, 1)) * (2 * math.pi / LAMP_SAMPLES)
    rad = l_radius * np.sqrt((np.arange(LAMP_SAMPLES) + 0.5) / LAMP_SAMPLES)
    rng.shuffle(rad)
    to_lamp = l_centre / np.linalg.norm(l_centre)
    e1 = np.cross(to_lamp, [0.0, 0.0, 1.0])
    e1 = e1 / (np.linalg.norm(e1) + 1e-12) if np.linalg.norm(e1) > 1e-6 else np.array([1.0, 0, 0])
    e2 = np.cross(to_lamp, e1)
    lamps = [
        l_centre + r * (math.cos(a) * e1 + math.sin(a) * e2) for a, r in zip(ang, rad, strict=True)
    ]
    occluded = np.zeros((LAMP_SAMPLES, hs, ws), np.bool_)
    ox = px + 0.05 * nx
    oy = py + 0.05 * ny
    oz = pz + 0.05 * nz
    for s in solids:
        pts = _outline(s)
        hull = [pts]
        for lp in lamps:
            lift = np.maximum(lp[2] - pts[:, 2], 1e-3)
            scale = (lp[2] - 0.0) / lift
            ground = lp + (pts - lp) * scale[:, None]
            hull.append(ground)
        rect = _rect(cam.project(np.vstack(hull)), 3)
        if rect is None:
            continue
        sub = (slice(rect[0], rect[1]), slice(rect[2], rect[3]))
        o = (ox[sub], oy[sub], oz[sub])
        for j, lp in enumerate(lamps):
            dvec = (lp[0] - o[0], lp[1] - o[1], lp[2] - o[2])
            s1, e1_, _n, s2, e2_, _m = _intervals(s, o, dvec, normals=False)
            hit = ((e1_ > 1e-6) & (s1 < 1.0)) | ((e2_ > 1e-6) & (s2 < 1.0))
            occluded[j][sub] |= hit
    lit = 1.0 - occluded.mean(axis=0)
    lx, ly, lz_ = l_centre[0] - px, l_centre[1] - py, l_centre[2] - pz
    ln = np.sqrt(lx * lx + ly * ly + lz_ * lz_)
    lx, ly, lz_ = lx / ln, ly / ln, lz_ / ln
    ndl = np.maximum(nx * lx + ny * ly + nz * lz_, 0.0)
    vx, vy, vz = eye[0] - px, eye[1] - py, eye[2] - pz
    vn = np.sqrt(vx * vx + vy * vy + vz * vz)
    hx, hy, hz = lx + vx / vn, ly + vy / vn, lz_ + vz / vn
    hn = np.sqrt(hx * hx + hy * hy + hz * hz) + 1e-9
    ndh = np.maximum((nx * hx + ny * hy + nz * hz) / hn, 0.0)
    spec = spec_k * np.power(ndh, shin) * (ndl > 0)
    falloff = (np.linalg.norm(l_centre - np.array([0.0, d / 2, 0.0])) / ln) ** 2
    hemi = 0.65 + 0.35 * nz
    out = np.empty((hs, ws, 3), np.float32)
    for ch in range(3):
        direct = lamp_col[ch] * (albedo[..., ch] * ndl + spec) * lit * falloff
        out[..., ch] = albedo[..., ch] * ambient * sky[ch] * hemi * ao + direct
    small = out.reshape(H, SS, W, SS, 3).mean(axis=(1, 3))
    table_small = on_table.reshape(H, SS, W, SS).all(axis=(1, 3))
    return small.astype(np.float64), visible, table_small


def _sensor(
    rng: np.random.Generator,
    lin: npt.NDArray[np.float64],
    table_mask: npt.NDArray[np.bool_],
    table_ref: npt.NDArray[np.float64],
    lamp_col: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.uint8], dict[str, Any]]:
    """Optics, a Bayer sensor with noise, demosaicing, white balance, gamma and JPEG."""
    blur = rng.uniform(0.3, 0.9)
    img = cv2.GaussianBlur(lin.astype(np.float32), (0, 0), blur)
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    cx, cy = W / 2 + rng.uniform(-40, 40), H / 2 + rng.uniform(-30, 30)
    r2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / (W / 2) ** 2
    vignette = rng.uniform(0.0, 0.35)
    img = img * (1 - vignette * np.clip(r2, 0, 1.6) / 1.6)[..., None]
    # Auto-exposure on the table's green, then a gain error.
    target = rng.uniform(0.22, 0.33)
    gain = rng.uniform(0.8, 1.2)
    exposure = target / float(np.median(img[table_mask][:, 1]))
    raw_rgb = img * exposure * gain
    full = 4095.0
    bayer = np.empty((H, W), np.float32)
    bayer[0::2, 0::2] = raw_rgb[0::2, 0::2, 0]  # R
    bayer[0::2, 1::2] = raw_rgb[0::2, 1::2, 1]  # G
    bayer[1::2, 0::2] = raw_rgb[1::2, 0::2, 1]  # G
    bayer[1::2, 1::2] = raw_rgb[1::2, 1::2, 2]  # B
    dn = bayer * full
    shot = rng.uniform(0.5, 1.6)
    read = rng.uniform(2.0, 7.0)
    noisy = dn + rng.normal(0.0, 1.0, dn.shape) * np.sqrt(read * read + shot * np.maximum(dn, 0))
    raw = np.clip(np.round(noisy), 0, full).astype(np.uint16)
    # OpenCV names a Bayer pattern by its second row's second and third pixels: RGGB is "BG".
    demosaic = cv2.cvtColor(raw, cv2.COLOR_BayerBG2BGR).astype(np.float32) / full
    # Auto white balance: neutral for the lamp, off by up to ±18 % in R and B.
    err_r, err_b = rng.uniform(-0.18, 0.18), rng.uniform(-0.18, 0.18)
    wb_bgr = np.array(
        [(1 + err_b) / lamp_col[2], 1.0 / lamp_col[1], (1 + err_r) / lamp_col[0]], np.float32
    )
    balanced = demosaic * wb_bgr
    out8 = np.clip(np.round(_srgb(balanced) * 255.0), 0, 255).astype(np.uint8)
    quality = int(rng.integers(70, 96))
    ok, buf = cv2.imencode(".jpg", out8, [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok
    image = np.asarray(cv2.imdecode(buf, cv2.IMREAD_COLOR), np.uint8)
    ref = _srgb(table_ref * exposure) * 255.0
    params = {
        "blur_px": round(blur, 2),
        "vignette": round(vignette, 2),
        "gain": round(gain, 2),
        "wb_error_rb": (round(err_r, 3), round(err_b, 3)),
        "jpeg": quality,
        "read_noise_dn": round(read, 1),
        "table_bgr": [round(float(ref[2]), 1), round(float(ref[1]), 1), round(float(ref[0]), 1)],
    }
    return image, params


# -- judging a location against the truth ---------------------------------------------------

FULL = 0.97
"""A part at least this visible counts as fully visible."""
HIDDEN = 0.6
"""Below this visible fraction a part is outside the targets (reported, not judged)."""


@dataclass(frozen=True)
class Verdict:
    """One part's outcome: how visible it was, whether found, its error, whether flagged."""

    name: str
    visible: float
    found: bool
    error_mm: float
    flagged: bool

    @property
    def judged(self) -> bool:
        """Inside the issue's targets (at least 60 % visible)."""
        return self.visible >= HIDDEN

    @property
    def silent(self) -> bool:
        """More than 5 mm off with no warning."""
        return self.found and self.error_mm > 5.0 and not self.flagged

    @property
    def false(self) -> bool:
        """More than 10 mm off with no warning: a wrong part, bound as if right."""
        return self.found and self.error_mm > 10.0 and not self.flagged

    def failures(self) -> list[str]:
        """How this part misses the issue's targets (empty when it meets them)."""
        if not self.judged:
            return []
        if not self.found:
            return [f"{self.name} ({self.visible:.0%} visible) not found"]
        out = []
        limit = 2.0 if self.visible >= FULL else 5.0
        if self.error_mm > limit:
            out.append(f"{self.name} ({self.visible:.0%} visible) {self.error_mm:.2f} mm off")
        if self.silent:
            out.append(f"{self.name} {self.error_mm:.2f} mm off without a warning")
        return out


def judge(cell: Cell, location: Any) -> list[Verdict]:
    """Every expected part's verdict, from the locator's reports and the truth."""
    out = []
    for rep, truth in zip(location.reports, cell.layout.parts, strict=True):
        err = math.hypot(
            rep.part.position[0] - truth.position[0], rep.part.position[1] - truth.position[1]
        )
        out.append(
            Verdict(
                truth.name,
                cell.visible[truth.name],
                bool(rep.found),
                err if rep.found else math.inf,
                rep.warning is not None,
            )
        )
    return out
