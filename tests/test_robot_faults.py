"""Fault tests against the simulated controller over a real pseudo-terminal.

Each fault stops the run with a clear error and an intact journal, and a
resume from that journal finishes the program. The controller's own log of
executed commands is the oracle: it must equal the journal's confirmed
commands (nothing ran that the journal does not know of, nothing twice), and
the program's commands must be confirmed exactly once each.
"""

from __future__ import annotations

import re
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from robot_cases import PEG_LAYOUT, PEG_PROGRAM, part

from vrteach.robot.errors import (
    ControllerError,
    ForceLimitError,
    InterruptedRun,
    LinkError,
    RobotError,
)
from vrteach.robot.executor import RunResult, run_program
from vrteach.robot.journal import JournalData, read_journal
from vrteach.robot.movemaster.simulator import Controller, Fault, FaultKind, SimConfig

URL = "movemaster+sim://"
GUARDED = 8  # index of the guarded descent into the hole


def _controller(*faults: Fault) -> Controller:
    return Controller(PEG_LAYOUT, SimConfig(time_scale=0.0), faults)


def _run(controller: Controller, journal: Path, **options: Any) -> RunResult:
    return run_program(
        PEG_PROGRAM, URL, layout=PEG_LAYOUT, journal=journal, controller=controller, **options
    )


def _resume(controller: Controller, journal: Path, **options: Any) -> RunResult:
    return run_program(
        PEG_PROGRAM, URL, layout=PEG_LAYOUT, resume=journal, controller=controller, **options
    )


def _program_commands(data: JournalData) -> list[str]:
    return [
        c["command"] for c in data.commands() if c["state"] == "done" and c["role"] == "program"
    ]


@pytest.fixture
def shm(tmp_path: Path) -> Iterator[Path]:
    """A folder for the many journals of the exhaustive tests: in memory where Linux offers
    it, because every journal record is fsynced and a disk makes that the whole cost."""
    base = Path("/dev/shm")
    if not base.is_dir():
        yield tmp_path
        return
    folder = Path(tempfile.mkdtemp(prefix="vrteach-robot-", dir=base))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="module")
def reference() -> list[str]:
    """The program's commands in a fault-free run."""
    controller = _controller()
    result = run_program(PEG_PROGRAM, URL, layout=PEG_LAYOUT, controller=controller)
    assert result.completed
    return [r["command"] for r in result.records if r["role"] == "program"]


def _executed(controller: Controller, data: JournalData) -> list[str]:
    """The controller's log, less the first run of commands the journal says it sent twice
    because nothing could read back whether the first one arrived (``repeats``)."""
    executed = list(controller.executed)
    commands = {c["seq"]: c for c in data.commands()}
    for c in commands.values():
        if "repeats" in c:
            first = commands[c["repeats"]]
            assert first["state"] == "unknown" and first["command"] == c["command"]
            if executed.count(c["command"]) > data.confirmed_executed().count(c["command"]):
                # Drop the occurrence where the unconfirmed one ran, not an earlier one.
                earlier = sum(
                    1
                    for d in commands.values()
                    if d["seq"] < first["seq"]
                    and d["command"] == c["command"]
                    and d["state"] == "done"
                    and d["role"] != "query"
                )
                where = [i for i, x in enumerate(executed) if x == c["command"]][earlier]
                del executed[where]
    return executed


def _finished(controller: Controller, journal: Path, reference: list[str]) -> JournalData:
    data = read_journal(journal)
    assert data.notes == []
    assert controller.executed == data.confirmed_executed()
    assert _program_commands(data) == reference
    assert data.records[-1] == {"event": "finished", "run": 2}
    scene = controller.scene_json()
    assert scene is not None
    assert part(scene, "peg green")["inserted_in"] == "hole red"
    return data


def _stopped(journal: Path, code: str) -> JournalData:
    data = read_journal(journal)
    assert data.notes == []
    last = data.records[-1]
    assert last["event"] == "stopped" and last["code"] == code
    return data


def test_link_cut_mid_program(shm: Path, reference: list[str]) -> None:
    journal = shm / "run.jsonl"
    controller = _controller(Fault(FaultKind.CUT, at=11))
    with pytest.raises(LinkError) as info:
        _run(controller, journal)
    assert info.value.code == "robot/link-cut"
    assert re.fullmatch(
        r"the serial link was cut \(.*\) \(after 'MP 100\.0,300\.0,100\.0,-90\.0,0\.0'\)",
        info.value.message,
    )
    data = _stopped(journal, "robot/link-cut")
    last = data.commands()[-1]
    assert (last["command"], last["state"]) == ("MP 100.0,300.0,100.0,-90.0,0.0", "unknown")
    assert "MP 100.0,300.0,100.0,-90.0,0.0" not in controller.executed
    _resume(controller, journal)
    _finished(controller, journal, reference)


def test_garbled_reply_is_asked_again(shm: Path, reference: list[str]) -> None:
    controller = _controller(Fault(FaultKind.GARBAGE, at=5, count=1))
    result = run_program(PEG_PROGRAM, URL, layout=PEG_LAYOUT, controller=controller)
    assert result.completed
    assert [r["command"] for r in result.records if r["role"] == "program"] == reference
    # The garbled ER was followed by a marker WH (its reply cannot pass for a late digit),
    # then asked again: one ER and one WH more than commands and queries.
    received = controller.received
    ers = received.count("ER")
    assert ers == len(received) - ers
    at = received.index("MP 0.0,300.0,100.0,-90.0,0.0")
    assert received[at : at + 4] == ["MP 0.0,300.0,100.0,-90.0,0.0", "ER", "WH", "ER"]


def test_garbage_replies_stop_then_resume(shm: Path, reference: list[str]) -> None:
    journal = shm / "run.jsonl"
    controller = _controller(Fault(FaultKind.GARBAGE, at=5, count=3))
    with pytest.raises(LinkError) as info:
        _run(controller, journal)
    assert info.value.message == (
        "ER reply must be one digit 0, 1 or 2, got '\\x15#?\\x7f' "
        "(after 'MP 0.0,300.0,100.0,-90.0,0.0')"
    )
    assert info.value.code == "robot/bad-reply"
    _stopped(journal, "robot/bad-reply")
    # It did run: the resume sees the pose with WH and does not send it again.
    assert controller.executed[-1] == "MP 0.0,300.0,100.0,-90.0,0.0"
    _resume(controller, journal)
    data = _finished(controller, journal, reference)
    assert any(c.get("confirmed") == "WH" for c in data.commands())


def test_late_reply_times_out_then_resume(shm: Path, reference: list[str]) -> None:
    journal = shm / "run.jsonl"
    controller = _controller(Fault(FaultKind.LATE, at=7, delay=1.0))
    with pytest.raises(LinkError) as info:
        _run(controller, journal, motion_timeout=0.3)
    assert info.value.message == "no reply within 0.3 s (after 'MS 629,10')"
    assert info.value.code == "robot/timeout"
    _stopped(journal, "robot/timeout")
    _resume(controller, journal)
    _finished(controller, journal, reference)


def test_error_mode_2_mid_program(shm: Path, reference: list[str]) -> None:
    journal = shm / "run.jsonl"
    controller = _controller(Fault(FaultKind.ERROR, at=8))
    with pytest.raises(ControllerError) as info:
        _run(controller, journal)
    assert info.value.render() == (
        "Error Mode II (command or position error) after 'GC'\n"
        "hint: send RS to reset Error Mode II (the run stops; resume continues after RS)"
    )
    assert (info.value.mode, info.value.command) == (2, "GC")
    data = _stopped(journal, "robot/error-mode-2")
    assert data.commands()[-1]["state"] == "failed"
    assert "GC" not in controller.executed
    _resume(controller, journal)
    data = _finished(controller, journal, reference)
    assert [c["command"] for c in data.commands() if c["role"] == "recover"] == ["RS"]


def test_force_torque_violation(shm: Path, reference: list[str]) -> None:
    journal = shm / "run.jsonl"
    controller = _controller()
    scene = controller.physics.scene if controller.physics else None
    assert scene is not None
    hole = scene.parts[("hole", "red")]
    # The real hole stands 15 mm off the layout: the peg lands on the rim.
    scene.parts[("hole", "red")] = replace(hole, position=(115.0, 300.0, 0.0))
    with pytest.raises(ForceLimitError) as info:
        _run(controller, journal)
    err = info.value
    assert err.message == (
        "force-torque guard tripped during 'MS 100.0,300.0,52.0,-90.0,0.0': fz = -30 N is "
        "outside -20..2 (step 18, at (100.0, 300.0, 64.0, -90.0, 0.0)); "
        "backed off to (100.0, 300.0, 100.0, -90.0, 0.0)"
    )
    assert (err.axis, err.value, err.low, err.high) == ("fz", -30.0, -20.0, 2.0)
    assert err.span is not None and err.span.line == 10
    data = _stopped(journal, "robot/force-limit")
    guard = next(r for r in data.records if r.get("event") == "guard")
    assert guard["axis"] == "fz" and guard["index"] == GUARDED
    assert data.commands()[-1]["role"] == "backoff"
    lateral = data.commands()[-2]["reading"]
    assert lateral["fx"] != 0.0  # the rim pushes the peg sideways too
    # The operator puts the hole where the layout says; the resume tries the descent again.
    scene.parts[("hole", "red")] = hole
    _resume(controller, journal)
    data = read_journal(journal)
    assert controller.executed == data.confirmed_executed()
    confirmed = [c for c in data.commands() if c["state"] == "done" and c["role"] == "program"]
    steps = re.compile(r"MP 100\.0,300\.0,(?!100\.0)")  # the guarded descent's steps
    others = [c["command"] for c in confirmed if c["index"] != GUARDED]
    assert others == [c for c in reference if not steps.match(c)]
    # The first attempt got 18 steps down, the retry went all the way from the backed-off pose.
    first = [c["command"] for c in confirmed if c["index"] == GUARDED and c["attempt"] == 0]
    retry = [c["command"] for c in confirmed if c["index"] == GUARDED and c["attempt"] == 2]
    assert len(first) == 18
    assert retry == [c for c in reference if steps.match(c)]
    assert part(controller.scene_json() or {}, "peg green")["inserted_in"] == "hole red"


def test_power_cycle_mid_run(shm: Path, reference: list[str]) -> None:
    journal = shm / "run.jsonl"
    controller = _controller(Fault(FaultKind.POWER, at=13))
    with pytest.raises(ControllerError) as info:
        _run(controller, journal)
    assert info.value.message == (
        "Error Mode II (command or position error) after 'MP 100.0,300.0,96.0,-90.0,0.0'"
    )
    assert controller.power_cycles == 1
    assert controller.errors[-1][2].endswith(
        "before NT: the controller does not know where the arm is"
    )
    _stopped(journal, "robot/error-mode-2")
    _resume(controller, journal)
    data = _finished(controller, journal, reference)
    restore = [c["command"] for c in data.commands() if c["role"] in ("recover", "restore")]
    assert restore == [
        "RS",
        "NT",
        "TL 150",
        "SP 5",
        "PD 629,0.0,300.0,100.0,-90.0,0.0",
        "MP 100.0,300.0,98.0,-90.0,0.0",
    ]


def test_interrupt_then_resume(shm: Path, reference: list[str]) -> None:
    journal = shm / "run.jsonl"
    controller = _controller()

    def stop_at_five(done: int, total: int, text: str) -> None:
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(InterruptedRun) as info:
        _run(controller, journal, progress=stop_at_five)
    assert info.value.message == "interrupted after 'MS 629,10'; the journal is intact"
    assert info.value.hint == f"resume with --resume {journal}"
    _stopped(journal, "robot/interrupted")
    _resume(controller, journal)
    _finished(controller, journal, reference)


def test_resume_refuses_another_program(shm: Path) -> None:
    journal = shm / "run.jsonl"
    controller = _controller(Fault(FaultKind.ERROR, at=3))
    with pytest.raises(RobotError):
        _run(controller, journal)
    other = replace(PEG_PROGRAM, primitives=PEG_PROGRAM.primitives[:-1])
    with pytest.raises(RobotError) as info:
        run_program(other, URL, resume=journal, controller=controller)
    assert info.value.message == f"{journal}: the journal belongs to another program"


@pytest.mark.parametrize(
    "kind", [FaultKind.CUT, FaultKind.ERROR, FaultKind.POWER, FaultKind.GARBAGE]
)
def test_any_fault_position_resumes_exactly_once(
    kind: FaultKind, shm: Path, reference: list[str]
) -> None:
    # Every command of the program in turn, in-process (the same protocol code above the
    # transport), so that no position of the fault is left untried.
    total = len(reference)
    for at in range(1, total + 1):
        journal = shm / f"{kind.value}-{at}.jsonl"
        controller = _controller(Fault(kind, at=at, count=3))
        try:
            run_program(
                PEG_PROGRAM, "sim://", layout=PEG_LAYOUT, journal=journal, controller=controller
            )
        except RobotError:
            run_program(
                PEG_PROGRAM, "sim://", layout=PEG_LAYOUT, resume=journal, controller=controller
            )
        else:
            # Only a power cycle before the first NT goes unnoticed (it changes nothing).
            assert (kind, at) == (FaultKind.POWER, 1)
        data = read_journal(journal)
        assert _executed(controller, data) == data.confirmed_executed(), at
        assert _program_commands(data) == reference, at
        scene = controller.scene_json()
        assert scene is not None and part(scene, "peg green")["inserted_in"] == "hole red", at


def test_interrupt_at_any_primitive_resumes_exactly_once(shm: Path, reference: list[str]) -> None:
    for stop in range(len(PEG_PROGRAM)):
        journal = shm / f"stop-{stop}.jsonl"
        controller = _controller()

        def interrupt(done: int, total: int, text: str, stop: int = stop) -> None:
            if done == stop:
                raise KeyboardInterrupt

        with pytest.raises(InterruptedRun):
            run_program(
                PEG_PROGRAM,
                "sim://",
                layout=PEG_LAYOUT,
                journal=journal,
                controller=controller,
                progress=interrupt,
            )
        run_program(PEG_PROGRAM, "sim://", layout=PEG_LAYOUT, resume=journal, controller=controller)
        data = read_journal(journal)
        assert controller.executed == data.confirmed_executed(), stop
        assert _program_commands(data) == reference, stop


def test_error_mode_1_needs_a_power_cycle_before_resume(shm: Path, reference: list[str]) -> None:
    journal = shm / "run.jsonl"
    controller = _controller(Fault(FaultKind.ERROR, at=10, mode=1))
    with pytest.raises(ControllerError) as info:
        _run(controller, journal)
    assert info.value.message == "Error Mode I (hardware error) after 'MS 629,10'"
    with pytest.raises(ControllerError) as info:
        _resume(controller, journal)
    assert info.value.message == "Error Mode I (hardware error) after 'RS'"
    controller.power_cycle()  # the operator fixes the fault and switches off and on
    _resume(controller, journal)
    data = read_journal(journal)
    assert controller.executed == data.confirmed_executed()
    assert _program_commands(data) == reference
    assert data.records[-1] == {"event": "finished", "run": 3}


def test_resuming_a_finished_run_sends_no_program_command(shm: Path) -> None:
    journal = shm / "run.jsonl"
    controller = _controller()
    _run(controller, journal)
    before = list(controller.executed)
    _resume(controller, journal)
    assert controller.executed == [*before, "RS"]
