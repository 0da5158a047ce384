"""A circle of known radius fitted to the visible outline of a round part's footprint.

An upright cylinder's footprint (peg, pole, ring) is a disc, not a box: a box model reads
its outline as a rectangle 78 % full, i.e. as a part with a corner hidden. Here the outline
is read by its support function ``h(θ)`` (how far it reaches in each direction ``u(θ)``):
a disc of radius ``r`` at ``c`` reaches ``c·u + r``. The outline seen is the disc minus
what is hidden or worn (those directions fall short) and minus a shrink of about a pixel
all round (the hull runs through pixel centres; edge pixels mixed with the table are not
the part's); the shrink is one number of pixels, so its size in mm follows each
direction's scale. The fit takes the centre and shrink that most directions agree with
(every pair of directions proposes a centre for each trial shrink), then least squares
on those directions. Deterministic: no random sampling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.calibration import Calibration

FloatArrayLike = npt.NDArray[np.float64]

DIRECTIONS = 48
"""Directions the outline's reach is sampled in (7.5° apart)."""

SHRINKS = np.arange(-4.0, 6.01, 1.0)
"""Trial shrinks of the outline (pixels): the hull through pixel centres is half a pixel in."""

SHRINK_PRIOR = 0.5
"""The shrink (pixels) preferred when the visible arc cannot tell it from the centre."""

TOLERANCE_PX = 0.6
"""A direction agrees with a circle when its reach is within this (pixels) of it..."""

TOLERANCE_MM = 0.4
"""... plus this (mm)."""


@dataclass(frozen=True, slots=True)
class CircleFit:
    """A circle fitted to a footprint outline."""

    centre: tuple[float, float]
    """The disc's centre on the table (mm)."""
    shrink_px: float
    """How far inside the disc the outline runs where it is seen (pixels)."""
    seen: float
    """The fraction of directions whose reach agrees with the disc (1: the whole outline)."""
    visible: float
    """The fraction of the disc (shrunk as fitted) the outline covers."""
    mm_per_px: float
    """The table's mean scale at the part (mm per pixel)."""
    beyond_px: float
    """How far (pixels) the outline reaches outside the fitted disc at most: more than a
    pixel or two where it disagrees means the outline is not this disc's, minus what is
    hidden (grown on one side, or a wrong fit)."""
    wide: float
    """The fraction of directions in which the outline reaches beyond the disc: a box's
    corners do in about half of them."""


def mm_per_px(calibration: Calibration, centre: tuple[float, float], z: float) -> FloatArrayLike:
    """Per sampled direction ``u``, the table distance (mm) along ``u`` that moves a line
    with normal ``u`` one pixel in the image, at ``centre`` on the plane at height ``z``."""
    cx, cy = centre
    uv = calibration.project([(cx, cy, z), (cx + 1.0, cy, z), (cx, cy + 1.0, z)])
    jac = np.stack([uv[1] - uv[0], uv[2] - uv[0]], axis=1)  # d(u, v) / d(x, y)
    normals = np.linalg.inv(jac).T @ _UNITS.T  # image normals of table lines, (2, N)
    out: FloatArrayLike = 1.0 / np.maximum(np.linalg.norm(normals, axis=0), 1e-9)
    return out


def fit_circle(poly: npt.NDArray[Any], radius: float, scale: FloatArrayLike) -> CircleFit | None:
    """The disc of ``radius`` (mm) that the outline ``poly`` ((N, 2) mm, convex) fits best,
    with ``scale`` from :func:`mm_per_px`; ``None`` when fewer than a third of its
    directions agree with any such disc."""
    pts = np.asarray(poly, np.float64).reshape(-1, 2)
    if len(pts) < 3:
        return None
    units = _UNITS
    reach = (pts @ units.T).max(axis=0)  # h(θ), (N,)
    tol = TOLERANCE_PX * scale + TOLERANCE_MM
    # For every trial shrink s, the centre proposed by directions i, j solves
    # c·u_i = h_i - r + s m_i, c·u_j = h_j - r + s m_j.
    n, i, j, inv = DIRECTIONS, _PAIR_I, _PAIR_J, _PAIR_INV
    rhs = reach[None, :] - radius + SHRINKS[:, None] * scale[None, :]  # (S, N)
    centres = np.einsum("pab,spb->spa", inv, np.stack([rhs[:, i], rhs[:, j]], axis=2))
    resid = np.abs(rhs[:, None, :] - centres @ units.T)  # (S, P, N)
    agree = resid <= tol
    count = agree.sum(axis=2)  # (S, P)
    # The most directions agreeing; ties go to the shrink nearest the prior, then to the
    # smaller residual over the agreeing directions.
    spread = np.where(agree, resid, 0.0).sum(axis=2)
    key = count * 1e6 - np.abs(SHRINKS - SHRINK_PRIOR)[:, None] * 1e3 - spread
    s_best, p_best = np.unravel_index(int(key.argmax()), key.shape)
    if count[s_best, p_best] < n / 3:
        return None
    inliers = agree[s_best, p_best]
    centre, shrink = _refine(units[inliers], reach[inliers], scale[inliers], radius)
    # Then again over the directions that agree with the refined disc, and once more with
    # a quarter of the tolerance on the short side: the directions at the ends of a hidden
    # stretch fall only a little short and would pull the centre their way.
    for short in (1.0, 0.25):
        e = reach - radius + shrink * scale - units @ centre
        near = (e <= tol) & (e >= -short * tol)
        if near.sum() < n / 3:
            break
        inliers = near
        centre, shrink = _refine(units[inliers], reach[inliers], scale[inliers], radius)
    beyond = (reach - radius + shrink * scale - units @ centre) / scale
    wide = float((beyond * scale > tol).mean())
    outline = centre + (radius - shrink * scale)[:, None] * units
    disc = cv2.convexHull(outline.astype(np.float32))
    inter, _ = cv2.intersectConvexConvex(disc, pts.astype(np.float32).reshape(-1, 1, 2))
    area = float(cv2.contourArea(disc))
    visible = min(1.0, float(inter) / area) if area > 0 else 0.0
    return CircleFit(
        (float(centre[0]), float(centre[1])),
        float(shrink),
        float(inliers.mean()),
        visible,
        float(scale.mean()),
        float(beyond.max()),
        wide,
    )


def _refine(
    units: npt.NDArray[np.float64],
    reach: npt.NDArray[np.float64],
    scale: npt.NDArray[np.float64],
    radius: float,
) -> tuple[npt.NDArray[np.float64], float]:
    """Least squares for centre and shrink over the agreeing directions, the shrink held
    towards its prior (weakly: it only decides when the arc seen cannot)."""
    weight = 0.02 * math.sqrt(len(units))
    a = np.column_stack([units, -scale])
    b = reach - radius
    # The normal equations of a 3-unknown least squares (lstsq costs ten times as much).
    ata = a.T @ a + np.diag([0.0, 0.0, weight * weight])
    atb = a.T @ b + np.array([0.0, 0.0, weight * weight * SHRINK_PRIOR])
    sol = np.linalg.solve(ata, atb)
    shrink = float(np.clip(sol[2], SHRINKS[0], SHRINKS[-1]))
    if shrink != sol[2]:
        rhs = b + shrink * scale
        sol2 = np.linalg.solve(units.T @ units, units.T @ rhs)
        return np.asarray(sol2, np.float64), shrink
    return np.asarray(sol[:2], np.float64), shrink


def _units() -> npt.NDArray[np.float64]:
    t = np.arange(DIRECTIONS) * (2.0 * math.pi / DIRECTIONS)
    return np.column_stack([np.cos(t), np.sin(t)])


_UNITS = _units()
# Directions a quarter and a sixth of a turn apart propose centres: any arc seen of more
# than 90° holds such pairs.
_PAIR_I = np.concatenate([np.arange(DIRECTIONS)] * 2)
_PAIR_J = np.concatenate([(np.arange(DIRECTIONS) + DIRECTIONS // k) % DIRECTIONS for k in (4, 6)])
_PAIR_INV = np.linalg.inv(np.stack([_UNITS[_PAIR_I], _UNITS[_PAIR_J]], axis=1))
