"""Camera calibration: the map between image pixels and table millimetres.

A :class:`Calibration` holds a pinhole camera — intrinsics ``K`` and the
table-to-camera pose ``R``, ``t`` — with no lens distortion (undistort real
images first). That is what the locator needs to *correct for height*: the
map from pixels to the table plane (``z = 0``) differs from the map to the
plane of a part's top face, and a 40 mm block mapped through the table plane
is off by a centimetre or more.

Ways to build one:

* :meth:`Calibration.from_camera` — known intrinsics and extrinsics;
* :meth:`Calibration.from_points` — four or more reference points, pixel ↔
  table mm. Points all on the table (``z = 0``, or given as ``(x, y)``) give
  a homography, from which the focal length and the pose are recovered
  assuming square pixels and the principal point at the image centre (true
  of ordinary cameras to a few pixels); six or more points at two or more
  heights give the full projection matrix directly (DLT).

Calibration files are JSON, ``{"format": "vrteach-calibration/1", …}``, with
either ``camera_matrix``/``rotation``/``translation`` or ``points`` (a list
of ``{"pixel": [u, v], "table": [x, y] or [x, y, z]}``), plus ``image_size``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.errors import CalibrationError

FORMAT = "vrteach-calibration/1"

FloatArray = npt.NDArray[np.float64]


def _array(value: Any, shape: tuple[int, ...], what: str) -> FloatArray:
    if value is None:
        raise CalibrationError(
            f"calibration: missing field {what!r} (numbers of shape {shape})",
            code="calibration/missing",
        )
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise CalibrationError(
            f"calibration: {what} is not numeric", code="calibration/format"
        ) from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise CalibrationError(
            f"calibration: {what} must be finite numbers of shape {shape}, got {arr.shape}",
            code="calibration/format",
        )
    return arr


@dataclass(frozen=True)
class Calibration:
    """A pinhole camera: ``pixel ~ K (R X + t)`` for a table-frame point ``X`` in mm."""

    camera_matrix: FloatArray
    rotation: FloatArray
    translation: FloatArray
    image_size: tuple[int, int]
    """(width, height) in pixels."""
    distortion: FloatArray = field(default_factory=lambda: np.zeros(5))
    """OpenCV's Brown–Conrady coefficients ``k1, k2, p1, p2[, k3[, k4, k5, k6]]``."""
    table_color: tuple[float, float, float] | None = None
    """The table's BGR colour under neutral light: the white-balance reference."""
    fiducials: tuple[Fiducial, ...] = ()
    """ArUco markers lying at known places on the table."""
    posed: bool = True
    """``False`` for intrinsics only (a chessboard calibration): the pose comes from the
    fiducials found in each image (:func:`vrteach.task.fiducials.solve_pose`)."""
    _cache: dict[str, npt.NDArray[Any]] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    @classmethod
    def from_camera(
        cls,
        camera_matrix: Any,
        rotation: Any,
        translation: Any,
        image_size: tuple[int, int],
        distortion: Any = None,
    ) -> Calibration:
        """From intrinsics ``K`` (3×3) and the table→camera rotation (3×3) and translation (3)."""
        k = _array(camera_matrix, (3, 3), "camera_matrix")
        r = _array(rotation, (3, 3), "rotation")
        t = _array(translation, (3,), "translation")
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise CalibrationError(
                "calibration: rotation is not a proper rotation matrix",
                code="calibration/rotation",
            )
        if k[0, 0] <= 0 or k[1, 1] <= 0:
            raise CalibrationError(
                "calibration: focal lengths must be positive", code="calibration/intrinsics"
            )
        return cls(k, r, t, (int(image_size[0]), int(image_size[1])), _distortion(distortion))

    @classmethod
    def from_points(
        cls,
        pixels: Sequence[Sequence[float]],
        points: Sequence[Sequence[float]],
        image_size: tuple[int, int],
    ) -> Calibration:
        """From ≥ 4 reference points on the table, or ≥ 6 at two or more heights."""

        uv = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        pts = [tuple(float(c) for c in p) for p in points]
        if len(pts) != len(uv):
            raise CalibrationError(
                f"calibration: {len(uv)} pixels but {len(pts)} table points",
                code="calibration/points",
            )
        if any(len(p) not in (2, 3) for p in pts):
            raise CalibrationError(
                "calibration: table points are (x, y) or (x, y, z) in mm",
                code="calibration/points",
            )
        xyz = np.array([(p[0], p[1], p[2] if len(p) == 3 else 0.0) for p in pts])
        width, height = int(image_size[0]), int(image_size[1])
        if np.ptp(xyz[:, 2]) > 1e-6:
            if len(xyz) < 6:
                raise CalibrationError(
                    "calibration: points at several heights need at least 6 of them",
                    code="calibration/too-few",
                )
            return cls._from_dlt(uv, xyz, (width, height))
        if len(xyz) < 4:
            raise CalibrationError(
                f"calibration: need at least 4 reference points, got {len(xyz)}",
                code="calibration/too-few",
            )
        if abs(xyz[0, 2]) > 1e-6:
            raise CalibrationError(
                "calibration: coplanar reference points must lie on the table (z = 0)",
                code="calibration/points",
            )
        h, _ = cv2.findHomography(xyz[:, :2], uv, 0)
        if h is None:
            raise CalibrationError(
                "calibration: the reference points are degenerate (three on a line?)",
                code="calibration/degenerate",
            )
        return cls._from_homography(np.asarray(h, np.float64), (width, height))

    @classmethod
    def _from_homography(cls, h: FloatArray, size: tuple[int, int]) -> Calibration:
        # Zhang's constraints with K = [[f, 0, cx], [0, f, cy], [0, 0, 1]]: after moving the
        # principal point to the origin, r1·r2 = 0 and |r1| = |r2| are linear in 1/f².
        cx, cy = (size[0] - 1) / 2.0, (size[1] - 1) / 2.0
        shift = np.array([[1.0, 0.0, -cx], [0.0, 1.0, -cy], [0.0, 0.0, 1.0]])
        g = shift @ h
        # Looking (almost) straight down, the homography carries no perspective and the
        # focal length is unobservable: refuse rather than return a wild guess.
        if math.hypot(g[2, 0], g[2, 1]) * 500.0 < 0.02 * abs(g[2, 2]):
            raise CalibrationError(
                "calibration: cannot recover the focal length from table points alone "
                "(is the camera looking straight down?)",
                code="calibration/degenerate",
                hint="give 6 or more reference points at two heights, or the camera matrix",
            )
        a = np.array(
            [
                g[0, 0] * g[0, 1] + g[1, 0] * g[1, 1],
                g[0, 0] ** 2 + g[1, 0] ** 2 - g[0, 1] ** 2 - g[1, 1] ** 2,
            ]
        )
        b = -np.array([g[2, 0] * g[2, 1], g[2, 0] ** 2 - g[2, 1] ** 2])
        denom = float(a @ a)
        inv_f2 = float(a @ b) / denom if denom > 0 else 0.0
        if inv_f2 <= 0:
            raise CalibrationError(
                "calibration: cannot recover the focal length from table points alone "
                "(is the camera looking straight down?)",
                code="calibration/degenerate",
                hint="give 6 or more reference points at two heights, or the camera matrix",
            )
        f = 1.0 / math.sqrt(inv_f2)
        k = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
        m = np.linalg.inv(k) @ h
        scale = 2.0 / (np.linalg.norm(m[:, 0]) + np.linalg.norm(m[:, 1]))
        if m[2, 2] * scale < 0:  # the table must be in front of the camera
            scale = -scale
        r1, r2, t = m[:, 0] * scale, m[:, 1] * scale, m[:, 2] * scale
        r = np.column_stack([r1, r2, np.cross(r1, r2)])
        u, _, vt = np.linalg.svd(r)
        r = u @ vt
        if np.linalg.det(r) < 0:
            r = u @ np.diag([1.0, 1.0, -1.0]) @ vt
        return cls(k, r, t, size)

    @classmethod
    def _from_dlt(cls, uv: FloatArray, xyz: FloatArray, size: tuple[int, int]) -> Calibration:

        rows = []
        for (u, v), (x, y, z) in zip(uv, xyz, strict=True):
            rows.append([x, y, z, 1, 0, 0, 0, 0, -u * x, -u * y, -u * z, -u])
            rows.append([0, 0, 0, 0, x, y, z, 1, -v * x, -v * y, -v * z, -v])
        _, s, vt = np.linalg.svd(np.asarray(rows))
        if s[-2] < 1e-9 * s[0]:
            raise CalibrationError(
                "calibration: the reference points are degenerate", code="calibration/degenerate"
            )
        p = vt[-1].reshape(3, 4)
        k, r, c_h = cv2.decomposeProjectionMatrix(p)[:3]
        k = np.asarray(k, np.float64)
        r = np.asarray(r, np.float64)
        centre = (c_h[:3] / c_h[3]).ravel()
        k = k / k[2, 2]
        if np.linalg.det(r) < 0:
            r = -r
        t = -r @ centre
        return cls(k, r, t, size)

    # -- geometry -------------------------------------------------------------------------

    @property
    def projection(self) -> FloatArray:
        """The 3×4 projection matrix ``K [R | t]``."""
        cached = self._cache.get("projection")
        if cached is None:
            cached = self.camera_matrix @ np.column_stack([self.rotation, self.translation])
            self._cache["projection"] = cached
        return cached

    @property
    def centre(self) -> FloatArray:
        """The camera's optical centre in the table frame (mm)."""
        out: FloatArray = -self.rotation.T @ self.translation
        return out

    @property
    def distorted(self) -> bool:
        """Whether the lens model has any distortion."""
        return bool(self.distortion.any())

    def project(self, points: Any) -> FloatArray:
        """Pixels ``(N, 2)`` of table-frame points ``(N, 3)`` (through the lens model)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        cam = pts @ self.rotation.T + self.translation
        if self.distorted and len(pts):
            uv, _ = cv2.projectPoints(
                cam.reshape(-1, 1, 3),
                np.zeros(3),
                np.zeros(3),
                self.camera_matrix,
                self.distortion,
            )
            dist: FloatArray = np.asarray(uv, np.float64).reshape(-1, 2)
            return dist
        img = cam @ self.camera_matrix.T
        out: FloatArray = img[:, :2] / img[:, 2:3]
        return out

    def undistort(self, pixels: Any) -> FloatArray:
        """The ideal pinhole pixels ``(N, 2)`` of image pixels (identity without distortion)."""
        uv = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        if not self.distorted or not len(uv):
            return uv
        out = cv2.undistortPoints(
            uv.reshape(-1, 1, 2), self.camera_matrix, self.distortion, P=self.camera_matrix
        )
        return np.asarray(out, np.float64).reshape(-1, 2)

    def plane_homography(self, z: float) -> FloatArray:
        """The 3×3 map from table ``(x, y, 1)`` on the plane at height ``z`` to pixels."""
        base = self._cache.get("plane0")
        if base is None:
            p = self.projection
            base = self._cache["plane0"] = p[:, [0, 1, 3]].copy()
            self._cache["plane_dz"] = p[:, 2].copy()
        out: FloatArray = base.copy()
        out[:, 2] += self._cache["plane_dz"] * z
        return out

    def to_plane(self, pixels: Any, z: float) -> FloatArray:
        """Table ``(x, y)`` ``(N, 2)`` where the rays of ``pixels`` cross the plane at height z."""
        uv = self.undistort(pixels)
        h_inv = np.linalg.inv(self.plane_homography(z))
        q = np.column_stack([uv, np.ones(len(uv))]) @ h_inv.T
        out: FloatArray = q[:, :2] / q[:, 2:3]
        return out

    def map_to_plane(self, pixels: npt.NDArray[Any], z: float) -> npt.NDArray[np.float32]:
        """Like :meth:`to_plane` for an OpenCV point array ``(N, 1, 2)``, as float32 (fast)."""

        h_inv = cv2.invert(self.plane_homography(z))[1]
        if self.distorted:
            pixels = cv2.undistortPoints(
                np.ascontiguousarray(pixels, dtype=np.float64).reshape(-1, 1, 2),
                self.camera_matrix,
                self.distortion,
                P=self.camera_matrix,
            )
        pts = np.ascontiguousarray(pixels, dtype=np.float32).reshape(-1, 1, 2)
        return np.asarray(cv2.perspectiveTransform(pts, h_inv), np.float32)

    def ray_directions(self, pixels: Any) -> FloatArray:
        """Table-frame ray directions ``(N, 3)`` scaled so their camera-z component is 1."""
        uv = self.undistort(pixels)
        cam = np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(self.camera_matrix).T
        out: FloatArray = cam @ self.rotation
        return out

    def ray_z_map(self) -> npt.NDArray[np.float32]:
        """Per pixel, the table-z component of its ray (camera-z = 1), float32; cached."""
        cached = self._cache.get("ray_z")
        if cached is None:
            w, h = self.image_size
            m = self.rotation.T @ np.linalg.inv(self.camera_matrix)
            u = np.arange(w, dtype=np.float64)[None, :]
            v = np.arange(h, dtype=np.float64)[:, None]
            if self.distorted:
                grid = np.stack(np.broadcast_arrays(u, v), axis=-1).reshape(-1, 2)
                ideal = self.undistort(grid).reshape(h, w, 2)
                u, v = ideal[..., 0], ideal[..., 1]
            cached = (m[2, 0] * u + m[2, 1] * v + m[2, 2]).astype(np.float32)
            self._cache["ray_z"] = cached
        return cached

    def backproject(self, pixels: Any, depth_mm: Any) -> FloatArray:
        """Table-frame points ``(N, 3)`` of pixels with camera-z depths (a depth image's values)."""
        d = np.asarray(depth_mm, dtype=np.float64).reshape(-1, 1)
        out: FloatArray = self.centre + self.ray_directions(pixels) * d
        return out

    def mm_per_pixel(self, point: Sequence[float] = (0.0, 250.0, 0.0)) -> float:
        """The size of one pixel on the table near ``point`` (mm), for tolerances and reports."""
        p = np.array([point, (point[0] + 10.0, point[1], point[2])], dtype=np.float64)
        uv = self.project(p)
        return 10.0 / float(np.linalg.norm(uv[1] - uv[0]))

    # -- files ----------------------------------------------------------------------------

    def to_json(self) -> dict[str, object]:
        """The calibration as a JSON-ready mapping."""
        out: dict[str, object] = {
            "format": FORMAT,
            "image_size": list(self.image_size),
            "camera_matrix": np.round(self.camera_matrix, 9).tolist(),
        }
        if self.posed:
            out["rotation"] = np.round(self.rotation, 12).tolist()
            out["translation"] = np.round(self.translation, 9).tolist()
        if self.distorted:
            out["distortion"] = np.round(self.distortion, 12).tolist()
        if self.table_color is not None:
            out["table_color"] = [round(c, 3) for c in self.table_color]
        if self.fiducials:
            out["fiducials"] = [f.to_json() for f in self.fiducials]
        return out

    def with_extras(
        self,
        *,
        table_color: tuple[float, float, float] | None = None,
        fiducials: Sequence[Fiducial] | None = None,
    ) -> Calibration:
        """The same camera with a table reference colour and/or fiducials."""
        return Calibration(
            self.camera_matrix,
            self.rotation,
            self.translation,
            self.image_size,
            self.distortion,
            self.table_color if table_color is None else table_color,
            self.fiducials if fiducials is None else tuple(fiducials),
            self.posed,
        )

    def with_pose(self, rotation: Any, translation: Any) -> Calibration:
        """The same camera (intrinsics, lens, extras) at another pose."""
        posed = Calibration.from_camera(
            self.camera_matrix, rotation, translation, self.image_size, self.distortion
        )
        return posed.with_extras(table_color=self.table_color, fiducials=self.fiducials)

    def intrinsics_only(self) -> Calibration:
        """The same camera with its pose forgotten (to be found from the fiducials)."""
        return Calibration(
            self.camera_matrix,
            np.eye(3),
            np.array([0.0, 0.0, 1000.0]),
            self.image_size,
            self.distortion,
            self.table_color,
            self.fiducials,
            False,
        )

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Calibration:
        """A calibration from :meth:`to_json`'s mapping, or from reference ``points``."""
        if data.get("format") != FORMAT:
            raise CalibrationError(
                f"not a calibration file: expected format {FORMAT!r}", code="calibration/format"
            )
        size = _array(data.get("image_size"), (2,), "image_size")
        image_size = (int(size[0]), int(size[1]))
        if "points" in data:
            points = data["points"]
            if not isinstance(points, list) or not all(
                isinstance(p, Mapping) and "pixel" in p and "table" in p for p in points
            ):
                raise CalibrationError(
                    'calibration: \'points\' is a list of {"pixel": [u, v], "table": [x, y, z]}',
                    code="calibration/format",
                )
            calib = cls.from_points(
                [p["pixel"] for p in points], [p["table"] for p in points], image_size
            )
        else:
            unposed = "rotation" not in data and "translation" not in data
            calib = cls.from_camera(
                data.get("camera_matrix"),
                np.eye(3) if unposed else data.get("rotation"),
                (0.0, 0.0, 1000.0) if unposed else data.get("translation"),
                image_size,
                data.get("distortion"),
            )
            if unposed:
                calib = calib.intrinsics_only()
        table = data.get("table_color")
        colour = (
            None if table is None else tuple(float(c) for c in _array(table, (3,), "table_color"))
        )
        fids = data.get("fiducials", [])
        if not isinstance(fids, list):
            raise CalibrationError(
                'calibration: \'fiducials\' is a list of {"id": N, "center": [x, y], "size": mm}',
                code="calibration/format",
            )
        return calib.with_extras(
            table_color=colour,  # type: ignore[arg-type]
            fiducials=[Fiducial.from_json(f) for f in fids],
        )

    @classmethod
    def load(cls, path: str | Path) -> Calibration:
        """Read a calibration JSON file."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise CalibrationError(
                f"{path}: cannot read calibration: {exc}", code="calibration/read"
            ) from None
        if not isinstance(data, Mapping):
            raise CalibrationError(f"{path}: not a calibration file", code="calibration/format")
        try:
            return cls.from_json(data)
        except CalibrationError as exc:
            raise CalibrationError(f"{path}: {exc.message}", code=exc.code, hint=exc.hint) from None

    def save(self, path: str | Path) -> None:
        """Write the calibration as JSON."""
        Path(path).write_text(json.dumps(self.to_json(), indent=2) + "\n", encoding="utf-8")


def _distortion(value: Any) -> FloatArray:
    if value is None:
        return np.zeros(5)
    try:
        arr = np.asarray(value, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise CalibrationError(
            "calibration: distortion is not numeric", code="calibration/format"
        ) from None
    if arr.size not in (4, 5, 8) or not np.all(np.isfinite(arr)):
        raise CalibrationError(
            "calibration: distortion is OpenCV's k1, k2, p1, p2[, k3[, k4, k5, k6]] "
            f"(4, 5 or 8 numbers), got {arr.size}",
            code="calibration/format",
        )
    return arr


@dataclass(frozen=True, slots=True)
class Fiducial:
    """An ArUco marker (OpenCV's 4×4 dictionary) lying flat on the table at a known place."""

    id: int
    center: tuple[float, float]
    """Table-frame centre (mm)."""
    size: float
    """Side of the black square (mm); a white border of a quarter of it surrounds it."""
    yaw: float = 0.0
    """Degrees about the table's z axis."""

    def corners(self) -> FloatArray:
        """The marker's four corners ``(4, 3)`` in OpenCV's order (top-left first, clockwise)."""
        c, s = math.cos(math.radians(self.yaw)), math.sin(math.radians(self.yaw))
        h = self.size / 2.0
        # Marker "up" is table +y; seen from above, clockwise from the top-left.
        local = [(-h, h), (h, h), (h, -h), (-h, -h)]
        x0, y0 = self.center
        return np.array([(x0 + c * x - s * y, y0 + s * x + c * y, 0.0) for x, y in local])

    def to_json(self) -> dict[str, object]:
        """The fiducial as a JSON-ready mapping."""
        return {"id": self.id, "center": list(self.center), "size": self.size, "yaw": self.yaw}

    @classmethod
    def from_json(cls, data: Any) -> Fiducial:
        """A fiducial from :meth:`to_json`'s mapping."""
        if not isinstance(data, Mapping):
            raise CalibrationError(
                'calibration: a fiducial is {"id": N, "center": [x, y], "size": mm}',
                code="calibration/format",
            )
        for key in ("id", "center", "size"):
            if key not in data:
                raise CalibrationError(
                    f"calibration: fiducial is missing field {key!r}", code="calibration/missing"
                )
        c = _array(data["center"], (2,), "fiducial center")
        return cls(
            int(data["id"]),
            (float(c[0]), float(c[1])),
            float(data["size"]),
            float(data.get("yaw", 0.0)),
        )


def look_at(
    position: Sequence[float], target: Sequence[float], up: Sequence[float] = (0.0, 0.0, 1.0)
) -> tuple[FloatArray, FloatArray]:
    """The table→camera ``(R, t)`` of a camera at ``position`` looking at ``target``."""
    c = np.asarray(position, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - c
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(right) < 1e-9:
        right = np.cross(forward, np.array([0.0, 1.0, 0.0]))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    r = np.vstack([right, down, forward])
    return r, -r @ c
