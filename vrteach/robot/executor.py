"""Running a program on a robot: check first, guard the motions, journal every command.

:func:`run_program` is the entry point (the CLI's ``vrteach run`` and the
pipeline use it):

1. the whole program is checked (:func:`~vrteach.robot.check.check_program`),
   with the configured tool length, before anything is opened or sent; a
   violation rejects it, listing them all;
2. the preamble — ``TL`` with :attr:`RunConfig.tool_length`, what the model
   assumes — goes out before the first primitive that is not ``NT``;
3. each primitive becomes RV-M1 commands. A *guarded* primitive (one with
   ``mode`` ranges) moves in steps of ``guard_step`` mm (``MP`` to each
   intermediate pose) with a force-torque reading after each; a reading out of
   range stops it, backs off to where the motion started and reports the
   command, the axis, the value and the range;
4. every command is journaled (:mod:`vrteach.robot.journal`) before it is sent
   and again after its ``ER``, with its expected busy time given to the link
   (its waits); where a motion that states no pose (``NT``, ``DW``, ``MJ``…)
   ended is read back with ``WH`` before the next motion, never taken from the
   model. On a cut link, an error mode or Ctrl-C the run stops, the journal
   says what is known;
5. with ``resume=JOURNAL`` the run resets the error state (``RS``), reads the
   pose with ``WH`` (a comparison reading that never becomes the journal's
   pose), settles the unconfirmed command by the pose, re-nests and restores
   settings, positions and the last confirmed pose after a power cycle, refuses
   (sending nothing, changing nothing) when the arm is elsewhere, and continues
   from the first unconfirmed command. A confirmed command is never sent again;
   a guarded primitive that did not finish is planned again from the pose the
   arm is at. See docs/robot.md for what this promises and what it cannot.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any
from urllib.parse import parse_qsl, urlsplit

from vrteach.robot.backend import Robot, open_robot
from vrteach.robot.check import CheckConfig, check_program, is_straight_pose, straight, to_commands
from vrteach.robot.commands import (
    Command,
    Kind,
    make_command,
    parse_command,
    parse_pose,
    specs,
)
from vrteach.robot.errors import (
    ControllerError,
    ForceLimitError,
    InterruptedRun,
    JournalError,
    LinkError,
    ProgramRejected,
    RobotError,
)
from vrteach.robot.journal import Journal, JournalData, read_journal
from vrteach.robot.kinematics import DEFAULT_TOOL_LENGTH, RV_M1, Pose, format_pose
from vrteach.robot.model import Tracker
from vrteach.robot.movemaster.simulator import Controller
from vrteach.robot.timing import DEFAULT_TIMING, Timing, expected_time
from vrteach.rules.program import Primitive, Program, program_from_json, programs_equal
from vrteach.world.layout import Layout

Progress = Callable[[int, int, str], None]
"""``progress(done, total, text)``: called before each primitive and at the end."""


@dataclass(frozen=True, slots=True)
class RunConfig:
    """How a program is run."""

    check: CheckConfig = field(default_factory=CheckConfig)
    guard_step: float = 2.0
    """mm between force-torque readings on a guarded motion."""
    backoff: bool = True
    """Retreat to the start of a guarded motion when its guard trips."""
    pose_tolerance: float = 0.5
    """mm / degrees within which a WH pose matches an expected one."""
    renest: bool = False
    """On resume, re-nest (NT) and restore even when WH does not read all zeros."""
    nest: bool = True
    """Send NT first when the controller is not nested (WH reads all zeros) and the
    program's first motion is not NT."""
    tool_length: float = DEFAULT_TOOL_LENGTH
    """mm from the hand mounting surface to the tool tip: what the checks and the model
    assume, sent as ``TL`` in the program's preamble (the RV-M1's power-on value is not
    known for certain, so it is always set). The CLI's ``--tool-length``."""
    timing: Timing = DEFAULT_TIMING
    """The speeds behind the expected busy time of each command (the link's waits)."""

    def preamble(self) -> list[Command]:
        """The commands sent before the program: every setting the model assumes."""
        return [make_command("TL", [round(self.tool_length, 1)], limits=self.check.limits)]

    def tracker(self) -> Tracker:
        """A fresh host model with this configuration's tool length."""
        return Tracker(arm=RV_M1.with_tool(self.tool_length))


@dataclass
class RunResult:
    """What a run did: the journal, the commands of this run, where things ended."""

    journal: Path | None
    completed: bool
    records: list[dict[str, Any]]
    final_pose: Pose | None
    scene: dict[str, Any] | None
    error: RobotError | None = None
    executed: list[str] | None = None
    """The simulated controller's own log of executed commands (simulated backends)."""

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready summary."""
        return {
            "journal": str(self.journal) if self.journal is not None else None,
            "completed": self.completed,
            "commands": self.records,
            "final_pose": list(self.final_pose) if self.final_pose is not None else None,
            "scene": self.scene,
            "error": self.error.to_json() if self.error is not None else None,
        }


class _MemoryJournal(Journal):
    def __init__(self) -> None:
        self.path = Path("<memory>")
        self.lines: list[dict[str, Any]] = []

    def write(self, record: dict[str, Any], *, sync: bool = True) -> None:
        self.lines.append(record)

    def close(self) -> None:
        pass


def _close(a: Pose, b: Pose, tol: float) -> bool:
    return all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


class Executor:
    """Runs one program on one connected robot, writing one journal."""

    def __init__(
        self,
        robot: Robot,
        program: Program,
        journal: Journal,
        *,
        config: RunConfig | None = None,
        progress: Progress | None = None,
    ) -> None:
        self.robot = robot
        self.program = program
        self.journal = journal
        self.config = config or RunConfig()
        self.progress = progress
        self.tracker = self.config.tracker()
        self.seq = 0
        self.run_number = 1
        self.records: dict[int, dict[str, Any]] = {}
        self._skip: set[tuple[int, int]] = set()
        self._attempt: dict[int, int] = {}
        self._repeat: dict[tuple[int, int], int] = {}
        self._repeat_prepare: dict[str, int] = {}
        self._read_due = False
        self._last_command = ""

    # --- journaled exchanges ------------------------------------------------------------

    def _write(self, record: dict[str, Any], *, sync: bool = True) -> None:
        self.journal.write(record, sync=sync)
        seq = record.get("seq")
        if isinstance(seq, int):
            self.records.setdefault(seq, {}).update(record)

    def _send(
        self,
        command: Command,
        role: str,
        index: int | None,
        step: int = 0,
        note: dict[str, int] | None = None,
    ) -> int:
        if command.kind is Kind.MOTION and self._read_due and self.tracker.pose is None:
            self.tracker.pose = self._where()
        self.seq += 1
        seq = self.seq
        text = command.text()
        self._last_command = text
        self._write(
            {
                "seq": seq,
                "run": self.run_number,
                "index": index,
                "step": step,
                "attempt": self._attempt.get(index, 0) if index is not None else 0,
                "role": role,
                "command": text,
                "state": "sent",
                **self._repeat_note(index, step),
                **(note or {}),
            }
        )
        busy = expected_time(command, self.tracker, self.config.timing)
        try:
            exchange = self.robot.execute(command, busy=busy)
        except ControllerError as exc:
            self._write({"seq": seq, "state": "failed", "error": exc.mode, "message": exc.message})
            raise
        except LinkError as exc:
            self._write({"seq": seq, "state": "unknown", "error": None, "message": exc.message})
            raise
        except KeyboardInterrupt:
            self._write({"seq": seq, "state": "unknown", "error": None, "message": "interrupted"})
            raise
        if command.name == "WH" and exchange.reply is not None:
            pose: Pose | None = parse_pose(exchange.reply)
            if pose is not None and all(v == 0.0 for v in pose):
                pose = None  # all zeros: the controller does not know (not nested)
        else:
            self.tracker.apply(command)
            if command.kind is Kind.MOTION and not _explicit(command):
                # The model's idea of where NT, DW, MJ… end is not a confirmed pose: it is
                # read back with WH below, and the journal keeps no modelled pose for it.
                self.tracker.pose = None
            pose = self.tracker.pose
        done: dict[str, Any] = {
            "seq": seq,
            "state": "done",
            "reply": exchange.reply,
            "error": exchange.error,
            "pose": [round(v, 2) + 0.0 for v in pose] if pose is not None else None,
        }
        # Durable with the next command's "sent" record, before that command goes out.
        self._write(done, sync=False)
        if command.name == "TL":
            # The joints stay and the reported tool tip moves: read where it now is.
            self.tracker.pose = self._where()
        elif command.kind is Kind.MOTION and self.tracker.pose is None:
            # Read where it ended before the next motion, not now: the preamble's TL may
            # come first, and a reading in the old tool's frame is no pose to return to.
            self._read_due = True
        return seq

    def _repeat_note(self, index: int | None, step: int) -> dict[str, int]:
        if index is None or (index, step) not in self._repeat:
            return {}
        return {"repeats": self._repeat.pop((index, step))}

    def _where(self, role: str = "query") -> Pose | None:
        """The pose read by WH (``None``: all zeros, not nested). ``role`` ``check`` is the
        resume's comparison reading, which never becomes the journal's confirmed pose."""
        self._read_due = False
        seq = self._send(Command("WH"), role, None)
        reply = self.records[seq].get("reply")
        pose = parse_pose(str(reply))
        return None if all(v == 0.0 for v in pose) else pose

    # --- the run ----------------------------------------------------------------------------

    def run(self, resume: JournalData | None = None) -> RunResult:
        """Run (or resume) the program; raises the :class:`RobotError` that stopped it."""
        start_index = 0
        if resume is not None:
            self.run_number = resume.runs() + 1
        self.journal.write({"event": "start", "run": self.run_number, "resume": resume is not None})
        try:
            if resume is not None:
                start_index = self._recover(resume)
            else:
                self.tracker.pose = self._where()
                if self.tracker.pose is None and self.config.nest and not self._nests_first():
                    # WH reads all zeros: the controller has not been nested since power-on,
                    # and the program's first motion is not NT.
                    self._send(Command("NT"), "prepare", None)
            total = len(self.program)
            for index in range(start_index, total):
                primitive = self.program[index]
                if self.progress is not None:
                    self.progress(index, total, primitive.command())
                if primitive.name.upper() != "NT":
                    self._preamble()
                self._primitive(index, primitive)
                self.journal.write({"index": index, "state": "complete"}, sync=False)
            self._preamble()
            if self.progress is not None:
                self.progress(total, total, "done")
            self.journal.write({"event": "finished", "run": self.run_number})
        except RobotError as exc:
            self.journal.write(
                {
                    "event": "stopped",
                    "run": self.run_number,
                    "code": exc.code,
                    "message": exc.message,
                }
            )
            raise
        except KeyboardInterrupt:
            self.journal.write(
                {
                    "event": "stopped",
                    "run": self.run_number,
                    "code": "robot/interrupted",
                    "message": "interrupted",
                }
            )
            raise InterruptedRun(
                f"interrupted after {self._last_command!r}; the journal is intact",
                code="robot/interrupted",
                hint=f"resume with --resume {self.journal.path}",
            ) from None
        return self.result(completed=True)

    def _preamble(self) -> None:
        """Send the settings the model assumes, once, before the first primitive that is
        not NT: after a nest, so that a power cycle before it is harmless and one after
        it is caught (the next motion meets Error Mode II) and restored on resume."""
        for command in self.config.preamble():
            if command.name not in self.tracker.settings:
                first = self._repeat_prepare.pop(command.name, None)
                note = {"repeats": first} if first is not None else None
                self._send(command, "prepare", None, note=note)

    def _nests_first(self) -> bool:
        """Whether the program nests before it moves (or never moves)."""
        for primitive in self.program:
            name = primitive.name.upper()
            if name == "NT":
                return True
            spec = specs().get(name)
            if spec is not None and spec.kind is Kind.MOTION:
                return False
        return True  # no motion at all: nothing needs the nest

    def result(self, *, completed: bool, error: RobotError | None = None) -> RunResult:
        """The run's :class:`RunResult` so far."""
        controller = self.robot.controller
        return RunResult(
            None if isinstance(self.journal, _MemoryJournal) else self.journal.path,
            completed,
            [self.records[k] for k in sorted(self.records)],
            self.tracker.pose,
            self.robot.scene_json(),
            error,
            list(controller.executed) if controller is not None else None,
        )

    def _primitive(self, index: int, primitive: Primitive) -> None:
        guarded = primitive.mode is not None and bool(primitive.mode.ranges)
        if guarded:
            target = self._guarded_target(primitive)
            if target is not None:
                self._guarded(index, primitive, target)
                return
        for step, command in enumerate(to_commands(primitive, self.config.check)):
            if (index, step) in self._skip:
                continue
            self._send(command, "program", index, step)
            if guarded:
                self._check_guard(index, primitive, None, step)

    def _guarded_target(self, primitive: Primitive) -> Pose | None:
        if is_straight_pose(primitive) or primitive.name.upper() == "MP":
            return Pose(*(float(a) for a in primitive.args))
        try:
            command = make_command(primitive.name, list(primitive.args))
        except RobotError:
            return None
        return self.tracker.target(command) if command.kind is Kind.MOTION else None

    def _guarded(self, index: int, primitive: Primitive, target: Pose) -> None:
        start = self.tracker.pose or self._where()
        if start is None:
            raise RobotError(
                f"{primitive.command()}: a guarded motion needs a known start pose; send NT first",
                primitive.span,
                code="robot/no-pose",
            )
        if _close(start, target, 0.05):
            return
        path = [p.rounded() for p in straight(start, target, self.config.guard_step)]
        for step, pose in enumerate(path):
            self._send(make_command("MP", list(pose)), "program", index, step)
            self._check_guard(index, primitive, start, step)

    def _check_guard(self, index: int, primitive: Primitive, start: Pose | None, step: int) -> None:
        reading = self.robot.read_force()
        assert primitive.mode is not None
        if reading is None:
            return
        self._write({"seq": self.seq, "reading": reading}, sync=False)
        found = primitive.mode.violation(reading)
        if found is None:
            return
        axis, value, rng = found
        self.journal.write(
            {
                "event": "guard",
                "index": index,
                "seq": self.seq,
                "axis": axis,
                "value": value,
                "range": [rng.low, rng.high],
            }
        )
        unit = "N" if axis.startswith("f") else "N·m"
        where = format_pose(self.tracker.pose) if self.tracker.pose is not None else "?"
        message = (
            f"force-torque guard tripped during {primitive.command()!r}: {axis} = {value:g} {unit} "
            f"is outside {rng.low:g}..{rng.high:g} (step {step + 1}, at {where})"
        )
        if start is not None and self.config.backoff:
            self._attempt[index] = self._attempt.get(index, 0) + 1
            self._send(make_command("MP", list(start.rounded())), "backoff", index, step)
            message += f"; backed off to {format_pose(start)}"
        origin = f" [from {primitive.origin}]" if primitive.origin else ""
        raise ForceLimitError(
            message + origin,
            primitive.span,
            command=primitive.command(),
            axis=axis,
            value=value,
            low=rng.low,
            high=rng.high,
            hint="check the part's position (a misaligned insertion pushes back), then resume",
        )

    # --- resume -------------------------------------------------------------------------------

    def _recover(self, data: JournalData) -> int:
        """Rebuild the model from the journal, check the arm, settle the unconfirmed
        command; returns the index of the first primitive still to run."""
        commands = data.commands()
        self.seq = max((c["seq"] for c in commands), default=0)
        complete = {r["index"] for r in data.records if r.get("state") == "complete"}
        start_index = next(
            (i for i in range(len(self.program)) if i not in complete), len(self.program)
        )
        moved = False  # whether any motion was ever confirmed
        for c in commands:
            index = c.get("index")
            if isinstance(index, int):
                self._attempt[index] = max(self._attempt.get(index, 0), int(c.get("attempt", 0)))
            if c["state"] != "done" or c["role"] == "check":
                # A resume's own WH reading is a comparison, never a confirmed pose: a
                # refused resume must leave the last confirmed pose as it was.
                continue
            if c["role"] != "query":
                command = parse_command(c["command"])
                self.tracker.apply(command)
                moved = moved or command.kind is Kind.MOTION
            if "pose" in c:
                self.tracker.pose = Pose(*c["pose"]) if c["pose"] is not None else None
            same_attempt = isinstance(index, int) and c.get("attempt", 0) == self._attempt.get(
                index, 0
            )
            if c["role"] == "program" and index == start_index and same_attempt:
                self._skip.add((index, int(c["step"])))
        pending = _pending(commands)
        if self.program and start_index < len(self.program):
            primitive = self.program[start_index]
            if primitive.mode is not None and primitive.mode.ranges:
                # A guarded motion is planned again from wherever the arm is.
                self._attempt[start_index] = self._attempt.get(start_index, 0) + 1
                self._skip.clear()
        before = self.tracker.pose
        pending_command = parse_command(pending["command"]) if pending is not None else None
        if pending_command is not None:
            # The arm may still be busy with it: the first replies wait behind it.
            self.robot.link.queue(expected_time(pending_command, self.tracker, self.config.timing))
        self._send(Command("RS"), "recover", None)
        now = self._where("check")
        tol = self.config.pose_tolerance
        resend: Command | None = None
        if pending is not None and pending_command is not None:
            command = pending_command
            after = self.tracker.target(command) if _explicit(command) else None
            key = (pending["index"], int(pending["step"]))
            in_program = pending["role"] == "program" and pending["index"] == start_index
            if command.name == "PD" and command.line is None and now is not None:
                # A position can be read back: PR tells whether the PD arrived.
                seq = self._send(Command("PR", (command.args[0],)), "query", None)
                stored = parse_pose(str(self.records[seq].get("reply")))
                wanted = Pose(*(float(v) for v in command.args[1:]))
                if _close(stored, wanted, 0.05):
                    self.tracker.apply(command)
                    self._write(
                        {"seq": pending["seq"], "state": "done", "error": 0, "confirmed": "PR"}
                    )
                    if in_program:
                        self._skip.add(key)
            elif command.kind is not Kind.MOTION and pending["role"] == "prepare":
                self._repeat_prepare[command.name] = int(pending["seq"])
            elif command.kind is not Kind.MOTION and pending["role"] == "program":
                # Nothing reads back a hand or setting command: it is sent again (they are
                # idempotent), and the journal says the first one may have run.
                self._repeat[key] = int(pending["seq"])
            if command.kind is Kind.MOTION:
                ran, not_run = _settle(command, self.tracker.target(command), before, now, tol)
                if ran:
                    self.tracker.apply(command)
                    # Only a stated pose is taken as it is; any other end is the reading.
                    self.tracker.pose = after if after is not None else now
                    pose = self.tracker.pose
                    self._write(
                        {
                            "seq": pending["seq"],
                            "state": "done",
                            "error": 0,
                            "confirmed": "WH",
                            "pose": [round(v, 2) + 0.0 for v in pose] if pose else None,
                        }
                    )
                    if in_program:
                        self._skip.add(key)
                    before = pose
                    moved = True
                elif not_run:
                    # The arm is where the command found it: it did not run (sent again).
                    self._write({"seq": pending["seq"], "state": "not-run", "by": "WH"})
                    if pending["role"] == "restore":
                        resend = command
        if now is None or (before is None and moved) or self.config.renest:
            # Not nested (a power cycle), or the last motion's end was never read back:
            # nest again, read the pose, restore what the journal confirmed.
            self._renest(before)
        elif before is not None and not _close(now, before, tol):
            raise JournalError(
                f"the arm is at {format_pose(now)} but the journal left it at "
                f"{format_pose(before)}; nothing was sent",
                code="robot/pose-mismatch",
                hint="move the arm back, or resume with --renest to nest and restore",
            )
        else:
            self.tracker.pose = now
            if resend is not None:
                self._send(resend, "restore", None)
        return start_index

    def _renest(self, before: Pose | None) -> None:
        """NT, the settings and positions the journal confirmed, then back to ``before`` —
        a pose that was confirmed or read, never a modelled one — unless already there."""
        settings = dict(self.tracker.settings)
        positions = dict(self.tracker.positions)
        self._send(Command("NT"), "recover", None)
        for name in ("TL", "SP", "GP"):
            if name in settings:
                self._send(settings[name], "restore", None)
        for number in sorted(positions):
            self._send(make_command("PD", [number, *positions[number].rounded()]), "restore", None)
        here = self.tracker.pose
        if before is not None and (here is None or not _close(here, before, 0.05)):
            self._send(make_command("MP", list(before.rounded())), "restore", None)


def _settle(
    command: Command, modelled: Pose | None, before: Pose | None, now: Pose | None, tol: float
) -> tuple[bool, bool]:
    """Whether an unconfirmed motion ran (``now`` read by WH shows it) or did not (the arm
    is still at ``before``); both ``False`` when the pose cannot tell."""
    if now is None:
        return False, False
    if command.name == "NT" and before is None:
        return True, False  # only a nest tells an un-nested controller where it is
    if (
        modelled is not None
        and _close(now, modelled, tol)
        and not (
            before is not None and _close(now, before, tol) and not _close(modelled, before, tol)
        )
    ):
        return True, False
    if before is not None and _close(now, before, tol):
        return False, modelled is None or not _close(modelled, before, tol)
    return False, False


def _explicit(command: Command) -> bool:
    """Whether a motion's end pose is stated by the command itself (MP) or by position
    data the host defined (MO, MS): a confirmed ``ER`` then confirms that pose too."""
    return command.line is None and command.name in ("MP", "MO", "MS")


_TRACKED = ("program", "prepare", "backoff", "restore")


def _pending(commands: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The unconfirmed command a resume must settle: the last command that changes the
    arm or the controller, while it is neither confirmed nor shown not to have run.
    Queries and a resume's own RS and readings never take its place."""
    last: dict[str, Any] | None = next(
        (c for c in reversed(commands) if c["role"] in _TRACKED), None
    )
    if last is None or last["state"] not in ("sent", "unknown"):
        return None
    return last


def _simulated(url: str) -> bool:
    scheme = urlsplit(url).scheme.lower()
    return scheme == "sim" or scheme.endswith("+sim")


def _roll_frame(url: str, options: dict[str, Any]) -> str:
    controller = options.get("controller")
    if isinstance(controller, Controller):
        return controller.config.roll_frame
    query = dict(parse_qsl(urlsplit(url).query))
    return str(options.get("roll", query.get("roll", "arm")))


def plan_program(
    program: Program, config: CheckConfig | None = None, preamble: Sequence[Command] | None = None
) -> list[str]:
    """The RV-M1 commands of the unguarded primitives, guarded ones as one line each, and
    the preamble (``RunConfig().preamble()`` unless given) where the run sends it: before
    the first primitive that is not NT (``--dry-run`` output)."""
    config = config or CheckConfig()
    due = list(RunConfig(check=config).preamble() if preamble is None else preamble)
    out = []

    def settings() -> None:
        for command in due:
            out.append(f"{command.text()}  ; preamble: the model assumes it (--tool-length)")
        due.clear()

    for primitive in program:
        if primitive.name.upper() != "NT":
            settings()
        if primitive.mode is not None and primitive.mode.ranges:
            out.append(f"{primitive.command()}  ; guarded ({primitive.mode.to_text()}): MP steps")
        else:
            out.extend(c.text() for c in to_commands(primitive, config))
    settings()
    return out


def run_program(
    program: Program,
    url: str,
    *,
    layout: Layout | None = None,
    journal: str | Path | None = None,
    resume: str | Path | None = None,
    new_journal: bool = False,
    dry_run: bool = False,
    progress: Progress | None = None,
    config: RunConfig | None = None,
    **options: Any,
) -> RunResult:
    """Check ``program``, then run it on the robot at ``url`` (or resume it).

    ``layout`` drives the simulated parts on a simulated backend and the clearance
    check. ``journal`` is the journal file to write (kept in memory when ``None``): an
    existing file is refused unless ``new_journal``, and the file is only created when
    the first command goes out. ``resume`` is a journal to continue (appended to).
    Raises :class:`RobotError` subclasses when the run stops; the exception's
    ``result`` attribute then holds the :class:`RunResult` so far.
    """
    config = config or RunConfig()
    data: JournalData | None = None
    if resume is not None:
        data = read_journal(resume)
        recorded = program_from_json(data.header.get("program", {}))
        if not programs_equal(recorded.primitives, program.primitives):
            raise JournalError(
                f"{resume}: the journal belongs to another program", code="robot/journal-program"
            )
    simulated = _simulated(url)
    check = config.check
    if simulated:
        # The clearance model turns the fingers the way the simulated controller will.
        check = replace(check, roll_frame=_roll_frame(url, options))
    violations = check_program(
        program,
        tracker=config.tracker(),
        layout=layout,
        has_sensor=simulated or "sensor" in options,
        config=check,
    )
    if violations:
        raise ProgramRejected(violations)
    if dry_run:
        records = [
            {"command": text, "state": "planned"}
            for text in plan_program(program, config.check, config.preamble())
        ]
        return RunResult(None, False, records, None, None)
    if layout is not None and simulated and "controller" not in options:
        options["layout"] = layout
    target: Journal
    if data is not None and resume is not None:
        target = Journal(resume)
    elif journal is not None:
        target = Journal(journal, {"program": program.to_json(), "url": url}, overwrite=new_journal)
    else:
        target = _MemoryJournal()
    robot = open_robot(url, **options)
    executor = Executor(robot, program, target, config=config, progress=progress)
    try:
        return executor.run(resume=data)
    except RobotError as exc:
        exc.result = executor.result(completed=False, error=exc)  # type: ignore[attr-defined]
        raise
    finally:
        robot.close()
        target.close()


__all__ = ["Executor", "RunConfig", "RunResult", "plan_program", "run_program"]
