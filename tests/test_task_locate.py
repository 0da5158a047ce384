"""The synthetic camera and the HSV locator: accuracy targets, heights, errors with overlays."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from vrteach.resources import data_dir
from vrteach.task import (
    CameraSpec,
    LocateError,
    Palette,
    TaskError,
    default_palette,
    get_locator,
    locate,
    render_cell,
)
from vrteach.task.camera import Rendered, random_camera, random_layout
from vrteach.task.palette import ColorRange
from vrteach.world.layout import Layout, PartSpec, load_layout, read_layouts

LAYOUTS = data_dir("rulesets") / "layouts"

CASES = ["peg-in-hole", "rings-on-pole", "block-on-blocks", "bridge"]

ERRORS_CELL = read_layouts(
    """(deflayout c
 (part block red (position -100 250 0) (size 40 40 40))
 (part peg red (position 120 300 0) (size 20 20 60))
 (part block green (position 0 200 0) (size 7 7 6))
 (part block blue (position 60 200 0) (size 40 40 30)))"""
)[0]


def _errors(found: Layout, truth: Layout) -> list[float]:
    return [
        float(np.hypot(a.position[0] - b.position[0], a.position[1] - b.position[1]))
        for a, b in zip(found.parts, truth.parts, strict=True)
    ]


def test_render_is_deterministic_per_seed() -> None:
    lay = load_layout(LAYOUTS / "bridge-task.vrl")
    a, b, c = render_cell(lay, seed=4), render_cell(lay, seed=4), render_cell(lay, seed=5)
    assert a.image.shape == (480, 640, 3) and a.image.dtype == np.uint8
    assert a.depth is not None and a.depth.dtype == np.uint16
    assert np.array_equal(a.image, b.image) and np.array_equal(a.depth, b.depth)
    assert not np.array_equal(a.image, c.image)
    assert a.truth is lay


def test_depth_is_camera_z_in_mm() -> None:
    lay = load_layout(LAYOUTS / "bridge-task.vrl")
    r = render_cell(lay, seed=1)
    top = lay.part("block", "green")
    u, v = np.rint(r.calibration.project([(top.position[0], top.position[1], top.top)])[0])
    assert r.depth is not None
    point = r.calibration.backproject([(u, v)], [float(r.depth[int(v), int(u)])])[0]
    assert point[2] == pytest.approx(top.top, abs=3.0)


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("with_depth", [False, True])
def test_case_cells_are_located_within_target(case: str, with_depth: bool) -> None:
    lay = load_layout(LAYOUTS / f"{case}-task.vrl")
    for seed in (1, 2):
        r = render_cell(lay, seed=seed)
        loc = locate(r.image, r.calibration, lay, depth=r.depth if with_depth else None)
        err = _errors(loc.layout, lay)
        assert max(err) <= 2.0, (seed, err)
        for got, want in zip(loc.layout.parts, lay.parts, strict=True):
            assert got.key == want.key
            assert sorted(got.size[:2]) == pytest.approx(sorted(want.size[:2]), abs=3.0)
            if with_depth:
                assert got.size[2] == pytest.approx(want.size[2], abs=1.5)
        assert {r.height_from for r in loc.reports} == {"depth" if with_depth else "description"}


@functools.cache
def _random_cells() -> list[tuple[Layout, Rendered]]:
    # Ordinary cell geometry: 700-900 mm up, 20-40° off vertical, 4-12 parts of
    # different kinds, heights (8-130 mm), sizes and yaws, two of a colour at times.
    out = []
    for seed in range(12):
        rng = np.random.default_rng(seed)
        cam = random_camera(rng)
        lay = random_layout(rng, int(rng.integers(4, 13)), cam)
        out.append((lay, render_cell(lay, cam, seed=seed)))
    return out


@pytest.mark.parametrize("with_depth", [False, True])
def test_random_cells_meet_the_accuracy_targets(with_depth: bool) -> None:
    errors: list[float] = []
    for lay, r in _random_cells():
        loc = locate(r.image, r.calibration, lay, depth=r.depth if with_depth else None)
        errors += _errors(loc.layout, lay)
    assert len(errors) > 80
    assert float(np.mean(errors)) <= 1.0
    assert max(errors) <= 2.0


def test_height_correction_matters() -> None:
    # The same cell through the table plane only (every part "0 mm high") is far off.
    lay = load_layout(LAYOUTS / "rings-on-pole-task.vrl")
    r = render_cell(lay, seed=3)
    flat = lay.with_parts(p.moved(p.position) for p in lay.parts)
    flat = flat.with_parts(
        PartSpec(p.kind, p.color, p.position, (p.size[0], p.size[1], 0.01)) for p in lay.parts
    )
    wrong = locate(r.image, r.calibration, flat)
    assert max(_errors(wrong.layout, lay)) > 10.0
    right = locate(r.image, r.calibration, lay)
    assert max(_errors(right.layout, lay)) <= 2.0


def test_depth_measures_heights_the_description_gets_wrong() -> None:
    lay = load_layout(LAYOUTS / "peg-in-hole-task.vrl")
    r = render_cell(lay, seed=2)
    guess = lay.with_parts(
        PartSpec(p.kind, p.color, p.position, (p.size[0], p.size[1], p.size[2] + 25.0))
        for p in lay.parts
    )
    loc = locate(r.image, r.calibration, guess, depth=r.depth)
    assert [p.size[2] for p in loc.layout.parts] == pytest.approx([55.0, 32.0], abs=1.5)
    assert max(_errors(loc.layout, lay)) <= 2.0


def test_yaw_and_footprint() -> None:
    lay = read_layouts(
        "(deflayout y (part block blue (position 30 280 0) (size 120 40 30) (yaw 25)))"
    )[0]
    r = render_cell(lay, seed=0)
    p = locate(r.image, r.calibration, lay).layout.parts[0]
    assert p.yaw == pytest.approx(25.0, abs=1.0)
    assert p.size[0] == pytest.approx(120.0, abs=2.5)
    assert p.size[1] == pytest.approx(40.0, abs=2.5)


def test_location_report_and_json() -> None:
    lay = load_layout(LAYOUTS / "peg-in-hole-task.vrl")
    r = render_cell(lay, seed=1)
    loc = locate(r.image, r.calibration, lay, depth=r.depth)
    text = str(loc).splitlines()
    assert text[0] == "located 2 parts of 'peg-in-hole-task':"
    assert text[1].startswith("  peg green      at (  120.")
    data = loc.to_json()
    assert [p["part"] for p in data["parts"]] == ["peg green", "hole red"]
    assert data["parts"][0]["height_from"] == "depth"
    assert loc.overlay.shape == (480, 640, 3)
    assert loc.layout.part("hole", "red").attr("bore") == (21.0,)


def _fail(expected: Layout) -> LocateError:
    r = render_cell(ERRORS_CELL, seed=2)
    loc = locate(r.image, r.calibration, expected)
    assert not loc.complete
    with pytest.raises(LocateError) as err:
        loc.check()
    exc = err.value
    assert exc.overlay is not None and exc.overlay.shape == (480, 640, 3)
    assert not np.array_equal(exc.overlay, r.image)
    return exc


TWO_RED = read_layouts(
    """(deflayout c
 (part block red (position -100 250 0) (size 40 40 40))
 (part hole red (position 120 300 0) (size 40 40 40))
 (part block blue (position 60 200 0) (size 40 40 30)))"""
)[0]


def test_two_blobs_for_one_colour() -> None:
    # Two red boxes of the described size: either could be the block.
    r = render_cell(TWO_RED, seed=2)
    loc = locate(r.image, r.calibration, TWO_RED.with_parts([TWO_RED.parts[0], TWO_RED.parts[2]]))
    with pytest.raises(LocateError) as info:
        loc.check()
    assert info.value.code == "locate/two-blobs"
    assert str(info.value) == (
        "cannot locate 1 of 2 parts: part 'block red': 2 red blobs for 1 red part "
        "(blobs at pixels (242, 244), (410, 212))"
    )


def test_a_smaller_blob_of_the_colour_beside_a_part_that_fits_is_not_bound() -> None:
    # The red peg (20 x 20 mm) shows a quarter of the 40 mm block at most; the block's
    # own blob shows all of it: bound, the peg reported as another object.
    r = render_cell(ERRORS_CELL, seed=2)
    loc = locate(r.image, r.calibration, ERRORS_CELL.with_parts([ERRORS_CELL.parts[0]]))
    assert loc.complete
    assert max(_errors(loc.layout, ERRORS_CELL.with_parts([ERRORS_CELL.parts[0]]))) < 1.0
    assert [b.why for b in loc.unexpected if b.color == "red"] == [
        "a red blob that is not the red part: smaller than half of it, or larger (another object?)"
    ]


def test_blob_too_small() -> None:
    exc = _fail(ERRORS_CELL.with_parts([ERRORS_CELL.parts[2]]))
    assert exc.code == "locate/too-small"
    assert str(exc) == (
        "cannot locate 1 of 1 parts: part 'block green': the green blob at pixel (320, 284) "
        "is too small (42 px < 60 px); is the part hidden or out of view?"
    )


def test_colour_not_in_palette() -> None:
    exc = _fail(ERRORS_CELL.with_parts([PartSpec("block", "pink", (0, 0, 0), (9, 9, 9))]))
    assert exc.code == "locate/unknown-color"
    assert str(exc) == (
        "cannot locate 1 of 1 parts: part 'block pink': colour 'pink' is not in the palette "
        "(it has: red, orange, yellow, green, cyan, blue, purple, magenta, white, black)"
    )


def test_part_not_found() -> None:
    exc = _fail(ERRORS_CELL.with_parts([PartSpec("block", "orange", (0, 0, 0), (9, 9, 9))]))
    assert exc.code == "locate/not-found"
    assert str(exc) == "cannot locate 1 of 1 parts: part 'block orange' not found: no orange blob"
    assert exc.problems == ["part 'block orange' not found: no orange blob"]


def test_two_parts_of_one_colour_are_told_apart_by_size() -> None:
    r = render_cell(ERRORS_CELL, seed=2)
    expected = ERRORS_CELL.with_parts([ERRORS_CELL.parts[1], ERRORS_CELL.parts[0]])
    loc = locate(r.image, r.calibration, expected)
    assert max(_errors(loc.layout, expected)) <= 2.0


def test_image_size_must_match_calibration() -> None:
    lay = load_layout(LAYOUTS / "peg-in-hole-task.vrl")
    r = render_cell(lay, CameraSpec(width=320, height=240, focal=380.0), seed=0)
    with pytest.raises(LocateError) as err:
        locate(r.image, CameraSpec().calibration(), lay)
    assert str(err.value) == "the image is 320x240 but the calibration is for 640x480"


def test_palette_json_and_checks() -> None:
    pal = default_palette()
    assert Palette.from_json(pal.to_json()).to_json() == pal.to_json()
    with pytest.raises(TaskError) as err:
        Palette([ColorRange("a", ((0, 10),)), ColorRange("b", ((10, 20),))])
    assert str(err.value) == "palette: colours 'a' and 'b' overlap at hue 10"
    with pytest.raises(TaskError) as err:
        get_locator("nope")
    assert str(err.value) == "no locator called 'nope' (known: hsv)"


def test_custom_palette_is_used() -> None:
    lay = load_layout(LAYOUTS / "peg-in-hole-task.vrl")
    r = render_cell(lay, seed=0)
    pal = Palette([ColorRange("green", ((35, 80),)), ColorRange("red", ((0, 6), (172, 179)))])
    assert len(locate(r.image, r.calibration, lay, palette=pal).reports) == 2


def test_a_footprint_far_from_the_description_is_flagged() -> None:
    lay = load_layout(LAYOUTS / "peg-in-hole-task.vrl")
    r = render_cell(lay, seed=0)
    wrong = lay.with_parts(
        [PartSpec("block", "green", (0.0, 0.0, 0.0), (170.0, 40.0, 55.0)), lay.parts[1]]
    )
    loc = locate(r.image, r.calibration, wrong)
    assert loc.reports[1].warning is None
    warning = loc.reports[0].warning
    assert warning is not None
    assert warning.startswith("measured footprint 17.")
    assert warning.endswith("described 170.0 x 40.0 mm: is this blob really 'block green'?")
    assert "    warning: measured footprint" in str(loc)


def test_blobs_of_colours_nobody_expects_are_reported_or_refused() -> None:
    r = render_cell(ERRORS_CELL, seed=2)
    expected = ERRORS_CELL.with_parts([ERRORS_CELL.parts[3]])  # only the blue block
    loc = locate(r.image, r.calibration, expected)
    assert [b.color for b in loc.unexpected] == ["red", "red"]
    assert str(loc).splitlines()[-1].startswith("  unexpected red blob at pixel (")
    assert loc.to_json()["unexpected"][0]["color"] == "red"
    assert not np.array_equal(loc.overlay, r.image)
    with pytest.raises(LocateError) as err:
        get_locator("hsv", strict=True).locate(r.image, r.calibration, expected).check()
    assert err.value.code == "locate/unexpected-blob"
    assert str(err.value).startswith("something unexpected is in the cell: a red blob at pixel (")


def test_a_part_reaching_into_a_neighbours_box_is_traced_once() -> None:
    # The blue block lies inside the bounding box of the long, turned red block without
    # touching it; it used to be traced a second time, clipped, inside the red region's
    # box ("2 blue blobs for 1 blue part").
    lay = read_layouts(
        """(deflayout t
 (part block red (position -40 260 0) (size 160 24 30) (yaw 40))
 (part block blue (position 20 200 0) (size 30 30 30)))"""
    )[0]
    r = render_cell(lay, seed=0)
    loc = locate(r.image, r.calibration, lay)
    assert loc.complete and loc.problems == []
    assert max(_errors(loc.layout, lay)) <= 2.0


def test_partial_results_keep_every_part_located() -> None:
    r = render_cell(ERRORS_CELL, seed=2)
    expected = ERRORS_CELL.with_parts(
        [ERRORS_CELL.parts[3], PartSpec("block", "orange", (0, 0, 0), (9, 9, 9))]
    )
    loc = locate(r.image, r.calibration, expected)
    assert not loc.complete
    assert [(r.part.name, r.found) for r in loc.reports] == [
        ("block blue", True),
        ("block orange", False),
    ]
    assert [p.name for p in loc.layout.parts] == ["block blue"]
    assert loc.missing == {("block", "orange"): "part 'block orange' not found: no orange blob"}
    assert [(p.part, p.code) for p in loc.problems] == [("block orange", "locate/not-found")]
    data = loc.to_json()
    assert data["complete"] is False
    assert data["parts"][1]["robot_position"] is None
    assert str(loc).splitlines()[0] == "located 1 of 2 parts of 'c':"
