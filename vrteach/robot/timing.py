"""How long the RV-M1 will be busy with a command: the basis of the link's waits.

The arm answers nothing until a command is done, so the wait for the reply that
follows a motion must cover the motion. :func:`expected_time` estimates it from
the distance each joint turns and the ``SP`` speed, with the reference's joint
speeds at ``SP 9`` ([U]: about 120/72/109/100/163 °/s) scaled by ``(sp + 1) / 10``
([U]), and from the path length at 1000 mm/s ([U]) for a straight move. The link
waits a multiple of the estimate (its ``slack``), so an arm somewhat slower than
the estimate still passes; ``None`` means unknown (the link's ``motion_timeout``).
"""

from __future__ import annotations

from dataclasses import dataclass

from vrteach.robot.commands import Command, Kind
from vrteach.robot.kinematics import Pose, solve
from vrteach.robot.model import Tracker


@dataclass(frozen=True, slots=True)
class Timing:
    """The speeds the estimate assumes ([U] defaults from the reference)."""

    joint_speed: tuple[float, ...] = (120.0, 72.0, 109.0, 100.0, 163.0)
    """°/s of each joint at ``SP 9``."""
    path_speed: float = 1000.0
    """mm/s of a straight move at ``SP 9``."""
    hand: float = 0.5
    """s to open or close the hand."""
    power_on_speed: int = 0
    """The speed assumed before any ``SP`` (the slowest: the wait is then the longest)."""


DEFAULT_TIMING = Timing()


def _factor(tracker: Tracker, timing: Timing) -> float:
    sp = tracker.settings.get("SP")
    speed = int(sp.args[0]) if sp is not None else timing.power_on_speed
    return (speed + 1) / 10.0


def expected_time(
    command: Command, tracker: Tracker, timing: Timing = DEFAULT_TIMING
) -> float | None:
    """Seconds the controller is expected to be busy with ``command`` sent in the state
    ``tracker`` describes (before it is applied); ``None`` when it cannot be told."""
    if command.line is not None:
        return 0.0
    if command.kind is Kind.HAND:
        return timing.hand
    if command.name == "TI":
        return int(command.args[0]) * 0.1
    if command.kind is not Kind.MOTION:
        return 0.0
    start = tracker.pose
    target = tracker.target(command)
    if start is None or target is None or command.name in ("MC", "RN"):
        return None
    return motion_time(start, target, tracker, timing, straight=command.name == "MS")


def motion_time(
    start: Pose, target: Pose, tracker: Tracker, timing: Timing, *, straight: bool
) -> float | None:
    """Seconds from ``start`` to ``target`` at the tracker's speed."""
    a = solve(start, tracker.arm)
    b = solve(target, tracker.arm)
    if isinstance(a, str) or isinstance(b, str):
        return None
    factor = _factor(tracker, timing)
    joints = max(
        abs(u - v) / (w * factor) for u, v, w in zip(a, b, timing.joint_speed, strict=True)
    )
    if straight:
        joints = max(joints, start.distance(target) / (timing.path_speed * factor))
    return joints


__all__ = ["DEFAULT_TIMING", "Timing", "expected_time", "motion_time"]
