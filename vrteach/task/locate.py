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
from dataclasses import dataclass, field, replace
from functools import cached_property
from itertools import permutations
from typing import Any, Protocol, runtime_checkable

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.balance import DEFAULT_TABLE_BGR, Balance, balance
from vrteach.task.calibration import Calibration, FloatArray
from vrteach.task.errors import CalibrationError, LocateError, TaskError
from vrteach.task.fiducials import solve_pose
from vrteach.task.palette import Palette, default_palette
from vrteach.world.layout import Layout, PartSpec

_cv: Any = cv2  # OpenCV's stubs do not admit scalar operands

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

FIT_MM, FIT_RATIO = 2.5, 0.06
"""A measured footprint side within this (mm, or this fraction) of the described one fits;
beyond it the part is treated as partly hidden (or not this part)."""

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
        core = _trusted_bodies(
            np.asarray(self.palette.core(hsv, loose, table), np.uint8), hsv, loose, self.palette
        )
        cls = _with_cores(loose, core, self.palette)
        _unmix_edges(cls, core, src, self.palette)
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
        found = _blobs(classes, (x0, y0, x1, y1), self.palette.names, self.noise_area, seed)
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
                _tops_on_table([b for b in blobs if not b.grounded], tops, calibration, base)
            )
            found[color] = [b for b in blobs if b.grounded or next(lifted)]
        bores = _drop_bores(found, self.palette, classes)
        unexpected = [
            b
            for color, blobs in sorted(found.items())
            if color not in by_color
            for b in blobs
            if b.area >= self.min_area
        ]
        unexpected += self._lookalikes(loose, cls, (x0, y0))
        unexpected += _coloured_darks(found, self.palette, src, (x0, y0), classes)
        pieces: dict[int, int] = {}
        for color, wanted in by_color.items():
            if len(found.get(color, [])) > len(wanted):
                found[color] = _join_pieces(found[color], len(wanted), classes, pieces)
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
            return _overlay(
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
        table_mask, fid_mask = _table_masks(calibration, layout, window)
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
        cv2.dilate(mask, _KERNEL5, dst=mask)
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
        rest = cv2.morphologyEx(rest, cv2.MORPH_OPEN, _KERNEL)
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
        want_w, want_d = p.size[0], p.size[1]

        def measure(
            poly: npt.NDArray[Any],
        ) -> tuple[tuple[float, float], float, float, float, float]:
            (cx, cy), (w, d), angle = cv2.minAreaRect(poly)
            m = cv2.moments(poly)
            centre = (m["m10"] / m["m00"], m["m01"] / m["m00"]) if m["m00"] > 0 else (cx, cy)
            yaw, w, d = _yaw(float(angle), float(w), float(d), p.size)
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
                away = _hidden_direction(blob, found, calibration, bottom, centre, False)
                if away is None:
                    # Nothing seen touches it. A few pixels short along the line of sight
                    # is the silhouette's two ends worn (blur, the shaded base, a thin tall
                    # part), which keeps the centre; more is something unseen in front.
                    away = _towards_camera(calibration, centre, bottom, (w, d), (want_w, want_d))
                w_seen, d_seen = w, d
                centre, w, d, sure = _complete(centre, yaw, (w, d), (want_w, want_d), away, poly)
                visible = max(0.0, min(1.0, area_mm / max(want_w * want_d, 1e-6)))
                seen = (
                    f"about {100 * visible:.0f} % of its footprint seen"
                    if visible < 0.95
                    else f"its footprint measured {w_seen:.1f} x {d_seen:.1f} mm"
                )
                if not fits(w_seen, d_seen) and not _short((w_seen, d_seen), (want_w, want_d)):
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
                centre, w, d, _sure = _complete(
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


def _join_pieces(
    blobs: list[Blob], wanted: int, classes: Image, pieces: dict[int, int]
) -> list[Blob]:
    """Blobs of one colour with pieces of one part (split by a nearer part) joined."""
    out = sorted(blobs, key=lambda b: -b.area)
    count = {id(b): 1 for b in out}
    while len(out) > wanted:
        best: tuple[float, int, int] | None = None
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                gap = float(
                    np.min(np.linalg.norm(out[i].hull[:, None, :] - out[j].hull[None], axis=2))
                )
                if best is None or gap < best[0]:
                    best = (gap, i, j)
        if best is None or best[0] > 40.0:
            break
        _gap, i, j = best
        a, b = out[i], out[j]
        hull = cv2.convexHull(np.vstack([a.hull, b.hull]).astype(np.float32)).reshape(-1, 2)
        # Only a part in front may split a part: the gap between the pieces must be
        # another colour, not the table (counted in the hull's box: the same pixels as a
        # whole-image mask, at a fraction of its cost).
        pts = np.rint(hull).astype(np.int32)
        bx, by, bw, bh = cv2.boundingRect(pts)
        rows, cols = classes.shape[:2]
        x0, y0 = max(bx, 0), max(by, 0)
        x1, y1 = min(bx + bw, cols), min(by + bh, rows)
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillConvexPoly(mask, pts - (x0, y0), 1)
        inside = classes[y0:y1, x0:x1][mask > 0]
        own = np.count_nonzero(inside == classes[int(a.centroid[1]), int(a.centroid[0])])
        other = np.count_nonzero(inside) - own
        between = max(len(inside) - a.area - b.area, 1)
        if other < 0.5 * between:
            break
        x, y, w, h = cv2.boundingRect(hull.astype(np.float32))
        total = a.area + b.area
        centroid = (
            (a.centroid[0] * a.area + b.centroid[0] * b.area) / total,
            (a.centroid[1] * a.area + b.centroid[1] * b.area) / total,
        )
        joined = Blob(a.color, total, (x, y, w, h), centroid, hull.astype(np.float64))
        count[id(joined)] = count.pop(id(a)) + count.pop(id(b))
        out = [o for k, o in enumerate(out) if k not in (i, j)] + [joined]
        out.sort(key=lambda o: -o.area)
    for o in out:
        if count.get(id(o), 1) > 1:
            pieces[id(o)] = count[id(o)]
    return out


def _coloured_darks(
    found: dict[str, list[Blob]],
    palette: Palette,
    src: Image,
    origin: tuple[int, int],
    classes: Image,
) -> list[Blob]:
    """Take out dark blobs whose mean colour is not grey: a dark material's shaded face."""
    out: list[Blob] = []
    for c in palette:
        if c.achromatic != "dark" or c.name not in found:
            continue
        index = palette.index(c.name)
        keep: list[Blob] = []
        for b in found[c.name]:
            x, y, w, h = b.bbox
            # The blob's own pixels, not its hull: the hull of a partly hidden black part
            # takes in the coloured part in front of it.
            mask = np.zeros((h, w), np.uint8)
            hull = np.rint(b.hull - (x, y)).astype(np.int32)
            cv2.fillConvexPoly(mask, hull, 1)
            mask &= (classes[y : y + h, x : x + w] == index).view(np.uint8)
            x, y = x - origin[0], y - origin[1]
            sub = src[y : y + h, x : x + w]
            if sub.shape[:2] != mask.shape:
                keep.append(b)
                continue
            mean = np.asarray(cv2.mean(sub, mask)[:3])
            sat = (mean.max() - mean.min()) / max(float(mean.max()), 1.0)
            if sat > DARK_MAX_SATURATION and b.area >= 12:
                out.append(
                    replace(
                        b, why=f"dark but not grey (mean saturation {sat:.2f}): another material"
                    )
                )
            else:
                keep.append(b)
        found[c.name] = keep
    return out


DARK_MAX_SATURATION = 0.3
"""A dark blob whose mean colour is more saturated than this is not a black part."""


def _trusted_bodies(core: Image, hsv: Image, loose: Image, palette: Palette) -> Image:
    """The core mask without the bodies beside a look-alike that no pixel vouches for.

    A part's shaded face is dark, so its saturation is noisy, but it joins the part's lit
    face. A look-alike's shaded face (an olive box beside a yellow part) may read as
    saturated as a part, and so may the dark, two-pixel strip of a box's side seen edge
    on (JPEG's coarse chroma overshoots there); but no pixel of them is both
    trustworthy (:meth:`Palette.trusted_core`) and 2 px inside a body. Such a body is
    dropped when it lies beside a look-alike's own body (coloured, not saturated, and
    more than a rim); elsewhere (a small part far off) it stays.
    """
    grey = np.asarray(palette.achromatic_mask(loose), np.uint8)
    # Achromatic bodies are judged by value, not saturation, and kept whole; they must
    # not vouch for a chromatic one.
    chromatic = cv2.bitwise_and(core, cv2.bitwise_not(grey))
    if cv2.countNonZero(chromatic) == 0:
        return core
    # Only the chromatic bodies' box matters, with the reach of the 5×5 open and dilate
    # below (6 px) around it: the same masks there as over the whole image, for less.
    x, y, w, h = cv2.boundingRect(chromatic)
    x0, y0 = max(x - _REACH, 0), max(y - _REACH, 0)
    x1, y1 = min(x + w + _REACH, core.shape[1]), min(y + h + _REACH, core.shape[0])
    box = (slice(y0, y1), slice(x0, x1))
    chromatic, loose_b, core_b, grey = chromatic[box], loose[box], core[box], grey[box]
    n, found = cv2.connectedComponents(chromatic, connectivity=8)
    # A look-alike's own body beside a component: pale pixels more than a rim (a 5×5
    # opening removes a part's anti-aliased edge), within 2 px.
    pale = cv2.bitwise_and(_cv.compare(loose_b, 0, cv2.CMP_GT), cv2.bitwise_not(core_b))
    pale = cv2.bitwise_and(pale, cv2.bitwise_not(grey))
    near = cv2.dilate(cv2.morphologyEx(pale, cv2.MORPH_OPEN, _KERNEL5), _KERNEL5)
    if not cv2.countNonZero(cv2.bitwise_and(near, chromatic)):
        return core  # no look-alike beside any body: nothing to vouch for
    if n <= 256:
        # Few components (the usual case): 8-bit labels, so that OpenCV's histograms
        # and look-up tables do the counting.
        lab8 = np.asarray(found, np.int32).astype(np.uint8)

        def hist(mask: Any) -> npt.NDArray[np.float64]:
            h = cv2.calcHist([lab8], [0], mask, [256], [0, 256])
            return np.asarray(h, np.float64).ravel()[:n]

        size, beside = hist(chromatic), hist(cv2.bitwise_and(near, chromatic))
        drop = beside >= 0.3 * np.maximum(size, 1.0)
        drop[0] = False
        if not drop.any():
            return core
        # Trust is asked only of the bodies beside a look-alike, in their box (with the
        # 5×5 erosion's reach): the rest of the image cannot vouch for them.
        table = np.zeros(256, np.uint8)
        table[:n][drop] = 255
        bx, by, bw, bh = cv2.boundingRect(cv2.LUT(lab8, table))
        bx0, by0 = max(bx - 2, 0), max(by - 2, 0)
        bx1, by1 = min(bx + bw + 2, chromatic.shape[1]), min(by + bh + 2, chromatic.shape[0])
        sub = (slice(by0 + y0, by1 + y0), slice(bx0 + x0, bx1 + x0))
        inner = (slice(by0, by1), slice(bx0, bx1))
        trusted = cv2.erode(palette.trusted_core(hsv[sub], loose[sub], core[sub]), _KERNEL5)
        h_t = cv2.calcHist([np.ascontiguousarray(lab8[inner])], [0], trusted, [256], [0, 256])
        drop &= ~(np.asarray(h_t, np.float64).ravel()[:n] > 0)
        if not drop.any():
            return core
        table[:n][~drop] = 0
        out = np.array(core, np.uint8)
        out[box] = cv2.bitwise_and(core_b, cv2.bitwise_not(cv2.LUT(lab8, table)))
        return out
    trusted = cv2.erode(palette.trusted_core(hsv[box], loose_b, core_b), _KERNEL5)
    labels = np.asarray(found, np.int32)
    vouched = np.zeros(n, bool)
    vouched[labels[np.asarray(trusted) > 0]] = True
    counts = np.bincount(labels.ravel(), minlength=n)
    close = np.bincount(labels[np.asarray(cv2.bitwise_and(near, chromatic)) > 0], minlength=n)
    drop = ~vouched & (close >= 0.3 * np.maximum(counts, 1))
    drop[0] = False
    out = np.array(core, np.uint8)
    out[box] = np.where(drop[labels], 0, core_b)
    return out


_REACH = 8
"""Pixels around the chromatic bodies' box that :func:`_trusted_bodies` looks at (≥ 6)."""


def _unmix_edges(cls: Image, core: Image, src: Image, palette: Palette, passes: int = 2) -> None:
    """Unclass (in place) a chromatic part's outline pixels less than half covered by it.

    An outline pixel mixes the part with what lies beyond (the table, a shadow, a
    look-alike box): its colour is ``a P + (1 - a) B`` for the body's colour ``P`` and
    the background's ``B`` nearby (means over 7×7 of the body and of the unclassed
    pixels). The part covers the pixel when ``a ≥ 1/2``. Keeping every coloured pixel
    down to ``min_saturation`` (about a third covered, and less beside a saturated
    look-alike) grew outlines by a pixel or more on some sides only, which an oblique
    view turns into millimetres. Two passes peel the two pixels blur and JPEG mix.
    """
    grey = np.asarray(palette.achromatic_mask(cls), np.uint8)
    coloured = cv2.bitwise_and(_cv.compare(cls, 0, cv2.CMP_GT), cv2.bitwise_not(grey))
    if cv2.countNonZero(coloured) == 0:
        return
    x, y, w, h = cv2.boundingRect(coloured)
    x0, y0 = max(x - 4, 0), max(y - 4, 0)
    x1, y1 = min(x + w + 4, cls.shape[1]), min(y + h + 4, cls.shape[0])
    view = cls[y0:y1, x0:x1]
    img = src[y0:y1, x0:x1]
    g = grey[y0:y1, x0:x1]
    body = cv2.bitwise_and(core[y0:y1, x0:x1], cv2.bitwise_not(g))
    other = cv2.bitwise_or(_cv.compare(view, 0, cv2.CMP_EQ), g)
    # Sums over 7×7 (exact in 16 bits), divided only at the outline pixels below.
    k = (7, 7)

    def sums(mask: Any) -> tuple[Any, Any]:
        colour = cv2.boxFilter(cv2.bitwise_and(img, img, mask=mask), cv2.CV_16U, k, normalize=False)
        count = cv2.boxFilter((mask > 0).view(np.uint8), cv2.CV_16U, k, normalize=False)
        return colour, count

    pb, wb = sums(body)
    po, wo = sums(other)
    # Which pixels' mixtures can be measured does not change between passes.
    measurable = cv2.bitwise_and(_cv.compare(wb, 3, cv2.CMP_GE), _cv.compare(wo, 3, cv2.CMP_GE))
    measurable = cv2.bitwise_and(measurable, cv2.bitwise_not(g))
    # Flat views of the sums (new, contiguous arrays) gather faster than 2-D indexing.
    pbf, pof, wbf, wof = pb.reshape(-1, 3), po.reshape(-1, 3), wb.ravel(), wo.ravel()
    cols = view.shape[1]
    for _ in range(passes):
        # The outline: coloured pixels with a pixel of another class beside them.
        edge = _cv.compare(cv2.erode(view, _KERNEL), cv2.dilate(view, _KERNEL), cv2.CMP_NE)
        edge = cv2.bitwise_and(cv2.bitwise_and(edge, measurable), _cv.compare(view, 0, cv2.CMP_GT))
        at = np.flatnonzero(edge)
        if not len(at):
            return
        part = pbf[at] / wbf[at][:, None].astype(np.float64)
        back = pof[at] / wof[at][:, None].astype(np.float64)
        d = part - back
        dd = (d * d).sum(axis=1)
        ys, xs = np.divmod(at, cols)
        a = ((img[ys, xs] - back) * d).sum(axis=1) / np.maximum(dd, 1e-6)
        # Only where the part and what lies beyond differ clearly (20 levels) is the
        # mixture measurable.
        drop = (dd > 400.0) & (a < 0.5)
        view[ys[drop], xs[drop]] = 0


def _with_cores(loose: Image, core: Image, palette: Palette) -> Image:
    """The colour classes of part bodies and the edges next to them.

    A part's body is saturated (``core``); its anti-aliased edges and shaded faces may
    be less so and, mixed with the table, take a neighbouring hue (a red part's edge
    reads orange). Every coloured pixel within 2 px of a body keeps its class when that
    body has it, takes the body's class when only one body is near and the two hues are
    neighbours, and is dropped otherwise: what is coloured but far from any body is a
    look-alike. A white part's shaded faces are far from its lit top: they count when
    connected to it.
    """
    solid = cv2.morphologyEx(core, cv2.MORPH_OPEN, _KERNEL)
    core_cls = cv2.bitwise_and(loose, loose, mask=solid)
    hi = cv2.dilate(core_cls, _KERNEL5)
    lo = cv2.erode(cv2.bitwise_or(core_cls, cv2.bitwise_not(solid)), _KERNEL5)
    coloured = _cv.compare(loose, 0, cv2.CMP_GT)
    same = cv2.bitwise_or(_cv.compare(loose, hi, cv2.CMP_EQ), _cv.compare(loose, lo, cv2.CMP_EQ))
    same = cv2.bitwise_and(same, coloured)
    cls = cv2.bitwise_and(loose, loose, mask=same)
    retake = cv2.bitwise_and(coloured, cv2.bitwise_not(same))
    retake = cv2.bitwise_and(retake, _cv.compare(hi, lo, cv2.CMP_EQ))
    retake = cv2.bitwise_and(retake, _cv.compare(hi, 0, cv2.CMP_GT))
    out = np.asarray(cls, np.uint8)
    found = cv2.findNonZero(retake)
    if found is not None:
        xs, ys = found.reshape(-1, 2).T
        hi_u8 = np.asarray(hi, np.uint8)
        near = palette.adjacent[loose[ys, xs], hi_u8[ys, xs]]
        out[ys[near], xs[near]] = hi_u8[ys[near], xs[near]]
    light = palette.light_index()
    if light:
        mask = _cv.compare(loose, light, cv2.CMP_EQ)
        if cv2.countNonZero(mask):
            x, y, w, h = cv2.boundingRect(mask)
            sub = mask[y : y + h, x : x + w]
            view = out[y : y + h, x : x + w]
            if _paint_lit(sub, solid[y : y + h, x : x + w], view, light):
                return out
            n, labels = cv2.connectedComponents(sub, connectivity=8, ltype=cv2.CV_16U)
            if 1 < n <= 256:
                # Few regions (the usual case): which are lit by a histogram, painted by a
                # look-up table; the same as the general path below, five times faster.
                small = labels.astype(np.uint8)
                hist = cv2.calcHist([small], [0], solid[y : y + h, x : x + w], [256], [0, 256])
                lut = np.where(hist.ravel() > 0, 255, 0).astype(np.uint8)
                lut[0] = 0
                np.copyto(view, np.uint8(light), where=cv2.LUT(small, lut) > 0)
            elif n > 256:
                lit = np.bincount(labels[solid[y : y + h, x : x + w] > 0], minlength=n) > 0
                lit[0] = False
                view[lit[labels]] = light
    return out


def _paint_lit(mask: Any, solid: Any, view: Image, light: int, most: int = 16) -> bool:
    """Paint (in place) ``light`` on the regions of ``mask`` that hold a ``solid`` pixel.

    A flood fill from each lit region's first solid pixel: the same regions as
    labelling every region of ``mask``, without labelling the thousands of lone bright
    specks a hostile frame has. False (nothing painted) past ``most`` lit regions.
    """
    seeds: Any = cv2.findNonZero(cv2.bitwise_and(mask, solid))
    if seeds is None:
        return True
    pts = np.asarray(seeds, np.intp).reshape(-1, 2)
    fill = np.array(mask, np.uint8)
    for _ in range(most):
        cv2.floodFill(fill, None, (int(pts[0, 0]), int(pts[0, 1])), 128, 0, 0, 8)
        pts = pts[fill[pts[:, 1], pts[:, 0]] == 255]
        if not len(pts):
            np.copyto(view, np.uint8(light), where=fill == 128)
            return True
    return False


def _hidden_direction(
    blob: Blob,
    found: dict[str, list[Blob]],
    calibration: Calibration,
    z: float,
    centre: tuple[float, float],
    camera: bool = True,
) -> tuple[float, float] | None:
    """Unit table direction from the part towards what hides it: a touching blob, else
    the camera (``None`` instead with ``camera=False``)."""
    bx, by, bw, bh = blob.bbox
    best: tuple[float, Blob] | None = None
    for blobs in found.values():
        for other in blobs:
            if other is blob or other.area < 4 * 12:
                continue
            ox, oy, ow, oh = other.bbox
            if ox > bx + bw + 2 or bx > ox + ow + 2 or oy > by + bh + 2 or by > oy + oh + 2:
                continue
            # Touching in the image: a corner of either hull within a few pixels of (or
            # inside) the other.
            gap = min(_hull_gap(other.hull, blob.hull), _hull_gap(blob.hull, other.hull))
            if gap <= 3.0 and (best is None or other.area > best[1].area):
                best = (gap, other)
    if best is not None:
        # Towards where the nearer part touches this one (its contact with this blob,
        # mapped through this part's base plane; a tall occluder's centroid is far off).
        corners = best[1].hull
        d = np.linalg.norm(corners[:, None, :] - blob.hull[None, :, :], axis=2)
        contact = corners[d.min(axis=1) <= d.min() + 2.0].mean(axis=0)
        mine = np.asarray(blob.centroid)
        step = (contact - mine) / max(float(np.linalg.norm(contact - mine)), 1e-9)
        ends = calibration.to_plane([mine, mine + 5.0 * step], z)
        v = ends[1] - ends[0]
        n = float(np.linalg.norm(v))
        return (0.0, 0.0) if n < 1e-9 else (float(v[0] / n), float(v[1] / n))
    elif not camera:
        return None
    else:
        c = calibration.centre
        target = np.array([c[0], c[1]])
    v = np.asarray(target, np.float64) - np.asarray(centre, np.float64)
    n = float(np.linalg.norm(v))
    return (0.0, 0.0) if n < 1e-9 else (float(v[0] / n), float(v[1] / n))


WORN_PX = 4.0
"""A footprint this many pixels short along the line of sight, with nothing touching it, has
worn ends rather than a hidden side."""


def _towards_camera(
    calibration: Calibration,
    centre: tuple[float, float],
    z: float,
    seen: tuple[float, float],
    want: tuple[float, float],
) -> tuple[float, float]:
    """Unit direction towards the camera's foot, or none when the shortfall is worn ends."""
    c = calibration.centre
    v = np.array([c[0] - centre[0], c[1] - centre[1]])
    v /= max(float(np.linalg.norm(v)), 1e-9)
    ends = calibration.project([(centre[0], centre[1], z), (centre[0] + v[0], centre[1] + v[1], z)])
    mm_px = 1.0 / max(float(np.linalg.norm(ends[1] - ends[0])), 1e-9)
    short = max(want[0] - seen[0], want[1] - seen[1])
    if short <= WORN_PX * mm_px:
        return (0.0, 0.0)
    return (float(v[0]), float(v[1]))


def _tops_on_table(
    blobs: Sequence[Blob], tops: Sequence[float], calibration: Calibration, layout: Layout
) -> list[bool]:
    """Per blob, whether it, seen as the top face of a part ``top`` mm high, lies on the
    table (for any of ``tops``)."""
    if not blobs:
        return []
    w, d = layout.table_size
    on = np.zeros(len(blobs), bool)
    centroids = [b.centroid for b in blobs]
    for z in tops:
        xy = calibration.to_plane(centroids, z)
        on |= (np.abs(xy[:, 0]) <= w / 2) & (xy[:, 1] >= 0.0) & (xy[:, 1] <= d)
    return [bool(v) for v in on]


def _hull_gap(a: FloatArray, b: FloatArray) -> float:
    """The smallest distance from a corner of ``a`` to polygon ``b`` (0 inside it)."""
    poly = b.astype(np.float32).reshape(-1, 1, 2)
    d = [cv2.pointPolygonTest(poly, (float(x), float(y)), True) for x, y in a]
    return max(0.0, -max(d))


def _short(seen: tuple[float, float], want: tuple[float, float]) -> bool:
    """Whether a measured footprint side is shorter than described beyond the fit."""
    return any(
        full - got > max(FIT_MM, FIT_RATIO * full) for got, full in zip(seen, want, strict=True)
    )


def _complete(
    centre: tuple[float, float],
    yaw: float,
    seen: tuple[float, float],
    want: tuple[float, float],
    away: tuple[float, float],
    poly: npt.NDArray[Any],
) -> tuple[tuple[float, float], float, float, bool]:
    """The centre and size of a partly hidden footprint, kept on its visible sides."""
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    axes = (np.array([c, s]), np.array([-s, c]))
    rel = np.asarray(poly, np.float64).reshape(-1, 2)
    cx, cy = centre
    new = np.array([cx, cy])
    sizes = []
    sure = True
    for axis, got, full in zip(axes, seen, want, strict=True):
        proj = rel @ axis
        lo, hi = float(proj.min()), float(proj.max())
        if abs(got - full) <= max(FIT_MM, FIT_RATIO * full):
            sizes.append(got)
            continue
        if got > full:
            # Longer than described is no hiding: an outline grown at its edges (blur, a
            # darker neighbour) grows both sides alike, so its middle stays.
            sizes.append(full)
            continue
        toward = float(axis @ np.asarray(away))
        if abs(toward) < 0.3:
            sure = False
            mid = (lo + hi) / 2.0
        elif toward > 0:
            mid = lo + full / 2.0  # the hidden side is +axis: keep the low side
        else:
            mid = hi - full / 2.0
        cur = float(new @ axis)
        new = new + axis * (mid - cur)
        sizes.append(full)
    return (float(new[0]), float(new[1])), sizes[0], sizes[1], sure


def _blobs(
    classes: Image,
    window: tuple[int, int, int, int],
    names: Sequence[str],
    noise: int,
    seed: npt.NDArray[np.uint8] | None = None,
) -> dict[str, list[Blob]]:
    """Every colour's blobs: one connected region of one colour each, each traced once."""
    wx0, wy0, wx1, wy1 = window
    view = classes[wy0:wy1, wx0:wx1]
    coloured = cv2.threshold(view, 0, 255, cv2.THRESH_BINARY)[1]
    # Regions of "any colour" first: outer contours never nest, so each pixel belongs to
    # exactly one filled region and a part reaching into a neighbour's box is never traced
    # again, clipped, there.
    regions, _ = cv2.findContours(coloured, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out: dict[str, list[Blob]] = {}
    for region in regions:
        x, y, w, h = cv2.boundingRect(region)
        if w * h < noise or cv2.contourArea(region) + cv2.arcLength(region, True) < noise:
            continue
        own = np.zeros((h, w), np.uint8)
        cv2.drawContours(own, [region - (x, y)], -1, 1, -1)
        grounded = seed is None or bool(
            cv2.countNonZero(cv2.bitwise_and(seed[y : y + h, x : x + w], own))
        )
        roi = cv2.bitwise_and(view[y : y + h, x : x + w], view[y : y + h, x : x + w], mask=own)
        counts = np.bincount(roi.ravel(), minlength=len(names) + 1)
        for idx in np.nonzero(counts[1:] >= noise)[0]:
            mask = (roi == idx + 1).view(np.uint8)
            contours, _ = cv2.findContours(
                mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(x + wx0, y + wy0)
            )
            for c in contours:
                blob = _blob(names[int(idx)], c, noise, grounded)
                if blob is not None:
                    out.setdefault(blob.color, []).append(blob)
    for blobs in out.values():
        blobs.sort(key=lambda b: -b.area)
    return out


def _blob(
    color: str, contour: npt.NDArray[np.int32], noise: int, grounded: bool = True
) -> Blob | None:
    # A blob's pixel count is its contour's area plus half its perimeter (the contour
    # runs through the boundary pixels' centres).
    area = round(cv2.contourArea(contour) + cv2.arcLength(contour, True) / 2.0 + 1.0)
    if area < noise:
        return None
    x, y, w, h = (int(v) for v in cv2.boundingRect(contour))
    m = cv2.moments(contour)
    if m["m00"] > 0:
        centroid = (m["m10"] / m["m00"], m["m01"] / m["m00"])
    else:
        centroid = (x + (w - 1) / 2.0, y + (h - 1) / 2.0)
    hull = cv2.convexHull(contour).reshape(-1, 2).astype(np.float64)
    return Blob(color, area, (x, y, w, h), centroid, hull, grounded=grounded)


def _drop_bores(found: dict[str, list[Blob]], palette: Palette, classes: Image) -> list[Blob]:
    """Take out dark blobs ringed by another colour's blob: bores and rings' holes."""
    dark = [(c.name, palette.index(c.name)) for c in palette if c.achromatic == "dark"]
    dropped: list[Blob] = []
    rows, cols = classes.shape[:2]
    for name, index in dark:
        keep: list[Blob] = []
        for b in found.get(name, []):
            x, y, w, h = b.bbox
            x0, y0, x1, y1 = (
                max(x - 3, 0),
                max(y - 3, 0),
                min(x + w + 3, cols),
                min(y + h + 3, rows),
            )
            mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
            cv2.fillConvexPoly(mask, np.rint(b.hull - (x0, y0)).astype(np.int32), 1)
            ring = (cv2.dilate(mask, _KERNEL5) > 0) & (mask == 0)
            around = classes[y0:y1, x0:x1][ring]
            around = around[around != index]
            counts = np.bincount(around, minlength=len(palette) + 1)
            counts[0] = 0
            inside = ring.sum() > 0 and counts.max() >= 0.6 * ring.sum()
            (dropped if inside else keep).append(b)
        if name in found:
            found[name] = keep
    return dropped


def _table_polygon(
    calibration: Calibration, layout: Layout, window: tuple[int, int, int, int], inset: float
) -> npt.NDArray[np.uint8] | None:
    """Window mask of the table top, shrunk by ``inset`` mm (grown when negative)."""
    x0, y0, x1, y1 = window
    w, d = layout.table_size
    t = np.linspace(0.0, 1.0, 12)
    xa, xb, ya, yb = -w / 2 + inset, w / 2 - inset, inset, d - inset
    edge = np.concatenate(
        [
            np.column_stack([xa + (xb - xa) * t, np.full_like(t, ya)]),
            np.column_stack([np.full_like(t, xb), ya + (yb - ya) * t]),
            np.column_stack([xb - (xb - xa) * t, np.full_like(t, yb)]),
            np.column_stack([np.full_like(t, xa), yb - (yb - ya) * t]),
        ]
    )
    pts = np.column_stack([edge, np.zeros(len(edge))])
    cam = pts @ calibration.rotation.T + calibration.translation
    if np.any(cam[:, 2] <= 1.0):
        return None
    uv = calibration.project(pts) - (x0, y0)
    table = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.fillPoly(table, [np.rint(uv).astype(np.int32).reshape(-1, 1, 2)], 255)
    return table


def _table_masks(
    calibration: Calibration, layout: Layout, window: tuple[int, int, int, int]
) -> tuple[npt.NDArray[np.uint8] | None, npt.NDArray[np.uint8] | None]:
    """Window masks of the table top (off the fiducials) and of the fiducials."""
    x0, y0, _x1, _y1 = window
    table = _table_polygon(calibration, layout, window, 4.0)
    if table is None:
        return None, None
    if not calibration.fiducials:
        return table, None
    fid = np.zeros_like(table)
    for f in calibration.fiducials:
        # The black square and its white border (a quarter of the side all round), and a
        # little more for blur.
        grown = type(f)(f.id, f.center, f.size * 1.7, f.yaw)
        quad = calibration.project(grown.corners()) - (x0, y0)
        cv2.fillConvexPoly(fid, np.rint(quad).astype(np.int32).reshape(-1, 1, 2), 255)
    table[fid > 0] = 0
    return table, fid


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
    bores: Sequence[Blob] = (),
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


_KERNEL = np.ones((3, 3), np.uint8)
_KERNEL5 = np.ones((5, 5), np.uint8)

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
