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

Before colours are judged the image is balanced against the table
(:mod:`vrteach.task.balance`); fiducials are masked out; a blob is a
connected component of one colour (so no pixel is ever traced twice); a blob
without a saturated core is a look-alike (reported, never bound); a dark blob
inside another part's blob is a bore or a ring's hole, not a black part; a
footprint smaller than described is a partly hidden part, completed from its
visible sides and its known size and flagged.

The result is partial: every part located is returned, every problem with
its part and reason (:class:`Problem`); :meth:`Location.check` raises them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace
from itertools import permutations
from typing import Any, Protocol, runtime_checkable

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.balance import DEFAULT_TABLE_BGR, balance
from vrteach.task.calibration import Calibration
from vrteach.task.errors import CalibrationError, LocateError, TaskError
from vrteach.task.fiducials import solve_pose
from vrteach.task.footprint import (
    FIT_MM,
    FIT_RATIO,
    box_like,
    complete_hidden,
    hidden_direction,
    is_round,
    is_short,
    normal_yaw,
    prefer_disc,
    round_footprint,
    top_from_depth,
    tops_on_table,
    towards_camera,
)
from vrteach.task.heap import settle
from vrteach.task.location import Blob, Depth, Image, Location, PartReport, Problem, draw_overlay
from vrteach.task.palette import Palette, default_palette
from vrteach.task.segment import (
    KERNEL,
    KERNEL5,
    coloured_darks,
    drop_bores,
    find_blobs,
    join_pieces,
    table_masks,
    trusted_bodies,
    unmix_edges,
    with_cores,
)
from vrteach.world.layout import Layout, PartSpec

_cv: Any = cv2  # OpenCV's stubs do not admit scalar operands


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
        """The parts located, with a :class:`Problem` for each one that was not.

        :class:`LocateError` only for inputs that cannot be used at all (the
        image's size or type); :meth:`Location.check` turns problems into one.
        """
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


POSES = ("auto", "fiducials", "calibration")
"""Where :class:`HsvLocator` takes the camera's pose from."""

MARGIN = 30.0
"""mm searched beyond the table's edges (and above the tallest part) when ``table_only``."""

EXTRA_RATIO = 0.3
"""Extra blobs of a colour smaller than this fraction of its parts' blobs are set aside."""

MIN_FILL = 0.9
"""A footprint polygon filling less of its rectangle than this has a corner hidden."""


DEPTH_TOLERANCE = 10.0
"""mm: how far the depth image's table may lie from the calibration's before it is refused."""


_Mask = npt.NDArray[np.uint8]
_Geometry = tuple[tuple[int, int, int, int], _Mask | None, _Mask | None, _Mask | None]


class HsvLocator:
    """The default locator: balance, HSV colour classes, connected blobs, two-plane footprint."""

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
        balance: bool = True,
        pose: str = "auto",
    ) -> None:
        self.palette = palette or default_palette()
        self.min_area = min_area
        """Blobs smaller than this (pixels) are too small to measure."""
        self.noise_area = noise_area
        """Blobs smaller than this are sensor noise and ignored."""
        self.strict = strict
        """Refuse a blob no expected part has (a problem; else it is only reported)."""
        self.table_only = table_only
        """Look for parts only over the table (x in [-w/2, w/2], y in [0, d], plus
        :data:`MARGIN`) and up to the tallest expected part; ``False`` searches the whole
        image."""
        self.blur = blur
        """Smooth the image (3×3 Gaussian) before classifying; off by default because it
        widens every blob by a fraction of a pixel and costs more than the noise it removes."""
        self.balance = balance
        """Correct white balance, gain and vignetting against the table first."""
        if pose not in POSES:
            raise TaskError(f"pose {pose!r}: one of {', '.join(POSES)}", code="locate/pose")
        self.pose = pose
        self._last_geometry: tuple[Calibration, object, _Geometry] | None = None
        """Where the camera's pose comes from: ``"auto"`` (the calibration's, or the
        fiducials' when the calibration has intrinsics only), ``"fiducials"`` (found in
        every image) or ``"calibration"``."""

    def locate(
        self,
        image: Image,
        calibration: Calibration,
        expected: Layout | Iterable[PartSpec],
        depth: Depth | None = None,
    ) -> Location:
        """Locate every expected part; a :class:`Problem` for each one that cannot be."""

        _name, parts, base = _expected_parts(expected)
        image = _check_image(image, calibration, depth)
        settle(image.shape[0] * image.shape[1])  # temporaries in reused pages
        problems: list[Problem] = []
        if self.pose == "fiducials" or (self.pose == "auto" and not calibration.posed):
            try:
                calibration = solve_pose(image, calibration).calibration
            except CalibrationError as exc:
                if not calibration.posed:
                    raise LocateError(
                        f"the camera's pose is unknown: {exc.message}",
                        code=exc.code,
                        hint=exc.hint,
                    ) from None
                problems.append(Problem(None, exc.code, f"pose from fiducials: {exc.message}"))
        for p in parts:
            if p.color not in self.palette:
                problems.append(
                    Problem(
                        p.name,
                        "locate/unknown-color",
                        f"part '{p.name}': colour {p.color!r} is not in the palette "
                        f"(it has: {', '.join(self.palette.names)})",
                    )
                )
        seen: set[tuple[str, str]] = set()
        for p in parts:
            if p.key in seen:
                problems.append(
                    Problem(p.name, "locate/duplicate", f"part '{p.name}' is expected twice")
                )
            seen.add(p.key)
        self._tops: dict[tuple[str, tuple[int, int, int, int]], float | None] = {}
        self._planes: dict[tuple[int, float], npt.NDArray[np.float32]] = {}
        # Only the table (and what stands on it) can hold parts: classify just that window.
        roi, search, table_mask, fid_mask = self._geometry(calibration, base, parts)
        x0, y0, x1, y1 = roi
        view = image[y0:y1, x0:x1]
        src = cv2.GaussianBlur(view, (3, 3), 0) if self.blur else view
        reference = calibration.table_color or DEFAULT_TABLE_BGR
        src = np.asarray(src, np.uint8)
        field_v = None
        if self.balance:
            src, bal, field_v = balance(src, table_mask, reference)
        else:
            bal = balance(src, None, reference)[1]
        hsv = np.asarray(cv2.cvtColor(src, cv2.COLOR_BGR2HSV), np.uint8)
        if field_v is not None:
            # Vignetting and gradients change brightness only: correct the value channel.
            value = cv2.multiply(cv2.extractChannel(hsv, 2), field_v, dtype=cv2.CV_8U)
            cv2.insertChannel(value, hsv, 2)
        table = (bal.table_saturation, bal.table_value)
        smooth = np.asarray(cv2.cvtColor(cv2.blur(src, (3, 3)), cv2.COLOR_BGR2HSV), np.uint8)
        loose = self.palette.classify(hsv, table, smooth)
        if fid_mask is not None:
            # A marker's checkers and border are black and white; a coloured part standing
            # in front of a marker keeps its colour.
            grey = np.arange(256, dtype=np.uint8)
            for c in self.palette:
                if c.achromatic:
                    grey[self.palette.index(c.name)] = 0
            cv2.copyTo(cv2.LUT(loose, grey), fid_mask, loose)
        if search is not None:
            loose &= search
        core = trusted_bodies(
            np.asarray(self.palette.core(hsv, loose, table), np.uint8), hsv, loose, self.palette
        )
        cls = with_cores(loose, core, self.palette)
        unmix_edges(cls, core, src, self.palette)
        classes = np.zeros(image.shape[:2], np.uint8)
        classes[y0:y1, x0:x1] = cls
        if depth is not None:
            depth = self._check_depth(depth, calibration, table_mask, (x0, y0), problems)
        by_color: dict[str, list[PartSpec]] = {}
        for p in parts:
            if p.color in self.palette:
                by_color.setdefault(p.color, []).append(p)

        reports: dict[tuple[str, str], PartReport] = {}
        all_blobs: list[Blob] = []
        small_blobs: list[Blob] = []
        extra_blobs: list[Blob] = []
        # A part stands on the table: a blob must reach down onto it (the floor around the
        # table, seen beside it, holds no parts).
        seed = None
        if self.table_only and table_mask is not None:
            seed = table_mask if fid_mask is None else np.maximum(table_mask, fid_mask)
        found = find_blobs(classes, (x0, y0, x1, y1), self.palette.names, self.noise_area, seed)
        # A part stands on the table: a blob not reaching down onto it counts only when it
        # is the top face of an expected part of its colour standing on the table (a white
        # pole's lit top beyond the table's far edge); the floor beside the table holds none.
        for color, blobs in found.items():
            # Only a light colour's sides can fail to classify (a white pole's shaded sides
            # on a grey table); a dark or chromatic part's sides reach the table, so a lone
            # dark patch beyond the far edge is the floor, not a top face.
            light = color in self.palette and self.palette.get(color).achromatic == "light"
            tops = [p.top for p in parts if p.color == color] if light else []
            lifted = iter(
                tops_on_table([b for b in blobs if not b.grounded], tops, calibration, base)
            )
            found[color] = [b for b in blobs if b.grounded or next(lifted)]
        bores = drop_bores(found, self.palette, classes)
        unexpected = [
            b
            for color, blobs in sorted(found.items())
            if color not in by_color
            for b in blobs
            if b.area >= self.min_area
        ]
        unexpected += self._lookalikes(loose, cls, (x0, y0))
        unexpected += coloured_darks(found, self.palette, src, (x0, y0), classes)
        pieces: dict[int, int] = {}
        for color, wanted in by_color.items():
            if len(found.get(color, [])) > len(wanted):
                found[color] = join_pieces(found[color], len(wanted), classes, pieces)
        for color, wanted in by_color.items():
            blobs = [b for b in found.get(color, []) if b.area >= self.min_area]
            small = [b for b in found.get(color, []) if b.area < self.min_area]
            all_blobs.extend(blobs)
            small_blobs.extend(small)
            if len(blobs) > len(wanted):
                # Small extra pieces (a look-alike's brightest patch) beside parts that fit
                # their description are reported, not bound; anything bigger is a problem.
                big, extras = blobs[: len(wanted)], blobs[len(wanted) :]
                if all(e.area < EXTRA_RATIO * min(b.area for b in big) for e in extras):
                    trial = self._assign(wanted, big, classes, calibration, depth, found)
                    if len(trial) == len(wanted) and all(r.warning is None for r in trial.values()):
                        unexpected += [
                            replace(
                                e,
                                why=f"a small extra {color} blob beside the {color} part "
                                "(another material?)",
                            )
                            for e in extras
                        ]
                        all_blobs[-len(blobs) :] = big
                        reports.update(trial)
                        continue
                extra_blobs.extend(extras)
                where = ", ".join(f"({b.centroid[0]:.0f}, {b.centroid[1]:.0f})" for b in blobs)
                for p in wanted:
                    problems.append(
                        Problem(
                            p.name,
                            "locate/two-blobs",
                            f"part '{p.name}': {len(blobs)} {color} blobs for "
                            f"{len(wanted)} {color} part{'s' if len(wanted) > 1 else ''} "
                            f"(blobs at pixels {where})",
                        )
                    )
                continue
            assigned = self._assign(wanted, blobs, classes, calibration, depth, found)
            for p in wanted:
                report = assigned.get(p.key)
                if report is None:
                    if small:
                        b = small[0]
                        problems.append(
                            Problem(
                                p.name,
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
                            Problem(
                                p.name,
                                "locate/not-found",
                                f"part '{p.name}' not found: no {color} blob",
                            )
                        )
                    continue
                if id(report_blob := _blob_of(report, blobs)) in pieces:
                    n = pieces[id(report_blob)]
                    note = (
                        f"seen in {n} pieces (something in front of it): placed from their "
                        "outline (uncertain)"
                    )
                    report = replace(
                        report, warning="; ".join(x for x in (report.warning, note) if x)
                    )
                reports[p.key] = report

        if self.strict:
            for b in unexpected:
                problems.append(
                    Problem(
                        None,
                        "locate/unexpected-blob",
                        f"a {b.color} blob at pixel ({b.centroid[0]:.0f}, {b.centroid[1]:.0f}) "
                        f"({b.area} px) belongs to no expected part",
                    )
                )
        problem_lines = [pr.message for pr in problems]

        def draw() -> Image:
            return draw_overlay(
                image,
                classes,
                self.palette,
                list(reports.values()),
                all_blobs + unexpected,
                small_blobs,
                extra_blobs + [b for b in unexpected if not any(b is e for e in extra_blobs)],
                calibration,
                problem_lines,
                bores,
            )

        ordered = [reports.get(p.key) or PartReport(p, False) for p in parts]
        layout = base.with_parts(r.part for r in ordered if r.found)
        out = Location(layout, ordered, draw, unexpected + extra_blobs, problems, bal)
        out.calibration = calibration
        return out

    # -- steps ------------------------------------------------------------------------------

    def _geometry(
        self, calibration: Calibration, layout: Layout, parts: Sequence[PartSpec]
    ) -> _Geometry:
        """The searched window, its search mask, and the table and fiducial masks in it.

        They depend only on the calibration (frozen), the table and the tallest part, so
        the last ones are kept: a fixed camera's frames reuse them (2 ms a frame)."""
        key = (layout.table_size, max((p.top for p in parts), default=0.0), self.table_only)
        last = self._last_geometry
        if last is not None and last[0] is calibration and last[1] == key:
            return last[2]
        roi, search = (
            self._table_window(calibration, layout, parts) if self.table_only else (None, None)
        )
        window = roi or (0, 0, *calibration.image_size)
        table_mask, fid_mask = table_masks(calibration, layout, window)
        for mask in (search, table_mask, fid_mask):
            if mask is not None:
                mask.flags.writeable = False  # shared by later frames
        geometry = (window, search, table_mask, fid_mask)
        self._last_geometry = (calibration, key, geometry)
        return geometry

    def _table_window(
        self, calibration: Calibration, layout: Layout, parts: Sequence[PartSpec]
    ) -> tuple[tuple[int, int, int, int] | None, npt.NDArray[np.uint8] | None]:
        """The image box of the table and everything up to the tallest part, plus a margin,
        and the mask (1 = searched) of that volume's outline inside the box."""
        w, d = layout.table_size
        m = MARGIN
        top = max((p.top for p in parts), default=0.0) + MARGIN
        xs = np.linspace(-w / 2 - m, w / 2 + m, 5)
        ys = np.linspace(-m, d + m, 5)
        corners = [(x, y, z) for x in xs for y in ys for z in (0.0, top)]
        cam = np.asarray(corners) @ calibration.rotation.T + calibration.translation
        if np.any(cam[:, 2] <= 1.0):
            return None, None  # part of the table is behind the camera: use the whole image
        uv = calibration.project(corners)
        width, height = calibration.image_size
        x0 = max(int(np.floor(uv[:, 0].min())) - 4, 0)
        y0 = max(int(np.floor(uv[:, 1].min())) - 4, 0)
        x1 = min(int(np.ceil(uv[:, 0].max())) + 5, width)
        y1 = min(int(np.ceil(uv[:, 1].max())) + 5, height)
        if x0 >= x1 or y0 >= y1:
            return None, None
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        hull = cv2.convexHull(np.rint(uv - (x0, y0)).astype(np.int32).reshape(-1, 1, 2))
        cv2.fillConvexPoly(mask, hull, 255)
        cv2.dilate(mask, KERNEL5, dst=mask)
        return (x0, y0, x1, y1), mask

    def _check_depth(
        self,
        depth: Depth,
        calibration: Calibration,
        table_mask: npt.NDArray[np.uint8] | None,
        origin: tuple[int, int],
        problems: list[Problem],
    ) -> Depth | None:
        """The depth image when its table agrees with the calibration; else a problem."""
        if table_mask is None:
            return depth
        x0, y0 = origin
        h, w = table_mask.shape
        sub = (slice(y0, y0 + h, 6), slice(x0, x0 + w, 6))
        d = depth[sub].astype(np.float32)
        ok = (table_mask[::6, ::6] > 0) & (d > 0)
        if ok.sum() < 30:
            return depth
        z = calibration.ray_z_map()[sub][ok] * d[ok] + np.float32(calibration.centre[2])
        # The table is what most of the window shows: the median of the lowest half.
        low = np.sort(z)[: max(len(z) // 2, 1)]
        level = float(np.median(low))
        if abs(level) > DEPTH_TOLERANCE:
            problems.append(
                Problem(
                    None,
                    "locate/depth-disagrees",
                    f"the depth image puts the table at z = {level:.1f} mm, the calibration at "
                    f"0 mm (more than {DEPTH_TOLERANCE:.0f} mm apart): depth not used; is it "
                    "registered to this camera, in mm, and is the calibration current?",
                )
            )
            return None
        return depth

    def _lookalikes(self, loose: Image, cls: Image, origin: tuple[int, int]) -> list[Blob]:
        """Blobs of a colour's hue without a saturated core: other materials, not parts."""
        rest = _cv.compare(loose, cls, cv2.CMP_NE)
        if cv2.countNonZero(rest) < self.min_area:
            return []
        rest = cv2.morphologyEx(rest, cv2.MORPH_OPEN, KERNEL)
        contours, _ = cv2.findContours(rest, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        out = []
        for c in contours:
            area = cv2.contourArea(c) + cv2.arcLength(c, True) / 2.0 + 1.0
            if area < 3 * self.min_area:
                continue
            x, y, w, h = cv2.boundingRect(c)
            sub = np.zeros((h, w), np.uint8)
            cv2.drawContours(sub, [c - (x, y)], -1, 1, -1)
            pix = loose[y : y + h, x : x + w][sub > 0]
            idx = int(np.bincount(pix, minlength=len(self.palette) + 1)[1:].argmax()) + 1
            color = self.palette.names[idx - 1]
            m = cv2.moments(c)
            cx = m["m10"] / m["m00"] if m["m00"] else x + w / 2
            cy = m["m01"] / m["m00"] if m["m00"] else y + h / 2
            box = (x + origin[0], y + origin[1], w, h)
            hull = cv2.convexHull(c).reshape(-1, 2).astype(np.float64) + origin
            out.append(
                Blob(
                    color,
                    round(area),
                    box,
                    (cx + origin[0], cy + origin[1]),
                    hull,
                    f"{color} hue but not saturated like a {color} part: another material",
                )
            )
        return out

    def _assign(
        self,
        wanted: list[PartSpec],
        blobs: list[Blob],
        classes: Image,
        calibration: Calibration,
        depth: Depth | None,
        found: dict[str, list[Blob]],
    ) -> dict[tuple[str, str], PartReport]:
        if len(wanted) == 1:
            if not blobs:
                return {}
            report = self._measure(wanted[0], blobs[0], classes, calibration, depth, found)
            return {wanted[0].key: report}
        # Several parts of one colour: measure every blob as every part and keep the pairing
        # whose footprints (and depth heights) best match the described sizes.
        trial = {
            (i, j): self._measure(p, b, classes, calibration, depth, found)
            for i, p in enumerate(wanted)
            for j, b in enumerate(blobs)
        }

        def cost(i: int, j: int) -> float:
            p, r = wanted[i], trial[i, j]
            want = sorted(p.size[:2])
            got = sorted(max(v, 1e-3) for v in r.part.size[:2])
            c = sum(abs(math.log(g / w)) for g, w in zip(got, want, strict=True))
            c += 2.0 * (1.0 - r.visible)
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
            self._tops[key] = top_from_depth(blob, classes, index, depth, calibration)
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
        found: dict[str, list[Blob]],
    ) -> PartReport:
        bottom = p.position[2]
        height = p.size[2]
        source = "description"
        notes: list[str] = []
        if depth is not None:
            measured = self._depth_top(blob, classes, depth, calibration)
            if measured is not None and measured > bottom + 1.0:
                if abs(measured - bottom - height) > 15.0:
                    notes.append(
                        f"the depth image gives it a height of {measured - bottom:.1f} mm, "
                        f"described {height:.1f} mm"
                    )
                height = measured - bottom
                source = "depth"
        top_poly = self._on_plane(blob, bottom + height, calibration)
        bottom_poly = self._on_plane(blob, bottom, calibration)
        area, inter = cv2.intersectConvexConvex(top_poly, bottom_poly)
        if inter is None or area <= 0:
            inter = top_poly
        disc = None
        if is_round(p) and not box_like(inter, p.size):
            disc = round_footprint(
                blob.hull,
                (inter, top_poly, bottom_poly),
                (p.size[0] + p.size[1]) / 2,
                calibration,
                bottom,
                bottom + height,
            )
        depth_notes = list(notes)
        want_w, want_d = p.size[0], p.size[1]

        def measure(
            poly: npt.NDArray[Any],
        ) -> tuple[tuple[float, float], float, float, float, float]:
            (cx, cy), (w, d), angle = cv2.minAreaRect(poly)
            m = cv2.moments(poly)
            centre = (m["m10"] / m["m00"], m["m01"] / m["m00"]) if m["m00"] > 0 else (cx, cy)
            yaw, w, d = normal_yaw(float(angle), float(w), float(d), p.size)
            return (float(centre[0]), float(centre[1])), yaw, w, d, float(m["m00"])

        def fits(w: float, d: float) -> bool:
            return all(
                abs(g - want) <= max(FIT_MM, FIT_RATIO * want)
                for g, want in ((w, want_w), (d, want_d))
            )

        poly = inter.reshape(-1, 2)
        centre, yaw, w, d, area_mm = measure(poly)
        visible = 1.0
        fill = area_mm / max(w * d, 1e-6)
        if fits(w, d) and fill < MIN_FILL:
            # The right size but a corner cut off: something in front hides it. Its
            # extreme sides are still seen; their rectangle's centre is the part's.
            (rx, ry), _size, _angle = cv2.minAreaRect(poly)
            centre = (float(rx), float(ry))
            visible = fill
            notes.append(
                f"partly hidden: its outline fills {100 * fill:.0f} % of its rectangle; "
                "placed from its extreme sides (uncertain)"
            )
        elif not fits(w, d):
            top = top_poly.reshape(-1, 2)
            t_centre, t_yaw, t_w, t_d, _t_area = measure(top)
            seen_enough = w >= 0.45 * want_w and d >= 0.45 * want_d
            if fits(t_w, t_d):
                # Only the top face has the colour (a white part's shaded sides on a grey
                # table read as table): its mapping through the top plane is the footprint.
                poly, centre, yaw, w, d = top, t_centre, t_yaw, t_w, t_d
            elif w <= want_w + 3.0 and d <= want_d + 3.0 and seen_enough:
                # Partly hidden: the sides that are seen are the part's own; the hidden
                # ones lie towards what hides it (a neighbouring blob, else the camera).
                away = hidden_direction(blob, found, calibration, bottom, centre, False)
                if away is None:
                    # Nothing seen touches it. A few pixels short along the line of sight
                    # is the silhouette's two ends worn (blur, the shaded base, a thin tall
                    # part), which keeps the centre; more is something unseen in front.
                    away = towards_camera(calibration, centre, bottom, (w, d), (want_w, want_d))
                w_seen, d_seen = w, d
                centre, w, d, sure = complete_hidden(
                    centre, yaw, (w, d), (want_w, want_d), away, poly
                )
                visible = max(0.0, min(1.0, area_mm / max(want_w * want_d, 1e-6)))
                seen = (
                    f"about {100 * visible:.0f} % of its footprint seen"
                    if visible < 0.95
                    else f"its footprint measured {w_seen:.1f} x {d_seen:.1f} mm"
                )
                if not fits(w_seen, d_seen) and not is_short((w_seen, d_seen), (want_w, want_d)):
                    notes.append(
                        f"its footprint measured {w_seen:.1f} x {d_seen:.1f} mm, larger than "
                        f"described ({want_w:.1f} x {want_d:.1f} mm): placed at its middle "
                        "(uncertain)"
                    )
                else:
                    notes.append(
                        f"partly hidden: {seen}; placed from its visible sides and its "
                        f"described size {want_w:.1f} x {want_d:.1f} mm"
                        + ("" if sure else " (which side is hidden is unclear: uncertain)")
                    )
            elif t_w >= 0.45 * want_w and t_d >= 0.45 * want_d and not seen_enough:
                # The base is hidden (behind a nearer part): the top face's far side is
                # the part's own; the rest of the top-plane mapping is its near side faces.
                c = calibration.centre
                v = np.array([c[0] - t_centre[0], c[1] - t_centre[1]])
                v /= max(float(np.linalg.norm(v)), 1e-9)
                centre, w, d, _sure = complete_hidden(
                    t_centre, t_yaw, (t_w, t_d), (want_w, want_d), (float(v[0]), float(v[1])), top
                )
                poly, yaw = top, t_yaw
                visible = 0.5
                notes.append(
                    "its base is hidden: placed from its top face and its described size "
                    f"{want_w:.1f} x {want_d:.1f} mm (uncertain)"
                )
        part = PartSpec(
            p.kind,
            p.color,
            (round(float(centre[0]), 3), round(float(centre[1]), 3), bottom),
            (round(w, 3), round(d, 3), round(float(height), 3)),
            round(yaw, 3),
            p.attrs,
            span=p.span,
        )
        if not notes and not fits(part.size[0], part.size[1]):
            notes.append(
                f"measured footprint {part.size[0]:.1f} x {part.size[1]:.1f} mm, described "
                f"{p.size[0]:.1f} x {p.size[1]:.1f} mm: is this blob really '{p.name}'?"
            )
        if disc is not None and prefer_disc(
            calibration, disc, (centre, yaw, w, d), bottom, bottom + height, blob.hull
        ):
            # A disc has no yaw to measure: the description's is kept.
            part = replace(
                p,
                position=(round(disc.centre[0], 3), round(disc.centre[1], 3), bottom),
                size=(disc.diameter, disc.diameter, round(float(height), 3)),
            )
            notes = depth_notes + ([disc.note] if disc.note else [])
            poly, visible = disc.poly, disc.visible
        return PartReport(
            part,
            True,
            blob.centroid,
            blob.area,
            source,
            poly.astype(np.float64),
            "; ".join(notes) or None,
            visible,
        )


def _blob_of(report: PartReport, blobs: Sequence[Blob]) -> Blob | None:
    for b in blobs:
        if b.centroid == report.pixel and b.area == report.area_px:
            return b
    return None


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


register_locator("hsv", HsvLocator)


def locate(
    image: Image,
    calibration: Calibration,
    expected_parts: Layout | Iterable[PartSpec],
    depth: Depth | None = None,
    palette: Palette | None = None,
    locator: str = "hsv",
) -> Location:
    """Locate the expected parts (kinds, colours, heights) in ``image`` with ``calibration``.

    The result is partial: see :attr:`Location.problems`, :meth:`Location.check`.
    """
    options: dict[str, Any] = {} if palette is None else {"palette": palette}
    return get_locator(locator, **options).locate(image, calibration, expected_parts, depth)
