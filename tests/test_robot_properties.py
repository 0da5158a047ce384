"""Properties of the executor on the simulated controller, over random programs."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.robot.errors import ProgramRejected
from vrteach.robot.executor import run_program
from vrteach.robot.kinematics import Pose, reachable
from vrteach.robot.movemaster.simulator import Controller, SimConfig
from vrteach.rules.program import Mode, Primitive, Program

tenth = st.integers(-1500, 1500).map(lambda i: i / 10.0)
poses = st.builds(
    Pose,
    st.integers(-1500, 1500).map(lambda i: i / 10.0),
    st.integers(2600, 3800).map(lambda i: i / 10.0),
    st.integers(100, 1500).map(lambda i: i / 10.0),
    st.just(-90.0),
    tenth,
).filter(reachable)


@st.composite
def programs(draw: st.DrawFn) -> Program:
    prims = [Primitive("NT"), Primitive("SP", (draw(st.integers(0, 9)),))]
    for pose in draw(st.lists(poses, min_size=1, max_size=6)):
        kind = draw(st.sampled_from(["MP", "MS", "guarded", "hand"]))
        if kind == "hand":
            prims.append(Primitive(draw(st.sampled_from(["GO", "GC"]))))
        elif kind == "guarded":
            prims.append(Primitive("MS", tuple(pose), Mode.of({"fz": (-20.0, 2.0)})))
        else:
            prims.append(Primitive(kind, tuple(pose)))
    return Program(tuple(prims))


@settings(max_examples=25, deadline=None)
@given(programs())
def test_the_journal_is_what_the_controller_did(program: Program) -> None:
    controller = Controller(None, SimConfig(time_scale=0.0))
    try:
        result = run_program(program, "sim://", controller=controller)
    except ProgramRejected:
        # A straight path may leave the envelope between two reachable poses: then
        # nothing at all reaches the controller.
        assert controller.received == []
        return
    confirmed = [r["command"] for r in result.records if r["role"] != "query"]
    assert controller.executed == confirmed
    last = next(p for p in reversed(program.primitives) if p.name in ("MP", "MS", "NT"))
    if last.name != "NT":
        assert controller.pose.rounded() == Pose(*map(float, last.args))
        assert result.final_pose is not None
        assert result.final_pose.close_to(Pose(*map(float, last.args)))
