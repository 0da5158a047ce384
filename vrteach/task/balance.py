"""White balance, gain and vignetting correction against the table, before colours are judged.

The table is a known reference: its colour under neutral light (the
calibration's ``table_color``, BGR; neutral grey when not given) fills most
of the window the locator searches. :func:`balance` samples the table at a
low resolution, fits the brightness over the image as a smooth quadratic
field (vignetting, a light gradient, the overall gain) and the colour cast
as one gain per channel, rejecting everything that does not look like the
table (parts, shadows, fiducials) by robust re-fitting, and returns the
image corrected so that the table reads as its reference colour everywhere.
A warm or cold cast of ±20 % on red/blue, an exposure gain of 0.8–1.2 and
vignetting of 30 % at the corners are taken out to within a few grey levels.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

Image = npt.NDArray[np.uint8]

DEFAULT_TABLE_BGR = (155.0, 155.0, 155.0)
"""The table's reference colour when the calibration gives none."""

_STEP = 8  # sampling step of the table fit (pixels)


@dataclass(frozen=True, slots=True)
class Balance:
    """What :func:`balance` measured and applied."""

    gains: tuple[float, float, float]
    """Per-channel (BGR) gains at the window's centre."""
    vignetting: float
    """Brightness at the darkest window corner relative to the centre, before correction."""
    table_saturation: float
    """The table's saturation after correction (OpenCV 0–255)."""
    table_value: float
    """The table's value after correction (OpenCV 0–255)."""
    samples: int
    """Table samples the fit kept."""

    def to_json(self) -> dict[str, object]:
        """The balance as a JSON-ready mapping."""
        return {
            "gains": [round(g, 4) for g in self.gains],
            "vignetting": round(self.vignetting, 4),
            "table_saturation": round(self.table_saturation, 2),
            "table_value": round(self.table_value, 2),
            "samples": self.samples,
        }


IDENTITY = Balance((1.0, 1.0, 1.0), 1.0, 16.0, 155.0, 0)


def _design(u: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    return np.column_stack([np.ones_like(u), u, v, u * u, u * v, v * v])


_CORNERS = _design(np.array([-0.5, 0.5, -0.5, 0.5]), np.array([-0.5, -0.5, 0.5, 0.5]))
_CORNERS.flags.writeable = False


@lru_cache(maxsize=8)
def _sample_design(sh: int, sw: int, h: int, w: int) -> npt.NDArray[np.float64]:
    """The fit's design matrix at the samples' centres (the same for every frame of a size)."""
    vv, uu = np.mgrid[0:sh, 0:sw].astype(np.float64)
    un, vn = (uu + 0.5) * _STEP / w - 0.5, (vv + 0.5) * _STEP / h - 0.5
    design = _design(un.ravel(), vn.ravel())
    design.flags.writeable = False
    return design


def _channel_mean(px: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``px.mean(axis=2)`` of three channels, bit for bit: the same sum and division,
    written out (numpy's reduction over a length-3 axis costs eight times as much)."""
    out: npt.NDArray[np.float64] = (px[..., 0] + px[..., 1] + px[..., 2]) / 3.0
    return out


def _channel_max(px: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``px.max(axis=2)`` of three channels, written out as :func:`_channel_mean`."""
    out: npt.NDArray[np.float64] = np.maximum(np.maximum(px[..., 0], px[..., 1]), px[..., 2])
    return out


def _median_rows(rows: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The median of each column of ``rows`` ``(N, k)``: what ``np.median(axis=0)`` gives,
    bit for bit, by one partition of the middle element(s) (a third of its time)."""
    n = len(rows)
    mid = n // 2
    if n % 2:
        part = np.partition(np.ascontiguousarray(rows.T), mid, axis=1)
        return np.ascontiguousarray(part[:, mid], np.float64)
    part = np.partition(np.ascontiguousarray(rows.T), (mid - 1, mid), axis=1)
    out: npt.NDArray[np.float64] = (part[:, mid - 1] + part[:, mid]) / 2.0
    return out


def _least_squares(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    # The normal equations of six well-conditioned columns (u, v in [-0.5, 0.5]): the
    # same fit as an SVD to ~1e-15, without LAPACK's SVD and its threads (ms under load).
    out: npt.NDArray[np.float64] = np.linalg.solve(a.T @ a, a.T @ b).astype(np.float64)
    return out


def balance(
    view: Image,
    table_mask: npt.NDArray[np.uint8] | None,
    reference: tuple[float, float, float] = DEFAULT_TABLE_BGR,
) -> tuple[Image, Balance, npt.NDArray[np.float32] | None]:
    """``view`` with the colour cast taken out, what was measured, and the brightness field.

    The returned image has the per-channel gains applied (so its table reads as
    ``reference`` at the window's centre); the field (float32, the size of
    ``view``, ``None`` when flat) is what every pixel's brightness must still
    be multiplied by to take out vignetting and gradients. Hue and saturation
    do not depend on it, so a caller corrects only the value channel (cheap).
    ``table_mask`` (same size as ``view``, non-zero on the table, off the
    fiducials) says where the table may be; ``None`` or too few table samples
    leave the image as it is.
    """
    h, w = view.shape[:2]
    sw, sh = max(w // _STEP, 1), max(h // _STEP, 1)
    # An exact multiple of the step takes OpenCV's fast block-averaging path.
    block = view[: sh * _STEP, : sw * _STEP]
    small = np.asarray(cv2.resize(block, (sw, sh), interpolation=cv2.INTER_AREA), np.float64)
    if table_mask is None:
        return view, _stats(small.reshape(-1, 3), IDENTITY), None
    mask = table_mask[_STEP // 2 : sh * _STEP : _STEP, _STEP // 2 : sw * _STEP : _STEP] > 0
    lum = _channel_mean(small) + 1.0
    keep = mask & (lum > 8.0)
    if np.count_nonzero(keep) < 24:
        return view, _stats(small[mask], IDENTITY), None
    # Chromaticity first: the table is the dominant colour; saturated parts are not it.
    chroma = small / lum[..., None]
    med = _median_rows(chroma[keep])
    keep &= _channel_max(np.abs(chroma - med)) < 0.12
    design = _sample_design(sh, sw, h, w)
    log_lum = np.log(lum).ravel()
    kept = keep.ravel()
    sel = kept
    coef = np.zeros(6)
    # Robust re-fitting: shadows (darker) and light parts of the table's hue fall away.
    for tol in (0.5, 0.25, 0.12, 0.08):
        if np.count_nonzero(sel) < 24:
            break
        coef = _least_squares(design[sel], log_lum[sel])
        resid = log_lum - design @ coef
        sel = kept & (np.abs(resid) < tol)
    if np.count_nonzero(sel) < 24:
        return view, _stats(small[mask], IDENTITY), None
    fitted = np.exp(design @ coef).reshape(sh, sw)
    centre = float(np.exp(coef[0]))
    field = (centre / fitted).astype(np.float32)
    inl = sel.reshape(sh, sw)
    # Only the inliers' corrected colours are used: the same products, on their rows.
    lit = small[inl] * field[inl][:, None]
    colour = _median_rows(lit)
    gains = np.asarray(reference, np.float64) / np.maximum(colour, 1e-3)
    corner_lum = np.exp(_CORNERS @ coef)
    field_full = np.asarray(cv2.resize(field, (w, h), interpolation=cv2.INTER_LINEAR), np.float32)
    out = cv2.transform(view, np.diag(gains).astype(np.float32))
    applied = Balance(
        (float(gains[0]), float(gains[1]), float(gains[2])),
        float(corner_lum.min() / centre),
        0.0,
        0.0,
        int(np.count_nonzero(sel)),
    )
    return np.asarray(out, np.uint8), _stats(lit * gains, applied), field_full


def _stats(rows: npt.NDArray[Any], b: Balance) -> Balance:
    """``b`` with the median saturation and value of the table samples ``rows`` (BGR)."""
    px = np.clip(rows, 0, 255).astype(np.uint8).reshape(-1, 1, 3)
    if px.size == 0:
        return b
    hsv = cv2.cvtColor(px, cv2.COLOR_BGR2HSV).reshape(-1, 3)
    saturation, value = _median_rows(hsv[:, 1:].astype(np.float64))
    return Balance(b.gains, b.vignetting, float(saturation), float(value), b.samples)
