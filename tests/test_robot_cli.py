"""``vrteach run`` and ``vrteach robot`` as subprocesses, output pinned."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from robot_cases import PEG_LAYOUT, PEG_PROGRAM

from vrteach.robot.journal import read_journal

SIM = "movemaster+sim://?time_scale=0"


def _vrteach(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vrteach", *args],
        capture_output=True,
        text=True,
        input=stdin,
        timeout=120,
    )


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path]:
    program = tmp_path / "peg.prog"
    program.write_text(PEG_PROGRAM.to_text())
    layout = tmp_path / "peg.vrl"
    layout.write_text(PEG_LAYOUT.to_text())
    return program, layout


def test_run_on_the_simulated_controller(files: tuple[Path, Path], tmp_path: Path) -> None:
    program, layout = files
    journal = tmp_path / "run.jsonl"
    done = _vrteach(
        "run", str(program), "--robot", SIM, "--layout", str(layout), "--journal", str(journal)
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == (
        "completed: 11 program lines, 40 wire commands confirmed\n"
        f"journal: {journal}\n"
        "pose: 100.0,300.0,100.0,-90.0,0.0\n"
        "  peg green: (100.0,300.0,6.0) in hole red\n"
        "  hole red: (100.0,300.0,0.0) on table\n"
    )
    # Not a terminal: plain progress lines.
    assert done.stderr.splitlines()[:2] == ["[1/11] NT", "[2/11] SP 5"]
    assert read_journal(journal).records[-1] == {"event": "finished", "run": 1}


def test_run_json(files: tuple[Path, Path]) -> None:
    program, layout = files
    done = _vrteach(
        "run", str(program), "--robot", "sim://?time_scale=0", "--layout", str(layout), "--json"
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["completed"] is True and result["error"] is None
    assert result["final_pose"] == [100.0, 300.0, 100.0, -90.0, 0.0]
    assert done.stderr == ""


def test_dry_run_and_rejection(files: tuple[Path, Path]) -> None:
    program, _ = files
    done = _vrteach("run", str(program), "--robot", "movemaster:///dev/ttyUSB9", "--dry-run")
    assert done.returncode == 1
    assert done.stdout == ""
    assert done.stderr == (
        "program rejected: 1 violation, nothing was sent\n"
        f"  command 9 ({program}:10:1): MS 100.0,300.0,52.0,-90.0,0.0: a guarded motion "
        "needs a force-torque sensor\n"
        "hint: this robot has no force-torque sensor to watch guarded motions; --allow-unguarded "
        "runs them anyway, in steps and unwatched (nothing stops the arm on contact)\n"
    )
    done = _vrteach(
        "run",
        str(program),
        "--robot",
        "movemaster:///dev/ttyUSB9",
        "--dry-run",
        "--allow-unguarded",
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "; 11 program lines checked, nothing sent"
    assert lines[1:5] == [
        "NT",
        "TL 150  ; preamble: the model assumes it (--tool-length)",
        "SP 5",
        "GO",
    ]
    done = _vrteach(
        "run",
        str(program),
        "--robot",
        "movemaster:///dev/ttyUSB9",
        "--dry-run",
        "--allow-unguarded",
        "--tool-length",
        "120",
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[2] == (
        "TL 120  ; preamble: the model assumes it (--tool-length)"
    )


def test_resume_after_a_bad_port(files: tuple[Path, Path], tmp_path: Path) -> None:
    program, _ = files
    done = _vrteach(
        "run", str(program), "--robot", "movemaster:///dev/nonexistent-rv-m1", "--allow-unguarded"
    )
    assert done.returncode == 1
    assert done.stderr.startswith("cannot open serial port '/dev/nonexistent-rv-m1': ")
    assert "hint: check the device path" in done.stderr
    done = _vrteach("run", str(program), "--robot", SIM, "--resume", str(tmp_path / "none"))
    assert done.returncode == 1
    assert done.stderr.startswith(f"cannot read journal '{tmp_path / 'none'}': ")


def test_console() -> None:
    done = _vrteach(
        "robot", "sim://?time_scale=0", stdin="NT\nWH\nMO 3\nER\nXX\n!PR 1\nSP 10\nquit\n"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == (
        "ok\n"
        "+.0,+160.0,+328.0,-90.0,+.0\n"
        "Error Mode II (command or position error) after 'MO 3'\n"
        "RS sent: Error Mode II reset\n"
        "0\n"
        "unknown RV-M1 command 'XX'\n"
        "+.0,+.0,+.0,+.0,+.0\n"
        "SP n = 10 is out of range 0..9\n"
    )
