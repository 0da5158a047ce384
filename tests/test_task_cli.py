"""``vrteach render-cell``, ``locate`` and ``plan`` as subprocesses, and the network pictures."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np

from vrteach.lang.reader import read
from vrteach.resources import data_dir
from vrteach.task import replan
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
    assert done.returncode == 1
    assert done.stdout == ""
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
