"""Calibration: from a camera, from reference points (homography or DLT), JSON round trip."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vrteach.task.calibration import Calibration
from vrteach.task.camera import CameraSpec
from vrteach.task.errors import CalibrationError

CAM = CameraSpec()
TRUE = CAM.calibration()
TABLE_POINTS = [(-250.0, 100.0), (250.0, 100.0), (250.0, 390.0), (-250.0, 390.0), (0.0, 250.0)]
PROBES = np.array([(x, y, z) for x in (-200, 0, 200) for y in (150, 300) for z in (0, 40, 120)])


def test_projection_and_plane_maps_agree() -> None:
    uv = TRUE.project(PROBES)
    for z in (0.0, 40.0, 120.0):
        pts = PROBES[PROBES[:, 2] == z]
        back = TRUE.to_plane(TRUE.project(pts), z)
        assert np.allclose(back, pts[:, :2], atol=1e-6)
    assert uv.shape == (len(PROBES), 2)
    assert np.allclose(TRUE.centre, CAM.position)


def test_backproject_inverts_depth() -> None:
    cam_z = (PROBES @ TRUE.rotation.T + TRUE.translation)[:, 2]
    assert np.allclose(TRUE.backproject(TRUE.project(PROBES), cam_z), PROBES, atol=1e-6)


def test_four_table_points_recover_the_camera() -> None:
    pixels = TRUE.project([(x, y, 0.0) for x, y in TABLE_POINTS[:4]])
    calib = Calibration.from_points(pixels, TABLE_POINTS[:4], (640, 480))
    assert calib.camera_matrix[0, 0] == pytest.approx(CAM.focal, rel=1e-6)
    assert np.allclose(calib.centre, CAM.position, atol=1e-3)
    # Height correction needs the full camera: points above the table project right too.
    assert np.abs(calib.project(PROBES) - TRUE.project(PROBES)).max() < 1e-3


def test_noisy_table_points_are_still_good_to_a_millimetre() -> None:
    rng = np.random.default_rng(3)
    grid = [(x, y) for x in (-250.0, -80.0, 80.0, 250.0) for y in (100.0, 250.0, 390.0)]
    pixels = TRUE.project([(x, y, 0.0) for x, y in grid]) + rng.normal(0, 0.2, (len(grid), 2))
    calib = Calibration.from_points(pixels, grid, (640, 480))
    top = PROBES[PROBES[:, 2] == 40.0]
    err = np.linalg.norm(calib.to_plane(TRUE.project(top), 40.0) - top[:, :2], axis=1)
    assert err.max() < 1.0


def test_points_at_two_heights_use_the_dlt() -> None:
    pts = [(x, y, z) for x, y in TABLE_POINTS for z in (0.0, 60.0)]
    calib = Calibration.from_points(TRUE.project(pts), pts, (640, 480))
    assert np.abs(calib.project(PROBES) - TRUE.project(PROBES)).max() < 1e-6


def test_json_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "cal.json"
    TRUE.save(path)
    again = Calibration.load(path)
    assert np.allclose(again.projection, TRUE.projection)
    assert again.image_size == (640, 480)
    data = json.loads(path.read_text())
    assert data["format"] == "vrteach-calibration/1"


def test_points_file(tmp_path: Path) -> None:
    pixels = TRUE.project([(x, y, 0.0) for x, y in TABLE_POINTS])
    path = tmp_path / "points.json"
    path.write_text(
        json.dumps(
            {
                "format": "vrteach-calibration/1",
                "image_size": [640, 480],
                "points": [
                    {"pixel": list(map(float, uv)), "table": list(xy)}
                    for uv, xy in zip(pixels, TABLE_POINTS, strict=True)
                ],
            }
        )
    )
    assert np.allclose(Calibration.load(path).centre, CAM.position, atol=1e-3)


@pytest.mark.parametrize(
    ("pixels", "points", "message"),
    [
        (
            [(0, 0), (1, 1), (2, 0)],
            [(0, 0), (1, 1), (2, 0)],
            "calibration: need at least 4 reference points, got 3",
        ),
        (
            [(0, 0)] * 4,
            [(0, 0, 0), (1, 0, 5), (0, 1, 0), (1, 1, 5)],
            "calibration: points at several heights need at least 6 of them",
        ),
        ([(0, 0)] * 4, [(0, 0)] * 3, "calibration: 4 pixels but 3 table points"),
    ],
)
def test_bad_points(pixels: list, points: list, message: str) -> None:
    with pytest.raises(CalibrationError) as err:
        Calibration.from_points(pixels, points, (640, 480))
    assert str(err.value) == message


def test_looking_straight_down_needs_more_than_table_points() -> None:
    cam = CameraSpec(position=(0.0, 250.0, 800.0), target=(0.0, 250.0001, 0.0))
    truth = cam.calibration()
    pixels = truth.project([(x, y, 0.0) for x, y in TABLE_POINTS])
    with pytest.raises(CalibrationError) as err:
        Calibration.from_points(pixels, TABLE_POINTS, (640, 480))
    assert err.value.code == "calibration/degenerate"


def test_bad_file(tmp_path: Path) -> None:
    path = tmp_path / "x.json"
    path.write_text('{"format": "something-else"}')
    with pytest.raises(CalibrationError) as err:
        Calibration.load(path)
    assert str(err.value) == (
        f"{path}: not a calibration file: expected format 'vrteach-calibration/1'"
    )
    path.write_text(
        '{"format": "vrteach-calibration/1", "image_size": [640, 480], '
        '"camera_matrix": [[1, 0], [0, 1]], "rotation": [], "translation": []}'
    )
    with pytest.raises(CalibrationError) as err:
        Calibration.load(path)
    assert str(err.value) == (
        f"{path}: calibration: camera_matrix must be finite numbers of shape (3, 3), got (2, 2)"
    )


def test_a_missing_field_is_named_with_the_file(tmp_path: Path) -> None:
    path = tmp_path / "cal.json"
    path.write_text(
        '{"format": "vrteach-calibration/1", "image_size": [640, 480], '
        '"camera_matrix": [[700, 0, 320], [0, 700, 240], [0, 0, 1]], "translation": [0, 0, 1]}'
    )
    with pytest.raises(CalibrationError) as err:
        Calibration.load(path)
    assert err.value.code == "calibration/missing"
    assert str(err.value) == (
        f"{path}: calibration: missing field 'rotation' (numbers of shape (3, 3))"
    )
