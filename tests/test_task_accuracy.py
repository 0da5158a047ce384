"""The misses and over-target errors found on the hostile cells, each reproduced and pinned:
look-alike strips taken for a part, a partly hidden black part taken for a dark material,
and a footprint larger than described taken for a hidden one."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from vrteach.task import HsvLocator, default_palette, footprint, segment
from vrteach.task.cells import Cell, hostile_cell
from vrteach.task.location import PartReport


@functools.cache
def _cell(condition: str, seed: int) -> Cell:
    return hostile_cell(seed, condition, depth=False)


def _report(condition: str, seed: int, name: str) -> tuple[PartReport, float | None, list[str]]:
    cell = _cell(condition, seed)
    r = cell.rendered
    loc = HsvLocator().locate(r.image, r.calibration, cell.expected)
    truth = next(p for p in cell.expected.parts if p.name == name)
    rep = next(x for x in loc.reports if x.part.name == name)
    err = None
    if rep.found:
        err = float(
            np.hypot(
                rep.part.position[0] - truth.position[0], rep.part.position[1] - truth.position[1]
            )
        )
    return rep, err, [p.message for p in loc.problems if p.part == name]


@pytest.mark.parametrize(
    ("seed", "name"),
    [
        # An olive box beside the yellow part: the dark strips of its sides, seen edge on,
        # read as saturated as yellow and were taken for two or three more yellow blobs.
        (2, "ring yellow"),
        (4, "pole yellow"),
    ],
)
def test_an_olive_box_beside_a_yellow_part_does_not_split_it(seed: int, name: str) -> None:
    _rep, err, problems = _report("hostile", seed, name)
    assert problems == []
    assert err is not None and err < 1.0


def test_a_partly_hidden_black_part_is_not_taken_for_a_dark_material() -> None:
    # Its convex hull took in the coloured pole in front of it, whose colour made the
    # black part's "mean colour" brown: it was reported as another material.
    _rep, err, problems = _report("hostile", 3, "hole black")
    assert problems == []
    assert err is not None and err < 0.5


def test_a_footprint_larger_than_described_keeps_its_middle() -> None:
    # A white peg's outline grown by its edges measured 22.4 x 21.9 mm (19.4 described):
    # it was taken for a partly hidden part and shifted 3.2 mm towards one side.
    rep, err, _problems = _report("lighting", 1, "peg white")
    assert err is not None and err < 1.0
    assert rep.warning == (
        "its footprint measured 22.4 x 21.9 mm, larger than described (19.4 x 19.4 mm): "
        "placed at its middle (uncertain)"
    )


def test_complete_keeps_the_middle_of_a_longer_side_and_moves_a_shorter_one() -> None:
    square = np.array([[-12.0, -10.0], [12.0, -10.0], [12.0, 10.0], [-12.0, 10.0]])
    # 24 x 20 measured, 20 x 30 described, hidden side towards +y: x keeps its middle,
    # y puts the described 30 mm against the visible low side (-10).
    centre, w, d, sure = footprint.complete_hidden(
        (0.0, 0.0), 0.0, (24.0, 20.0), (20.0, 30.0), (0.0, 1.0), square
    )
    assert centre == (0.0, 5.0)
    assert (w, d, sure) == (20.0, 30.0, True)


def test_dark_saturation_is_trusted_only_when_it_clears_the_noise() -> None:
    palette = default_palette()
    yellow = palette.index("yellow")
    black = palette.index("black")
    # (hue, saturation, value): a lit yellow face, a dark one, a dark olive-like one, black.
    hsv = np.array([[[27, 230, 200], [27, 220, 83], [25, 180, 40], [0, 40, 30]]], np.uint8)
    classes = np.array([[yellow, yellow, yellow, black]], np.uint8)
    core = np.full((1, 4), 255, np.uint8)
    trusted = np.asarray(palette.trusted_core(hsv, classes, core))
    # 165 + 255 * 5 / value: 171, 180 and 197 are needed; black is judged by value only.
    assert trusted.tolist() == [[255, 255, 0, 255]]


def test_outline_pixels_less_than_half_covered_are_not_the_part() -> None:
    palette = default_palette()
    red = palette.index("red")
    grey, body = np.array([150.0, 150.0, 150.0]), np.array([40.0, 40.0, 210.0])
    src = np.zeros((20, 24, 3), np.uint8)
    src[:] = grey
    src[5:15, 5:15] = body
    # Columns 4 and 15 are edge pixels the part covers 70 % and 30 % of.
    src[5:15, 4] = np.rint(0.7 * body + 0.3 * grey)
    src[5:15, 15] = np.rint(0.3 * body + 0.7 * grey)
    cls = np.zeros((20, 24), np.uint8)
    cls[5:15, 4:16] = red
    core = np.zeros((20, 24), np.uint8)
    core[5:15, 5:15] = 255
    segment.unmix_edges(cls, core, src, palette)
    assert (cls[5:15, 4] == red).all()
    assert (cls[5:15, 15] == 0).all()
    assert (cls[5:15, 5:15] == red).all()


@pytest.mark.parametrize(
    ("condition", "seed", "name", "before"),
    [
        # Edge pixels mixed with a cardboard box (orange hue, saturated enough) grew the
        # orange peg's outline on one side: 2.58 mm off.
        ("distractors", 1, "peg orange", 2.58),
        # Mixed with an olive box: 30.1 x 26.6 mm measured for 20.1 x 20.1, 2.81 mm off.
        ("hostile", 1, "pole yellow", 2.81),
    ],
)
def test_outlines_grown_by_a_neighbour_are_peeled(
    condition: str, seed: int, name: str, before: float
) -> None:
    _rep, err, problems = _report(condition, seed, name)
    assert problems == []
    assert err is not None and err < before / 3
