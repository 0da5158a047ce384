"""RV-M1 commands: formatting, validation with exact messages, reply parsing."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.robot.commands import (
    Command,
    Kind,
    Limits,
    format_pose_reply,
    make_command,
    parse_command,
    parse_error_state,
    parse_pose,
    specs,
)
from vrteach.robot.errors import CommandError, ReplyError
from vrteach.robot.kinematics import Pose


@pytest.mark.parametrize(
    ("text", "wire"),
    [
        ("mp 120, 300.0, 50,-90,0", "MP 120.0,300.0,50.0,-90.0,0.0"),
        ("MP -0.0,300,50,-90,-0", "MP 0.0,300.0,50.0,-90.0,0.0"),
        ("GP10, 5, 3", "GP 10,5,3"),
        ("SP 5,h", "SP 5,H"),
        ("SP 0", "SP 0"),
        ("MO 629,C", "MO 629,C"),
        ("MS 3,10,O", "MS 3,10,O"),
        ("MJ 10,-5.5,0,0,90", "MJ 10.0,-5.5,0.0,0.0,90.0"),
        ("DW 0,0,-10.5", "DW 0.0,0.0,-10.5"),
        ("PD 1,0,300,50,-90,0", "PD 1,0.0,300.0,50.0,-90.0,0.0"),
        ("TL 150", "TL 150"),
        ("TL 150.0", "TL 150"),
        ("TL 72.5", "TL 72.5"),
        ("10 MO 5,C", "10 MO 5,C"),
        ("RN 1,20", "RN 1,20"),
        ("  nt  ", "NT"),
        ("TI 15", "TI 15"),
        ("PC 1,629", "PC 1,629"),
        ("MC 1,100", "MC 1,100"),
        ("WH", "WH"),
        ("PR 7", "PR 7"),
        ("ER", "ER"),
    ],
)
def test_format(text: str, wire: str) -> None:
    assert parse_command(text).text() == wire


@pytest.mark.parametrize(
    ("text", "message", "code"),
    [
        ("SP 10", "SP n = 10 is out of range 0..9", "robot/out-of-range"),
        ("SP -1", "SP n = -1 is out of range 0..9", "robot/out-of-range"),
        ("SP 3,X", "SP accel must be H or L, got 'X'", "robot/bad-flag"),
        ("MO 0", "MO n = 0 is out of range 1..629", "robot/out-of-range"),
        ("MO 630", "MO n = 630 is out of range 1..629", "robot/out-of-range"),
        ("MO 1.5", "MO n = 1.5 must be a whole number", "robot/not-int"),
        ("MO 5,X", "MO hand must be O or C, got 'X'", "robot/bad-flag"),
        (
            "MP 1.25,0,0,0,0",
            "MP x = 1.25 is finer than the RV-M1's 0.1 resolution",
            "robot/resolution",
        ),
        ("MP 1,2", "MP takes 5 arguments (x, y, z, p, r), got 2", "robot/arity"),
        ("MS 3", "MS takes 2 to 3 arguments (n, k[, O|C]), got 1", "robot/arity"),
        ("MS 3,100", "MS k = 100 is out of range 1..99", "robot/out-of-range"),
        ("GC 1", "GC takes 0 arguments, got 1", "robot/arity"),
        ("GP 16,5,3", "GP start = 16 is out of range 0..15", "robot/out-of-range"),
        ("GP 1,5,100", "GP time = 100 is out of range 0..99", "robot/out-of-range"),
        ("TL 301", "TL length = 301 is out of range 0..300", "robot/out-of-range"),
        ("MP a,1,1,1,1", "MP x = 'a' is not a number", "robot/not-a-number"),
        ("MP 1000,1,1,1,1", "MP x = 1000 is out of range -999.9..999.9", "robot/out-of-range"),
        ("MC 1,200", "MC a..b spans 200 positions; at most 100", "robot/out-of-range"),
        ("XX 1", "unknown RV-M1 command 'XX'", "robot/unknown-command"),
        ("MOO", "unknown RV-M1 command 'MOO'", "robot/unknown-command"),
        ("", "empty command", "robot/empty"),
        ("0 MO 5", "program line 0 is out of range 1..2048", "robot/out-of-range"),
        ("10 WH", "WH cannot be stored in a program", "robot/not-storable"),
        ("RN 0", "RN a = 0 is out of range 1..2048", "robot/out-of-range"),
        ("TI 40000", "TI t = 40000 is out of range 0..32767", "robot/out-of-range"),
        ("#!", "not an RV-M1 command: '#!'", "robot/syntax"),
    ],
)
def test_rejects_with_exact_message(text: str, message: str, code: str) -> None:
    with pytest.raises(CommandError) as info:
        parse_command(text)
    assert info.value.message == message
    assert info.value.code == code


def test_every_brief_command_is_specified() -> None:
    wanted = "NT OG MP MJ DW MO MS MC MT MA IP DP PD HE PC SP TL GO GC GP TI RS NW WH PR ER RN"
    assert sorted(wanted.split(" ")) == sorted(specs())


def test_kinds_and_replies() -> None:
    assert parse_command("MP 0,300,50,-90,0").kind is Kind.MOTION
    assert parse_command("10 MP 0,300,50,-90,0").kind is Kind.MEMORY
    assert specs()["WH"].reply == "pose"
    assert specs()["ER"].reply == "digit"
    assert specs()["GC"].reply is None


def test_limits_are_configurable() -> None:
    wide = Limits(tool_length=(0.0, 400.0), positions=(0, 999))
    assert make_command("TL", [350.0], limits=wide).text() == "TL 350"
    assert parse_command("MO 0", wide).text() == "MO 0"


@pytest.mark.parametrize(
    ("line", "pose"),
    [
        ("+51,-88.3,+737.1,+10.9,+179.9", Pose(51.0, -88.3, 737.1, 10.9, 179.9)),
        ("+.5,-.3,+0.0,-90.0,.0", Pose(0.5, -0.3, 0.0, -90.0, 0.0)),
        ("  0,0,0,0,0 ", Pose(0.0, 0.0, 0.0, 0.0, 0.0)),
        ("+1.0, +2.0, +3.0, -4.0, +5.0", Pose(1.0, 2.0, 3.0, -4.0, 5.0)),
    ],
)
def test_parse_pose(line: str, pose: Pose) -> None:
    assert parse_pose(line) == pose


@pytest.mark.parametrize("line", ["+1,+2,+3,+4", "+1,+2,+3,+4,+5,+6", "a,b,c,d,e", "", "1,,2,3,4"])
def test_parse_pose_rejects(line: str) -> None:
    with pytest.raises(ReplyError) as info:
        parse_pose(line, "PR")
    assert info.value.message == f"PR reply must be 5 comma-separated numbers, got {line.strip()!r}"


def test_parse_error_state() -> None:
    assert [parse_error_state(x) for x in ("0", "1\r", " 2 ")] == [0, 1, 2]
    for bad in ("3", "00", "", "E"):
        with pytest.raises(ReplyError) as info:
            parse_error_state(bad)
        assert info.value.message == f"ER reply must be one digit 0, 1 or 2, got {bad.strip()!r}"


def test_pose_reply_drops_leading_zero() -> None:
    assert format_pose_reply((51, -88.3, 0.5, -90, 0)) == "+51.0,-88.3,+.5,-90.0,+.0"
    assert format_pose_reply((-0.04, 0, 0, 0, 0)) == "+.0,+.0,+.0,+.0,+.0"


tenths = st.integers(-9999, 9999).map(lambda i: i / 10.0)


@settings(max_examples=200, deadline=None)
@given(st.tuples(tenths, tenths, tenths, tenths, tenths))
def test_pose_reply_round_trips(values: tuple[float, ...]) -> None:
    assert parse_pose(format_pose_reply(values)) == Pose(*(v + 0.0 for v in values))


@settings(max_examples=200, deadline=None)
@given(
    st.one_of(
        st.tuples(tenths, tenths, tenths, tenths, tenths).map(lambda a: Command("MP", a)),
        st.tuples(st.integers(1, 629), st.integers(1, 99), st.sampled_from("OC")).map(
            lambda a: Command("MS", a)
        ),
        st.tuples(st.integers(0, 9), st.sampled_from("HL")).map(lambda a: Command("SP", a)),
    )
)
def test_text_parses_back(command: Command) -> None:
    assert parse_command(command.text()).text() == command.text()
