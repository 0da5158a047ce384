"""Layouts: deflayout forms to Layout values and back, with exact errors."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.world.layout import (
    Layout,
    LayoutError,
    PartSpec,
    layout_from_form,
    load_layout,
    read_layouts,
)

TEXT = """\
(deflayout peg-in-hole
  (table (size 600 400))
  (gripper (position 0 250 200) (opening 60))
  (part peg green (position 100 250 0) (size 20 20 60))
  (part HOLE Red (position 250 250 0) (size 60 60 30) (bore 22)))
"""


def test_reads_parts_gripper_and_table() -> None:
    (layout,) = read_layouts(TEXT, "cell.vrl")
    assert layout.name == "peg-in-hole"
    assert layout.table_size == (600.0, 400.0)
    assert layout.gripper is not None and layout.gripper.opening == 60.0
    peg = layout.part("PEG", "Green")
    assert peg == PartSpec("peg", "green", (100.0, 250.0, 0.0), (20.0, 20.0, 60.0))
    hole = layout.part("hole", "red")
    assert hole.attr("bore") == (22.0,)
    assert hole.top == 30.0
    assert hole.span is not None and hole.span.location() == "cell.vrl:5:3"


def test_prints_and_reads_back() -> None:
    (layout,) = read_layouts(TEXT)
    assert layout.to_text() == (
        "(deflayout peg-in-hole\n"
        "  (table (size 600.0 400.0))\n"
        "  (gripper (position 0.0 250.0 200.0) (opening 60.0) (finger 10.0 20.0 40.0))\n"
        "  (part peg green (position 100.0 250.0 0.0) (size 20.0 20.0 60.0))\n"
        "  (part hole red (position 250.0 250.0 0.0) (size 60.0 60.0 30.0) (bore 22.0)))\n"
    )
    assert read_layouts(layout.to_text()) == [layout]


coords = st.floats(-500, 500, allow_nan=False).map(lambda v: round(v, 1))
sizes = st.floats(1, 200, allow_nan=False).map(lambda v: round(v, 1))


@st.composite
def layouts(draw: st.DrawFn) -> Layout:
    kinds = draw(st.lists(st.sampled_from(["peg", "hole", "ring", "block"]), max_size=6))
    parts = []
    for i, kind in enumerate(kinds):
        parts.append(
            PartSpec(
                kind,
                f"c{i}",
                (draw(coords), draw(coords), draw(coords)),
                (draw(sizes), draw(sizes), draw(sizes)),
                draw(st.sampled_from([0.0, 30.0, -45.5])),
            )
        )
    base = draw(st.sampled_from([(0.0, 0.0, 0.0, 0.0), (10.0, -20.0, 5.0, 90.0)]))
    return Layout("random", tuple(parts), robot_base=base)


@settings(max_examples=50, deadline=None)
@given(layouts())
def test_round_trip_property(layout: Layout) -> None:
    assert read_layouts(layout.to_text()) == [layout]


@settings(max_examples=50, deadline=None)
@given(coords, coords, coords)
def test_robot_frame_round_trip(x: float, y: float, z: float) -> None:
    layout = Layout("l", (), robot_base=(10.0, -20.0, 5.0, 30.0))
    back = layout.robot_to_table(layout.table_to_robot((x, y, z)))
    assert back == pytest.approx((x, y, z), abs=1e-9)


@pytest.mark.parametrize(
    ("text", "message", "where"),
    [
        (
            "(deflayout x (part peg a (position 1 2) (size 1 1 1)))",
            "position takes 3 numbers, got 2",
            "f.vrl:1:26",
        ),
        (
            "(deflayout x (part peg a (position 1 2 3)))",
            "part 'peg a' has no (size …) clause",
            "f.vrl:1:14",
        ),
        (
            "(deflayout x (part peg a (position 1 2 q) (size 1 1 1)))",
            "position: expected a number here",
            "f.vrl:1:40",
        ),
        (
            "(deflayout x (part peg a (position 0 0 0) (size 1 1 1))"
            " (part PEG A (position 0 0 0) (size 1 1 1)))",
            "part 'peg a' appears twice in layout 'x'",
            "f.vrl:1:57",
        ),
        ("(deflayout x (floor 1))", "unknown deflayout clause 'floor'", "f.vrl:1:14"),
        ("(layout x)", "expected (deflayout name …)", "f.vrl:1:1"),
        (
            "(deflayout x (part peg a (position 0 0 0) (size 0 1 1)))",
            "sizes must be positive",
            "f.vrl:1:43",
        ),
    ],
)
def test_errors_have_exact_text_and_span(text: str, message: str, where: str) -> None:
    with pytest.raises(LayoutError) as info:
        read_layouts(text, "f.vrl")
    assert info.value.message == message
    assert info.value.span is not None and info.value.span.location() == where


def test_error_renders_with_a_caret() -> None:
    with pytest.raises(LayoutError) as info:
        read_layouts("(deflayout x (part peg a (position 1 2) (size 1 1 1)))", "f.vrl")
    assert info.value.render() == (
        "f.vrl:1:26: position takes 3 numbers, got 2\n"
        "    (deflayout x (part peg a (position 1 2) (size 1 1 1)))\n"
        "                             ^~~~~~~~~~~~~~"
    )


def test_missing_part_lists_what_is_there() -> None:
    (layout,) = read_layouts(TEXT)
    with pytest.raises(LayoutError, match=r"has no part 'peg red' \(it has: peg green, hole red\)"):
        layout.part("peg", "red")


def test_load_layout_picks_by_name(tmp_path: pytest.TempPathFactory) -> None:
    path = tmp_path / "two.vrl"  # type: ignore[operator]
    path.write_text(TEXT + "(deflayout other (part peg blue (position 0 0 0) (size 1 1 1)))\n")
    assert load_layout(path, "OTHER").part("peg", "blue").size == (1.0, 1.0, 1.0)
    with pytest.raises(LayoutError, match="several layouts"):
        load_layout(path)
    with pytest.raises(LayoutError, match="no layout named 'third'"):
        load_layout(path, "third")


def test_layout_from_form_is_what_read_layouts_uses() -> None:
    from vrteach.lang.reader import read

    (form,) = read(TEXT)
    assert layout_from_form(form) == read_layouts(TEXT)[0]
