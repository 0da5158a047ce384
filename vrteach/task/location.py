"""What the locator found: parts, reports, problems, unexpected blobs and the overlay."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.balance import Balance
from vrteach.task.calibration import Calibration, FloatArray
from vrteach.task.errors import LocateError
from vrteach.task.palette import Palette
from vrteach.world.layout import Layout, PartSpec

Image = npt.NDArray[np.uint8]
"""An 8-bit image (BGR, or one channel of classes or a mask)."""
Depth = npt.NDArray[np.uint16]
"""A depth image in millimetres along the camera's z (0: no reading)."""


@dataclass(frozen=True, slots=True)
class Blob:
    """One connected region of a colour: its pixel statistics and silhouette hull."""

    color: str
    area: int
    bbox: tuple[int, int, int, int]
    """x, y, width, height in pixels."""
    centroid: tuple[float, float]
    hull: FloatArray
    """The silhouette's convex hull in pixels (through the boundary pixels' centres)."""
    why: str = "no expected part has this colour"
    """Why it is not a part, when it is reported as unexpected."""
    grounded: bool = True
    """Whether its region reaches down onto the table in the image."""


@dataclass(frozen=True, slots=True)
class PartReport:
    """What the locator found for one expected part."""

    part: PartSpec
    """The located part (task layout geometry), or the expected one when not found."""
    found: bool
    pixel: tuple[float, float] | None = None
    area_px: int = 0
    height_from: str = "description"
    """Where the height came from: ``"depth"`` or ``"description"``."""
    footprint: FloatArray | None = field(default=None, compare=False)
    """The footprint polygon on the table, ``(N, 2)`` mm."""
    warning: str | None = None
    """Set when the result is uncertain: the footprint is far from the described one (the
    wrong part?), the part is partly hidden, or its depth height disagrees with the
    description."""
    visible: float = 1.0
    """The fraction of the described footprint that was seen (below 1: partly hidden)."""

    def to_json(self) -> dict[str, object]:
        """The report as a JSON-ready mapping."""
        p = self.part
        return {
            "part": p.name,
            "found": self.found,
            "position": [round(v, 2) for v in p.position],
            "size": [round(v, 2) for v in p.size],
            "yaw": round(p.yaw, 2),
            "pixel": None if self.pixel is None else [round(v, 2) for v in self.pixel],
            "area_px": self.area_px,
            "height_from": self.height_from,
            "visible": round(self.visible, 3),
            "warning": self.warning,
        }


@dataclass(frozen=True, slots=True)
class Problem:
    """One thing the locator could not do: its part (``None`` for the cell), code and reason."""

    part: str | None
    code: str
    message: str

    def to_json(self) -> dict[str, object]:
        """The problem as a JSON-ready mapping."""
        return {"part": self.part, "code": self.code, "message": self.message}


class Location:
    """The result of locating: the parts found, one report per part, problems, an overlay."""

    def __init__(
        self,
        layout: Layout,
        reports: Sequence[PartReport],
        draw: Callable[[], Image],
        unexpected: Sequence[Blob] = (),
        problems: Sequence[Problem] = (),
        balance: Balance | None = None,
    ) -> None:
        self.layout = layout
        """The task layout of the parts that were located (missing ones are left out)."""
        self.reports = list(reports)
        """One report per expected part, in the expected order (``found`` says which)."""
        self.unexpected = list(unexpected)
        """Blobs no expected part has (other colours, look-alikes, extra blobs): never bound."""
        self.problems = list(problems)
        self.balance = balance
        """The white balance and vignetting correction applied before classifying."""
        self.calibration: Calibration | None = None
        """The calibration used (with the pose solved from the fiducials, when it was)."""
        self._draw = draw

    @property
    def complete(self) -> bool:
        """Every expected part located and nothing refused."""
        return not self.problems

    @property
    def missing(self) -> dict[tuple[str, str], str]:
        """The (kind, colour) of every part not located → why."""
        out: dict[tuple[str, str], str] = {}
        for r in self.reports:
            if not r.found:
                why = [p.message for p in self.problems if p.part == r.part.name]
                out[r.part.key] = "; ".join(why) or "not located"
        return out

    @cached_property
    def overlay(self) -> Image:
        """The image with masks, blobs, footprints and labels drawn on it (BGR)."""
        return self._draw()

    def check(self) -> Location:
        """This location when complete; else :class:`LocateError` listing every problem."""
        if not self.problems:
            return self
        lines = [p.message for p in self.problems]
        n_bad = len({p.part for p in self.problems if p.part is not None})
        if n_bad:
            message = f"cannot locate {n_bad} of {len(self.reports)} parts: " + "; ".join(lines)
        else:
            message = "something unexpected is in the cell: " + "; ".join(lines)
        raise LocateError(
            message,
            code=self.problems[0].code,
            hint="look at the debug overlay (masks, blobs, labels): --overlay OUT.png",
            overlay=self.overlay,
            problems=lines,
        )

    def to_json(self) -> dict[str, object]:
        """Every part's report (table and robot frame) and the located layout's text."""
        parts = []
        for r in self.reports:
            data = r.to_json()
            robot = self.layout.table_to_robot(r.part.position)
            data["robot_position"] = [round(v, 2) for v in robot] if r.found else None
            parts.append(data)
        return {
            "layout": self.layout.name,
            "complete": self.complete,
            "parts": parts,
            "problems": [p.to_json() for p in self.problems],
            "unexpected": [
                {
                    "color": b.color,
                    "pixel": [round(c, 1) for c in b.centroid],
                    "area_px": b.area,
                    "why": b.why,
                }
                for b in self.unexpected
            ],
            "balance": None if self.balance is None else self.balance.to_json(),
            "layout_text": self.layout.to_text(),
        }

    def __str__(self) -> str:
        found = sum(r.found for r in self.reports)
        head = f"located {found} parts of {self.layout.name!r}"
        if found < len(self.reports):
            head = f"located {found} of {len(self.reports)} parts of {self.layout.name!r}"
        lines = [head + ":"]
        for r in self.reports:
            p = r.part
            if not r.found:
                lines.append(f"  {p.name:<14} NOT LOCATED")
                continue
            x, y, z = p.position
            lines.append(
                f"  {p.name:<14} at ({x:7.1f}, {y:7.1f}, {z:5.1f}) mm  "
                f"size {p.size[0]:.1f} x {p.size[1]:.1f} x {p.size[2]:.1f}  "
                f"yaw {p.yaw:6.1f}  height from {r.height_from}"
            )
            if r.warning:
                lines.append(f"    warning: {r.warning}")
        for b in self.unexpected:
            lines.append(
                f"  unexpected {b.color} blob at pixel ({b.centroid[0]:.0f}, "
                f"{b.centroid[1]:.0f}), {b.area} px: {b.why}"
            )
        for pr in self.problems:
            lines.append(f"  problem: {pr.message}")
        return "\n".join(lines)


def draw_overlay(
    image: Image,
    classes: Image,
    palette: Palette,
    reports: list[PartReport],
    blobs: list[Blob],
    small: list[Blob],
    extra: list[Blob],
    calibration: Calibration,
    problems: list[str],
    bores: Sequence[Blob] = (),
) -> Image:
    """The picture of a locate call: classes tinted, blobs, footprints, labels, problems."""
    out = (image.astype(np.uint16) * 3 // 5).astype(np.uint8)
    for i, color in enumerate(palette, start=1):
        sel = classes == i
        if sel.any():
            tint = np.array(color.display, np.uint16)
            out[sel] = ((out[sel].astype(np.uint16) + tint) // 2).astype(np.uint8)
    for b in blobs:
        pts = np.rint(b.hull).astype(np.int32).reshape(-1, 1, 2)
        colour = (0, 0, 255) if any(b is e for e in extra) else (255, 255, 255)
        cv2.polylines(out, [pts], True, colour, 1, cv2.LINE_AA)
    for r in reports:
        if r.footprint is None:
            continue
        top = r.part.top
        for z in (r.part.position[2], top):
            fp = np.column_stack([r.footprint, np.full(len(r.footprint), z)])
            uv = calibration.project(fp)
            cv2.polylines(
                out,
                [np.rint(uv).astype(np.int32).reshape(-1, 1, 2)],
                True,
                (0, 255, 255),
                1,
                cv2.LINE_AA,
            )
        u, v = (round(c) for c in calibration.project([(*r.part.position[:2], top)])[0])
        cv2.drawMarker(out, (u, v), (255, 255, 255), cv2.MARKER_CROSS, 8, 1)
        x, y = r.part.position[:2]
        _label(out, f"{r.part.name} ({x:.0f},{y:.0f})", (u + 6, v - 6), (255, 255, 255))
    for b in extra:
        _label(
            out,
            f"extra {b.color} blob",
            (int(b.centroid[0]) + 6, int(b.centroid[1]) + 12),
            (0, 0, 255),
        )
    for b in small:
        x, y, w, h = b.bbox
        cv2.rectangle(out, (x - 2, y - 2), (x + w + 1, y + h + 1), (0, 0, 255), 1)
        _label(out, f"{b.color} {b.area}px: too small", (x + w + 4, y + h // 2), (0, 0, 255))
    for b in bores:
        pts = np.rint(b.hull).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [pts], True, (128, 128, 128), 1, cv2.LINE_AA)
    for k, text in enumerate(problems[:8]):
        _label(out, text[:100], (6, 16 + 14 * k), (0, 0, 255), scale=0.38)
    return out


def _label(
    img: Image, text: str, org: tuple[int, int], colour: tuple[int, int, int], scale: float = 0.4
) -> None:
    # A dark box behind the text keeps it readable on any background.
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    x, y = org
    cv2.rectangle(img, (x - 2, y - h - 2), (x + w + 2, y + base), (0, 0, 0), -1)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)
