"""Named colours, chromatic and achromatic, for finding parts by colour in a camera image.

Hues follow OpenCV's 8-bit convention (0–179, red wraps around 0).

A *chromatic* colour is one or more hue intervals plus a floor on saturation
and value. Two saturation levels matter: ``min_saturation`` is the floor a
pixel needs to count at all (low, so anti-aliased edges and shaded side faces
still count), ``core_saturation`` the level a blob's body must reach. A
look-alike material — a brown cardboard box beside an orange part: the same
hue, much less saturated — has no core and is reported as a look-alike blob,
never as the part. Both floors are raised to stay clear of the table's own
saturation (``table_margin`` above it), so a tinted table is never a part.

An *achromatic* colour (``"achromatic": "light"`` or ``"dark"``) has no hue
and is judged against the table's own saturation and value, measured in
every image:

* light (white): a pixel whose saturation is at most ``saturation_ratio``
  times the table's and whose value is at least ``min_value_ratio`` times the
  table's (a white part's shaded faces on a tinted table), or any pixel of at
  most ``max_saturation`` brighter than ``value_ratio`` times the table (a
  white top face on a neutral table);
* dark (black): a pixel darker than ``value_ratio`` times the table and, in
  the smoothed image, no more saturated than ``max_saturation`` (a dark blue
  bore or the shaded face of a brown box is dark but not grey). Shadows on
  the table keep about half the table's light, so they stay above it.

Hue intervals of different colours must not overlap and there is at most one
light and one dark colour, so every pixel belongs to at most one colour.

A palette reads from and writes to JSON::

    {"format": "vrteach-palette/1",
     "colors": {"red": {"hue": [[0, 9], [170, 179]], "min_saturation": 90, "min_value": 35},
                "white": {"achromatic": "light"}, "black": {"achromatic": "dark"}, …}}
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.errors import TaskError

_cv: Any = cv2  # OpenCV's stubs do not admit scalar operands

FORMAT = "vrteach-palette/1"

NEUTRAL_TABLE = (16.0, 155.0)
"""(saturation, value) assumed for the table when it cannot be measured."""


@dataclass(frozen=True, slots=True)
class ColorRange:
    """One named colour: hue intervals and saturation/value floors, or an achromatic band."""

    name: str
    hue: tuple[tuple[int, int], ...]
    min_saturation: int = 90
    min_value: int = 35
    max_value: int = 255
    display: tuple[int, int, int] = (255, 255, 255)
    """BGR colour used to draw this colour's mask and labels in overlays."""
    core_saturation: int = 165
    """A chromatic blob must have pixels at least this saturated (look-alikes have none)."""
    achromatic: str | None = None
    """``None`` (chromatic), ``"light"`` (white) or ``"dark"`` (black)."""
    value_ratio: float = 0.0
    """Light: bright-rule floor; dark: ceiling; both times the table's value."""
    max_saturation: int = 255
    """Light, bright rule: the saturation ceiling."""
    saturation_ratio: float = 0.0
    """Light, tinted-table rule: saturation at most this times the table's (0 = off)."""
    min_value_ratio: float = 0.0
    """Light, tinted-table rule: value at least this times the table's."""

    def to_json(self) -> dict[str, object]:
        """The colour as a JSON-ready mapping."""
        if self.achromatic is not None:
            return {
                "achromatic": self.achromatic,
                "value_ratio": self.value_ratio,
                "max_saturation": self.max_saturation,
                "saturation_ratio": self.saturation_ratio,
                "min_value_ratio": self.min_value_ratio,
                "display": list(self.display),
            }
        return {
            "hue": [list(h) for h in self.hue],
            "min_saturation": self.min_saturation,
            "core_saturation": self.core_saturation,
            "min_value": self.min_value,
            "max_value": self.max_value,
            "display": list(self.display),
        }


def white(name: str = "white", display: tuple[int, int, int] = (255, 255, 255)) -> ColorRange:
    """The default light achromatic colour."""
    return ColorRange(
        name,
        (),
        display=display,
        achromatic="light",
        value_ratio=1.18,
        max_saturation=40,
        saturation_ratio=0.45,
        min_value_ratio=0.4,
    )


def black(name: str = "black", display: tuple[int, int, int] = (90, 90, 90)) -> ColorRange:
    """The default dark achromatic colour."""
    return ColorRange(
        name, (), display=display, achromatic="dark", value_ratio=0.33, max_saturation=120
    )


class Palette:
    """An ordered set of named colours with non-overlapping hue intervals."""

    table_margin: float = 20.0
    """Chromatic floors stay this far above the table's saturation (a tinted table)."""

    pale_core_ratio: float = 1.13
    """On a tinted table, a light pixel this much brighter than the table (and unsaturated)
    can be a white part's body (:meth:`core`)."""

    dark_noise: float = 5.0
    """Grey levels of noise assumed in ``max - min`` when judging a dark pixel's saturation
    (:meth:`trusted_core`)."""

    def __init__(self, colors: Iterable[ColorRange]) -> None:
        self._colors: dict[str, ColorRange] = {}
        owner = [""] * 180
        kinds: dict[str, str] = {}
        for color in colors:
            key = color.name.lower()
            if key in self._colors:
                raise TaskError(f"palette: colour {key!r} is defined twice", code="palette/twice")
            if color.achromatic is not None:
                if color.achromatic not in ("light", "dark"):
                    raise TaskError(
                        f'palette: colour {key!r}: \'achromatic\' is "light" or "dark", '
                        f"not {color.achromatic!r}",
                        code="palette/achromatic",
                    )
                if color.achromatic in kinds:
                    raise TaskError(
                        f"palette: colours {kinds[color.achromatic]!r} and {key!r} are both "
                        f"{color.achromatic} achromatic colours",
                        code="palette/overlap",
                    )
                kinds[color.achromatic] = key
            for lo, hi in color.hue:
                if not (0 <= lo <= hi <= 179):
                    raise TaskError(
                        f"palette: colour {key!r} has hue interval [{lo}, {hi}] outside 0..179",
                        code="palette/hue",
                    )
                for h in range(lo, hi + 1):
                    if owner[h]:
                        raise TaskError(
                            f"palette: colours {owner[h]!r} and {key!r} overlap at hue {h}",
                            code="palette/overlap",
                            hint="hue intervals of different colours must be disjoint",
                        )
                    owner[h] = key
            self._colors[key] = color
        self._names = list(self._colors)
        # Index 0 means "no colour"; colour i (1-based) owns the hues in lut[hue] == i.
        lut = np.zeros(256, np.uint8)
        for h, name in enumerate(owner):
            if name:
                lut[h] = self._names.index(name) + 1
        self.hue_lut: npt.NDArray[np.uint8] = lut
        # adjacent[a, b]: colours a and b have touching hue intervals (an edge of one,
        # mixed with the table, may read as the other).
        self.adjacent = np.zeros((256, 256), bool)
        for i, name in enumerate(self._names, start=1):
            for h in range(180):
                if owner[h] == name:
                    for n in (owner[(h + 1) % 180], owner[(h - 1) % 180]):
                        if n and n != name:
                            self.adjacent[i, self._names.index(n) + 1] = True
        self._core_lut = np.zeros(256, np.uint8)
        for i, c in enumerate(self._colors.values(), start=1):
            self._core_lut[i] = 0 if c.achromatic else c.core_saturation
        self._achromatic_lut = np.zeros(256, np.uint8)
        for i, c in enumerate(self._colors.values(), start=1):
            self._achromatic_lut[i] = 255 if c.achromatic else 0
        values = np.maximum(np.arange(256, dtype=np.float64), 1.0)
        self._noise_lut = np.minimum(np.rint(255.0 * self.dark_noise / values), 255).astype(
            np.uint8
        )

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name.lower() in self._colors

    def __iter__(self) -> Iterator[ColorRange]:
        return iter(self._colors.values())

    def __len__(self) -> int:
        return len(self._colors)

    @property
    def names(self) -> list[str]:
        """The colour names, in palette order."""
        return list(self._names)

    def index(self, name: str) -> int:
        """The 1-based class index of a colour (its value in :meth:`classify`'s output)."""
        return self._names.index(name.lower()) + 1

    def get(self, name: str) -> ColorRange:
        """The colour called ``name`` (case-insensitive); ``TaskError`` when absent."""
        try:
            return self._colors[name.lower()]
        except KeyError:
            raise TaskError(
                f"colour {name.lower()!r} is not in the palette (it has: {', '.join(self._names)})",
                code="palette/unknown-color",
            ) from None

    def classify(
        self,
        hsv: npt.NDArray[np.uint8],
        table: tuple[float, float] | None = None,
        smooth: npt.NDArray[np.uint8] | None = None,
    ) -> npt.NDArray[np.uint8]:
        """Per-pixel colour index (0 = none) of an OpenCV HSV image.

        ``table`` is the table's (saturation, value) in this image; achromatic
        colours and the chromatic floors are judged against it. ``smooth`` is the
        HSV of the image smoothed (3×3): a single dark pixel's saturation is noise.
        """
        ts, tv = table or NEUTRAL_TABLE
        h, s, v = cv2.split(hsv)
        classes = np.asarray(cv2.LUT(h, self.hue_lut), np.uint8)
        s_floor = np.zeros(256, np.uint8)
        v_floor = np.zeros(256, np.uint8)
        v_ceil = np.full(256, 255, np.uint8)
        for i, c in enumerate(self._colors.values(), start=1):
            if c.achromatic is None:
                s_floor[i] = min(255, max(c.min_saturation, round(ts + self.table_margin)))
                v_floor[i], v_ceil[i] = c.min_value, c.max_value
        ok = np.asarray(_cv.compare(s, cv2.LUT(classes, s_floor), cv2.CMP_GE), np.uint8)
        ok &= np.asarray(_cv.compare(v, cv2.LUT(classes, v_floor), cv2.CMP_GE), np.uint8)
        if v_ceil.min() < 255:  # no colour has a ceiling by default: skip a full pass
            ok &= np.asarray(_cv.compare(v, cv2.LUT(classes, v_ceil), cv2.CMP_LE), np.uint8)
        classes &= ok
        achromatic = [(i, c) for i, c in enumerate(self._colors.values(), 1) if c.achromatic]
        if achromatic:
            # Single pixels' saturation is noisy on grey surfaces: judge a 3×3 mean.
            sm = cv2.blur(s, (3, 3)) if smooth is None else cv2.extractChannel(smooth, 1)
            free = _cv.compare(classes, 0, cv2.CMP_EQ)
            for i, c in achromatic:
                if c.achromatic == "dark":
                    # A deep black's ``max - min`` is mostly noise (a few levels of a value
                    # of ten read as full saturation): allow ``dark_noise`` levels of chroma
                    # on top of the ratio, as a brown's shaded face still exceeds.
                    value = cv2.extractChannel(smooth, 2) if smooth is not None else v
                    limit = _cv.add(cv2.LUT(value, self._noise_lut), c.max_saturation)
                    grey = _cv.compare(sm, limit, cv2.CMP_LE)
                    sel = cv2.bitwise_and(_cv.compare(v, c.value_ratio * tv, cv2.CMP_LE), grey)
                else:
                    grey = _cv.compare(sm, c.max_saturation, cv2.CMP_LE)
                    sel = cv2.bitwise_and(_cv.compare(v, c.value_ratio * tv, cv2.CMP_GE), grey)
                    if c.saturation_ratio > 0 and ts * c.saturation_ratio >= 8.0:
                        pale = cv2.bitwise_and(
                            _cv.compare(sm, c.saturation_ratio * ts, cv2.CMP_LE),
                            _cv.compare(v, c.min_value_ratio * tv, cv2.CMP_GE),
                        )
                        sel = cv2.bitwise_or(sel, pale)
                sel = cv2.bitwise_and(sel, free)
                _cv.bitwise_or(classes, i, dst=classes, mask=sel)
                free = cv2.bitwise_and(free, cv2.bitwise_not(sel))
        return classes

    def core(
        self,
        hsv: npt.NDArray[np.uint8],
        classes: npt.NDArray[np.uint8],
        table: tuple[float, float] | None = None,
        smooth: npt.NDArray[np.uint8] | None = None,
    ) -> Any:
        """Mask (255 = yes) of the pixels that can be a part's body, not only its edge.

        Chromatic: at least ``core_saturation``; light: the bright rule (a lit white
        face, not a grey surface) or, on a tinted table, brighter than the table by
        :attr:`pale_core_ratio` and as unsaturated as the tinted-table rule asks (a white
        top on a pale table is only a little brighter than it); dark: every pixel of the
        colour. ``smooth`` is :meth:`classify`'s.
        """
        ts, tv = table or NEUTRAL_TABLE
        s = cv2.extractChannel(hsv, 1)
        ok = np.asarray(_cv.compare(s, cv2.LUT(classes, self._core_lut), cv2.CMP_GE), np.uint8)
        ok &= np.asarray(_cv.compare(classes, 0, cv2.CMP_GT), np.uint8)
        for i, c in enumerate(self._colors.values(), start=1):
            if c.achromatic == "light":
                v = cv2.extractChannel(hsv, 2)
                sel = _cv.compare(classes, i, cv2.CMP_EQ)
                dim = cv2.bitwise_and(sel, _cv.compare(v, c.value_ratio * tv, cv2.CMP_LT))
                if smooth is not None and c.saturation_ratio > 0 and ts * c.saturation_ratio >= 8:
                    sm = cv2.extractChannel(smooth, 1)
                    pale = cv2.bitwise_and(
                        _cv.compare(v, self.pale_core_ratio * tv, cv2.CMP_GE),
                        _cv.compare(sm, c.saturation_ratio * ts, cv2.CMP_LE),
                    )
                    dim = cv2.bitwise_and(dim, cv2.bitwise_not(pale))
                ok = np.asarray(cv2.bitwise_and(ok, cv2.bitwise_not(dim)), np.uint8)
        return ok

    def trusted_core(
        self,
        hsv: npt.NDArray[np.uint8],
        classes: npt.NDArray[np.uint8],
        core: npt.NDArray[np.uint8],
    ) -> Any:
        """The part of a :meth:`core` mask whose saturation is trustworthy (255 = yes).

        A dark pixel's saturation is inflated by sensor noise and JPEG's coarse chroma
        (a grey level or two of ``max - min`` is a large fraction of a small ``max``):
        the shaded face of an olive box reads as saturated as a yellow part's. A
        chromatic core pixel is trusted only when it clears its colour's
        ``core_saturation`` by ``255 * dark_noise / value`` as well; achromatic ones
        always are (the whole mask of an achromatic colour is 255).
        """
        s, v = cv2.extractChannel(hsv, 1), cv2.extractChannel(hsv, 2)
        need = cv2.add(cv2.LUT(v, self._noise_lut), cv2.LUT(classes, self._core_lut))
        ok = np.asarray(_cv.compare(s, need, cv2.CMP_GE), np.uint8)
        return cv2.bitwise_and(cv2.bitwise_or(ok, cv2.LUT(classes, self._achromatic_lut)), core)

    def achromatic_mask(self, classes: npt.NDArray[np.uint8]) -> Any:
        """Mask (255 = yes) of the pixels classified as an achromatic colour."""
        return cv2.LUT(classes, self._achromatic_lut)

    def light_index(self) -> int:
        """The class index of the light achromatic colour (0 when there is none)."""
        for i, c in enumerate(self._colors.values(), start=1):
            if c.achromatic == "light":
                return i
        return 0

    def to_json(self) -> dict[str, object]:
        """The palette as a JSON-ready mapping."""
        return {"format": FORMAT, "colors": {c.name: c.to_json() for c in self}}

    @classmethod
    def from_json(cls, data: Mapping[str, object]) -> Palette:
        """A palette from :meth:`to_json`'s mapping."""
        colors = data.get("colors")
        if data.get("format") != FORMAT or not isinstance(colors, Mapping):
            raise TaskError(
                f"not a palette: expected {{'format': {FORMAT!r}, 'colors': {{…}}}}",
                code="palette/format",
            )
        out = []
        for name, spec in colors.items():
            if not isinstance(spec, Mapping) or ("hue" not in spec and "achromatic" not in spec):
                raise TaskError(
                    f"palette colour {name!r} needs a 'hue' or 'achromatic'",
                    code="palette/format",
                )
            try:
                display = tuple(int(x) for x in spec.get("display", (255, 255, 255)))[:3]
                if "achromatic" in spec:
                    kind = str(spec["achromatic"])
                    base = white(str(name).lower()) if kind == "light" else black(str(name))
                    out.append(
                        ColorRange(
                            str(name).lower(),
                            (),
                            display=display,  # type: ignore[arg-type]
                            achromatic=kind,
                            value_ratio=float(spec.get("value_ratio", base.value_ratio)),
                            max_saturation=int(spec.get("max_saturation", base.max_saturation)),
                            saturation_ratio=float(
                                spec.get("saturation_ratio", base.saturation_ratio)
                            ),
                            min_value_ratio=float(
                                spec.get("min_value_ratio", base.min_value_ratio)
                            ),
                        )
                    )
                    continue
                hue = tuple((int(lo), int(hi)) for lo, hi in spec["hue"])
                out.append(
                    ColorRange(
                        str(name).lower(),
                        hue,
                        int(spec.get("min_saturation", 90)),
                        int(spec.get("min_value", 35)),
                        int(spec.get("max_value", 255)),
                        display,  # type: ignore[arg-type]
                        int(spec.get("core_saturation", 165)),
                    )
                )
            except (TypeError, ValueError) as exc:
                raise TaskError(f"palette colour {name!r}: {exc}", code="palette/format") from None
        return cls(out)

    @classmethod
    def load(cls, path: str | Path) -> Palette:
        """A palette from a JSON file."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise TaskError(f"{path}: cannot read palette: {exc}", code="palette/read") from None
        if not isinstance(data, Mapping):
            raise TaskError(f"{path}: not a palette", code="palette/format")
        return cls.from_json(data)

    def save(self, path: str | Path) -> None:
        """Write the palette as JSON."""
        Path(path).write_text(json.dumps(self.to_json(), indent=2) + "\n", encoding="utf-8")


def default_palette() -> Palette:
    """Eight chromatic colours for saturated plastic parts, plus white and black."""
    return Palette(
        [
            ColorRange("red", ((0, 6), (172, 179)), display=(0, 0, 255)),
            ColorRange("orange", ((7, 17),), display=(0, 128, 255)),
            ColorRange("yellow", ((18, 34),), display=(0, 230, 255)),
            ColorRange("green", ((35, 80),), display=(0, 200, 0)),
            ColorRange("cyan", ((81, 97),), display=(230, 230, 0)),
            ColorRange("blue", ((98, 128),), display=(255, 80, 0)),
            ColorRange("purple", ((129, 150),), display=(200, 0, 150)),
            ColorRange("magenta", ((151, 171),), display=(200, 0, 255)),
            white(),
            black(),
        ]
    )
