"""Programs: RV-M1 text with mode annotations, JSON, and their round-trips."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.rules.program import (
    Mode,
    Primitive,
    Program,
    ProgramError,
    dumps_json,
    format_number,
    parse_program,
    program_from_json,
)


def test_text_format_is_exact() -> None:
    program = Program.of(
        [
            Primitive("MP", (120.0, 45.5, 130.0, -90.0, 0.0)),
            Primitive(
                "MS", (120.0, 45.5, 80.0, -90.0, -0.0), Mode.of({"tz": (-1, 1), "fz": (-20, 2)})
            ),
            Primitive("GC"),
            Primitive("SP", (5, "H")),
        ]
    )
    assert program.to_text() == (
        "; vrteach program/1\n"
        "MP 120.0,45.5,130.0,-90.0,0.0\n"
        "MS 120.0,45.5,80.0,-90.0,-0.0  @mode fz=-20.0..2.0 tz=-1.0..1.0\n"
        "GC\n"
        "SP 5,H\n"
    )
    assert parse_program(program.to_text()) == program


def test_number_formatting() -> None:
    assert format_number(2.25) == "2.2"  # ties to even, like C printf
    assert format_number(2.35) == "2.4"  # 2.35 is stored as 2.35000000000000008882
    assert format_number(-0.0) == "-0.0"
    assert format_number(7) == "7"
    with pytest.raises(ValueError):
        format_number(float("nan"))


def test_comments_and_blank_lines_are_skipped_and_spans_kept() -> None:
    program = parse_program("; vrteach program/1\n\n  GO ; open\nMO 3,C\n", "p.rvm")
    assert [p.command() for p in program] == ["GO", "MO 3,C"]
    assert program[1].span is not None and program[1].span.location() == "p.rvm:4:1"


@pytest.mark.parametrize(
    ("text", "message", "where"),
    [
        ("MP 1.0,2.0\n12 GO\n", "not a program line: '12 GO'", "p.rvm:2:1"),
        ("GC  @mode fq=1..2\n", "bad mode range 'fq=1..2'", "p.rvm:1:11"),
    ],
)
def test_bad_lines(text: str, message: str, where: str) -> None:
    with pytest.raises(ProgramError) as info:
        parse_program(text, "p.rvm")
    assert info.value.message == message
    assert info.value.span is not None and info.value.span.location() == where


def test_mode_violation_reports_the_first_axis_out_of_range() -> None:
    mode = Mode.of({"fz": (-20.0, 2.0), "tx": (-1.0, 1.0)})
    assert mode.violation({"fz": -5.0, "tx": 0.5}) is None
    axis, value, rng = mode.violation({"fz": -25.0, "tx": 3.0}) or ("", 0.0, None)
    assert (axis, value) == ("fz", -25.0)
    assert rng is not None and (rng.low, rng.high) == (-20.0, 2.0)
    with pytest.raises(ValueError, match="unknown force-torque axes"):
        Mode.of({"fw": (0.0, 1.0)})


tenths = st.integers(-9999, 9999).map(lambda i: i / 10)
modes = st.none() | st.dictionaries(
    st.sampled_from(["fx", "fy", "fz", "tx", "ty", "tz"]), st.tuples(tenths, tenths), min_size=1
).map(Mode.of)
primitives = st.builds(
    Primitive,
    st.sampled_from(["MP", "MS", "MT", "GO", "GC", "SP", "MO"]),
    st.lists(tenths | st.integers(0, 629) | st.sampled_from(["O", "C", "H", "L"]), max_size=5).map(
        tuple
    ),
    modes,
)


@settings(max_examples=100, deadline=None)
@given(st.lists(primitives, max_size=8).map(Program.of))
def test_text_and_json_round_trip(program: Program) -> None:
    assert parse_program(program.to_text()) == program
    import json

    assert program_from_json(json.loads(dumps_json(program))) == program


def test_json_format_is_checked() -> None:
    with pytest.raises(ProgramError, match="unknown program format 'x'"):
        program_from_json({"format": "x"})
