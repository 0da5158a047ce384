"""Finding the parts in a camera image: the Locator plug point and its default, HSV + geometry.

The default locator (``"hsv"``) classifies every pixel by colour with one
look-up table (:class:`~vrteach.task.palette.Palette`), takes the connected
blobs of each expected colour, and turns each blob into a footprint on the
table with the camera calibration.

Height correction
-----------------
A part seen at an angle shows its top and the side faces towards the
camera, so its blob is the silhouette of a box, not its footprint. Mapped
through the plane of the part's *top*, the silhouette is the footprint
stretched towards the camera's foot point; mapped through the plane of its
*bottom*, the footprint stretched away from it. For any convex upright
prism the footprint is exactly the intersection of the two (the support
function of the footprint is the smaller of the two in every direction), so
the locator intersects the silhouette's two mappings and measures that
polygon: centre, size (``minAreaRect``) and yaw. Mapping the centroid
through the table plane instead would be off by centimetres for a tall part.

The top's height comes from the depth image when one is given (the top
face's camera-z values back-projected into the table frame), else from the
expected parts' description (their layout sizes).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from itertools import permutations
from typing import Any, Protocol, runtime_checkable

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.calibration import Calibration, FloatArray
from vrteach.task.errors import LocateError, TaskError
from vrteach.task.palette import Palette, default_palette
from vrteach.world.layout import Layout, PartSpec

Image = npt.NDArray[np.uint8]
Depth = npt.NDArray[np.uint16]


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
    """Set when the measured footprint is far from the described one (the wrong part?)."""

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
            "warning": self.warning,
        }


class Location:
    """The result of locating: the task layout, one report per part and a debug overlay."""

    def __init__(
        self,
        layout: Layout,
        reports: Sequence[PartReport],
        draw: Callable[[], Image],
        unexpected: Sequence[Blob] = (),
    ) -> None:
        self.layout = layout
        self.reports = list(reports)
        self.unexpected = list(unexpected)
        """Blobs of palette colours no expected part has: something else is in the cell."""
        self._draw = draw

    @cached_property
    def overlay(self) -> Image:
        """The image with masks, blobs, footprints and labels drawn on it (BGR)."""
        return self._draw()

    def to_json(self) -> dict[str, object]:
        """Every part's report (table and robot frame) and the located layout's text."""
        parts = []
        for r in self.reports:
            data = r.to_json()
            robot = self.layout.table_to_robot(r.part.position)
            data["robot_position"] = [round(v, 2) for v in robot]
            parts.append(data)
        return {
            "layout": self.layout.name,
            "parts": parts,
            "unexpected": [
                {"color": b.color, "pixel": [round(c, 1) for c in b.centroid], "area_px": b.area}
                for b in self.unexpected
            ],
            "layout_text": self.layout.to_text(),
        }

    def __str__(self) -> str:
        lines = [f"located {len(self.reports)} parts of {self.layout.name!r}:"]
        for r in self.reports:
            p = r.part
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
                f"{b.centroid[1]:.0f}), {b.area} px: no expected part has this colour"
            )
        return "\n".join(lines)


@runtime_checkable
class Locator(Protocol):
    """Finds the expected parts in a colour (and optional depth) image."""

    name: str

    def locate(
        self,
        image: Image,
        calibration: Calibration,
        expected: Layout | Iterable[PartSpec],
        depth: Depth | None = None,
    ) -> Location:
        """The located parts; :class:`LocateError` (with an overlay) when any is missing."""
        ...


LOCATORS: dict[str, Callable[..., Locator]] = {}
"""Locator factories by name; ``register_locator`` adds one."""


def register_locator(name: str, factory: Callable[..., Locator]) -> None:
    """Make a locator selectable by ``name`` (``--locator NAME``)."""
    LOCATORS[name] = factory


def get_locator(name: str = "hsv", **options: Any) -> Locator:
    """A new locator of the registered kind ``name``."""
    try:
        factory = LOCATORS[name]
    except KeyError:
        raise TaskError(
            f"no locator called {name!r} (known: {', '.join(sorted(LOCATORS))})",
            code="locate/unknown-locator",
        ) from None
    return factory(**options)


def _expected_parts(expected: Layout | Iterable[PartSpec]) -> tuple[str, list[PartSpec], Layout]:
    if isinstance(expected, Layout):
        return expected.name, list(expected.parts), expected
    parts = list(expected)
    return "located", parts, Layout("located", tuple(parts))


class HsvLocator:
    """The default locator: HSV colour classes, connected blobs, two-plane footprint."""

    name = "hsv"

    def __init__(
        self,
        palette: Palette | None = None,
        *,
        min_area: int = 60,
        noise_area: int = 12,
        blur: bool = False,
        strict: bool = False,
        table_only: bool = True,
    ) -> None:
        self.palette = palette or default_palette()
        self.min_area = min_area
        """Blobs smaller than this (pixels) are too small to measure."""
        self.noise_area = noise_area
        """Blobs smaller than this are sensor noise and ignored."""
        self.strict = strict
        self.table_only = table_only
        """Look for parts only over the table (the layout's ``table_size``) and up to the
        tallest expected part; ``False`` searches the whole image."""
        """Fail on a blob of a palette colour that no expected part has (else report it)."""
        self.blur = blur
        """Smooth the image (3×3 Gaussian) before classifying; off by default because it
        widens every blob by a fraction of a pixel and costs more than the noise it removes."""

    def locate(
        self,
        image: Image,
        calibration: Calibration,
        expected: Layout | Iterable[PartSpec],
        depth: Depth | None = None,
    ) -> Location:
        """Locate every expected part; raise :class:`LocateError` listing every problem."""

        _name, parts, base = _expected_parts(expected)
        image = _check_image(image, calibration, depth)
        problems: list[tuple[str, str]] = []  # (code, text)
        for p in parts:
            if p.color not in self.palette:
                problems.append(
                    (
                        "locate/unknown-color",
                        f"part '{p.name}': colour {p.color!r} is not in the palette "
                        f"(it has: {', '.join(self.palette.names)})",
                    )
                )
        seen: set[tuple[str, str]] = set()
        for p in parts:
            if p.key in seen:
                problems.append(("locate/duplicate", f"part '{p.name}' is expected twice"))
            seen.add(p.key)
        self._tops: dict[tuple[str, tuple[int, int, int, int]], float | None] = {}
        self._planes: dict[tuple[int, float], npt.NDArray[np.float32]] = {}
        # Only the table (and what stands on it) can hold parts: classify just that window.
        roi = self._table_window(calibration, base, parts) if self.table_only else None
        x0, y0, x1, y1 = roi or (0, 0, image.shape[1], image.shape[0])
        view = image[y0:y1, x0:x1]
        src = cv2.GaussianBlur(view, (3, 3), 0) if self.blur else view
        hsv = np.asarray(cv2.cvtColor(src, cv2.COLOR_BGR2HSV), np.uint8)
        classes = np.zeros(image.shape[:2], np.uint8)
        classes[y0:y1, x0:x1] = self.palette.classify(hsv)
        by_color: dict[str, list[PartSpec]] = {}
        for p in parts:
            if p.color in self.palette:
                by_color.setdefault(p.color, []).append(p)

        reports: dict[tuple[str, str], PartReport] = {}
        all_blobs: list[Blob] = []
        small_blobs: list[Blob] = []
        extra_blobs: list[Blob] = []
        found = self._all_blobs(classes, (x0, y0, x1, y1)) if by_color else {}
        unexpected = [
            b
            for color, blobs in sorted(found.items())
            if color not in by_color
            for b in blobs
            if b.area >= self.min_area
        ]
        for color, wanted in by_color.items():
            blobs = [b for b in found.get(color, []) if b.area >= self.min_area]
            small = [b for b in found.get(color, []) if b.area < self.min_area]
            all_blobs.extend(blobs)
            small_blobs.extend(small)
            if len(blobs) > len(wanted):
                extra_blobs.extend(blobs[len(wanted) :])
                where = ", ".join(f"({b.centroid[0]:.0f}, {b.centroid[1]:.0f})" for b in blobs)
                for p in wanted:
                    problems.append(
                        (
                            "locate/two-blobs",
                            f"part '{p.name}': {len(blobs)} {color} blobs for "
                            f"{len(wanted)} {color} part{'s' if len(wanted) > 1 else ''} "
                            f"(blobs at pixels {where})",
                        )
                    )
                continue
            assigned = self._assign(wanted, blobs, classes, calibration, depth)
            for p in wanted:
                report = assigned.get(p.key)
                if report is None:
                    if small:
                        b = small[0]
                        problems.append(
                            (
                                "locate/too-small",
                                f"part '{p.name}': the {color} blob at pixel "
                                f"({b.centroid[0]:.0f}, {b.centroid[1]:.0f}) is too small "
                                f"({b.area} px < {self.min_area} px); is the part hidden "
                                "or out of view?",
                            )
                        )
                        small = small[1:]
                    else:
                        problems.append(
                            ("locate/not-found", f"part '{p.name}' not found: no {color} blob")
                        )
                    continue
                reports[p.key] = report

        def draw() -> Image:
            return _overlay(
                image,
                classes,
                self.palette,
                list(reports.values()),
                all_blobs + unexpected,
                small_blobs,
                extra_blobs + [b for b in unexpected if not any(b is e for e in extra_blobs)],
                calibration,
                [t for _, t in problems],
            )

        if self.strict:
            for b in unexpected:
                problems.append(
                    (
                        "locate/unexpected-blob",
                        f"a {b.color} blob at pixel ({b.centroid[0]:.0f}, {b.centroid[1]:.0f}) "
                        f"({b.area} px) belongs to no expected part",
                    )
                )
            extra_blobs.extend(unexpected)
        if problems:
            codes = [c for c, _ in problems]
            lines = [t for _, t in problems]
            n_bad = len({t.split("'")[1] for t in lines if t.startswith("part '")})
            if n_bad:
                message = f"cannot locate {n_bad} of {len(parts)} parts: " + "; ".join(lines)
            else:
                message = "something unexpected is in the cell: " + "; ".join(lines)
            raise LocateError(
                message,
                code=codes[0],
                hint="look at the debug overlay (masks, blobs, labels): --overlay OUT.png",
                overlay=draw(),
                problems=lines,
            )
        ordered = [reports[p.key] for p in parts]
        layout = base.with_parts(r.part for r in ordered)
        return Location(layout, ordered, draw, unexpected)

    # -- steps ------------------------------------------------------------------------------

    def _table_window(
        self, calibration: Calibration, layout: Layout, parts: Sequence[PartSpec]
    ) -> tuple[int, int, int, int] | None:
        """The image box of the table and everything up to the tallest part, plus a margin."""
        w, d = layout.table_size
        m = 30.0
        top = max((p.top for p in parts), default=0.0) + 30.0
        corners = [
            (x, y, z) for x in (-w / 2 - m, w / 2 + m) for y in (-m, d + m) for z in (0.0, top)
        ]
        cam = np.asarray(corners) @ calibration.rotation.T + calibration.translation
        if np.any(cam[:, 2] <= 1.0):
            return None  # part of the table is behind the camera: use the whole image
        uv = calibration.project(corners)
        width, height = calibration.image_size
        x0 = max(int(np.floor(uv[:, 0].min())) - 4, 0)
        y0 = max(int(np.floor(uv[:, 1].min())) - 4, 0)
        x1 = min(int(np.ceil(uv[:, 0].max())) + 5, width)
        y1 = min(int(np.ceil(uv[:, 1].max())) + 5, height)
        if x0 >= x1 or y0 >= y1:
            return None
        return (x0, y0, x1, y1)

    def _all_blobs(
        self, classes: Image, window: tuple[int, int, int, int]
    ) -> dict[str, list[Blob]]:

        # One contour pass over "any colour" finds the regions; each colour's blobs are then
        # traced inside its region only, so touching parts of different colours stay apart.
        wx0, wy0, wx1, wy1 = window
        coloured = cv2.threshold(classes[wy0:wy1, wx0:wx1], 0, 255, cv2.THRESH_BINARY)[1]
        # Sensor noise on dark surfaces leaves coloured specks by the hundred; opening the
        # "any colour" mask drops them before the per-region work (the blobs themselves are
        # traced in the unopened classes, a few pixels round each region).
        core = cv2.morphologyEx(coloured, cv2.MORPH_OPEN, _KERNEL)
        regions, _ = cv2.findContours(
            core, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(wx0, wy0)
        )
        names = self.palette.names
        out: dict[str, list[Blob]] = {}
        rows, cols = classes.shape[:2]
        for region in regions:
            x, y, w, h = cv2.boundingRect(region)
            x0, y0 = max(x - _PAD, 0), max(y - _PAD, 0)
            x1, y1 = min(x + w + _PAD, cols), min(y + h + _PAD, rows)
            x, y = x0, y0
            roi = classes[y0:y1, x0:x1]
            counts = np.bincount(roi.ravel(), minlength=len(names) + 1)
            for idx in np.nonzero(counts[1:] >= self.noise_area)[0]:
                mask = (roi == idx + 1).view(np.uint8)
                contours, _ = cv2.findContours(
                    mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(x, y)
                )
                for c in contours:
                    blob = self._blob(names[idx], c)
                    if blob is not None:
                        out.setdefault(blob.color, []).append(blob)
        for blobs in out.values():
            blobs.sort(key=lambda b: -b.area)
        return out

    def _blob(self, color: str, contour: npt.NDArray[np.int32]) -> Blob | None:

        # A blob's pixel count is its contour's area plus half its perimeter (the contour
        # runs through the boundary pixels' centres).
        area = round(cv2.contourArea(contour) + cv2.arcLength(contour, True) / 2.0 + 1.0)
        if area < self.noise_area:
            return None
        x, y, w, h = (int(v) for v in cv2.boundingRect(contour))
        m = cv2.moments(contour)
        if m["m00"] > 0:
            centroid = (m["m10"] / m["m00"], m["m01"] / m["m00"])
        else:
            centroid = (x + (w - 1) / 2.0, y + (h - 1) / 2.0)
        hull = cv2.convexHull(contour).reshape(-1, 2).astype(np.float64)
        return Blob(color, area, (x, y, w, h), centroid, hull)

    def _assign(
        self,
        wanted: list[PartSpec],
        blobs: list[Blob],
        classes: Image,
        calibration: Calibration,
        depth: Depth | None,
    ) -> dict[tuple[str, str], PartReport]:
        if len(wanted) == 1:
            if not blobs:
                return {}
            return {wanted[0].key: self._measure(wanted[0], blobs[0], classes, calibration, depth)}
        # Several parts of one colour: measure every blob as every part and keep the pairing
        # whose footprints (and depth heights) best match the described sizes.
        trial = {
            (i, j): self._measure(p, b, classes, calibration, depth)
            for i, p in enumerate(wanted)
            for j, b in enumerate(blobs)
        }

        def cost(i: int, j: int) -> float:
            p, r = wanted[i], trial[i, j]
            want = sorted(p.size[:2])
            got = sorted(max(v, 1e-3) for v in r.part.size[:2])
            c = sum(abs(math.log(g / w)) for g, w in zip(got, want, strict=True))
            return c + abs(math.log(max(r.part.size[2], 1e-3) / p.size[2]))

        best: tuple[float, tuple[int, ...]] | None = None
        for perm in permutations(range(len(blobs)), min(len(blobs), len(wanted))):
            total = sum(cost(i, j) for i, j in enumerate(perm))
            if best is None or total < best[0]:
                best = (total, perm)
        if best is None:
            return {}
        return {wanted[i].key: trial[i, j] for i, j in enumerate(best[1])}

    def _depth_top(
        self, blob: Blob, classes: Image, depth: Depth, calibration: Calibration
    ) -> float | None:
        key = (blob.color, blob.bbox)
        if key not in self._tops:
            index = self.palette.index(blob.color)
            self._tops[key] = _top_from_depth(blob, classes, index, depth, calibration)
        return self._tops[key]

    def _on_plane(self, blob: Blob, z: float, calibration: Calibration) -> npt.NDArray[np.float32]:
        # Trial pairings of same-coloured parts map one blob to the same plane repeatedly.
        key = (id(blob), z)
        poly = self._planes.get(key)
        if poly is None:
            hull = blob.hull.reshape(-1, 1, 2)
            poly = np.asarray(cv2.convexHull(calibration.map_to_plane(hull, z)), np.float32)
            self._planes[key] = poly
        return poly

    def _measure(
        self,
        p: PartSpec,
        blob: Blob,
        classes: Image,
        calibration: Calibration,
        depth: Depth | None,
    ) -> PartReport:
        bottom = p.position[2]
        height = p.size[2]
        source = "description"
        if depth is not None:
            measured = self._depth_top(blob, classes, depth, calibration)
            if measured is not None and measured > bottom + 1.0:
                height = measured - bottom
                source = "depth"
        top_poly = self._on_plane(blob, bottom + height, calibration)
        bottom_poly = self._on_plane(blob, bottom, calibration)
        area, inter = cv2.intersectConvexConvex(top_poly, bottom_poly)
        if inter is None or area <= 0:
            inter = top_poly
        poly = inter.reshape(-1, 2)
        (cx, cy), (w, d), angle = cv2.minAreaRect(poly)
        m = cv2.moments(poly)
        centre = (m["m10"] / m["m00"], m["m01"] / m["m00"]) if m["m00"] > 0 else (cx, cy)
        yaw, w, d = _yaw(float(angle), float(w), float(d), p.size)
        part = PartSpec(
            p.kind,
            p.color,
            (round(float(centre[0]), 3), round(float(centre[1]), 3), bottom),
            (round(w, 3), round(d, 3), round(float(height), 3)),
            round(yaw, 3),
            p.attrs,
            span=p.span,
        )
        want = sorted(p.size[:2])
        got = sorted(part.size[:2])
        warning = None
        if any(g > 1.5 * w or g < w / 1.5 for g, w in zip(got, want, strict=True)):
            warning = (
                f"measured footprint {part.size[0]:.1f} x {part.size[1]:.1f} mm, described "
                f"{p.size[0]:.1f} x {p.size[1]:.1f} mm: is this blob really '{p.name}'?"
            )
        return PartReport(
            part, True, blob.centroid, blob.area, source, poly.astype(np.float64), warning
        )


def _check_image(image: Any, calibration: Calibration, depth: Depth | None) -> Image:
    if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3:
        raise LocateError(
            "the camera image must be a colour (3-channel) image", code="locate/image"
        )
    if image.dtype != np.uint8:
        raise LocateError("the camera image must be 8-bit", code="locate/image")
    h, w = image.shape[:2]
    if (w, h) != calibration.image_size:
        raise LocateError(
            f"the image is {w}x{h} but the calibration is for "
            f"{calibration.image_size[0]}x{calibration.image_size[1]}",
            code="locate/image-size",
        )
    if depth is not None and (depth.shape[:2] != (h, w) or depth.ndim != 2):
        raise LocateError(
            f"the depth image is {depth.shape[1] if depth.ndim > 1 else '?'}x{depth.shape[0]} "
            f"but the colour image is {w}x{h}; register them first",
            code="locate/depth-size",
        )
    return image


def _top_from_depth(
    blob: Blob, classes: Image, index: int, depth: Depth, calibration: Calibration
) -> float | None:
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


def _yaw(
    angle: float, w: float, d: float, described: tuple[float, float, float]
) -> tuple[float, float, float]:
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


def _overlay(
    image: Image,
    classes: Image,
    palette: Palette,
    reports: list[PartReport],
    blobs: list[Blob],
    small: list[Blob],
    extra: list[Blob],
    calibration: Calibration,
    problems: list[str],
) -> Image:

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


_KERNEL = np.ones((3, 3), np.uint8)
_PAD = 3

register_locator("hsv", HsvLocator)


def locate(
    image: Image,
    calibration: Calibration,
    expected_parts: Layout | Iterable[PartSpec],
    depth: Depth | None = None,
    palette: Palette | None = None,
    locator: str = "hsv",
) -> Location:
    """Locate the expected parts (kinds, colours, heights) in ``image`` with ``calibration``."""
    options: dict[str, Any] = {} if palette is None else {"palette": palette}
    return get_locator(locator, **options).locate(image, calibration, expected_parts, depth)
