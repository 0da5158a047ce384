"""``vrteach render-cell``, ``locate`` and ``plan`` as subprocesses, and the network pictures."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from vrteach.lang.reader import read
from vrteach.resources import data_dir
from vrteach.task import Calibration, CameraSpec, replan
from vrteach.task.graph import draw, to_dot
from vrteach.world.layout import load_layout

LAYOUTS = data_dir("rulesets") / "layouts"


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vrteach", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
        check=False,
    )


def test_render_locate_plan(tmp_path: Path) -> None:
    task = str(LAYOUTS / "bridge-task.vrl")
    done = run(
        "render-cell",
        task,
        "-o",
        "cell.png",
        "--depth",
        "depth.png",
        "--seed",
        "3",
        "--calibration-out",
        "cal.json",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == (
        "rendered 640x480 cell of 'bridge-task' (block blue, block red, block green, "
        "block yellow)\nwrote cell.png, depth.png, depth-preview.png, cal.json\n"
    )
    image = cv2.imread(str(tmp_path / "cell.png"))
    depth = cv2.imread(str(tmp_path / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert image.shape == (480, 640, 3) and depth.dtype == np.uint16
    preview = cv2.imread(str(tmp_path / "depth-preview.png"), cv2.IMREAD_UNCHANGED)
    assert preview.shape == (480, 640, 3) and preview.dtype == np.uint8

    done = run(
        "locate",
        "cell.png",
        "--calibration",
        "cal.json",
        "--parts",
        task,
        "--depth",
        "depth.png",
        "--overlay",
        "overlay.png",
        "--layout-out",
        "located.vrl",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "located 4 parts of 'bridge-task':"
    assert [line.split()[0:2] for line in lines[1:]] == [
        ["block", "blue"],
        ["block", "red"],
        ["block", "green"],
        ["block", "yellow"],
    ]
    assert all(line.endswith("height from depth") for line in lines[1:])
    assert (tmp_path / "overlay.png").is_file()
    located = load_layout(tmp_path / "located.vrl")
    truth = load_layout(task)
    for a, b in zip(located.parts, truth.parts, strict=True):
        assert abs(a.position[0] - b.position[0]) < 2 and abs(a.position[1] - b.position[1]) < 2

    done = run(
        "locate", "cell.png", "--calibration", "cal.json", "--parts", task, "--json", cwd=tmp_path
    )
    data = json.loads(done.stdout)
    assert [p["part"] for p in data["parts"]] == [
        "block blue",
        "block red",
        "block green",
        "block yellow",
    ]
    assert data["parts"][0]["height_from"] == "description"

    teach = str(LAYOUTS / "bridge-teach.vrl")
    done = run(
        "plan",
        teach,
        "--layout",
        "located.vrl",
        "--teach",
        teach,
        "--graph",
        "net.png",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert "planned order:  op1-op2-op4-op3" in done.stdout
    assert cv2.imread(str(tmp_path / "net.png")) is not None


def test_locate_error_writes_the_overlay(tmp_path: Path) -> None:
    task = str(LAYOUTS / "peg-in-hole-task.vrl")
    assert (
        run(
            "render-cell", task, "-o", "cell.png", "--calibration-out", "cal.json", cwd=tmp_path
        ).returncode
        == 0
    )
    parts = tmp_path / "parts.vrl"
    parts.write_text(
        "(deflayout expected (part peg green (position 0 0 0) (size 18 18 55))\n"
        "  (part block orange (position 0 0 0) (size 40 40 40)))\n"
    )
    done = run(
        "locate",
        "cell.png",
        "--calibration",
        "cal.json",
        "--parts",
        "parts.vrl",
        "--overlay",
        "debug.png",
        cwd=tmp_path,
    )
    assert done.returncode == 4  # partial: the peg was located, the block was not
    assert done.stdout.splitlines()[0] == "located 1 of 2 parts of 'expected':"
    assert done.stdout.splitlines()[2] == "  block orange   NOT LOCATED"
    assert done.stderr == (
        "cannot locate 1 of 2 parts: part 'block orange' not found: no orange blob\n"
        "hint: the debug overlay (masks, blobs, labels) is in debug.png\n"
    )
    assert cv2.imread(str(tmp_path / "debug.png")).shape == (480, 640, 3)


def test_plan_command(tmp_path: Path) -> None:
    cmds = tmp_path / "bridge.cmd"
    cmds.write_text(
        "(pick_up BLOCK BLUE) (put BLOCK BLUE on TABLE at -60 300)\n"
        "(pick_up BLOCK RED) (put BLOCK RED on TABLE at 60 300)\n"
        "(pick_up BLOCK GREEN) (put BLOCK GREEN on BLOCK BLUE and BLOCK RED)\n"
        "(pick_up BLOCK YELLOW) (put BLOCK YELLOW on TABLE at 0 300)\n"
    )
    task = str(LAYOUTS / "bridge-task.vrl")
    done = run("plan", "bridge.cmd", "--layout", task, "--graph", "net.dot", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-3:] == [
        "operator order: op1-op2-op3-op4",
        "planned order:  op1-op2-op4-op3",
        "  op4 (put BLOCK YELLOW on TABLE at 0.0 300.0) now comes before op3 (put BLOCK GREEN "
        "on BLOCK BLUE and BLOCK RED): access constraint: once BLOCK GREEN is in place it "
        "blocks the rv-m1 approach for the placement of BLOCK YELLOW",
    ]
    assert (tmp_path / "net.dot").read_text().startswith("digraph precedence {")
    done = run(
        "plan", "bridge.cmd", "--layout", task, "--robot-model", "pusher", "--json", cwd=tmp_path
    )
    data = json.loads(done.stdout)
    assert data["planned_order"] == ["op1", "op2", "op3", "op4"] and data["unchanged"]
    done = run("plan", "bridge.cmd", "--layout", task, "--graph", "net.svg", cwd=tmp_path)
    assert done.returncode == 1
    assert done.stderr == "--graph net.svg: the file name must end in .png or .dot\n"
    done = run("plan", "missing.cmd", "--layout", task, cwd=tmp_path)
    assert (done.returncode, done.stderr) == (1, "missing.cmd: no such file\n")


def test_graph_pictures() -> None:
    layout = load_layout(LAYOUTS / "bridge-task.vrl")
    commands = read(
        "(pick_up BLOCK BLUE) (put BLOCK BLUE on TABLE at -60 300)"
        "(pick_up BLOCK RED) (put BLOCK RED on TABLE at 60 300)"
        "(pick_up BLOCK GREEN) (put BLOCK GREEN on BLOCK BLUE and BLOCK RED)"
        "(pick_up BLOCK YELLOW) (put BLOCK YELLOW on TABLE at 0 300)"
    )
    plan = replan(commands, layout)
    dot = to_dot(plan)
    assert '  op4 -> op3 [color="red", label="access: BLOCK GREEN"' in dot
    assert '  op1 -> op3 [color="blue", label="support: BLOCK BLUE"' in dot
    assert "planned order: op1-op2-op4-op3" in dot
    assert 'op3 [label="op3\\nput BLOCK GREEN on BLOCK BLUE and BLOCK RED", penwidth=3' in dot
    img = draw(plan)
    assert img.ndim == 3 and img.shape[2] == 3 and img.shape[0] > 200
    assert (img != 255).any()


def test_locate_partial_and_options(tmp_path: Path) -> None:
    task = str(LAYOUTS / "bridge-task.vrl")
    assert (
        run(
            "render-cell",
            task,
            "-o",
            "c.png",
            "--hostile",
            "--seed",
            "3",
            "--calibration-out",
            "cal.json",
            cwd=tmp_path,
        ).returncode
        == 0
    )
    cal = json.loads((tmp_path / "cal.json").read_text())
    assert len(cal["fiducials"]) == 4 and len(cal["distortion"]) == 5
    done = run(
        "locate",
        "c.png",
        "--calibration",
        "cal.json",
        "--parts",
        task,
        "--pose",
        "fiducials",
        "--json",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["complete"] is True
    assert [p["found"] for p in data["parts"]] == [True] * 4
    done = run(
        "locate",
        "c.png",
        "--calibration",
        "cal.json",
        "--parts",
        task,
        "--no-table-only",
        "--no-balance",
        cwd=tmp_path,
    )
    assert done.returncode in (0, 4)
    assert done.stdout.startswith("located ")


def test_a_broken_png_is_one_clear_line(tmp_path: Path) -> None:
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 40)
    (tmp_path / "cal.json").write_text(json.dumps(CameraSpec().calibration().to_json()))
    done = run(
        "locate",
        "bad.png",
        "--calibration",
        "cal.json",
        "--parts",
        str(LAYOUTS / "bridge-task.vrl"),
        cwd=tmp_path,
    )
    assert done.returncode == 1
    assert done.stderr == "bad.png: not an image OpenCV can read\n"


def test_calibrate_camera_from_chessboard_images(tmp_path: Path) -> None:
    calib = CameraSpec(distortion=(-0.2, 0.05, 0.0, 0.0, 0.0)).calibration()
    names = []
    for k, (rx, ry, dx, dy) in enumerate(
        [
            (0.0, 0.0, 0, 0),
            (0.3, 0.0, -60, -45),
            (-0.3, 0.1, 60, 45),
            (0.1, 0.35, -60, 45),
            (0.2, -0.3, 60, -45),
            (-0.2, -0.2, 0, 40),
            (0.25, 0.25, 50, 0),
        ]
    ):
        img = _board_view(calib, rx, ry, dx, dy)
        names.append(f"b{k}.png")
        cv2.imwrite(str(tmp_path / names[-1]), img)
    (tmp_path / "markers.json").write_text('[{"id": 0, "center": [-255, 30], "size": 30}]')
    done = run(
        "calibrate-camera",
        *names,
        "--board",
        "9x6",
        "--square",
        "25",
        "--fiducials",
        "markers.json",
        "--table-color",
        "125,150,172",
        "-o",
        "intr.json",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("board found in 7 of 7 images; reprojection error 0.")
    got = Calibration.load(tmp_path / "intr.json")
    assert not got.posed
    assert got.fiducials[0].id == 0 and got.table_color == (125.0, 150.0, 172.0)
    assert got.camera_matrix[0, 0] == pytest.approx(760.0, rel=0.01)
    assert got.distortion[0] == pytest.approx(-0.2, abs=0.03)
    done = run(
        "calibrate-camera",
        names[0],
        "--board",
        "9x6",
        "--square",
        "25",
        "-o",
        "x.json",
        cwd=tmp_path,
    )
    assert done.returncode == 1
    assert done.stderr.startswith(
        "the 9x6 chessboard was found in 1 of 1 images; at least 3 views are needed"
    )


def _board_view(calib: Calibration, rx: float, ry: float, dx: float, dy: float) -> np.ndarray:
    # A 10x7-square board of 25 mm squares, turned and moved in front of the camera,
    # drawn through the lens (each square's corners projected with the distortion).
    rvec = np.array([rx, ry, 0.0])
    t = np.array([-125.0 + dx, -87.5 + dy, 430.0])
    img = np.full((480, 640, 3), 235, np.uint8)
    k, d = calib.camera_matrix, calib.distortion
    for i in range(10):
        for j in range(7):
            if (i + j) % 2:
                continue
            sq = np.array([(i, j, 0), (i + 1, j, 0), (i + 1, j + 1, 0), (i, j + 1, 0)], float)
            edge = (
                np.vstack(
                    [
                        sq[a] + (sq[(a + 1) % 4] - sq[a]) * s
                        for a in range(4)
                        for s in np.linspace(0, 1, 6)[:-1]
                    ]
                )
                * 25.0
            )
            uv, _ = cv2.projectPoints(edge, rvec, t, k, d)
            cv2.fillPoly(
                img,
                [np.rint(uv.reshape(-1, 2) * 4).astype(np.int32)],
                (20, 20, 20),
                lineType=cv2.LINE_AA,
                shift=2,
            )
    return cv2.GaussianBlur(img, (3, 3), 0)
