"""The simulated force-torque sensor: readings from contact in the scene."""

from __future__ import annotations

import io
from dataclasses import replace

import pytest
from robot_cases import PEG_LAYOUT, RINGS_LAYOUT

from vrteach.cli.robot_commands import _Progress
from vrteach.robot.kinematics import Pose
from vrteach.robot.movemaster.physics import Physics
from vrteach.robot.sensor import contact_reading, zero_reading


def _holding_peg() -> Physics:
    physics = Physics(PEG_LAYOUT)
    physics.move(Pose(0.0, 300.0, 40.0, -90.0, 0.0))
    assert physics.close_hand() == "peg green"
    return physics


def test_free_air_reads_zero() -> None:
    physics = _holding_peg()
    physics.move(Pose(0.0, 300.0, 100.0, -90.0, 0.0))
    assert contact_reading(physics.scene, tool_length=150.0) == zero_reading()


def test_pressing_on_the_table_reads_negative_fz() -> None:
    physics = _holding_peg()
    physics.move(Pose(0.0, 300.0, 37.0, -90.0, 0.0))  # the peg's bottom 3 mm into the table
    reading = contact_reading(physics.scene, tool_length=150.0, stiffness=5.0)
    assert reading["fz"] == pytest.approx(-15.0)
    assert reading["fx"] == 0.0 and reading["fy"] == 0.0


def test_peg_in_the_bore_is_free_until_the_floor() -> None:
    physics = _holding_peg()
    physics.move(Pose(100.0, 300.0, 50.0, -90.0, 0.0))  # bottom at 10, floor at 6
    assert contact_reading(physics.scene, tool_length=150.0)["fz"] == 0.0
    physics.move(Pose(100.0, 300.0, 44.0, -90.0, 0.0))  # bottom at 4: 2 mm into the floor
    assert contact_reading(physics.scene, tool_length=150.0)["fz"] == pytest.approx(-10.0)


def test_misaligned_peg_lands_on_the_rim_and_is_pushed_sideways() -> None:
    physics = _holding_peg()
    hole = physics.scene.parts[("hole", "red")]
    physics.scene.parts[("hole", "red")] = replace(hole, position=(115.0, 300.0, 0.0))
    physics.move(Pose(100.0, 300.0, 66.0, -90.0, 0.0))  # bottom at 26: 4 mm below the rim
    reading = contact_reading(physics.scene, tool_length=150.0, stiffness=5.0, chamfer=0.5)
    assert reading["fz"] == pytest.approx(-20.0)
    # Toward the bore's axis (+x in the table), as the fingers see it (yaw -18.4°).
    assert reading["fx"] == pytest.approx(10.0 * 0.9487, abs=0.01)
    assert abs(reading["tx"]) + abs(reading["ty"]) > 0.0


def test_ring_slides_down_a_pole() -> None:
    physics = Physics(RINGS_LAYOUT, roll_frame="table")
    physics.move(Pose(100.0, 280.0, 5.0, -90.0, 0.0))
    assert physics.close_hand() == "ring blue"
    physics.move(Pose(0.0, 300.0, 50.0, -90.0, 0.0))  # the pole passes through the ring
    assert contact_reading(physics.scene, tool_length=150.0)["fz"] == 0.0
    physics.move(Pose(0.0, 300.0, 3.0, -90.0, 0.0))  # the ring 2 mm into the table
    assert contact_reading(physics.scene, tool_length=150.0)["fz"] == pytest.approx(-10.0)


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_on_a_terminal_and_lines_otherwise() -> None:
    tty = _Terminal()
    bar = _Progress(tty)
    bar(0, 4, "NT")
    bar(2, 4, "MP 0.0,300.0,100.0,-90.0,0.0")
    bar(4, 4, "done")
    assert tty.getvalue() == (
        "\r["
        + "." * 30
        + "] 0/4 "
        + "NT".ljust(40)
        + "\r["
        + "#" * 15
        + "." * 15
        + "] 2/4 "
        + "MP 0.0,300.0,100.0,-90.0,0.0".ljust(40)
        + "\r["
        + "#" * 30
        + "] 4/4 "
        + "done".ljust(40)
        + "\n"
    )
    plain = io.StringIO()
    lines = _Progress(plain)
    lines(0, 2, "NT")
    lines(1, 2, "GC")
    lines(2, 2, "done")
    assert plain.getvalue() == "[1/2] NT\n[2/2] GC\n"
