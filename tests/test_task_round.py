"""Round parts (pegs, poles, rings) measured as discs of their known diameter, not as boxes."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from indep_render import Cell, judge, render

from vrteach.task import HsvLocator, circle_fit, footprint
from vrteach.world.layout import PartSpec

SCALE = np.full(circle_fit.DIRECTIONS, 0.5)
"""Half a millimetre a pixel in every direction."""


def _disc(cx: float, cy: float, r: float, n: int = 90) -> np.ndarray:
    t = np.arange(n) * (2.0 * math.pi / n)
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


def _cut(poly: np.ndarray, normal: tuple[float, float], offset: float) -> np.ndarray:
    """The convex polygon clipped to ``p·normal <= offset``."""
    n = np.asarray(normal)
    out = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        da, db = a @ n - offset, b @ n - offset
        if da <= 0:
            out.append(a)
        if da * db < 0:
            out.append(a + (b - a) * (da / (da - db)))
    return np.asarray(out)


def test_a_whole_outline_gives_its_centre_and_its_shrink() -> None:
    # Drawn one pixel (0.5 mm) inside a 10 mm disc at (3, -2).
    fit = circle_fit.fit_circle(_disc(3.0, -2.0, 9.5), 10.0, SCALE)
    assert fit is not None
    assert fit.centre == pytest.approx((3.0, -2.0), abs=0.01)
    assert fit.shrink_px == pytest.approx(1.0, abs=0.02)
    assert fit.seen == 1.0
    assert fit.visible == pytest.approx(1.0, abs=0.01)


def test_a_disc_cut_by_a_chord_is_placed_by_its_visible_arc() -> None:
    # The +x side hidden beyond x = 4: about 75 % of the disc is left. The rectangle of
    # what is seen would put the centre 3 mm off towards -x.
    poly = _cut(_disc(0.0, 0.0, 10.0), (1.0, 0.0), 4.0)
    fit = circle_fit.fit_circle(poly, 10.0, SCALE)
    assert fit is not None
    assert fit.centre == pytest.approx((0.0, 0.0), abs=0.1)
    assert fit.visible == pytest.approx(0.748, abs=0.01)
    assert fit.seen == pytest.approx(0.729, abs=0.01)


def test_worn_ends_keep_the_centre() -> None:
    # A thin pole's outline a millimetre and a half short at both ends along the line of
    # sight (blur, a shaded base): the sides still hold it.
    poly = _cut(_cut(_disc(5.0, 5.0, 8.0), (0.0, 1.0), 11.5), (0.0, -1.0), 1.5)
    fit = circle_fit.fit_circle(poly, 8.0, SCALE)
    assert fit is not None
    assert fit.centre == pytest.approx((5.0, 5.0), abs=0.05)


def test_an_outline_with_no_arc_of_the_disc_is_no_fit() -> None:
    square = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    assert circle_fit.fit_circle(square, 30.0, SCALE) is None
    assert circle_fit.fit_circle(square[:2], 3.0, SCALE) is None


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.floats(-50, 50),
    st.floats(-50, 50),
    st.floats(6, 30),
    st.floats(0, 2 * math.pi),
    st.floats(0.25, 1.0),
)
def test_up_to_a_third_hidden_behind_a_chord_the_centre_is_kept(
    cx: float, cy: float, r: float, angle: float, depth: float
) -> None:
    # A chord at depth·r from the centre hides at most 34 % of the disc.
    normal = (math.cos(angle), math.sin(angle))
    offset = cx * normal[0] + cy * normal[1] + depth * r
    poly = _cut(_disc(cx, cy, r, 120), normal, offset)
    fit = circle_fit.fit_circle(poly, r, SCALE)
    assert fit is not None
    assert math.hypot(fit.centre[0] - cx, fit.centre[1] - cy) < 0.15  # 0.3 pixel


def test_round_kinds_are_discs_and_boxes_stay_boxes() -> None:
    def part(kind: str, w: float, d: float) -> PartSpec:
        return PartSpec(kind, "red", (0.0, 0.0, 0.0), (w, d, 30.0))

    assert footprint.is_round(part("peg", 20.0, 20.0))
    assert footprint.is_round(part("ring", 45.0, 45.2))
    assert not footprint.is_round(part("pole", 20.0, 30.0))  # elliptic: measured as a box
    assert not footprint.is_round(part("block", 20.0, 20.0))


# -- on the independent renderer's cells (seeds 0..7 were used to tune the fit) -------------


@functools.cache
def _cell(seed: int) -> Cell:
    return render(seed)


@functools.cache
def _located(seed: int) -> object:
    cell = _cell(seed)
    return HsvLocator().locate(cell.image, cell.calibration, cell.layout)


def _verdict(seed: int, name: str) -> tuple[float, str | None, float]:
    loc = _located(seed)
    rep = next(r for r in loc.reports if r.part.name == name)  # type: ignore[attr-defined]
    v = next(v for v in judge(_cell(seed), loc) if v.name == name)
    return v.error_mm, rep.warning, rep.visible


def test_a_whole_pole_is_a_disc_not_a_box_with_a_corner_hidden() -> None:
    # Its outline fills 77 % of its rectangle: the box model placed it from its extreme
    # sides, 1.23 mm off, and flagged it partly hidden.
    err, warning, visible = _verdict(2, "pole orange")
    assert err == pytest.approx(0.38, abs=0.01)
    assert warning is None
    assert visible > 0.9


def test_a_lone_white_pole_is_placed_by_its_whole_outline() -> None:
    # Its ends worn by a few pixels: the box model read 53 % of its footprint, 0.96 mm off.
    err, warning, _visible = _verdict(2, "pole white")
    assert err == pytest.approx(0.51, abs=0.01)
    assert warning is None


@pytest.mark.parametrize(
    ("seed", "name", "before", "after", "seen"),
    [
        # Its top stands in front of a fiducial, whose mask takes it away: the two-plane
        # footprint of the rest measured 14.2 x 69.1 mm, 62 mm off.
        (0, "pole black", 62.11, 2.11, 52),
        # A tall pole whose two-plane footprint measured 99.0 x 16.2 mm, 51.5 mm off.
        (3, "pole purple", 51.51, 1.23, 84),
    ],
)
def test_a_pole_whose_top_is_lost_is_placed_by_its_base(
    seed: int, name: str, before: float, after: float, seen: int
) -> None:
    err, warning, _visible = _verdict(seed, name)
    assert err == pytest.approx(after, abs=0.01) and err < before / 20
    diameter = next(p for p in _cell(seed).layout.parts if p.name == name).size[0]
    assert warning == (
        f"partly hidden: about {seen} % of its silhouette seen; placed by a circle of its "
        f"described diameter {diameter:.1f} mm fitted to its base (uncertain)"
    )


def test_a_partly_hidden_ring_is_placed_by_its_visible_arc() -> None:
    # 70 % of it visible: placed 0.16 mm off (0.80 with the box model).
    err, warning, visible = _verdict(5, "ring orange")
    assert err == pytest.approx(0.16, abs=0.01)
    assert visible == pytest.approx(0.77, abs=0.01)
    assert warning == (
        "partly hidden: about 77 % of its silhouette seen; placed by a circle of its "
        "described diameter 46.1 mm fitted to its visible arc"
    )
