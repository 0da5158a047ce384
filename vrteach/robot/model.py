"""The host's model of the controller: where each command will leave the arm.

:class:`Tracker` follows a command stream the way the controller would (pose,
position memory, tool length, speed, grip, hand) without talking to it. The
executor uses it to check a program before sending anything, to plan guarded
steps, to record the expected pose in the journal, and on resume to rebuild
the controller's state from the confirmed commands.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vrteach.robot.commands import Command, Kind
from vrteach.robot.errors import UnreachableError
from vrteach.robot.kinematics import RV_M1, ArmGeometry, Joints, Pose, fk, ik, solve, tool_axis

ORIGIN_JOINTS = Joints(0.0, 90.0, -90.0, -90.0, 0.0)
"""[U] the NT/OG posture (the simulated controller uses the same default)."""


@dataclass
class Tracker:
    """The controller state the host expects; ``pose`` is ``None`` when unknown."""

    arm: ArmGeometry = RV_M1
    origin: Joints = ORIGIN_JOINTS
    pose: Pose | None = None
    positions: dict[int, Pose] = field(default_factory=dict)
    pointer: int = 0
    hand_closed: bool | None = None
    settings: dict[str, Command] = field(default_factory=dict)
    """The last SP, TL and GP sent (re-sent after a power cycle)."""

    def copy(self) -> Tracker:
        """An independent copy."""
        return Tracker(
            self.arm,
            self.origin,
            self.pose,
            dict(self.positions),
            self.pointer,
            self.hand_closed,
            dict(self.settings),
        )

    def target(self, command: Command) -> Pose | None:
        """The pose a motion command goes to (``None``: unknown or not a motion)."""
        name, a = command.name, command.args
        if command.line is not None or command.kind is not Kind.MOTION:
            return None
        if name in ("NT", "OG"):
            return fk(self.origin, self.arm)
        if name == "MP":
            return Pose(*(float(v) for v in a))
        if name == "DW":
            if self.pose is None:
                return None
            p = self.pose
            return Pose(p.x + float(a[0]), p.y + float(a[1]), p.z + float(a[2]), p.p, p.r)
        if name == "MJ":
            if self.pose is None:
                return None
            joints = solve(self.pose, self.arm)
            if isinstance(joints, str):
                return None
            return fk(tuple(j + float(d) for j, d in zip(joints, a, strict=True)), self.arm)
        if name in ("MO", "MS", "MT", "MA"):
            base = self.positions.get(int(a[0]))
            if base is None:
                return None
            if name == "MT":
                d = float(a[1])
                ax = tool_axis(base)
                return Pose(
                    base.x + d * ax[0], base.y + d * ax[1], base.z + d * ax[2], base.p, base.r
                )
            if name == "MA":
                other = self.positions.get(int(a[1]))
                if other is None:
                    return None
                return Pose(*(u + v for u, v in zip(base, other, strict=True)))
            return base
        if name == "MC":
            return self.positions.get(int(a[1]))
        if name in ("IP", "DP"):
            return self.positions.get(self.pointer + (1 if name == "IP" else -1))
        return None  # RN: the stored program is not followed

    def apply(self, command: Command) -> None:
        """Update the model as the controller would after ``command`` succeeded."""
        if command.line is not None:
            return
        name, a = command.name, command.args
        if command.kind is Kind.MOTION:
            self.pose = self.target(command)
            if name in ("MO", "MS", "MT", "MA"):
                self.pointer = int(a[0])
                flag = next((x for x in a[1:] if isinstance(x, str)), None)
                if flag is not None:
                    self.hand_closed = flag == "C"
            elif name == "MC":
                self.pointer = int(a[1])
            elif name in ("IP", "DP"):
                self.pointer += 1 if name == "IP" else -1
        elif name == "PD":
            self.positions[int(a[0])] = Pose(*(float(v) for v in a[1:]))
        elif name == "HE":
            if self.pose is not None:
                self.positions[int(a[0])] = self.pose.rounded()
        elif name == "PC":
            first = int(a[0])
            last = int(a[1]) if len(a) > 1 else first
            for n in range(min(first, last), max(first, last) + 1):
                self.positions.pop(n, None)
        elif name == "NW":
            self.positions.clear()
        elif name in ("SP", "TL", "GP"):
            self.settings[name] = command
            if name == "TL":
                # The joints stay; the tool tip the controller reports moves with the tool.
                if self.pose is not None:
                    try:
                        joints = ik(self.pose, self.arm)
                    except UnreachableError:
                        joints = None
                    self.arm = self.arm.with_tool(float(a[0]))
                    self.pose = fk(joints, self.arm) if joints is not None else None
                else:
                    self.arm = self.arm.with_tool(float(a[0]))
        elif name in ("GO", "GC"):
            self.hand_closed = name == "GC"
        elif name == "RN":
            self.pose = None
