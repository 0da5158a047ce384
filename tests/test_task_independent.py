"""The locator on cells it has never seen: an independent renderer (tests/indep_render.py).

The renderer shares no code with ``vrteach.task.camera``/``cells``; it is written from the
documented formats (layout, ``vrteach-calibration/1``, fiducials, the kinds' geometry). The
issue's targets are asserted on a bounded sample of seeds; ``make bench`` runs more
(``benchmarks/bench_task.py``, "independent renderer"). Where the locator does not meet a
target the case is a strict xfail naming the failure, so a fix shows up as an XPASS.
"""

from __future__ import annotations

import functools
import hashlib

import cv2
import numpy as np
import pytest
from indep_render import FULL, Cell, judge, render

from vrteach.task import locate
from vrteach.task.calibration import Calibration
from vrteach.task.fiducials import detect_markers, refine_corners, solve_pose

SEEDS = range(6)


@functools.cache
def _cell(seed: int, pose: str | None = None) -> Cell:
    return render(seed, pose=pose)


@functools.cache
def _located(seed: int, pose: str | None = None) -> object:
    cell = _cell(seed, pose)
    return locate(cell.image, cell.calibration, cell.layout)


def test_the_same_seed_gives_the_same_bytes() -> None:
    a, b = render(4), _cell(4)
    assert (
        hashlib.sha256(a.image.tobytes()).hexdigest()
        == hashlib.sha256(b.image.tobytes()).hexdigest()
    )
    assert a.calibration_json == b.calibration_json
    assert a.image.shape == (480, 640, 3)
    assert not np.array_equal(render(5).image, a.image)


def test_its_calibration_file_reads_as_the_project_reads_it() -> None:
    cell = _cell(0, "given")
    cal = Calibration.from_json(cell.calibration_json)
    assert cal.posed and cal.distorted and len(cal.fiducials) == 4
    # Every part's top centre projects into the image, where the part is drawn.
    for p in cell.layout.parts:
        u, v = cal.project([(p.position[0], p.position[1], p.top)])[0]
        assert 0 <= u < 640 and 0 <= v < 480
    assert _cell(1, "fiducials").calibration.posed is False


def test_all_eight_colours_and_the_hard_conditions_are_drawn() -> None:
    cells = [_cell(s) for s in SEEDS]
    assert all(
        sorted(p.color for p in c.layout.parts)
        == sorted(["red", "orange", "yellow", "green", "blue", "purple", "white", "black"])
        for c in cells
    )
    assert any(c.params["touching"] for c in cells)
    assert any(c.params["hidden"] for c in cells)
    assert all(c.distractors for c in cells)
    assert {c.params["pose"] for c in cells} == {"given", "fiducials"}
    assert all(45.0 <= c.params["camera_elevation"] <= 70.5 for c in cells)


def test_a_dark_floor_beyond_the_far_edge_is_not_a_black_part() -> None:
    # Seen past the table's far edge, the dark floor mapped through a tall black part's
    # top plane lands on the table; it used to count as that part's top face, and eight
    # "black blobs" lost the black peg.
    loc = _located(2, "given")
    assert not [p for p in loc.problems if p.code == "locate/two-blobs"]  # type: ignore[attr-defined]
    black = next(r for r in loc.reports if r.part.color == "black")  # type: ignore[attr-defined]
    assert black.found


def test_a_lone_thin_pole_keeps_its_centre_when_its_ends_are_worn() -> None:
    # Nothing touches it, its silhouette is a few pixels short along the line of sight
    # (blur, its shaded base): that used to be "hidden towards the camera", 2.1 mm off.
    cell = _cell(2, "given")
    verdict = next(v for v in judge(cell, _located(2, "given")) if v.name == "pole white")
    # Measured as a disc of its diameter (tests/test_task_round.py), its sides hold it and
    # the worn ends do not pull it: 0.51 mm off, nothing to flag.
    assert verdict.visible == 1.0 and verdict.found
    assert verdict.error_mm <= 0.6
    assert not verdict.flagged


def test_marker_corners_are_refined_to_a_fraction_of_a_pixel() -> None:
    errors = {"detector": [], "refined": []}
    for seed in SEEDS:
        cell = _cell(seed, "given")
        cal = cell.calibration
        grey = cv2.cvtColor(cell.image, cv2.COLOR_BGR2GRAY)
        seen = detect_markers(cell.image)
        for f in cal.fiducials:
            if f.id in seen:
                truth = cal.undistort(cal.project(f.corners()))
                found = {
                    "detector": cal.undistort(seen[f.id]),
                    "refined": refine_corners(grey, seen[f.id], cal),
                }
                for k, v in found.items():
                    errors[k] += list(np.linalg.norm(v - truth, axis=1))
    assert len(errors["refined"]) >= 4 * 4 * len(SEEDS) // 2
    assert float(np.mean(errors["detector"])) > 0.6  # cv2.aruco's own sub-pixel corners
    assert float(np.mean(errors["refined"])) < 0.25


def test_the_pose_from_fiducials_puts_the_table_within_half_a_millimetre() -> None:
    pts = np.array([[x, y, 0.0] for x in (-200, 0, 200) for y in (100, 300)])
    for seed in (1, 4, 5):
        cal = _cell(seed, "given").calibration
        pose = solve_pose(_cell(seed, "given").image, cal.intrinsics_only())
        back = cal.to_plane(pose.calibration.project(pts), 0.0)
        assert np.linalg.norm(back - pts[:, :2], axis=1).max() < 0.5, seed


@pytest.mark.parametrize("seed", SEEDS)
def test_no_part_is_off_by_more_than_5_mm_without_a_warning(seed: int) -> None:
    verdicts = judge(_cell(seed), _located(seed))
    silent = [v for v in verdicts if v.judged and v.silent]
    assert not silent, silent


MISSED = {1: "peg black and peg orange (100 % visible) not found, pose from fiducials"}


@pytest.mark.parametrize(
    "seed",
    [
        pytest.param(s, marks=pytest.mark.xfail(strict=True, reason=MISSED[s]))
        if s in MISSED
        else s
        for s in SEEDS
    ],
)
def test_every_part_at_least_60_percent_visible_is_found(seed: int) -> None:
    verdicts = judge(_cell(seed), _located(seed))
    missed = [v.name for v in verdicts if v.judged and not v.found]
    assert not missed


FAR = {
    0: "pole black 2.1 mm off (its top lost behind a fiducial's mask), pole white 2.0",
    3: "ring white 2.2 mm off; hole black (partly hidden) 5.8 mm",
    5: "ring white (62 % visible) 5.6 mm off",
}


@pytest.mark.parametrize(
    "seed",
    [
        pytest.param(s, marks=pytest.mark.xfail(strict=True, reason=FAR[s])) if s in FAR else s
        for s in SEEDS
    ],
)
def test_fully_visible_parts_within_2_mm_and_partly_visible_within_5_mm(seed: int) -> None:
    verdicts = judge(_cell(seed), _located(seed))
    bad = [f for v in verdicts for f in v.failures() if v.found]
    assert not bad


def test_fully_visible_boxes_are_within_2_mm() -> None:
    # Blocks and holes (boxes) on every sampled cell: the locator's own shape.
    errors = [
        v.error_mm
        for s in SEEDS
        for v, p in zip(judge(_cell(s), _located(s)), _cell(s).layout.parts, strict=True)
        if v.found and v.visible >= FULL and p.kind in ("block", "hole")
    ]
    assert len(errors) >= 6
    assert max(errors) <= 2.0, errors
