"""Black parts, the dark floor, markers' printed pattern and a pose from few markers (issue 16).

Seeded cells of the independent renderer (tests/indep_render.py) and exact pixels: each case
pins one fix, with the numbers it gives.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np
from indep_render import Cell, judge, render

from vrteach.task import locate
from vrteach.task.fiducials import WEAK_MM, solve_pose
from vrteach.task.location import Location
from vrteach.task.palette import default_palette
from vrteach.task.segment import MARKER_EDGE, MARKER_INK, MARKER_PAPER, _marker_print


@functools.cache
def _cell(seed: int, pose: str | None = None) -> Cell:
    return render(seed, pose=pose)


@functools.cache
def _located(seed: int, pose: str | None = None) -> Location:
    cell = _cell(seed, pose)
    return locate(cell.image, cell.calibration, cell.layout)


def test_a_deep_black_pixel_is_black_though_its_noise_reads_saturated() -> None:
    pal = default_palette()
    black = pal.index("black")
    # BGR: value 10 with 6 levels of max - min (saturation 153, over the ratio's 120);
    # value 25 with 20 levels (a dark brown's shade); value 40 grey; value 60 (above a third
    # of the table's 155).
    px = np.array([[[4, 7, 10], [5, 15, 25], [40, 40, 40], [60, 60, 60]]], np.uint8)
    hsv = np.asarray(cv2.cvtColor(px, cv2.COLOR_BGR2HSV), np.uint8)
    assert pal.classify(hsv, (16.0, 155.0), hsv).tolist() == [[black, 0, black, 0]]


def test_a_glossy_black_peg_before_a_brown_box_is_one_blob_and_found() -> None:
    # Its deep black pixels used to read too saturated: the peg fell apart into two
    # blobs, and the dark floor (grounded through a green pole at the far edge) and a grey
    # box's shaded face were black blobs too: "4 black blobs for 1 black part".
    loc = _located(1)
    verdict = {v.name: v for v in judge(_cell(1), loc)}["peg black"]
    # (Measured as a disc it is within a millimetre, and so not flagged.)
    assert verdict.found and not verdict.flagged
    assert round(verdict.error_mm, 2) == 0.88
    assert not [p for p in loc.problems if p.part == "peg black"]
    darks = [(b.area, b.why) for b in loc.unexpected if b.color == "black"]
    assert darks == [
        (
            237,
            "a black blob that is not the black part: smaller than half of it, or larger "
            "(another object?)",
        )
    ]


def test_a_marker_is_cleared_by_its_printed_pattern() -> None:
    # Marker 0 drawn straight onto a 102 px square (the marker's 60 px and its border,
    # grown 1.7 times): black where OpenCV prints black, white where it prints white.
    quad = np.array([(0, 0), (102, 0), (102, 102), (0, 102)], np.float64)
    (x0, y0), ink, paper = _marker_print(0, quad, (102, 102))
    assert (x0, y0) == (0, 0) and ink.shape == paper.shape == (102, 102)
    bits = cv2.aruco.generateImageMarker(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), 0, 6, borderBits=1
    )
    at = (102 - 60) // 2
    for row in range(6):
        for col in range(6):
            y, x = at + 10 * row + 5, at + 10 * col + 5
            printed_black = bits[row, col] < 128
            assert (ink[y, x] > 0, paper[y, x] > 0) == (printed_black, not printed_black)
    # The border and the table just around it are paper; the edges both (grown 2 px).
    assert paper[3, 3] and not ink[3, 3]
    assert ink[at, at + 20] and paper[at - 2, at + 20] and ink[at - 2, at + 20]
    assert (MARKER_PAPER, MARKER_EDGE, MARKER_INK) == (128, 192, 255)


def test_a_black_pole_in_front_of_a_marker_keeps_the_pixels_over_the_white() -> None:
    # Its top crosses marker 23's white border; all of the marker used to be cleared, which
    # cut the pole's blob 38 px high instead of 49 (its top is still lost where it crosses
    # the printed black: placed from its top face, flagged).
    loc = _located(0)
    report = next(r for r in loc.reports if r.part.color == "black")
    assert report.found and report.area_px == 430
    assert report.warning is not None and "fitted to its base (uncertain)" in report.warning


def test_a_corner_off_by_pixels_is_dropped_from_the_pose() -> None:
    # One corner of marker 37 is 2.9 px off (refined on an edge that is not straight): the
    # table was 2.4 mm off at its corners; without it, 0.57 mm.
    cell = _cell(3, "given")
    cal = cell.calibration
    pose = solve_pose(cell.image, cal.intrinsics_only())
    assert pose.used == (27, 37, 39) and pose.dropped == 1
    pts = np.array([[x, y, 0.0] for x in (-200, 0, 200) for y in (100, 300)])
    back = cal.to_plane(pose.calibration.project(pts), 0.0)
    assert round(float(np.linalg.norm(back - pts[:, :2], axis=1).max()), 2) == 0.57


def test_a_pose_on_two_markers_is_weak_and_says_so_per_part() -> None:
    # Two markers (23, 28) close together: the table is up to 4.8 mm off at its far
    # corner. The pose's own uncertainty (its Jacobian, 0.25 px corners) says where.
    cell = _cell(0, "fiducials")
    pose = solve_pose(cell.image, cell.calibration)
    assert pose.used == (23, 28)
    spread = pose.spread_mm([(0.0, 0.0), (-225.0, 170.0)])
    assert [round(float(s), 1) for s in spread] == [2.5, 4.4]
    loc = _located(0, "fiducials")
    warned = {
        r.part.color
        for r in loc.reports
        if r.warning and "the camera's pose rests on 2 fiducials (ids 23, 28)" in r.warning
    }
    assert warned == {"black", "white", "green", "red", "purple"}
    # Where the pose is weak a part's position is as uncertain: every part that is off
    # by more than 2 mm is flagged.
    for v in judge(cell, loc):
        if v.found and v.error_mm > 2.0:
            assert v.flagged, v
    four = solve_pose(_cell(1).image, _cell(1).calibration)
    assert len(four.used) == 4
    assert float(four.spread_mm([(0.0, 200.0)])[0]) < WEAK_MM


def test_a_white_top_a_little_brighter_than_a_pale_table_is_a_body() -> None:
    pal = default_palette()
    white = pal.index("white")
    table = (87.0, 170.0)  # a pale wood table's (saturation, value) after balancing
    # Value 197 (1.16 times the table, under the bright rule's 1.18) and saturation 20:
    # a white peg's lit top; value 185 (1.09 times): not a body; saturation 60: the table.
    hsv = np.array([[[0, 20, 197], [0, 20, 185], [0, 60, 197]]], np.uint8)
    classes = np.array([[white, white, white]], np.uint8)
    assert (pal.core(hsv, classes, table, hsv) > 0).tolist() == [[True, False, False]]
    assert not (pal.core(hsv, classes, table) > 0).any()  # the bright rule alone


def test_a_white_peg_on_a_pale_wood_table_is_found() -> None:
    # Its lit top is 1.15-1.25 times the table's value: under the bright rule's 1.18 for
    # most of its pixels, so no body and no white blob ("not found").
    verdict = {v.name: v for v in judge(_cell(10), _located(10))}["peg white"]
    assert verdict.found and verdict.flagged
    assert round(verdict.error_mm, 2) == 0.31
