"""The whole-program check, the journal format, dry runs and the run result."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from robot_cases import CASES, PEG_LAYOUT, PEG_PROGRAM

from vrteach.robot.check import CheckConfig, check_program
from vrteach.robot.errors import JournalError, ProgramRejected
from vrteach.robot.executor import plan_program, run_program
from vrteach.robot.journal import read_journal
from vrteach.rules.program import parse_program

BAD = parse_program(
    """; vrteach program/1
NT
SP 12
MP 0.0,700.0,100.0,-90.0,0.0
MO 9
MP 100.0,300.0,10.0,-90.0,0.0
MP 0.0,300.0,100.0,-90.0,0.0
MS 0.0,300.0,40.0,-90.0,0.0  @mode fz=-20.0..2.0
MP 0.0,300.0,1.25,-90.0,0.0
""",
    "bad.prog",
)


def test_rejects_listing_every_violation_before_opening_the_port() -> None:
    with pytest.raises(ProgramRejected) as info:
        run_program(BAD, "movemaster:///dev/does-not-exist", layout=PEG_LAYOUT)
    assert info.value.render() == (
        "program rejected: 6 violations, nothing was sent\n"
        "  command 2 (bad.prog:3:1): SP 12: SP n = 12 is out of range 0..9\n"
        "  command 3 (bad.prog:4:1): MP 0.0,700.0,100.0,-90.0,0.0: unreachable: the wrist is "
        "700.3 mm from the shoulder, beyond the arm's reach\n"
        "  command 4 (bad.prog:5:1): MO 9: position 9 is not defined\n"
        "  command 5 (bad.prog:6:1): MP 100.0,300.0,10.0,-90.0,0.0: the gripper would cut 4.7 "
        "mm into hole red at the target\n"
        "  command 7 (bad.prog:8:1): MS 0.0,300.0,40.0,-90.0,0.0: a guarded motion needs a "
        "force-torque sensor\n"
        "  command 8 (bad.prog:9:1): MP 0.0,300.0,1.2,-90.0,0.0: MP z = 1.25 is finer than the "
        "RV-M1's 0.1 resolution"
    )
    assert info.value.code == "robot/rejected"


def test_clearance_sees_the_table_and_a_misaligned_insertion() -> None:
    program = parse_program(
        """; vrteach program/1
NT
MP 0.0,300.0,100.0,-90.0,0.0
MS 0.0,300.0,40.0,-90.0,0.0
GC
MS 0.0,300.0,100.0,-90.0,0.0
MP 80.0,300.0,100.0,-90.0,0.0
MS 80.0,300.0,52.0,-90.0,0.0
MP 0.0,350.0,-10.0,-90.0,0.0
""",
        "clear.prog",
    )
    assert check_program(program, layout=PEG_LAYOUT) == [
        "command 7 (clear.prog:8:1): MS 80.0,300.0,52.0,-90.0,0.0: "
        "the held peg green would cut 8.4 mm into hole red on the way",
        "command 8 (clear.prog:9:1): MP 0.0,350.0,-10.0,-90.0,0.0: "
        "the held peg green would cut 50.0 mm into the table at the target",
    ]


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_experiments_pass_the_check(name: str) -> None:
    layout, program = CASES[name]
    assert check_program(program, layout=layout) == []


def test_origin_is_named() -> None:
    program = parse_program("; vrteach program/1\nSP 10\n", "o.prog")
    from dataclasses import replace

    tagged = replace(program, primitives=(replace(program[0], origin="pick_up PEG GREEN"),))
    assert check_program(tagged) == [
        "command 1 (o.prog:2:1): SP 10 [from pick_up PEG GREEN]: SP n = 10 is out of range 0..9"
    ]


def test_dry_run_sends_nothing() -> None:
    result = run_program(
        PEG_PROGRAM,
        "movemaster:///dev/does-not-exist",
        dry_run=True,
        layout=PEG_LAYOUT,
        sensor=None,
    )
    assert not result.completed
    assert [r["command"] for r in result.records] == plan_program(PEG_PROGRAM)
    assert plan_program(PEG_PROGRAM)[:2] == [
        "NT",
        "TL 150  ; preamble: the model assumes it (--tool-length)",
    ]
    assert plan_program(PEG_PROGRAM)[4:7] == [
        "MP 0.0,300.0,100.0,-90.0,0.0",
        "PD 629,0.0,300.0,40.0,-90.0,0.0",
        "MS 629,10",
    ]
    assert plan_program(PEG_PROGRAM)[11] == (
        "MS 100.0,300.0,52.0,-90.0,0.0  ; guarded (fz=-20.0..2.0): MP steps"
    )


def test_journal_records(tmp_path: Path) -> None:
    journal = tmp_path / "j.jsonl"
    result = run_program(PEG_PROGRAM, "sim://", layout=PEG_LAYOUT, journal=journal, time_scale=0)
    assert result.journal == journal
    lines = [json.loads(x) for x in journal.read_text().splitlines()]
    assert lines[0]["format"] == "vrteach-robot-journal/1"
    assert lines[0]["program"] == PEG_PROGRAM.to_json()
    assert lines[1] == {"event": "start", "resume": False, "run": 1}
    assert lines[4] == {
        "attempt": 0,
        "command": "NT",
        "index": 0,
        "role": "program",
        "run": 1,
        "seq": 2,
        "state": "sent",
        "step": 0,
    }
    # Where NT ends is not taken from the model: it is read back with WH — after the
    # preamble's TL, so that the pose is read in the frame of the tool the model assumes.
    assert lines[5] == {"error": 0, "pose": None, "reply": None, "seq": 2, "state": "done"}
    assert lines[6] == {"index": 0, "state": "complete"}
    assert (lines[7]["command"], lines[7]["role"]) == ("TL 150", "prepare")
    assert lines[9]["command"] == "WH" and lines[9]["role"] == "query"
    assert lines[10] == {
        "error": 0,
        "pose": [0.0, 160.0, 328.0, -90.0, 0.0],
        "reply": "+.0,+160.0,+328.0,-90.0,+.0",
        "seq": 4,
        "state": "done",
    }
    readings = [r for r in lines if "reading" in r]
    assert len(readings) == 24  # 48 mm down in 2 mm steps, a reading after each
    assert readings[-1]["reading"]["fz"] == 0.0  # the peg hangs free in the bore
    assert lines[-1] == {"event": "finished", "run": 1}
    assert [r["command"] for r in result.records][:5] == ["WH", "NT", "TL 150", "WH", "SP 5"]
    assert result.records[2]["role"] == "prepare"


def test_truncated_last_line_is_tolerated(tmp_path: Path) -> None:
    journal = tmp_path / "j.jsonl"
    run_program(PEG_PROGRAM, "sim://", layout=PEG_LAYOUT, journal=journal, time_scale=0)
    text = journal.read_text()
    journal.write_text(text + '{"seq": 99, "sta')
    data = read_journal(journal)
    assert data.notes == [
        f"line {text.count(chr(10)) + 1} is incomplete (the run stopped while writing it)"
    ]
    journal.write_text('{"seq": 1}\n')
    with pytest.raises(JournalError) as info:
        read_journal(journal)
    assert info.value.message == (
        f"{journal}: not a vrteach robot journal (expected a 'vrteach-robot-journal/1' header)"
    )


def test_gc_that_grasps_nothing_and_the_roll_frame() -> None:
    layout, _ = CASES["blocks"]
    program = parse_program(
        """; vrteach program/1
NT
GO
MP 0.0,370.0,80.0,-90.0,0.0
MS 0.0,370.0,15.0,-90.0,0.0
GC
MS 0.0,370.0,100.0,-90.0,0.0
""",
        "roll.prog",
    )
    # Roll 0 leaves the fingers along the bridge's 160 mm: they cannot close on it.
    assert check_program(program, layout=layout) == [
        "command 4 (roll.prog:5:1): MS 0.0,370.0,15.0,-90.0,0.0: "
        "the gripper would cut 5.7 mm into block yellow on the way",
        "command 5 (roll.prog:6:1): GC: "
        "block yellow is 160.0 mm across the fingers, which open 60.0 mm (turn the roll?)",
    ]
    off_axis = parse_program(
        """; vrteach program/1
NT
GO
MP 100.0,280.0,60.0,-90.0,0.0
MS 100.0,280.0,5.0,-90.0,0.0
GC
""",
        "ring.prog",
    )
    rings, _ = CASES["rings"]
    # Off the y axis the fingers turn with the waist (roll relative to the arm plane)...
    assert check_program(off_axis, layout=rings) == [
        "command 5 (ring.prog:6:1): GC: "
        "ring blue is 63.9 mm across the fingers, which open 60.0 mm (turn the roll?)"
    ]
    # ...unless the controller holds the roll in the base frame.
    assert check_program(off_axis, layout=rings, config=CheckConfig(roll_frame="table")) == []
