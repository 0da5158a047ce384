"""Forward and inverse kinematics of the MOVEMASTER EX RV-M1 (5 axes).

Joints: J1 waist, J2 shoulder (from the horizontal), J3 elbow (relative to
the upper arm, ≤ 0 folds the forearm down), J4 wrist pitch (relative to the
forearm), J5 wrist roll. A pose is ``(x, y, z, p, r)`` in the robot base frame
(mm, degrees): x right, y forward at waist 0, z up from the base; ``p`` is
the tool axis' pitch from the horizontal (−90 = pointing straight down) and
``r`` the roll joint angle. ``(x, y, z)`` is the *tool tip*: the wrist pitch
axis plus ``wrist + tool_length`` along the tool axis.

Why five numbers fully determine the pose: with five axes the tool axis always
lies in the vertical plane through the waist axis, so its yaw is forced to
``atan2(x, y)``. ``p`` fixes the axis' elevation in that plane and ``r`` the
rotation about it; a pose that needs any other yaw cannot be expressed, and a
target whose tool axis would leave that plane does not exist on this arm.

Link lengths and limits follow the RV-M1 model in the MATLAB thesis code the
project's reference cites (d1 300, a2 250, a3 160, wrist-to-flange 72). d1 is
uncertain there, so every number is a field of :class:`ArmGeometry`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

from vrteach.robot.errors import UnreachableError

DEFAULT_TOOL_LENGTH = 150.0
"""mm from the hand mounting surface to the point between the fingertips.

The RV-M1 gripper length is not known to the project; 150 mm is the value the
cited kinematics model uses for a mounted hand. With it a vertical approach
(p = −90) reaches tool-tip radii of about 250–400 mm from the waist axis for
tool-tip heights 0–200 mm; nearer points need the elbow past −110°.
"""

JOINT_NAMES: tuple[str, ...] = ("waist", "shoulder", "elbow", "pitch", "roll")
POSE_NAMES: tuple[str, ...] = ("x", "y", "z", "p", "r")


class Pose(NamedTuple):
    """A tool-tip pose ``(x, y, z, p, r)``: mm and degrees, robot base frame."""

    x: float
    y: float
    z: float
    p: float
    r: float

    def rounded(self) -> Pose:
        """The pose at the RV-M1's 0.1 resolution."""
        return Pose(*(round(v, 1) + 0.0 for v in self))

    def distance(self, other: Pose) -> float:
        """Euclidean distance of the tool tips (mm)."""
        return math.dist(self[:3], other[:3])

    def close_to(self, other: Pose, tol: float = 0.15) -> bool:
        """Every coordinate within ``tol`` (0.1 resolution plus rounding)."""
        return all(abs(a - b) <= tol for a, b in zip(self, other, strict=True))


class Joints(NamedTuple):
    """Joint angles in degrees, J1…J5."""

    waist: float
    shoulder: float
    elbow: float
    pitch: float
    roll: float


@dataclass(frozen=True, slots=True)
class ArmGeometry:
    """Link lengths (mm), tool length and joint limits (degrees) of the arm."""

    d1: float = 300.0
    a2: float = 250.0
    a3: float = 160.0
    wrist: float = 72.0
    tool_length: float = DEFAULT_TOOL_LENGTH
    limits: tuple[tuple[float, float], ...] = (
        (-150.0, 150.0),
        (-30.0, 100.0),
        (-110.0, 0.0),
        (-90.0, 90.0),
        (-180.0, 180.0),
    )

    @property
    def dg(self) -> float:
        """Wrist pitch axis to tool tip (mm)."""
        return self.wrist + self.tool_length

    def with_tool(self, tool_length: float) -> ArmGeometry:
        """The same arm with another tool length (the ``TL`` command)."""
        return replace(self, tool_length=tool_length)


RV_M1 = ArmGeometry()
"""The RV-M1 with the default tool."""


def fk(joints: Joints | tuple[float, ...], arm: ArmGeometry = RV_M1) -> Pose:
    """The tool-tip pose of joint angles (no limit check)."""
    t1, t2, t3, t4 = (math.radians(j) for j in joints[:4])
    s23 = t2 + t3
    p = s23 + t4
    r = arm.a2 * math.cos(t2) + arm.a3 * math.cos(s23) + arm.dg * math.cos(p)
    z = arm.d1 + arm.a2 * math.sin(t2) + arm.a3 * math.sin(s23) + arm.dg * math.sin(p)
    # The three pitch joints may sum past ±180 (−181 is 179): a pose reports -180 < p <= 180.
    return Pose(r * math.sin(t1), r * math.cos(t1), z, _turn(math.degrees(p)), joints[4] + 0.0)


def _turn(degrees: float) -> float:
    """``degrees`` as the same direction in (-180, 180] (unchanged, bit for bit, if it is)."""
    if -180.0 < degrees <= 180.0:
        return degrees
    return 180.0 - (180.0 - degrees) % 360.0


def limit_problem(joints: Joints | tuple[float, ...], arm: ArmGeometry = RV_M1) -> str | None:
    """``"elbow -120.0° is outside -110..0"`` for the first joint past its limit, else None."""
    for name, value, (low, high) in zip(JOINT_NAMES, joints, arm.limits, strict=True):
        if not (low - 1e-9 <= value <= high + 1e-9):
            return f"{name} {value:.1f}° is outside {low:g}..{high:g}"
    return None


def solve(pose: Pose, arm: ArmGeometry = RV_M1) -> Joints | str:
    """The elbow-up joint angles for ``pose`` without the limit check, or why none exist."""
    x, y, z, p, r = pose
    if math.hypot(x, y) < 1e-9:
        return "the tool tip is on the waist axis (the waist angle is undefined)"
    t1 = math.degrees(math.atan2(x, y))
    pr = math.radians(p)
    rw = math.hypot(x, y) - arm.dg * math.cos(pr)
    zw = z - arm.d1 - arm.dg * math.sin(pr)
    c3 = (rw * rw + zw * zw - arm.a2 * arm.a2 - arm.a3 * arm.a3) / (2.0 * arm.a2 * arm.a3)
    if c3 > 1.0 + 1e-12:
        return f"the wrist is {math.hypot(rw, zw):.1f} mm from the shoulder, beyond the arm's reach"
    if c3 < -1.0 - 1e-12:
        return "the wrist is too close to the shoulder"
    t3 = -math.acos(max(-1.0, min(1.0, c3)))
    t2 = math.atan2(zw, rw) - math.atan2(arm.a3 * math.sin(t3), arm.a2 + arm.a3 * math.cos(t3))
    d2, d3 = math.degrees(t2), math.degrees(t3)
    # A pitch is a direction: 180 and -180 are one, and the wrist joint (±90) is within a turn.
    return Joints(t1, d2, d3, _turn(p - d2 - d3), r)


def ik(pose: Pose | tuple[float, ...], arm: ArmGeometry = RV_M1) -> Joints:
    """Joint angles (elbow up) that put the tool tip at ``pose``.

    Raises :class:`UnreachableError` naming why: out of reach, or the joint
    past its limit.
    """
    pose = Pose(*pose)
    solved = solve(pose, arm)
    if isinstance(solved, str):
        raise UnreachableError(
            f"{format_pose(pose)} is unreachable: {solved}", code="robot/unreachable"
        )
    problem = limit_problem(solved, arm)
    if problem is not None:
        raise UnreachableError(
            f"{format_pose(pose)} is unreachable: {problem}", code="robot/joint-limit"
        )
    return solved


def reach_problem(pose: Pose | tuple[float, ...], arm: ArmGeometry = RV_M1) -> str | None:
    """Why ``pose`` is unreachable, or ``None`` when the arm can take it."""
    solved = solve(Pose(*pose), arm)
    if isinstance(solved, str):
        return solved
    return limit_problem(solved, arm)


def reachable(pose: Pose | tuple[float, ...], arm: ArmGeometry = RV_M1) -> bool:
    """Whether the arm can take ``pose`` within its joint limits."""
    return reach_problem(pose, arm) is None


def tool_axis(pose: Pose) -> tuple[float, float, float]:
    """The unit vector along the tool (approach direction) in the base frame.

    It lies in the vertical plane through the waist: yaw ``atan2(x, y)``.
    """
    yaw = math.atan2(pose.x, pose.y)
    p = math.radians(pose.p)
    return (math.cos(p) * math.sin(yaw), math.cos(p) * math.cos(yaw), math.sin(p))


def format_pose(pose: Pose | tuple[float, ...]) -> str:
    """``(120.0, 300.0, 50.0, -90.0, 0.0)`` at 0.1 resolution."""
    return "(" + ", ".join(f"{v:.1f}" for v in pose) + ")"
