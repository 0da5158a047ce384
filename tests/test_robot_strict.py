"""The eight defects of issue 17, each against the strict RV-M1 simulator (tests/strict_rvm1.py)
over a real pseudo-terminal: the tool length, refused resumes, the journal file, restoring
after a power cycle, noise during a resume, replies out of step, waits, URL checks."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from robot_cases import CASES, PEG_PROGRAM
from strict_rvm1 import Fault, Injected, StrictConfig, StrictServer, StrictUnit

from vrteach.robot.backend import open_robot
from vrteach.robot.check import CheckConfig
from vrteach.robot.errors import (
    BackendError,
    ControllerError,
    InterruptedRun,
    JournalError,
    LinkError,
)
from vrteach.robot.executor import RunConfig, RunResult, run_program
from vrteach.robot.journal import read_journal
from vrteach.rules.program import Program, parse_program

CONFIG = RunConfig(check=CheckConfig(require_sensor=False))


def _run(
    unit: StrictUnit,
    program: Program = PEG_PROGRAM,
    query: str = "",
    config: RunConfig = CONFIG,
    **options: Any,
) -> RunResult:
    with StrictServer(unit) as server:
        return run_program(program, server.url(query), config=config, **options)


def _moves(unit: StrictUnit) -> list[tuple[str, tuple[float, ...] | None, tuple[float, ...]]]:
    """Each executed motion: its text, the pose it asked for (None: NT), the tip after it."""
    positions: dict[int, tuple[float, ...]] = {}
    out: list[tuple[str, tuple[float, ...] | None, tuple[float, ...]]] = []
    for e in unit.executed:
        name, _, rest = e.text.partition(" ")
        args = [float(a) for a in rest.split(",")] if rest else []
        if name == "PD":
            positions[int(args[0])] = tuple(args[1:])
        elif e.pose is not None:
            target = None
            if name == "MP":
                target = tuple(args)
            elif name in ("MS", "MO"):
                target = positions[int(args[0])]
            out.append((e.text, target, e.pose))
    return out


def _targets(unit: StrictUnit) -> list[tuple[str, tuple[float, ...] | None]]:
    """Each executed motion with the pose it asked for (None: NT)."""
    return [(text, target) for text, target, _ in _moves(unit)]


def _close(a: tuple[float, ...], b: tuple[float, ...], tol: float = 0.06) -> bool:
    return all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


def _program_poses(program: Program) -> list[tuple[float, ...]]:
    return [tuple(float(a) for a in p.args) for p in program if p.name in ("MP", "MS")]


# --- 1. the tool length ---------------------------------------------------------------------------


@pytest.mark.parametrize("power_on_tool", [0.0, 150.0])
@pytest.mark.parametrize("tl_decimals", [True, False])
def test_the_tool_length_is_set_before_the_program(power_on_tool: float, tl_decimals: bool) -> None:
    # Both readings of the uncertain power-on value, and of whether TL takes decimals.
    unit = StrictUnit(StrictConfig(power_on_tool=power_on_tool, tl_decimals=tl_decimals))
    result = _run(unit)
    assert result.completed and unit.errors == []
    texts = [e.text for e in unit.executed]
    assert texts[:3] == ["NT", "TL 150", "SP 5"]
    assert b"TL 150\r" in b"".join(data for way, data in unit.log if way == "in")
    motions = _moves(unit)
    assert len(motions) == 30  # NT, 5 moves, 24 guarded steps
    for text, target, tip in motions:
        if target is not None:  # the tool tip is physically where the program said
            assert _close(tip, target), text


def test_the_tool_length_is_the_users_setting() -> None:
    unit = StrictUnit(StrictConfig(mounted_tool=120.0))
    config = RunConfig(check=CheckConfig(require_sensor=False), tool_length=120.0)
    assert _run(unit, config=config).completed
    assert [e.text for e in unit.executed][1] == "TL 120"
    for text, target, tip in _moves(unit):
        assert target is None or _close(tip, target), text


# --- 2. a refused resume --------------------------------------------------------------------------


def test_a_refused_resume_keeps_the_last_confirmed_pose(tmp_path: Path) -> None:
    journal = tmp_path / "run.jsonl"
    unit = StrictUnit()

    def stop(done: int, total: int, text: str) -> None:
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(InterruptedRun):
        _run(unit, journal=journal, progress=stop)
    moved = len(unit.motions())
    unit.jog(20.0)  # someone moves the arm with the teaching box
    for _attempt in range(2):  # the second resume must not trust the first one's reading
        with pytest.raises(JournalError) as info:
            _run(unit, resume=journal)
        assert info.value.code == "robot/pose-mismatch"
        assert info.value.message == (
            "the arm is at (0.0, 300.0, 60.0, -90.0, 0.0) but the journal left it at "
            "(0.0, 300.0, 40.0, -90.0, 0.0); nothing was sent"
        )
        assert len(unit.motions()) == moved  # a refusal moves nothing
    unit.jog(-20.0)
    assert _run(unit, resume=journal).completed
    assert [t for t, _ in _targets(unit)] == [t for t, _ in _targets(_reference())]


def _reference(program: Program = PEG_PROGRAM) -> StrictUnit:
    unit = StrictUnit()
    assert _run(unit, program).completed
    return unit


# --- 3. and 8. the journal file -------------------------------------------------------------------


def test_an_existing_journal_is_never_truncated(tmp_path: Path) -> None:
    journal = tmp_path / "run.jsonl"
    unit = StrictUnit(faults=[Injected(Fault.ERROR2, match="MS 629,10")])
    with pytest.raises(ControllerError):
        _run(unit, journal=journal)
    before = journal.read_bytes()
    # A run that fails at once (a wrong device) must not wipe the interrupted run's journal.
    with pytest.raises(JournalError) as info:
        run_program(PEG_PROGRAM, "movemaster:///dev/does-not-exist", journal=journal, config=CONFIG)
    assert info.value.code == "robot/journal-exists"
    assert info.value.render() == (
        f"journal {str(journal)!r} already exists; it may hold an interrupted run\n"
        f"hint: continue that run with --resume {journal}, or start afresh with --new-journal "
        "(the old journal is then replaced)"
    )
    assert journal.read_bytes() == before
    assert _run(unit, resume=journal).completed  # and the resume still continues it
    data = read_journal(journal)
    assert [r["event"] for r in data.records if "event" in r] == [
        "start",
        "stopped",
        "start",
        "finished",
    ]


def test_a_journal_is_created_only_when_a_command_goes_out(tmp_path: Path) -> None:
    journal = tmp_path / "new.jsonl"
    with pytest.raises(LinkError) as info:
        run_program(PEG_PROGRAM, "movemaster:///dev/does-not-exist", journal=journal, config=CONFIG)
    assert info.value.code == "robot/port"
    assert not journal.exists()
    with pytest.raises(BackendError):
        run_program(PEG_PROGRAM, "movemaster:///dev/x?baudrate=0", journal=journal, config=CONFIG)
    assert not journal.exists()


def test_new_journal_replaces_an_existing_one(tmp_path: Path) -> None:
    journal = tmp_path / "run.jsonl"
    journal.write_text("old\n")
    unit = StrictUnit()
    assert _run(unit, journal=journal, new_journal=True).completed
    data = read_journal(journal)
    assert data.runs() == 1 and data.records[-1] == {"event": "finished", "run": 1}


def test_cli_refuses_an_existing_journal(tmp_path: Path) -> None:
    program = tmp_path / "peg.prog"
    program.write_text(PEG_PROGRAM.to_text())
    journal = tmp_path / "run.jsonl"
    journal.write_text("interrupted\n")
    done = subprocess.run(
        [sys.executable, "-m", "vrteach", "run", str(program), "--robot",
         "movemaster:///dev/does-not-exist", "--allow-unguarded", "--journal", str(journal)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 1
    assert done.stderr.startswith(f"journal {str(journal)!r} already exists")
    assert journal.read_text() == "interrupted\n"
    done = subprocess.run(
        [sys.executable, "-m", "vrteach", "run", str(program), "--robot",
         "movemaster+sim://?time_scale=0", "--journal", str(journal), "--new-journal"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert read_journal(journal).records[-1] == {"event": "finished", "run": 1}


# --- 4. restoring after a power cycle -------------------------------------------------------------


def test_power_cycle_just_after_nt_never_moves_to_a_modelled_pose(tmp_path: Path) -> None:
    # The strict unit nests to another posture than the host's model assumes.
    journal = tmp_path / "run.jsonl"
    unit = StrictUnit(StrictConfig(power_on_tool=150.0), [Injected(Fault.POWER, match="SP 5")])
    with pytest.raises(ControllerError) as info:
        _run(unit, journal=journal)
    assert info.value.command == "MP 0.0,300.0,100.0,-90.0,0.0"
    assert _run(unit, resume=journal).completed
    allowed = _program_poses(PEG_PROGRAM)
    for text, target in _targets(unit):
        if text.startswith("MP") and target is not None:
            # Every MP goes to a program pose or a guarded step on the way to one.
            assert any(_close(target, a, 0.06) for a in allowed) or target[2] < 100.0, text
    assert [t for t, _ in _targets(unit)][:2] == ["NT", "NT"]  # re-nested, then the program


# --- 5. noise on WH during a resume ---------------------------------------------------------------


@pytest.mark.parametrize("noise", [1, 3])
def test_noise_on_wh_during_a_resume(noise: int, tmp_path: Path) -> None:
    journal = tmp_path / "run.jsonl"
    first = "MP 0.0,300.0,100.0,-90.0,0.0"
    unit = StrictUnit(faults=[Injected(Fault.CUT_AFTER, match=first)])  # cut just after it
    with pytest.raises(LinkError):
        _run(unit, journal=journal)
    assert unit.executed[-1].text == "MP 0.0,300.0,100.0,-90.0,0.0"
    unit.faults.append(Injected(Fault.WH_NOISE, at=unit.whs + 1, count=noise))
    if noise > 2:  # more than the link re-asks: this resume stops, the next one settles it
        with pytest.raises(LinkError) as info:
            _run(unit, resume=journal)
        assert info.value.code == "robot/bad-reply"
    assert _run(unit, resume=journal).completed
    assert [t for t, _ in _targets(unit)] == [t for t, _ in _targets(_reference())]
    assert [e.text for e in unit.executed].count("MP 0.0,300.0,100.0,-90.0,0.0") == 1


# --- 6. replies in step ---------------------------------------------------------------------------


def test_noise_then_the_true_reply_back_to_back(tmp_path: Path) -> None:
    journal = tmp_path / "run.jsonl"
    # The ER after GO: noise, and 30 ms later the true reply; the next command fails.
    unit = StrictUnit(
        faults=[
            Injected(Fault.NOISE_THEN_REPLY, match="GO", gap=0.03),
            Injected(Fault.ERROR2, match="MP 0.0,300.0,100.0,-90.0,0.0"),
        ]
    )
    with pytest.raises(ControllerError) as info:
        _run(unit, journal=journal)
    assert info.value.command == "MP 0.0,300.0,100.0,-90.0,0.0"
    last = read_journal(journal).commands()[-1]
    assert (last["command"], last["state"]) == ("MP 0.0,300.0,100.0,-90.0,0.0", "failed")
    assert _run(unit, resume=journal).completed
    assert [t for t, _ in _targets(unit)] == [t for t, _ in _targets(_reference())]


def test_noise_then_reply_at_every_command_keeps_in_step() -> None:
    reference = [e.text for e in _reference().executed]
    for at in range(1, 12):
        unit = StrictUnit(faults=[Injected(Fault.NOISE_THEN_REPLY, at=at, gap=0.02)])
        assert _run(unit).completed
        assert [e.text for e in unit.executed] == reference, at


# --- 7. waits -------------------------------------------------------------------------------------


SHORT = parse_program("; vrteach program/1\nNT\nSP 5\nMP 0.0,300.0,100.0,-90.0,0.0\n", "s.prog")


def test_noise_during_a_motion_waits_for_the_motion() -> None:
    # Real time: the MP takes about a second; the query timeout is 0.3 s. Noise arrives
    # while the arm moves; the re-asked ER waits behind the motion, as the real unit makes it.
    motion = SHORT[2].command()
    unit = StrictUnit(StrictConfig(time_scale=1.0), [Injected(Fault.NOISE_DURING, match=motion)])
    result = _run(unit, SHORT, "timeout=0.3")
    assert result.completed
    assert [e.text for e in unit.executed] == ["NT", "TL 150", "SP 5", SHORT[2].command()]


def test_no_reply_at_all_names_the_line_settings(tmp_path: Path) -> None:
    unit = StrictUnit(StrictConfig(baudrate=4800))  # the unit's switches say 4800
    with pytest.raises(LinkError) as info:
        _run(unit, SHORT, "timeout=0.3", journal=tmp_path / "j.jsonl")
    assert info.value.code == "robot/timeout"
    assert info.value.hint == (
        "no reply at all came on this line: check the line settings (baud rate 9600, "
        "7 data bits, even parity, 2 stop bits, rtscts=on) against the drive unit's switches, "
        "the cable, and that the unit is on with the teaching box switched OFF; then "
        "`vrteach run --resume JOURNAL`"
    )
    unit = StrictUnit(StrictConfig(baudrate=4800))
    assert _run(unit, SHORT, "baudrate=4800").completed


def test_waits_follow_the_queued_motion() -> None:
    from vrteach.robot.commands import parse_command
    from vrteach.robot.kinematics import Pose
    from vrteach.robot.model import Tracker
    from vrteach.robot.timing import expected_time

    tracker = Tracker(pose=Pose(0.0, 300.0, 100.0, -90.0, 0.0))
    tracker.apply(parse_command("SP 9"))
    fast = expected_time(parse_command("MP 0.0,300.0,200.0,-90.0,0.0"), tracker)
    tracker.apply(parse_command("SP 0"))
    slow = expected_time(parse_command("MP 0.0,300.0,200.0,-90.0,0.0"), tracker)
    assert fast is not None and slow is not None
    assert slow == pytest.approx(fast * 10.0)
    assert expected_time(parse_command("GO"), tracker) == 0.5
    assert expected_time(parse_command("TI 15"), tracker) == pytest.approx(1.5)
    assert expected_time(parse_command("NT"), Tracker()) is None  # from an unknown pose


# --- 8. URL checks --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("query", "message"),
    [
        ("baudrate=0", "baudrate=0 is not a rate the RV-M1 offers"),
        ("baudrate=12345", "baudrate=12345 is not a rate the RV-M1 offers"),
        (
            "rtscts=maybe",
            "option rtscts='maybe' in robot URL 'movemaster:///dev/x?rtscts=maybe' is not a "
            "valid value (a boolean: 1/0, true/false, yes/no, on/off)",
        ),
        (
            "xonxoff=2",
            "option xonxoff='2' in robot URL 'movemaster:///dev/x?xonxoff=2' is not a valid "
            "value (a boolean: 1/0, true/false, yes/no, on/off)",
        ),
        ("bytesize=5", "bad line settings 5E2"),
    ],
)
def test_url_checks(query: str, message: str) -> None:
    with pytest.raises(BackendError) as info:
        open_robot(f"movemaster:///dev/x?{query}")
    assert info.value.message == message
    assert info.value.code == "robot/option"


def test_url_booleans_and_rates_that_are_fine() -> None:
    unit = StrictUnit(StrictConfig(baudrate=4800))
    server = StrictServer(unit)
    with server, open_robot(server.url("baudrate=4800&rtscts=off&xonxoff=false")) as robot:
        assert robot.settings is not None
        assert (robot.settings.baudrate, robot.settings.rtscts) == (4800, False)
    with pytest.raises(BackendError):
        open_robot("movemaster:///dev/x", rtscts="yes")  # in code too: booleans only


# --- the strict simulator itself ------------------------------------------------------------------


def test_strict_unit_accepts_only_the_reference_syntax() -> None:
    unit = StrictUnit()
    for line in ("NT", "GP10, 5, 3", "SP 5,H", "PD 5,0.0,300.0,100.0,-90.0,0.0", "MO 5,C"):
        unit.line(line)  # a space after the comma, or none after the mnemonic: accepted
    assert unit.errors == []
    for bad in ("nt", "MP 1.25,300,100,-90,0", "SP 10", "MO 630", "MO 7", "XX", "NT 1"):
        unit.error = 0
        unit.line(bad)
        assert unit.error == 2, bad
    good = ["NT", "GP10, 5, 3", "SP 5,H", "PD 5,0.0,300.0,100.0,-90.0,0.0", "MO 5,C"]
    assert [e.text for e in unit.executed] == good
    out = unit.line("WH")
    assert out.pieces == [(0.0, b"+0,+300,+100,-90,+0\r\n")]


def test_strict_kinematics_round_trip() -> None:
    from strict_rvm1 import fk, ik

    for pose in _program_poses(CASES["rings"][1]):
        j = ik((pose[0], pose[1], pose[2], pose[3], pose[4]), 150.0)
        assert _close(fk(j, 150.0), pose, 1e-6)
    assert math.isclose(fk((0, 0, 0, 0, 0), 0.0)[1], 482.0)  # the reach of §3
