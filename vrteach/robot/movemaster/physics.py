"""The simulated parts the simulated controller moves: a robot pose drives the scene.

The geometric scene is :class:`vrteach.world.scene.Scene` (shared with the
teaching environment). This module only maps the arm onto it: the tool tip
of a pose (robot frame) becomes the gripper position (table frame, through
the layout's robot base), and the gripper's yaw about the vertical is the
roll joint minus the waist angle (the roll is relative to the arm plane)
plus the base's yaw. ``GC`` grasps the part between the fingers, ``GO``
releases the held part, which settles on what is under it.
"""

from __future__ import annotations

import math
from typing import Any

from vrteach.robot.kinematics import Pose
from vrteach.world.layout import Layout
from vrteach.world.scene import Scene, Support, part_name

ROLL_FRAMES = ("arm", "table")


def gripper_yaw(pose: Pose, base_yaw: float = 0.0, roll_frame: str = "arm") -> float:
    """The fingers' yaw in the table frame for a pose (degrees).

    ``roll_frame="arm"`` (the RV-M1, as far as the project knows): the roll is relative to
    the arm's vertical plane, so the fingers turn with the waist. ``"table"``: the roll is
    the fingers' heading in the robot base frame (a controller that compensates the waist).
    """
    if roll_frame == "table":
        return pose.r + base_yaw
    waist = math.degrees(math.atan2(pose.x, pose.y)) if math.hypot(pose.x, pose.y) > 1e-9 else 0.0
    return pose.r - waist + base_yaw


class Physics:
    """The scene driven by the arm: move, grasp, release, and a JSON snapshot."""

    def __init__(self, layout: Layout, roll_frame: str = "arm") -> None:
        self.layout = layout
        self.roll_frame = roll_frame
        self.scene = Scene.from_layout(layout)
        self.events: list[str] = []

    def tip(self, pose: Pose) -> tuple[float, float, float]:
        """The tool tip of a robot pose in the table frame."""
        return self.layout.robot_to_table((pose.x, pose.y, pose.z))

    def move(self, pose: Pose) -> None:
        """Put the gripper at ``pose`` (a held part moves with it)."""
        self.scene.move_gripper(
            self.tip(pose), gripper_yaw(pose, self.layout.robot_base[3], self.roll_frame)
        )

    def close_hand(self) -> str | None:
        """Close the fingers: grasp the part between them, if any; its name."""
        if self.scene.holding is not None:
            return None
        found = self.scene.graspable()
        if found is None:
            self.events.append("GC: closed on nothing")
            return None
        self.scene.grasp(found)
        self.events.append(f"GC: grasped {part_name(found)}")
        return part_name(found)

    def open_hand(self) -> Support | None:
        """Open the fingers: the held part settles; where it went."""
        if self.scene.holding is None:
            return None
        support = self.scene.release()
        self.events.append(f"GO: released {part_name(support.part)} ({support.kind})")
        return support

    def to_json(self) -> dict[str, Any]:
        """The scene's state as JSON (deterministic)."""
        return self.scene.to_json()
