"""The pictures explain themselves: network labels wrapped and clear of each other for 12+
operations, the depth preview, the summaries that link every picture."""

from __future__ import annotations

import io
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from vrteach.demo import depth_preview, run_demo
from vrteach.task import replan
from vrteach.task.graph import _free_spot, _overlap, _wrap, draw
from vrteach.task.workload import random_workload


@pytest.mark.parametrize("text", ["put BEAM PURPLE1 on BLOCK CYAN1 and BLOCK BLUE1", "x " * 40])
def test_wrapped_lines_fit_the_box_and_keep_every_word(text: str) -> None:
    lines = _wrap(text, 228, 0.38)
    assert " ".join(lines).split() == text.split()
    for line in lines:
        assert cv2.getTextSize(line, cv2.FONT_HERSHEY_SIMPLEX, 0.38, 1)[0][0] <= 228


def test_labels_are_placed_clear_of_what_is_taken() -> None:
    taken = [(0, 0, 100, 20), (0, 22, 100, 42)]
    rect = _free_spot(10, 5, 50, 12, taken, 500)
    assert not any(_overlap(rect, t) for t in taken)
    assert rect[2] - rect[0] == 50 and rect[3] - rect[1] == 12


def test_a_network_of_14_operations_is_drawn_whole() -> None:
    work = random_workload(3, 14)
    plan = replan(work.commands, work.layout, "rv-m1")
    img = draw(plan)
    assert img.shape[0] > 14 * 60  # a box per operation, sized to its wrapped text
    assert (img != 255).any()


def test_depth_preview_maps_near_to_warm_and_keeps_no_reading_black() -> None:
    depth = np.array([[0, 800, 850, 900]], np.uint16)
    picture = depth_preview(depth)
    assert picture.shape == (1, 4, 3) and picture.dtype == np.uint8
    assert picture[0, 0].tolist() == [0, 0, 0]
    near, far = picture[0, 1], picture[0, 3]
    assert near[2] > near[0] and far[0] > far[2]  # BGR: red near, blue far


def test_demo_summaries_link_every_picture_and_the_index_every_case(tmp_path: Path) -> None:
    (result,) = run_demo(tmp_path, ["peg-in-hole"], stream=io.StringIO())
    assert result.ok
    folder = tmp_path / "peg-in-hole"
    summary = (folder / "summary.md").read_text()
    links = set(re.findall(r"\]\(([^)]+)\)", summary))
    pictures = {p.name for p in folder.glob("*.png")}
    assert pictures <= links, pictures - links
    assert all((folder / link).is_file() for link in links)
    index = (tmp_path / "index.md").read_text()
    assert "## [peg-in-hole](peg-in-hole/summary.md)" in index
    for name in pictures:
        assert f"(peg-in-hole/{name})" in index
    depth = cv2.imread(str(folder / "cell-depth.png"), cv2.IMREAD_UNCHANGED)
    assert depth.dtype == np.uint16 and depth.ndim == 2
    preview = cv2.imread(str(folder / "cell-depth-preview.png"), cv2.IMREAD_UNCHANGED)
    assert preview.dtype == np.uint8 and preview.shape == (*depth.shape, 3)
