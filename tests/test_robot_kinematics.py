"""RV-M1 kinematics: known poses, IK∘FK identity, refusal of unreachable targets."""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from vrteach.robot.errors import UnreachableError
from vrteach.robot.kinematics import (
    RV_M1,
    ArmGeometry,
    Joints,
    Pose,
    fk,
    ik,
    limit_problem,
    reach_problem,
    reachable,
    tool_axis,
)


def test_straight_up_and_forward() -> None:
    # Shoulder 0, elbow 0, pitch 0: everything horizontal at shoulder height.
    pose = fk(Joints(0, 0, 0, 0, 0))
    assert pose == pytest.approx(Pose(0.0, 250 + 160 + 72 + 150, 300.0, 0.0, 0.0))
    # Waist 90° swings +y onto +x.
    assert fk(Joints(90, 0, 0, 0, 10)) == pytest.approx(Pose(632.0, 0.0, 300.0, 0.0, 10.0))


def test_tool_length_moves_the_tip() -> None:
    arm = ArmGeometry(tool_length=0.0)
    assert fk(Joints(0, 0, 0, 0, 0), arm).y == pytest.approx(482.0)


def test_unreachable_messages() -> None:
    with pytest.raises(UnreachableError) as info:
        ik(Pose(0, 700, 0, -90, 0))
    assert info.value.message == (
        "(0.0, 700.0, 0.0, -90.0, 0.0) is unreachable: "
        "the wrist is 704.3 mm from the shoulder, beyond the arm's reach"
    )
    assert info.value.code == "robot/unreachable"
    with pytest.raises(UnreachableError) as info:
        ik(Pose(0, 150, 50, -90, 0))
    assert info.value.code == "robot/joint-limit"
    assert info.value.message.startswith("(0.0, 150.0, 50.0, -90.0, 0.0) is unreachable: elbow ")
    assert reach_problem(Pose(0, 0, 100, -90, 0)) == (
        "the tool tip is on the waist axis (the waist angle is undefined)"
    )
    assert limit_problem(Joints(0, 0, 0, 0, 181)) == "roll 181.0° is outside -180..180"


def test_paper_workspace_band_is_reachable() -> None:
    for y in (270.0, 300.0, 350.0, 380.0):
        for x in (-100.0, 0.0, 100.0):
            for z in (10.0, 60.0, 120.0):
                assert reachable(Pose(x, y, z, -90.0, 0.0)), (x, y, z)


def _within(limits: tuple[float, float]) -> st.SearchStrategy[float]:
    low, high = limits
    return st.floats(low + 0.5, high - 0.5, allow_nan=False)


joints = st.builds(Joints, *(_within(lim) for lim in RV_M1.limits))


@settings(max_examples=300, deadline=None)
@given(joints)
def test_ik_inverts_fk_within_limits(j: Joints) -> None:
    # The elbow-up solution is the only one with elbow ≤ 0; near-singular stretched arms and
    # tips on the waist axis are excluded as the waist angle is undefined there.
    assume(j.elbow < -1.0)
    pose = fk(j)
    t1 = math.radians(j.waist)
    # The tip must lie in front of the waist axis, on the arm's side of it: behind it,
    # atan2(x, y) names the opposite waist angle (the same point, reached backwards).
    assume(pose.x * math.sin(t1) + pose.y * math.cos(t1) > 10.0)
    back = ik(pose)
    assert back == pytest.approx(j, abs=1e-6)
    assert fk(back) == pytest.approx(pose, abs=1e-6)


@settings(max_examples=200, deadline=None)
@given(joints)
def test_tool_axis_lies_in_the_waist_plane(j: Joints) -> None:
    pose = fk(j)
    t1 = math.radians(j.waist)
    assume(pose.x * math.sin(t1) + pose.y * math.cos(t1) > 10.0)
    ax, ay, az = tool_axis(pose)
    # The plane through the waist axis and the tip: normal (cos θ1, −sin θ1, 0).
    normal = (math.cos(t1), -math.sin(t1), 0.0)
    assert ax * normal[0] + ay * normal[1] + az * normal[2] == pytest.approx(0.0, abs=1e-9)
    forward = ax * math.sin(t1) + ay * math.cos(t1)
    # fk's pitch is the sum of the three pitch joints, which may pass ±180 (-181 is 179).
    turn = (math.degrees(math.atan2(az, forward)) - pose.p + 180.0) % 360.0 - 180.0
    assert turn == pytest.approx(0.0, abs=1e-6)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-700, 700),
    st.floats(-700, 700),
    st.floats(-400, 900),
    st.floats(-180, 180),
)
@example(0.0, 1.0, 27.0, 180.0)  # comes back at a pitch of -179.99999999999997
def test_unreachable_is_refused(x: float, y: float, z: float, p: float) -> None:
    pose = Pose(x, y, z, p, 0.0)
    if reachable(pose):
        joints = ik(pose)
        assert limit_problem(joints) is None
        back = fk(joints)
        assert back[:3] == pytest.approx(pose[:3], abs=1e-6)
        # Angles within a turn: a pitch of 180 may come back as -179.99999999999997.
        for got, want in zip(back[3:], pose[3:], strict=True):
            assert (got - want + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-6)
    else:
        with pytest.raises(UnreachableError):
            ik(pose)


def test_a_pose_reports_its_pitch_within_a_turn() -> None:
    # shoulder 0 + elbow -92 + wrist -89 sum to -181: the tool points at 179 degrees.
    assert fk((0.0, 0.0, -92.0, -89.0, 0.0)).p == pytest.approx(179.0)
    assert fk((0.0, 0.0, -90.0, -90.0, 0.0)).p == pytest.approx(180.0)
    assert fk((0.0, 100.0, 0.0, 90.0, 0.0)).p == pytest.approx(-170.0)
    assert fk((0.0, 0.0, -90.0, 0.0, 0.0)).p == -90.0  # exact where nothing wraps


def test_a_pitch_of_180_is_one_of_minus_180() -> None:
    # The joints sum to -180: fk reports 180, and ik finds the same joints from it.
    j = Joints(0.0, 0.0, -91.0, -89.0, 0.0)
    pose = fk(j)
    assert pose.p == pytest.approx(180.0)
    assert tuple(ik(pose)) == pytest.approx(tuple(j), abs=1e-9)
    assert tuple(ik(pose._replace(p=-180.0))) == pytest.approx(tuple(j), abs=1e-9)
