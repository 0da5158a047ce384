"""Fiducials and lens calibration: the camera's pose from ArUco markers, intrinsics from a board.

The cell's table carries ArUco markers (OpenCV's 4×4 dictionary, ids 0–49)
at known places, declared in the calibration file (``"fiducials": [{"id": 0,
"center": [x, y], "size": 30}, …]``, table frame, mm, the side of the black
square). :func:`solve_pose` finds them in an image with ``cv2.aruco`` and
solves the camera's pose with the known intrinsics and lens distortion
(``cv2.solvePnP``): the user never clicks pixels. :func:`calibrate_chessboard`
measures the intrinsics and the Brown–Conrady distortion from images of a
chessboard (``cv2.findChessboardCorners``, ``cv2.calibrateCamera``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.calibration import Calibration, FloatArray
from vrteach.task.errors import CalibrationError

Image = npt.NDArray[np.uint8]


def _detector() -> cv2.aruco.ArucoDetector:
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2.aruco.ArucoDetector(dictionary, params)


def detect_markers(image: Image) -> dict[int, FloatArray]:
    """Every ArUco marker seen: id → its four corners ``(4, 2)`` in pixels."""
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    found: Any = _detector().detectMarkers(grey)
    corners, ids = found[0], found[1]
    out: dict[int, FloatArray] = {}
    if ids is None:
        return out
    for c, i in zip(corners, np.asarray(ids).ravel(), strict=True):
        out[int(i)] = np.asarray(c, np.float64).reshape(4, 2)
    return out


_LINEAR = (((np.arange(256, dtype=np.float32) / 255.0 + 0.055) / 1.055) ** 2.4).astype(np.float32)


def refine_corners(grey: Image, corners: FloatArray, calibration: Calibration) -> FloatArray:
    """A marker's four corners ``(4, 2)`` as ideal (undistorted) pixels: each side's edge
    found to a fraction of a pixel along its middle, a line fitted to it through the lens
    model, and adjacent lines intersected."""
    # In linear light, where a blurred edge's profile is symmetric about the true edge
    # (through the camera's sRGB curve its middle moves towards the dark side).
    img = cv2.LUT(np.asarray(grey, np.uint8), _LINEAR)
    centre = corners.mean(axis=0)
    across = np.linspace(-3.0, 3.0, 25)
    mid = (across[:-1] + across[1:]) / 2.0
    lines = []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        side = b - a
        length = float(np.linalg.norm(side))
        if length < 8.0:
            return calibration.undistort(corners)
        normal = np.array([-side[1], side[0]]) / length
        if normal @ (a + side / 2 - centre) < 0:
            normal = -normal  # outwards: from the black square to its white border
        along = np.linspace(0.2, 0.8, max(6, int(length * 0.6)))
        base = a[None, :] + along[:, None] * side[None, :]
        pts = base[:, None, :] + across[None, :, None] * normal[None, None, :]
        prof = cv2.remap(
            img, pts[..., 0].astype(np.float32), pts[..., 1].astype(np.float32), cv2.INTER_LINEAR
        )
        grad = np.diff(prof, axis=1)
        grad = np.maximum(grad - 0.2 * grad.max(axis=1, keepdims=True), 0.0)
        weight = grad.sum(axis=1)
        ok = weight > 1e-3
        if int(ok.sum()) < 3:
            return calibration.undistort(corners)
        offset = (grad[ok] * mid).sum(axis=1) / weight[ok]
        edge = calibration.undistort(base[ok] + offset[:, None] * normal)
        m = edge.mean(axis=0)
        direction = np.linalg.svd(edge - m)[2][0]
        n = np.array([-direction[1], direction[0]])
        lines.append((n, float(n @ m)))
    out = []
    for i in range(4):
        (n1, c1), (n2, c2) = lines[(i - 1) % 4], lines[i]
        out.append(np.linalg.solve(np.array([n1, n2]), np.array([c1, c2])))
    refined = np.asarray(out, np.float64)
    detected = calibration.undistort(corners)
    if np.max(np.linalg.norm(refined - detected, axis=1)) > 3.0:
        return detected  # an edge not straight (something on the marker): keep the detector's
    return refined


CORNER_PX = 0.25
"""Assumed 1-sigma error of a refined corner (pixels): the floor of the pose's uncertainty."""

WEAK_MM = 1.5
"""A pose whose 1-sigma uncertainty at a table point exceeds this (mm) is weak there."""

OUTLIER_PX = 1.0
"""A corner whose reprojection error exceeds this (pixels) is dropped and the pose solved again
(a part lying on the marker's edge, a reflection)."""


@dataclass(frozen=True)
class Pose:
    """A camera pose solved from fiducials."""

    calibration: Calibration
    used: tuple[int, ...]
    """The marker ids the pose rests on."""
    rms_px: float
    """Root-mean-square reprojection error of their corners (pixels)."""
    covariance: FloatArray | None = None
    """6×6 covariance of the pose (OpenCV's rotation vector, then translation)."""
    dropped: int = 0
    """Corners left out as outliers (:data:`OUTLIER_PX`)."""

    def spread_mm(self, points: Any) -> FloatArray:
        """The pose's 1-sigma uncertainty (mm, on the table) at table points ``(N, 2)``:
        how far the point a pixel shows may lie from where this pose puts it."""
        xy = np.asarray(points, np.float64).reshape(-1, 2)
        if self.covariance is None or not len(xy):
            return np.zeros(len(xy))
        cal = self.calibration
        rvec = cv2.Rodrigues(cal.rotation)[0]
        tvec = np.asarray(cal.translation, np.float64).reshape(3, 1)
        k = cal.camera_matrix
        out = np.empty(len(xy))
        for n, (x, y) in enumerate(xy):
            obj = np.array([[x, y, 0.0], [x + 1.0, y, 0.0], [x, y + 1.0, 0.0]])
            uv, jac = cv2.projectPoints(obj, rvec, tvec, k, np.zeros(5))
            uv = uv.reshape(3, 2)
            # Pixels per mm along x and y at the point, and pixels per pose parameter.
            per_mm = np.column_stack([uv[1] - uv[0], uv[2] - uv[0]])
            move = np.linalg.solve(per_mm, jac[:2, :6])
            cov = move @ self.covariance @ move.T
            out[n] = float(np.sqrt(max(float(np.trace(cov)), 0.0)))
        return out

    def weak_at(self, points: Any) -> FloatArray:
        """Per table point, whether the pose is weak there (:data:`WEAK_MM`)."""
        return np.asarray(self.spread_mm(points) > WEAK_MM)


def solve_pose(image: Image, calibration: Calibration) -> Pose:
    """The camera's pose from the calibration's fiducials found in ``image``."""
    if not calibration.fiducials:
        raise CalibrationError(
            "calibration: no fiducials are declared, so the camera's pose cannot be found",
            code="calibration/no-fiducials",
            hint='declare the markers on the table: "fiducials": [{"id": 0, "center": '
            '[x, y], "size": mm}, …], or give rotation and translation',
        )
    seen = detect_markers(image)
    known = {f.id: f for f in calibration.fiducials}
    used = sorted(i for i in seen if i in known)
    if not used:
        raise CalibrationError(
            f"none of the fiducials {sorted(known)} was found in the image "
            f"(markers seen: {sorted(seen) or 'none'})",
            code="calibration/fiducials-not-found",
            hint="are the markers in view, printed from OpenCV's 4x4_50 dictionary, unoccluded?",
        )
    obj = np.vstack([known[i].corners() for i in used])
    grey: Image = np.asarray(
        cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image, np.uint8
    )
    # Ideal (undistorted) corners from lines fitted along the markers' edges: the detector's
    # corner refinement is off by about a pixel on small, foreshortened markers.
    img = np.vstack([refine_corners(grey, seen[i], calibration) for i in used])
    k, none = calibration.camera_matrix, np.zeros(5)
    keep = np.ones(len(obj), bool)
    while True:
        o, i = obj[keep], img[keep]
        # The corners are coplanar (the table's z = 0): IPPE's closed form, then
        # Levenberg–Marquardt on all of them.
        ok, rvec, tvec = cv2.solvePnP(o, i, k, none, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            raise CalibrationError(
                "the camera's pose cannot be solved from the fiducials found",
                code="calibration/pose",
            )
        if len(o) > 4:
            rvec, tvec = cv2.solvePnPRefineLM(o, i, k, none, rvec, tvec)
        res = np.linalg.norm(
            cv2.projectPoints(obj, rvec, tvec, k, none)[0].reshape(-1, 2) - img, axis=1
        )
        worst = int(np.argmax(np.where(keep, res, -1.0)))
        # One corner at a time, and never below six corners (a lone marker keeps its four).
        if res[worst] <= OUTLIER_PX or keep.sum() <= (6 if len(used) > 1 else 4):
            break
        keep[worst] = False
    rot = cv2.Rodrigues(rvec)[0]
    posed = calibration.with_pose(rot, np.asarray(tvec, np.float64).ravel())
    err = posed.undistort(posed.project(obj[keep])) - img[keep]
    rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    # The pose's covariance from the corners' Jacobian, with the larger of the fit's own
    # residual and the corners' assumed error.
    _uv, jac = cv2.projectPoints(obj[keep], rvec, tvec, k, none)
    j = np.asarray(jac, np.float64)[:, :6]
    n = 2 * int(keep.sum())
    sigma = max(CORNER_PX, rms * float(np.sqrt(n / max(n - 6, 1))))
    try:
        covariance = np.linalg.inv(j.T @ j) * sigma**2
    except np.linalg.LinAlgError:
        covariance = None
    return Pose(posed, tuple(used), rms, covariance, int((~keep).sum()))


@dataclass(frozen=True)
class BoardCalibration:
    """Intrinsics and lens distortion measured from chessboard images."""

    calibration: Calibration
    """Intrinsics only (``posed`` is ``False``): add fiducials or a pose to use it in a cell."""
    rms_px: float
    used: tuple[int, ...]
    """Indexes of the images in which the board was found."""


def calibrate_chessboard(
    images: Sequence[Image], board: tuple[int, int], square_mm: float
) -> BoardCalibration:
    """Intrinsics and distortion from views of a chessboard with ``board`` inner corners."""
    cols, rows = board
    pattern = np.zeros((cols * rows, 3), np.float32)
    pattern[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square_mm
    obj_pts: list[npt.NDArray[np.float32]] = []
    img_pts: list[npt.NDArray[np.float32]] = []
    used: list[int] = []
    size: tuple[int, int] | None = None
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 1e-3)
    for k, image in enumerate(images):
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        here = (int(grey.shape[1]), int(grey.shape[0]))
        if size is not None and here != size:
            raise CalibrationError(
                f"image {k + 1} is {here[0]}x{here[1]} but image 1 is {size[0]}x{size[1]}",
                code="calibration/image-size",
            )
        size = here
        found, corners = cv2.findChessboardCorners(grey, (cols, rows))
        if not found:
            continue
        corners = cv2.cornerSubPix(grey, corners, (5, 5), (-1, -1), criteria)
        obj_pts.append(pattern)
        img_pts.append(np.asarray(corners, np.float32))
        used.append(k)
    if size is None or len(used) < 3:
        raise CalibrationError(
            f"the {cols}x{rows} chessboard was found in {len(used)} of {len(images)} images; "
            "at least 3 views are needed",
            code="calibration/board",
            hint="--board counts inner corners (a board of 10x7 squares has 9x6)",
        )
    rms, k_mat, dist, _r, _t = cv2.calibrateCamera(obj_pts, img_pts, size, None, None)
    calib = Calibration.from_camera(
        k_mat, np.eye(3), (0.0, 0.0, 1000.0), size, np.asarray(dist).ravel()[:5]
    ).intrinsics_only()
    return BoardCalibration(calib, float(rms), tuple(used))
