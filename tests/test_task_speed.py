"""The locator's shortcuts for speed give exactly what the plain computations give."""

from __future__ import annotations

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from vrteach.task import HsvLocator, Location
from vrteach.task.balance import (
    _channel_max,
    _channel_mean,
    _least_squares,
    _median_rows,
    _sample_design,
)
from vrteach.task.cells import hostile_cell
from vrteach.task.palette import ColorRange, Palette, default_palette
from vrteach.task.segment import _blob, find_blobs
from vrteach.task.segment import with_cores as _with_cores

_rows = hnp.arrays(
    np.float64,
    st.tuples(st.integers(1, 60), st.integers(1, 3)),
    elements=st.floats(-1e3, 1e3, allow_nan=False, width=64),
)


@settings(max_examples=200, deadline=None)
@given(_rows)
def test_median_rows_is_numpys_median_bit_for_bit(rows: np.ndarray) -> None:
    assert np.array_equal(_median_rows(rows), np.median(rows, axis=0))


_pixels = hnp.arrays(
    np.float64,
    st.tuples(st.integers(1, 6), st.integers(1, 6), st.just(3)),
    elements=st.floats(-1e3, 1e3, allow_nan=False, width=64),
)


@settings(max_examples=200, deadline=None)
@given(_pixels)
def test_channel_mean_and_max_are_numpys_bit_for_bit(px: np.ndarray) -> None:
    assert np.array_equal(_channel_mean(px), px.mean(axis=2))
    assert np.array_equal(_channel_max(px), px.max(axis=2))


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(24, 400))
def test_least_squares_is_the_svd_fit(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    design = _sample_design(60, 80, 480, 640)
    rows = rng.choice(len(design), n, replace=False)
    b = rng.normal(5.0, 0.3, n)
    want = np.linalg.lstsq(design[rows], b, rcond=None)[0]
    assert np.allclose(_least_squares(design[rows], b), want, rtol=0, atol=1e-9)


def _summary(loc: Location) -> list[object]:
    return [(r.part.position, r.part.size, r.part.yaw, r.warning) for r in loc.reports]


def test_cached_geometry_serves_only_its_own_calibration() -> None:
    a, b = (hostile_cell(seed, "hostile", depth=False) for seed in (0, 1))
    shared = HsvLocator()
    for cell in (a, a, b, a):
        r = cell.rendered
        again = shared.locate(r.image, r.calibration, cell.expected)
        fresh = HsvLocator().locate(r.image, r.calibration, cell.expected)
        assert _summary(again) == _summary(fresh)
        assert [p.message for p in again.problems] == [p.message for p in fresh.problems]
    assert shared._last_geometry is not None
    _window, search, table, fiducials = shared._last_geometry[2]
    for mask in (search, table, fiducials):
        assert mask is not None and not mask.flags.writeable


def _patch() -> tuple[np.ndarray, np.ndarray]:
    """A 24×24 class image with white regions (one lit, one not), a red part and its edge."""
    palette = default_palette()
    white, red, orange = (palette.index(c) for c in ("white", "red", "orange"))
    loose = np.zeros((24, 24), np.uint8)
    core = np.zeros_like(loose)
    loose[4:10, 4:10] = white  # lit: its core survives the opening
    core[5:9, 5:9] = 255
    loose[4:8, 14:20] = white  # a white-ish surface with no lit core
    loose[13:20, 4:12] = red
    core[14:19, 5:11] = 255
    loose[13:20, 12] = orange  # a red part's edge read as orange
    loose[14:20, 15:20] = white  # shaded white face joined to nothing lit
    return loose, core


def test_lit_white_regions_are_the_same_with_many_regions() -> None:
    palette = default_palette()
    loose, core = _patch()
    white = palette.index("white")
    one = _with_cores(loose, core, palette)
    assert cv2.connectedComponents((loose == white).astype(np.uint8))[0] - 1 == 3
    # 20 × 20 copies: 1200 white regions, past the look-up table's 255 labels.
    many = _with_cores(np.tile(loose, (20, 20)), np.tile(core, (20, 20)), palette)
    assert np.array_equal(many, np.tile(one, (20, 20)))
    assert (one[4:10, 4:10] == white).all() and not (one[4:8, 14:20] == white).any()
    assert (one[13:20, 12] == palette.index("red")).all()


def test_a_value_ceiling_is_still_applied_when_one_colour_has_it() -> None:
    hsv = np.array([[[2, 200, 230], [2, 200, 150], [60, 200, 230]]], np.uint8)
    plain = default_palette()
    capped = Palette(
        [ColorRange("red", ((0, 6),), max_value=200), ColorRange("green", ((35, 80),))]
    )
    assert plain.classify(hsv).tolist() == [[1, 1, plain.index("green")]]
    assert capped.classify(hsv).tolist() == [[0, 1, 2]]


def _traced_per_colour(
    classes: np.ndarray, names: list[str], noise: int, seed: np.ndarray, origin: tuple[int, int]
) -> dict[str, list[object]]:
    """find_blobs without its one-colour shortcut: every colour of a region traced anew."""
    coloured = cv2.threshold(classes, 0, 255, cv2.THRESH_BINARY)[1]
    regions, _ = cv2.findContours(coloured, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out: dict[str, list[object]] = {}
    for region in regions:
        x, y, w, h = cv2.boundingRect(region)
        if w * h < noise or cv2.contourArea(region) + cv2.arcLength(region, True) < noise:
            continue
        own = np.zeros((h, w), np.uint8)
        cv2.drawContours(own, [region - (x, y)], -1, 1, -1)
        grounded = bool(cv2.countNonZero(cv2.bitwise_and(seed[y : y + h, x : x + w], own)))
        sub = classes[y : y + h, x : x + w]
        roi = cv2.bitwise_and(sub, sub, mask=own)
        counts = np.bincount(roi.ravel(), minlength=len(names) + 1)
        for idx in np.nonzero(counts[1:] >= noise)[0]:
            mask = (roi == idx + 1).view(np.uint8)
            contours, _ = cv2.findContours(
                mask,
                cv2.RETR_EXTERNAL,
                cv2.CHAIN_APPROX_SIMPLE,
                offset=(x + origin[0], y + origin[1]),
            )
            for c in contours:
                blob = _blob(names[int(idx)], c, noise, grounded)
                if blob is not None:
                    out.setdefault(blob.color, []).append(blob)
    for blobs in out.values():
        blobs.sort(key=lambda b: -b.area)  # type: ignore[attr-defined]
    return out


def _blob_key(b: object) -> tuple[object, ...]:
    return (b.color, b.area, b.bbox, b.centroid, b.hull.tobytes(), b.grounded)  # type: ignore[attr-defined]


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 12))
def test_find_blobs_one_colour_shortcut_traces_the_same_blobs(seed: int, cell: int) -> None:
    # Blocky classes (regions of one colour, of several, with holes and specks inside).
    rng = np.random.default_rng(seed)
    coarse = rng.choice(4, (90 // cell + 1, 120 // cell + 1), p=[0.55, 0.15, 0.15, 0.15])
    classes = np.kron(coarse, np.ones((cell, cell), np.int64))[:90, :120].astype(np.uint8)
    specks = rng.random(classes.shape) < 0.02
    classes[specks] = rng.integers(0, 4, int(specks.sum()))
    ground = np.zeros_like(classes)
    ground[45:] = 1
    names = ["red", "green", "blue"]
    image = np.zeros((100, 135), np.uint8)
    image[5:95, 7:127] = classes  # the window, not at the image's origin
    got = find_blobs(image, (7, 5, 127, 95), names, 12, ground)
    want = _traced_per_colour(classes, names, 12, ground, (7, 5))
    assert {k: [_blob_key(b) for b in v] for k, v in got.items()} == {
        k: [_blob_key(b) for b in v] for k, v in want.items()
    }
