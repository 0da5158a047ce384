"""Named colours as HSV ranges, for finding parts by colour in a camera image.

Hues follow OpenCV's 8-bit convention (0–179, red wraps around 0). A colour
is one or more hue intervals plus a floor on saturation and value; the
floors are low on purpose so that a part's shaded side faces and shadowed
patches still count as its colour, while the grey table (low saturation)
never does. Hue intervals of different colours must not overlap, so every
pixel belongs to at most one colour and the whole image is classified with a
single look-up table.

A palette reads from and writes to JSON::

    {"format": "vrteach-palette/1",
     "colors": {"red": {"hue": [[0, 9], [170, 179]], "min_saturation": 90, "min_value": 35}, …}}
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.errors import TaskError

FORMAT = "vrteach-palette/1"


@dataclass(frozen=True, slots=True)
class ColorRange:
    """One named colour: hue intervals (inclusive, 0–179) and saturation/value floors."""

    name: str
    hue: tuple[tuple[int, int], ...]
    min_saturation: int = 90
    min_value: int = 35
    max_value: int = 255
    display: tuple[int, int, int] = (255, 255, 255)
    """BGR colour used to draw this colour's mask and labels in overlays."""

    def to_json(self) -> dict[str, object]:
        """The colour as a JSON-ready mapping."""
        return {
            "hue": [list(h) for h in self.hue],
            "min_saturation": self.min_saturation,
            "min_value": self.min_value,
            "max_value": self.max_value,
            "display": list(self.display),
        }


class Palette:
    """An ordered set of named colours with non-overlapping hue intervals."""

    def __init__(self, colors: Iterable[ColorRange]) -> None:
        self._colors: dict[str, ColorRange] = {}
        owner = [""] * 180
        for color in colors:
            key = color.name.lower()
            if key in self._colors:
                raise TaskError(f"palette: colour {key!r} is defined twice", code="palette/twice")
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

    def classify(self, hsv: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
        """Per-pixel colour index (0 = none) of an OpenCV HSV image."""

        classes = np.asarray(cv2.LUT(cv2.extractChannel(hsv, 0), self.hue_lut), np.uint8)
        floors = {(c.min_saturation, c.min_value, c.max_value) for c in self._colors.values()}
        if len(floors) == 1:
            # The usual case: one saturation/value window for every colour, one pass.
            ((smin, vmin, vmax),) = floors
            valid = cv2.inRange(hsv, (0, smin, vmin), (255, 255, vmax))
            return np.asarray(cv2.bitwise_and(classes, valid), np.uint8)
        s, v = cv2.extractChannel(hsv, 1), cv2.extractChannel(hsv, 2)
        s_floor = np.zeros(256, np.uint8)
        v_floor = np.zeros(256, np.uint8)
        v_ceil = np.full(256, 255, np.uint8)
        for i, c in enumerate(self._colors.values(), start=1):
            s_floor[i], v_floor[i], v_ceil[i] = c.min_saturation, c.min_value, c.max_value
        ok = (s >= cv2.LUT(classes, s_floor)) & (v >= cv2.LUT(classes, v_floor))
        ok &= v <= cv2.LUT(classes, v_ceil)
        classes[~ok] = 0
        return classes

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
            if not isinstance(spec, Mapping) or "hue" not in spec:
                raise TaskError(f"palette colour {name!r} needs a 'hue'", code="palette/format")
            try:
                hue = tuple((int(lo), int(hi)) for lo, hi in spec["hue"])
                out.append(
                    ColorRange(
                        str(name).lower(),
                        hue,
                        int(spec.get("min_saturation", 90)),
                        int(spec.get("min_value", 35)),
                        int(spec.get("max_value", 255)),
                        tuple(int(x) for x in spec.get("display", (255, 255, 255)))[:3],  # type: ignore[arg-type]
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
    """Red, orange, yellow, green, cyan, blue, purple and magenta for saturated plastic parts."""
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
        ]
    )
