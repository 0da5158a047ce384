"""The serial link through pyserial on a real pseudo-terminal (no mocks of pyserial)."""

from __future__ import annotations

import pytest

from vrteach.robot.backend import backends, open_robot
from vrteach.robot.commands import parse_command
from vrteach.robot.errors import BackendError, ControllerError, LinkError
from vrteach.robot.kinematics import Pose
from vrteach.robot.link import LineSettings, Link, SerialTransport
from vrteach.robot.movemaster.ptyserver import PtyServer
from vrteach.robot.movemaster.simulator import Controller, Fault, FaultKind, SimConfig


def _sim(*faults: Fault) -> Controller:
    return Controller(None, SimConfig(time_scale=0.0), faults)


def test_7e2_on_a_pty_survives_reopening() -> None:
    controller = _sim()
    with PtyServer(controller) as server:
        for _ in range(3):
            # A pty drops 7 bits and parity; the server's speed juggling keeps each setup valid.
            transport = SerialTransport(server.path, LineSettings())
            link = Link(transport)
            link.exchange(parse_command("NT"))
            assert link.where() == Pose(0.0, 160.0, 328.0, -90.0, 0.0)
            link.close()
    assert controller.executed == ["NT", "NT", "NT"]


def test_every_command_is_followed_by_er() -> None:
    with open_robot("movemaster+sim://?baudrate=9600&bytesize=7&parity=E&stopbits=2") as robot:
        robot.execute(parse_command("NT"))
        robot.execute(parse_command("SP 9,H"))
        exchange = robot.execute(parse_command("PR 3"))
        assert exchange.reply == "+.0,+.0,+.0,+.0,+.0"
        assert robot.controller is not None
        assert robot.controller.received == ["NT", "ER", "SP 9,H", "ER", "PR 3", "ER"]


def test_error_mode_2_names_the_command() -> None:
    with open_robot("movemaster+sim://", time_scale=0) as robot:
        with pytest.raises(ControllerError) as info:
            robot.execute(parse_command("MO 5"))
        assert info.value.message == "Error Mode II (command or position error) after 'MO 5'"
        assert info.value.code == "robot/error-mode-2"
        assert robot.controller is not None
        assert robot.controller.errors == [
            ("MO 5", 2, "MO before NT: the controller does not know where the arm is")
        ]
        # Motion is ignored until RS.
        with pytest.raises(ControllerError):
            robot.execute(parse_command("NT"))
        robot.execute(parse_command("RS"))
        robot.execute(parse_command("NT"))
        assert robot.controller.executed == ["RS", "NT"]


def test_error_mode_1_survives_rs() -> None:
    controller = _sim(Fault(FaultKind.ERROR, at=2, mode=1))
    with open_robot("movemaster+sim://", controller=controller) as robot:
        robot.execute(parse_command("NT"))
        with pytest.raises(ControllerError) as info:
            robot.execute(parse_command("OG"))
        assert info.value.message == "Error Mode I (hardware error) after 'OG'"
        assert info.value.hint is not None and "power-cycle" in info.value.hint
        with pytest.raises(ControllerError) as info:
            robot.execute(parse_command("RS"))
        assert info.value.mode == 1
    controller.power_cycle()
    with open_robot("movemaster+sim://", controller=controller) as robot:
        robot.execute(parse_command("NT"))


def test_timeout_closes_the_link() -> None:
    controller = _sim(Fault(FaultKind.LATE, at=1, delay=0.5))
    with open_robot("movemaster+sim://", controller=controller, motion_timeout=0.1) as robot:
        with pytest.raises(LinkError) as info:
            robot.execute(parse_command("NT"))
        assert info.value.message == "no reply within 0.1 s (after 'NT')"
        assert info.value.command == "NT"
        with pytest.raises(LinkError) as info:
            robot.execute(parse_command("WH"))
        assert info.value.message == "the link is closed"


def test_cut_link_is_a_link_error() -> None:
    controller = _sim(Fault(FaultKind.CUT, at=2))
    with open_robot("movemaster+sim://", controller=controller) as robot:
        robot.execute(parse_command("NT"))
        with pytest.raises(LinkError) as info:
            robot.execute(parse_command("OG"))
        assert info.value.code == "robot/link-cut"
        assert info.value.message.endswith("(after 'OG')")
    assert controller.executed == ["NT"]


def test_raw_console_lines() -> None:
    with open_robot("movemaster+sim://", time_scale=0) as robot:
        assert robot.link.raw("NT", reply=False) is None
        assert robot.link.raw("WH", reply=True) == "+.0,+160.0,+328.0,-90.0,+.0"
        assert robot.link.raw("ER", reply=True) == "0"
        assert robot.link.raw("XY 1", reply=False) is None
        assert robot.link.raw("ER", reply=True) == "2"


def test_urls_and_options() -> None:
    assert backends() == ["movemaster", "movemaster+sim", "sim"]
    with pytest.raises(BackendError) as info:
        open_robot("tcp://robot")
    assert info.value.message == "unknown robot URL scheme 'tcp'"
    with pytest.raises(BackendError) as info:
        open_robot("sim://?speed=3")
    assert info.value.message == "unknown option 'speed' in robot URL 'sim://?speed=3'"
    with pytest.raises(BackendError) as info:
        open_robot("sim://?time_scale=fast")
    assert (
        info.value.message
        == "option time_scale='fast' in robot URL 'sim://?time_scale=fast' is not a valid value"
    )
    with pytest.raises(BackendError) as info:
        open_robot("sim://", baudrate=9600)
    assert info.value.message == "sim:// does not take option baudrate"
    with pytest.raises(LinkError) as info:
        open_robot("movemaster:///dev/does-not-exist")
    assert info.value.code == "robot/port"
    assert info.value.message.startswith("cannot open serial port '/dev/does-not-exist': ")


def test_line_time() -> None:
    assert LineSettings().chars_per_second() == pytest.approx(872.7, abs=0.1)
    assert LineSettings(bytesize=8, parity="N", stopbits=1).chars_per_second() == 960.0


def test_the_real_backend_on_a_pty_with_url_line_settings() -> None:
    controller = _sim()
    with PtyServer(controller) as server:
        url = f"movemaster://{server.path}?baudrate=4800&bytesize=7&parity=E&stopbits=1&rtscts=0"
        with open_robot(url, timeout=1.0) as robot:
            assert robot.settings == LineSettings(4800, 7, "E", 1.0, rtscts=False)
            assert robot.link.transport.port_name == server.path  # type: ignore[attr-defined]
            assert robot.sensor is None and not robot.simulated
            robot.execute(parse_command("NT"))
            assert robot.where() == Pose(0.0, 160.0, 328.0, -90.0, 0.0)
    assert controller.executed == ["NT"]
