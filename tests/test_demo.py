"""`vrteach demo` (what `make demo` runs) and `vrteach teach`, as subprocesses."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2

from vrteach.demo import final_checks
from vrteach.lang.forms import List
from vrteach.lang.reader import read

CASES = ("peg-in-hole", "rings-on-pole", "block-on-blocks", "bridge")


def vrteach(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vrteach", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
        check=False,
    )


def test_demo_runs_every_case_and_every_check_passes(tmp_path: Path) -> None:
    done = vrteach("demo", "--out", "out", cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    out = done.stdout
    for case in CASES:
        assert f"### {case}:" in out
    for stage in ("recognise", "locate", "bind", "plan", "expand", "run"):
        assert out.count(f"-- {stage} (") == len(CASES)
    assert "(pick_up PEG GREEN)\n" in out.replace("   ", "")
    assert "put RING RED on POLE GREEN" in out
    assert "put BLOCK YELLOW on BLOCK RED and BLOCK GREEN" in out
    assert "| bridge | 8 | op1-op2-op4-op3 (replanned) |" in out
    assert "4/4 cases pass" in out
    assert "FAIL" not in out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert [c["case"] for c in summary["cases"]] == list(CASES)
    assert all(c["ok"] for c in summary["cases"])
    for case in CASES:
        folder = tmp_path / "out" / case
        for name in ("storyboard.png", "cell.png", "overlay.png", "network.png"):
            image = cv2.imread(str(folder / name))
            assert image is not None and image.size > 0, f"{case}/{name}"
        assert (folder / "program.rvm").read_text().startswith("; vrteach program/1\n")
        assert (folder / "journal.jsonl").stat().st_size > 0
        assert (folder / "network.dot").read_text().startswith("digraph")


def test_final_checks_catch_a_part_in_the_wrong_place() -> None:
    commands = [c for c in read("(pick_up peg green) (put peg green into hole red)")]
    assert all(isinstance(c, List) for c in commands)
    scene = {
        "parts": [
            {
                "part": "peg green",
                "position": [0, 0, 0],
                "support": ["table"],
                "inserted_in": None,
                "around": None,
            }
        ]
    }
    (check,) = final_checks(commands, scene)  # type: ignore[arg-type]
    assert (check.what, check.ok) == ("(put peg green into hole red)", False)


def test_teach_chains_the_stages_from_files(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parent.parent / "rulesets" / "layouts"
    teach, task = root / "peg-in-hole-teach.vrl", root / "peg-in-hole-task.vrl"
    done = vrteach(
        "simulate-demo", str(teach), "--layout", str(teach), "-o", "d.glove.jsonl", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    done = vrteach(
        "render-cell",
        str(task),
        "-o",
        "cell.png",
        "--depth",
        "depth.png",
        "--calibration-out",
        "cal.json",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    done = vrteach(
        "teach",
        "--demo",
        "d.glove.jsonl",
        "--layout",
        str(teach),
        "--camera",
        "cell.png",
        "--depth",
        "depth.png",
        "--calibration",
        "cal.json",
        "--parts",
        str(task),
        "--journal",
        "run.jsonl",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "== recognise" in done.stdout and "== run" in done.stdout
    assert "peg green" in done.stdout and "in hole red" in done.stdout
    done = vrteach(
        "teach",
        "--demo",
        "d.glove.jsonl",
        "--layout",
        str(teach),
        "--until",
        "recognise",
        "--json",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert [s["stage"] for s in data["stages"]] == ["recognise"]
    assert data["stages"][0]["value"]["commands"] == [
        "(pick_up PEG GREEN)",
        "(put PEG GREEN into HOLE RED)",
    ]


def test_teach_stops_at_the_failing_stage(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parent.parent / "rulesets" / "layouts"
    teach = root / "peg-in-hole-teach.vrl"
    (tmp_path / "other.vrl").write_text(
        "(deflayout other (part peg blue (position 0 300 0) (size 20 20 60))"
        " (part hole red (position 100 300 0) (size 60 60 30) (bore 22)))\n"
    )
    vrteach(
        "simulate-demo", str(teach), "--layout", str(teach), "-o", "d.glove.jsonl", cwd=tmp_path
    )
    done = vrteach(
        "teach",
        "--demo",
        "d.glove.jsonl",
        "--layout",
        str(teach),
        "--task-layout",
        "other.vrl",
        cwd=tmp_path,
    )
    assert done.returncode == 1
    assert "stage bind failed:" in done.stderr
    assert "missing part" in done.stderr
