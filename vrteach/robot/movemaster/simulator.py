"""The simulated MOVEMASTER RV-M1 controller: the command protocol as a state machine.

:class:`Controller` takes one received line at a time (:meth:`Controller.handle`)
and answers what the real drive unit would: nothing for commands, one line
for ``WH``, ``PR`` and ``ER``. It keeps the error state (Error Mode II on a
syntax error, an argument out of range, an unreachable target, an undefined
position, motion before ``NT``; commands ignored until ``RS``), the joints and
the pose from :mod:`vrteach.robot.kinematics`, the hand, the speed, the tool
length, the position memory (1–629) and stored program lines (run by ``RN``).
Given a layout it moves the simulated parts (:mod:`.physics`): ``GC`` grasps,
``GO`` releases.

Each command reports how long the real arm would be busy (motion time from
the ``SP`` speed); the pseudo-terminal server (:mod:`.ptyserver`) waits that
long × ``time_scale`` before it reads the next line, which is how the arm's
flow control looks to a host that sends ``ER`` after every command.

``executed`` is the controller's own log of the commands it carried out —
the oracle the fault tests compare journals against. ``faults`` inject
failures at the n-th received command (:class:`Fault`).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

from vrteach.robot.commands import (
    DEFAULT_LIMITS,
    Command,
    Kind,
    Limits,
    format_pose_reply,
    parse_command,
)
from vrteach.robot.errors import RobotError
from vrteach.robot.kinematics import (
    RV_M1,
    ArmGeometry,
    Joints,
    Pose,
    fk,
    limit_problem,
    reach_problem,
    solve,
    tool_axis,
)
from vrteach.robot.movemaster.physics import Physics
from vrteach.world.layout import Layout


class FaultKind(Enum):
    """Failures the simulated controller can inject."""

    CUT = "cut"
    """The cable is pulled while the command is on the way: it is never received."""
    GARBAGE = "garbage"
    """The reply to the ``ER`` after the command is line noise (``count`` times)."""
    LATE = "late"
    """The reply to the ``ER`` after the command comes ``delay`` seconds late."""
    ERROR = "error"
    """The command fails with Error Mode ``mode`` (2 by default) instead of running."""
    POWER = "power"
    """The controller is power-cycled just before the command (it needs ``NT`` again)."""


@dataclass(slots=True)
class Fault:
    """One injected failure at the ``at``-th received non-query command (1-based)."""

    kind: FaultKind
    at: int
    count: int = 1
    delay: float = 0.0
    mode: int = 2
    fired: bool = False


ORIGIN = Joints(0.0, 90.0, -90.0, -90.0, 0.0)
"""[U] the posture ``NT``/``OG`` go to: tool pointing down above the base."""


@dataclass(frozen=True, slots=True)
class SimConfig:
    """Settings of the simulated controller (uncertain RV-M1 numbers are defaults here)."""

    arm: ArmGeometry = RV_M1
    limits: Limits = DEFAULT_LIMITS
    time_scale: float = 1.0
    """Real seconds per simulated second of arm motion (0: no waiting)."""
    origin: Joints = ORIGIN
    """[U] the posture ``NT``/``OG`` go to: tool pointing down above the base."""
    joint_speed: tuple[float, ...] = (120.0, 72.0, 109.0, 100.0, 163.0)
    """[U] maximum joint speeds in °/s at ``SP 9``."""
    path_speed: float = 1000.0
    """[U] maximum straight-line speed in mm/s at ``SP 9``."""
    default_speed: int = 4
    """[U] the speed after power-on."""
    roll_frame: str = "arm"
    """[U] ``"arm"``: ``r`` is relative to the arm plane (the fingers turn with the waist);
    ``"table"``: ``r`` is the fingers' heading in the base frame."""
    keep_memory: bool = False
    """Whether positions and program lines survive a power cycle ([U] battery backup)."""


class Response:
    """What the controller does with one line: a reply, busy time, or a cut link."""

    __slots__ = ("busy", "cut", "delay", "reply")

    def __init__(
        self, reply: str | None = None, busy: float = 0.0, delay: float = 0.0, cut: bool = False
    ) -> None:
        self.reply = reply
        self.busy = busy
        self.delay = delay
        self.cut = cut


class _Fail(Exception):
    def __init__(self, mode: int, reason: str) -> None:
        super().__init__(reason)
        self.mode = mode
        self.reason = reason


GARBAGE_REPLY = "\x15#?\x7f"


class Controller:
    """The simulated RV-M1 drive unit (thread-safe: one lock around every operation)."""

    def __init__(
        self,
        layout: Layout | None = None,
        config: SimConfig | None = None,
        faults: Sequence[Fault] = (),
    ) -> None:
        self.config = config or SimConfig()
        self.layout = layout
        self.physics = Physics(layout, self.config.roll_frame) if layout is not None else None
        self.faults: list[Fault] = list(faults)
        self.lock = threading.RLock()
        self.received: list[str] = []
        """Every line received, queries included."""
        self.executed: list[str] = []
        """Commands carried out (not queries, not ignored or failed ones), in wire text."""
        self.errors: list[tuple[str, int, str]] = []
        """(command line, mode, reason) for each error raised."""
        self.power_cycles = 0
        self._commands_received = 0
        self._pending_reply_fault: Fault | None = None
        self._power_on()
        # Physically the arm starts at the origin posture (its position is unknown to the
        # controller until NT).
        self.joints = self.config.origin
        if self.physics is not None:
            self.physics.move(self.pose)

    # --- state ------------------------------------------------------------------------

    def _power_on(self) -> None:
        self.nested = False
        self.error = 0
        self.speed = self.config.default_speed
        self.accel = "H"
        self.arm = self.config.arm
        self.grip = (10, 5, 3)
        # The hand keeps its state through a power cycle (it is a mechanism, not memory).
        self.hand_closed = getattr(self, "hand_closed", False)
        if not self.config.keep_memory or not hasattr(self, "positions"):
            self.positions: dict[int, Pose] = {}
            self.program: dict[int, Command] = {}
        self.pointer = 0

    def power_cycle(self) -> None:
        """Switch the drive unit off and on: the arm stays put, the controller forgets
        where it is (``NT`` needed), the error state, speed and tool length reset."""
        with self.lock:
            self.power_cycles += 1
            self._power_on()

    @property
    def pose(self) -> Pose:
        """The tool-tip pose of the current joints (with the current tool length)."""
        return fk(self.joints, self.arm)

    def scene_json(self) -> dict[str, Any] | None:
        """The simulated parts as JSON, or ``None`` without a layout."""
        with self.lock:
            return self.physics.to_json() if self.physics is not None else None

    # --- the protocol ---------------------------------------------------------------------

    def handle(self, line: str) -> Response:
        """Process one received line (without its terminator)."""
        with self.lock:
            text = line.strip()
            if not text:
                return Response()
            self.received.append(text)
            head = text[:2].upper()
            if head in ("ER", "WH", "PR") and not text[:1].isdigit():
                return self._query(text, head)
            self._commands_received += 1
            fault = self._fault(self._commands_received)
            if fault is not None:
                if fault.kind is FaultKind.CUT:
                    self.received.pop()
                    return Response(cut=True)
                if fault.kind is FaultKind.POWER:
                    self.power_cycle()
                elif fault.kind is FaultKind.ERROR:
                    self._raise(text, fault.mode, "injected fault")
                    return Response()
                else:
                    self._pending_reply_fault = fault
            try:
                command = parse_command(text, self.config.limits)
            except RobotError as exc:
                self._raise(text, 2, exc.message)
                return Response()
            if self.error == 1 or (self.error and command.name != "RS"):
                return Response()  # ignored until RS (Mode II) or a power cycle (Mode I)
            try:
                busy = self._execute(command)
            except _Fail as fail:
                self._raise(text, fail.mode, fail.reason)
                return Response()
            self.executed.append(command.text())
            return Response(busy=busy)

    def _fault(self, ordinal: int) -> Fault | None:
        for fault in self.faults:
            if not fault.fired and fault.at == ordinal:
                fault.fired = True
                return fault
        return None

    def _raise(self, text: str, mode: int, reason: str) -> None:
        if self.error != 1:
            self.error = mode
        self.errors.append((text, mode, reason))

    def _query(self, text: str, head: str) -> Response:
        if head == "ER":
            fault = self._pending_reply_fault
            if fault is not None:
                if fault.kind is FaultKind.GARBAGE and fault.count > 0:
                    fault.count -= 1
                    if fault.count == 0:
                        self._pending_reply_fault = None
                    return Response(GARBAGE_REPLY)
                if fault.kind is FaultKind.LATE:
                    self._pending_reply_fault = None
                    return Response(str(self.error), delay=fault.delay)
                self._pending_reply_fault = None
            return Response(str(self.error))
        try:
            command = parse_command(text, self.config.limits)
        except RobotError as exc:
            self._raise(text, 2, exc.message)
            return Response()
        if head == "WH":
            if not self.nested:
                return Response(format_pose_reply((0.0,) * 5))
            return Response(format_pose_reply(self.pose))
        number = int(command.args[0])
        return Response(format_pose_reply(self.positions.get(number, Pose(0, 0, 0, 0, 0))))

    # --- execution ------------------------------------------------------------------------

    def _execute(self, cmd: Command) -> float:
        if cmd.line is not None:
            self.program[cmd.line] = replace(cmd, line=None)
            return 0.0
        name, a = cmd.name, cmd.args
        if cmd.kind is Kind.MOTION and name != "NT" and not self.nested:
            raise _Fail(2, f"{name} before NT: the controller does not know where the arm is")
        if name == "NT":
            self.nested = True
            return self._move_joints(self.config.origin)
        if name == "OG":
            return self._move_joints(self.config.origin)
        if name == "MP":
            return self._move_pose(Pose(*map(float, a)))
        if name == "DW":
            p = self.pose
            return self._move_pose(Pose(p.x + _f(a[0]), p.y + _f(a[1]), p.z + _f(a[2]), p.p, p.r))
        if name == "MJ":
            goal = Joints(*(j + _f(d) for j, d in zip(self.joints, a, strict=True)))
            problem = limit_problem(goal, self.arm)
            if problem is not None:
                raise _Fail(2, problem)
            return self._move_joints(goal)
        if name in ("MO", "MS", "MT", "MA"):
            n = int(a[0])
            target = self._position(n)
            flag = next((x for x in a[1:] if isinstance(x, str)), None)
            if name == "MT":
                axis = tool_axis(target)
                d = _f(a[1])
                target = Pose(
                    target.x + d * axis[0],
                    target.y + d * axis[1],
                    target.z + d * axis[2],
                    target.p,
                    target.r,
                )
            elif name == "MA":
                b = self._position(int(a[1]))
                target = Pose(*(u + v for u, v in zip(target, b, strict=True)))
            if flag is not None:
                self._hand(flag == "C")
            self.pointer = n
            if name == "MS":
                return self._move_straight(target, int(a[1]))
            return self._move_pose(target)
        if name == "MC":
            first, last = int(a[0]), int(a[1])
            step = 1 if last >= first else -1
            busy = 0.0
            for n in range(first, last + step, step):
                busy += self._move_pose(self._position(n))
            self.pointer = last
            return busy
        if name in ("IP", "DP"):
            n = self.pointer + (1 if name == "IP" else -1)
            target = self._position(n)
            self.pointer = n
            return self._move_pose(target)
        if name == "PD":
            self.positions[int(a[0])] = Pose(*(_f(v) for v in a[1:]))
            return 0.0
        if name == "HE":
            if not self.nested:
                raise _Fail(2, "HE before NT")
            self.positions[int(a[0])] = self.pose.rounded()
            return 0.0
        if name == "PC":
            first = int(a[0])
            last = int(a[1]) if len(a) > 1 else first
            for n in range(min(first, last), max(first, last) + 1):
                self.positions.pop(n, None)
            return 0.0
        if name == "NW":
            self.positions.clear()
            self.program.clear()
            return 0.0
        if name == "SP":
            self.speed = int(a[0])
            if len(a) > 1:
                self.accel = str(a[1])
            return 0.0
        if name == "TL":
            # The joints stay where they are; the reported tool tip moves with the tool.
            self.arm = self.arm.with_tool(_f(a[0]))
            return 0.0
        if name == "GP":
            self.grip = (int(a[0]), int(a[1]), int(a[2]))
            return 0.0
        if name in ("GO", "GC"):
            return self._hand(name == "GC")
        if name == "TI":
            return int(a[0]) * 0.1
        if name == "RS":
            if self.error == 2:
                self.error = 0
            return 0.0
        if name == "RN":
            return self._run_program(int(a[0]), int(a[1]) if len(a) > 1 else None)
        raise _Fail(2, f"{name} is not simulated")  # pragma: no cover - table and code agree

    def _position(self, n: int) -> Pose:
        pose = self.positions.get(n)
        if pose is None:
            raise _Fail(2, f"position {n} is not defined")
        return pose

    def _hand(self, close: bool) -> float:
        self.hand_closed = close
        if self.physics is not None:
            if close:
                self.physics.close_hand()
            else:
                self.physics.open_hand()
        return 0.3

    def _move_pose(self, target: Pose) -> float:
        solved = solve(target, self.arm)
        if isinstance(solved, str):
            raise _Fail(2, f"unreachable: {solved}")
        problem = limit_problem(solved, self.arm)
        if problem is not None:
            raise _Fail(2, f"unreachable: {problem}")
        return self._move_joints(solved)

    def _move_joints(self, target: Joints) -> float:
        factor = (self.speed + 1) / 10.0
        busy = max(
            abs(t - j) / (w * factor)
            for t, j, w in zip(target, self.joints, self.config.joint_speed, strict=True)
        )
        self.joints = target
        if self.physics is not None:
            self.physics.move(self.pose)
        return busy

    def _move_straight(self, target: Pose, points: int) -> float:
        start = self.pose
        for i in range(1, points + 1):
            t = i / points
            mid = Pose(*(s + (e - s) * t for s, e in zip(start, target, strict=True)))
            problem = reach_problem(mid, self.arm)
            if problem is not None:
                raise _Fail(2, f"straight path unreachable: {problem}")
        self._move_pose(target)
        return start.distance(target) / (self.config.path_speed * (self.speed + 1) / 10.0)

    def _run_program(self, first: int, last: int | None) -> float:
        busy = 0.0
        for number in sorted(self.program):
            if number < first or (last is not None and number > last):
                continue
            command = self.program[number]
            busy += self._execute(command)
        return busy


def _f(value: float | int | str) -> float:
    return float(value)


__all__ = ["Controller", "Fault", "FaultKind", "Response", "SimConfig"]
