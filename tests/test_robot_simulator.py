"""The simulated RV-M1 controller's behaviour, line by line."""

from __future__ import annotations

import pytest
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule
from robot_cases import PEG_LAYOUT

from vrteach.robot.commands import parse_pose
from vrteach.robot.kinematics import Pose, reachable
from vrteach.robot.movemaster.simulator import Controller, SimConfig


def _send(c: Controller, *lines: str) -> list[str]:
    replies = []
    for line in lines:
        r = c.handle(line).reply
        if r is not None:
            replies.append(r)
    return replies


@pytest.fixture
def sim() -> Controller:
    return Controller(None, SimConfig(time_scale=0.0))


def test_motion_before_nt_is_error_mode_2(sim: Controller) -> None:
    assert _send(sim, "MP 0,300,100,-90,0", "ER") == ["2"]
    assert sim.errors == [
        ("MP 0,300,100,-90,0", 2, "MP before NT: the controller does not know where the arm is")
    ]
    assert _send(sim, "NT", "ER", "RS", "ER", "NT", "WH") == [
        "2",
        "0",
        "+.0,+160.0,+328.0,-90.0,+.0",
    ]
    assert sim.executed == ["RS", "NT"]


def test_unreachable_syntax_and_undefined_positions(sim: Controller) -> None:
    _send(sim, "NT")
    cases = [
        (
            "MP 0,700,0,-90,0",
            "unreachable: the wrist is 704.3 mm from the shoulder, beyond the arm's reach",
        ),
        ("MO 7", "position 7 is not defined"),
        ("MP 1,2", "MP takes 5 arguments (x, y, z, p, r), got 2"),
        ("ZZ", "unknown RV-M1 command 'ZZ'"),
        ("MJ 0,0,-30,0,0", "elbow -120.0° is outside -110..0"),
    ]
    for line, reason in cases:
        assert _send(sim, line, "ER", "RS") == ["2"]
        assert sim.errors[-1] == (line, 2, reason)


def test_positions_memory(sim: Controller) -> None:
    _send(sim, "NT", "PD 3,0,300,100,-90,0", "MO 3,C", "HE 4", "DW 10,0,-20")
    assert sim.hand_closed
    assert _send(sim, "PR 3", "PR 4", "WH", "PR 5") == [
        "+.0,+300.0,+100.0,-90.0,+.0",
        "+.0,+300.0,+100.0,-90.0,+.0",
        "+10.0,+300.0,+80.0,-90.0,+.0",
        "+.0,+.0,+.0,+.0,+.0",
    ]
    _send(sim, "PD 5,0,320,100,-90,0", "MO 4", "IP")
    assert parse_pose(_send(sim, "WH")[0]) == Pose(0.0, 320.0, 100.0, -90.0, 0.0)
    _send(sim, "DP", "MT 3,-20", "ER")
    assert parse_pose(_send(sim, "WH")[0]) == Pose(0.0, 300.0, 120.0, -90.0, 0.0)
    _send(sim, "PD 6,10,0,-10,0,0", "MA 3,6")
    assert parse_pose(_send(sim, "WH")[0]) == Pose(10.0, 300.0, 90.0, -90.0, 0.0)
    _send(sim, "PC 3,4", "ER")
    assert _send(sim, "PR 3", "PR 5") == ["+.0,+.0,+.0,+.0,+.0", "+.0,+320.0,+100.0,-90.0,+.0"]
    _send(sim, "NW")
    assert _send(sim, "PR 5") == ["+.0,+.0,+.0,+.0,+.0"]
    assert sim.error == 0


def test_tool_length_moves_the_reported_tip(sim: Controller) -> None:
    _send(sim, "NT", "TL 100")
    assert _send(sim, "WH") == ["+.0,+160.0,+378.0,-90.0,+.0"]


def test_straight_move_checks_its_path(sim: Controller) -> None:
    _send(sim, "NT", "PD 1,0,300,100,-90,0", "MO 1", "PD 2,0,300,20,-90,0")
    assert _send(sim, "MS 2,10", "ER", "WH") == ["0", "+.0,+300.0,+20.0,-90.0,+.0"]


def test_speed_sets_motion_time(sim: Controller) -> None:
    _send(sim, "NT", "SP 9")
    fast = sim.handle("MJ 90,0,0,0,0").busy
    _send(sim, "SP 0")
    slow = sim.handle("MJ -90,0,0,0,0").busy
    assert fast == pytest.approx(90 / 120)
    assert slow == pytest.approx(10 * fast)
    assert sim.handle("TI 15").busy == pytest.approx(1.5)


def test_program_lines_and_rn(sim: Controller) -> None:
    _send(sim, "NT", "PD 1,0,300,100,-90,0", "10 MO 1", "20 GC", "30 DW 0,0,-10")
    assert sim.pose.rounded() == parse_pose(_send(sim, "WH")[0])
    assert not sim.hand_closed
    _send(sim, "RN 10")
    assert sim.hand_closed
    assert _send(sim, "WH", "ER") == ["+.0,+300.0,+90.0,-90.0,+.0", "0"]


def test_power_cycle_forgets(sim: Controller) -> None:
    _send(sim, "NT", "SP 2", "PD 1,0,300,100,-90,0", "MO 1")
    sim.power_cycle()
    assert _send(sim, "WH", "PR 1", "ER") == ["+.0,+.0,+.0,+.0,+.0", "+.0,+.0,+.0,+.0,+.0", "0"]
    assert sim.speed == 4 and not sim.nested


def test_hand_grasps_and_releases_parts() -> None:
    sim = Controller(PEG_LAYOUT, SimConfig(time_scale=0.0))
    _send(sim, "NT", "MP 0,300,40,-90,0", "GC", "MP 0,300,100,-90,0")
    assert sim.physics is not None
    assert sim.physics.scene.holding == ("peg", "green")
    _send(sim, "MP 50,300,100,-90,0", "GO")
    scene = sim.scene_json()
    assert scene is not None
    peg = next(p for p in scene["parts"] if p["part"] == "peg green")
    assert peg["position"] == [50.0, 300.0, 0.0] and peg["support"] == ["table"]
    assert sim.physics.events == ["GC: grasped peg green", "GO: released peg green (table)"]


class ControllerMachine(RuleBasedStateMachine):
    """The controller against a plain model: error state, nesting, positions."""

    def __init__(self) -> None:
        super().__init__()
        self.sim = Controller(None, SimConfig(time_scale=0.0))
        self.error = 0
        self.nested = False
        self.positions: dict[int, tuple[float, ...]] = {}

    @rule()
    def nest(self) -> None:
        self.sim.handle("NT")
        if self.error == 0:
            self.nested = True

    @rule()
    def reset(self) -> None:
        self.sim.handle("RS")
        self.error = 0

    @rule(n=st.integers(1, 5), y=st.integers(200, 700))
    def define(self, n: int, y: int) -> None:
        self.sim.handle(f"PD {n},0,{y},100,-90,0")
        if self.error == 0:
            self.positions[n] = (0.0, float(y), 100.0, -90.0, 0.0)

    @rule(n=st.integers(1, 5))
    def move(self, n: int) -> None:
        self.sim.handle(f"MO {n}")
        if self.error:
            return
        pose = self.positions.get(n)
        if not self.nested or pose is None or not reachable(pose, self.sim.arm):
            self.error = 2

    @rule(n=st.integers(1, 5))
    def read(self, n: int) -> None:
        reply = self.sim.handle(f"PR {n}").reply
        assert reply is not None
        assert parse_pose(reply) == Pose(*self.positions.get(n, (0.0,) * 5))

    @invariant()
    def error_state(self) -> None:
        assert self.sim.handle("ER").reply == str(self.error)


TestControllerMachine = ControllerMachine.TestCase
TestControllerMachine.settings = settings(max_examples=50, stateful_step_count=20, deadline=None)
