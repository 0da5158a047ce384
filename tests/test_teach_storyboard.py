"""Storyboards: one frame per command, collision feedback in white and grey."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from vrteach.teach.session import Recognition, demonstrate, load_case, recognise
from vrteach.teach.storyboard import LEGEND_HEIGHT, FrameGeometry, FramePainter, frames, render
from vrteach.world.scene import Scene

WHITE = np.array([255, 255, 255], np.uint8)
GREY = np.array([128, 128, 128], np.uint8)


@pytest.fixture(scope="module")
def bridge() -> Recognition:
    return recognise(demonstrate("bridge", seed=2), load_case("bridge").layout)


def tile(sheet: np.ndarray, index: int, w: int, h: int, per_row: int = 4) -> np.ndarray:
    r, c = divmod(index, per_row)
    return sheet[r * (h + 4) : r * (h + 4) + h, c * (w + 4) : c * (w + 4) + w]


def test_png_has_one_frame_per_command(bridge: Recognition, tmp_path: Path) -> None:
    path = bridge.storyboard(tmp_path / "bridge.png")
    image = cv2.imread(str(path))
    painter = FramePainter(Scene.from_layout(bridge.layout), FrameGeometry())
    w, h = FrameGeometry().width, painter.height
    assert (w, h) == (360, 428)
    # 8 commands, 4 to a row, the legend of the collision colours below
    assert image.shape == (2 * h + 4 + LEGEND_HEIGHT, 4 * w + 3 * 4, 3)
    assert np.array_equal(image, render(frames(bridge)))
    one = recognise(demonstrate("peg-in-hole", seed=1), load_case("peg-in-hole").layout)
    assert render(frames(one), per_row=4).shape == (h + LEGEND_HEIGHT, 2 * w + 4, 3)


def test_collision_frame_is_white_where_the_gripper_is_and_grey_where_block_c_is(
    bridge: Recognition,
) -> None:
    sheet = render(frames(bridge))
    painter = FramePainter(Scene.from_layout(bridge.layout), FrameGeometry())
    w, h = 360, painter.height
    last = bridge.emissions[-1]
    assert [c.b for c in last.before.collisions()] == ["block green", "block green"]
    frame = tile(sheet, 7, w, h)
    gz = last.before.gripper.position[2]
    finger = last.before.gripper.boxes()[1]
    # Top view: a finger of the gripper in white, the middle of block C (green) in grey.
    col, row = painter.top_px(finger.x, finger.y)
    assert np.array_equal(frame[row, col], WHITE)
    c = last.before.part("block green")
    col, row = painter.top_px(c.position[0] - 50.0, c.position[1])
    assert np.array_equal(frame[row, col], GREY)
    # Side view: the finger in white where it passes through C.
    col, row = painter.side_px(finger.x, gz + 5.0)
    assert np.array_equal(frame[row, col], WHITE)
    # Frames without a collision have neither colour anywhere.
    for i in range(7):
        if bridge.emissions[i].before.collisions():
            continue
        f = tile(sheet, i, w, h)
        assert not np.all(f == WHITE, axis=2).any()
        assert not np.all(f == GREY, axis=2).any()


def test_storyboard_of_nothing_shows_the_layout(tmp_path: Path) -> None:
    case = load_case("peg-in-hole")
    stream = demonstrate("peg-in-hole", seed=1)
    result = recognise(stream, case.layout)
    result.emissions.clear()
    shown = frames(result)
    assert [f.caption for f in shown] == ["(no command recognised)"]
