"""Binding taught commands to the task cell: the four cases, carried-over placements, errors."""

from __future__ import annotations

import pytest

from vrteach.lang.forms import Form, List
from vrteach.lang.printer import to_text
from vrteach.lang.reader import read, read_file
from vrteach.resources import data_dir
from vrteach.task import BindError, bind, locate, render_cell, replan
from vrteach.world.layout import Layout, PartSpec, load_layout, read_layouts

LAYOUTS = data_dir("rulesets") / "layouts"

CASES = ["peg-in-hole", "rings-on-pole", "block-on-blocks", "bridge"]


def _script(case: str) -> list[Form]:
    forms = read_file(LAYOUTS / f"{case}-teach.vrl")
    script = next(f for f in forms if isinstance(f, List) and f.head_key == "defscript")
    return [f for f in script.items[2:] if isinstance(f, List) and f.head_key in ("pick_up", "put")]


def _teach(case: str) -> Layout:
    return load_layout(LAYOUTS / f"{case}-teach.vrl", f"{case}-teach")


@pytest.mark.parametrize("case", CASES)
def test_each_case_binds_to_its_located_task_cell(case: str) -> None:
    task = load_layout(LAYOUTS / f"{case}-task.vrl")
    rendered = render_cell(task, seed=7)
    located = locate(rendered.image, rendered.calibration, task, depth=rendered.depth).layout
    binding = bind(_script(case), _teach(case), located)
    teach = _teach(case)
    for key, part in binding.mapping.items():
        assert part == located.part(*key)
        # Same kind and colour, but the task cell's own geometry.
        assert teach.part(*key).key == key
        assert part.size != teach.part(*key).size or part.position != teach.part(*key).position
    assert binding.layout is located
    plan = replan(binding.commands, binding.layout)
    expected = "op1-op2-op4-op3" if case == "bridge" else plan.order_names(plan.operator_order)
    assert plan.order_names() == expected


def test_bridge_placements_are_carried_over() -> None:
    task = load_layout(LAYOUTS / "bridge-task.vrl")
    binding = bind(_script("bridge"), _teach("bridge"), task)
    assert [p.describe() for p in binding.placements] == [
        "op1: BLOCK BLUE taught at (-60.0, 300.0) goes to (-60.0, 300.0) at the same table "
        "coordinates (no part stays beside it)",
        "op2: BLOCK RED taught at (60.0, 300.0) goes to (60.0, 300.0) relative to BLOCK BLUE",
        "op4: BLOCK YELLOW taught at (0.0, 300.0) goes to (0.0, 300.0) relative to BLOCK BLUE "
        "and BLOCK RED",
    ]


TEACH_PIERS = read_layouts(
    """(deflayout piers-teach
  (part block blue (position -60 300 0) (size 40 40 40))
  (part block red (position 60 300 0) (size 40 40 40))
  (part block green (position 0 380 0) (size 160 40 30))
  (part block yellow (position -200 220 0) (size 40 40 40)))"""
)[0]
TASK_PIERS = read_layouts(
    """(deflayout piers-task
  (part block blue (position -110 250 0) (size 40 40 40))
  (part block red (position 90 290 0) (size 40 40 40))
  (part block green (position 150 380 0) (size 260 40 30))
  (part block yellow (position -220 180 0) (size 40 40 40)))"""
)[0]
PIER_COMMANDS = read(
    "(pick_up BLOCK GREEN) (put BLOCK GREEN on BLOCK BLUE and BLOCK RED)\n"
    "(pick_up BLOCK YELLOW) (put BLOCK YELLOW on TABLE at 0.0 310.0)",
    "piers.cmd",
)


def test_bridge_works_when_the_piers_stand_elsewhere_and_farther_apart() -> None:
    binding = bind(PIER_COMMANDS, TEACH_PIERS, TASK_PIERS)
    # Taught midway between the piers, 10 mm off their line: so it is in the task cell.
    assert to_text(binding.commands[3]) == "(put BLOCK YELLOW on TABLE at -12.0 279.8)"
    (placement,) = binding.placements
    assert placement.relative_to == (("block", "blue"), ("block", "red"))
    plan = replan(binding.commands, binding.layout)
    assert plan.order_names() == "op2-op1"
    assert "bound 4 parts to layout 'piers-task':" in str(binding)
    assert binding.to_json()["commands"][3] == "(put BLOCK YELLOW on TABLE at -12.0 279.8)"


def test_a_single_neighbour_keeps_its_offset() -> None:
    cmds = read("(pick_up BLOCK YELLOW) (put BLOCK YELLOW on TABLE at -60.0 220.0)")
    binding = bind(cmds, TEACH_PIERS, TASK_PIERS, radius=50.0)
    assert to_text(binding.commands[1]) == "(put BLOCK YELLOW on TABLE at -110.0 170.0)"


def test_missing_part() -> None:
    task = TASK_PIERS.with_parts(p for p in TASK_PIERS.parts if p.color != "yellow")
    with pytest.raises(BindError) as err:
        bind(PIER_COMMANDS, TEACH_PIERS, task)
    assert err.value.code == "bind/missing-part"
    assert str(err.value) == (
        "piers.cmd:2:24: missing part: the commands need BLOCK YELLOW, but the task cell "
        "'piers-task' has none"
    )


def test_duplicated_part() -> None:
    extra = PartSpec("block", "red", (200.0, 200.0, 0.0), (40.0, 40.0, 40.0))
    with pytest.raises(BindError) as err:
        bind(PIER_COMMANDS, TEACH_PIERS, TASK_PIERS.with_parts([*TASK_PIERS.parts, extra]))
    assert err.value.code == "bind/duplicated-part"
    assert str(err.value) == (
        "duplicated part: BLOCK RED appears twice in the task layout 'piers-task'"
    )


def test_unexpected_part_in_the_cell() -> None:
    extra = PartSpec("peg", "purple", (200.0, 200.0, 0.0), (20.0, 20.0, 60.0))
    with pytest.raises(BindError) as err:
        bind(PIER_COMMANDS, TEACH_PIERS, TASK_PIERS.with_parts([*TASK_PIERS.parts, extra]))
    assert err.value.code == "bind/unexpected-part"
    assert str(err.value) == (
        "unexpected part: the task cell 'piers-task' has PEG PURPLE, which the teaching "
        "layout 'piers-teach' does not have"
    )


def test_unexpected_part_in_the_commands() -> None:
    cmds = read("(pick_up RING BLUE) (put RING BLUE on BLOCK RED)", "r.cmd")
    with pytest.raises(BindError) as err:
        bind(cmds, TEACH_PIERS, TASK_PIERS)
    assert str(err.value) == (
        "r.cmd:1:21: unexpected part: the commands name RING BLUE, which the teaching layout "
        "'piers-teach' does not have"
    )
