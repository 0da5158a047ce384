"""The shipped rulesets: the paper's three experiments, number by number, and Figure 6."""

from __future__ import annotations

import pytest
from rules_cases import CELL, FIGURE6, expand, layout, lines, rules

from vrteach.rules import Engine, default_ruleset
from vrteach.rules.program import parse_program
from vrteach.world.state import World

GUARD_DESCEND = "  @mode fx=-10.0..10.0 fy=-10.0..10.0 fz=-10.0..10.0"
GUARD_INSERT = "  @mode fx=-10.0..10.0 fy=-10.0..10.0 fz=-20.0..5.0 tx=-1.0..1.0 ty=-1.0..1.0"


def test_pick_up_peg_approaches_opens_descends_closes_and_lifts() -> None:
    # peg 60 high grasped at 0.8 of its height (48), approached from 50 above.
    assert lines("(pick_up PEG GREEN)") == [
        "MP 100.0,250.0,98.0,-90.0,0.0",
        "GO",
        "MS 100.0,250.0,48.0,-90.0,0.0" + GUARD_DESCEND,
        "GC",
        "MS 100.0,250.0,98.0,-90.0,0.0",
    ]


def test_experiment_1_peg_into_hole() -> None:
    out = lines("(pick_up PEG GREEN) (put PEG GREEN into HOLE RED)")
    # The bore's floor is at 0.2 * 30 = 6; the tool holds the peg 48 above its bottom,
    # so it goes down to 54, from 50 above the point where the peg clears the hole (30+48).
    assert out[5:] == [
        "MP -100.0,300.0,128.0,-90.0,0.0" + GUARD_INSERT,
        "MS -100.0,300.0,54.0,-90.0,0.0" + GUARD_INSERT,
        "GO",
        "MS -100.0,300.0,128.0,-90.0,0.0" + GUARD_INSERT,
    ]


def test_experiment_1_world_has_the_peg_in_the_hole() -> None:
    final = expand("(pick_up peg green) (put peg green into hole red)").world
    peg = final.part("peg", "green")
    assert peg.position == (-100.0, 300.0, 6.0)
    assert peg.inserted_in is final.part("hole", "red")
    assert final.held is None


def test_experiment_2_second_ring_lands_on_the_first() -> None:
    out = lines(
        "(pick_up RING BLUE) (put RING BLUE on POLE GREEN)"
        " (pick_up RING RED) (put RING RED on POLE GREEN)"
    )
    # A ring is grasped at its rim, (25 + 12) / 2 = 18.5 off its centre, at half height (5).
    assert out[0] == "MP -101.5,220.0,55.0,-90.0,0.0"
    # Over the pole's top (120): 120 + 5 + 50 = 175; the first ring rests on the table (5).
    assert out[5:9] == [
        "MP 18.5,300.0,175.0,-90.0,0.0",
        "MS 18.5,300.0,5.0,-90.0,0.0",
        "GO",
        "MS 18.5,300.0,175.0,-90.0,0.0",
    ]
    # The second lands on the first ring's top (10): the tool goes to 15.
    assert out[14:18] == [
        "MP 18.5,300.0,175.0,-90.0,0.0",
        "MS 18.5,300.0,15.0,-90.0,0.0",
        "GO",
        "MS 18.5,300.0,175.0,-90.0,0.0",
    ]


def test_experiment_2_ring_stack_in_the_world() -> None:
    final = expand(
        "(pick_up ring blue) (put ring blue on pole green)"
        " (pick_up ring red) (put ring red on pole green)"
    ).world
    pole = final.part("pole", "green")
    assert final.part("ring", "blue").position == (0.0, 300.0, 0.0)
    assert final.part("ring", "red").position == (0.0, 300.0, 10.0)
    assert final.resting_on(pole) == (final.part("ring", "blue"), final.part("ring", "red"))
    assert pole.send("stack-top") == 20.0


def test_experiment_3_block_on_two_blocks() -> None:
    out = lines("(pick_up BLOCK YELLOW) (put BLOCK YELLOW on BLOCK RED and BLOCK GREEN)")
    assert out[:5] == [
        "MP 0.0,220.0,65.0,-90.0,0.0",
        "GO",
        "MS 0.0,220.0,15.0,-90.0,0.0" + GUARD_DESCEND,
        "GC",
        "MS 0.0,220.0,65.0,-90.0,0.0",
    ]
    # Midway between (-30, 350) and (30, 350), on the tops (40); held 15 above its bottom.
    assert out[5:] == [
        "MP 0.0,350.0,105.0,-90.0,0.0",
        "MS 0.0,350.0,55.0,-90.0,0.0",
        "GO",
        "MS 0.0,350.0,105.0,-90.0,0.0",
    ]


def test_experiment_3_block_rests_on_both() -> None:
    final = expand("(pick_up block yellow) (put block yellow on block red and block green)").world
    c = final.part("block", "yellow")
    assert c.position == (0.0, 350.0, 40.0)
    assert c.supports == (final.part("block", "red"), final.part("block", "green"))


def test_put_on_table_at_table_coordinates() -> None:
    out = lines("(pick_up block yellow) (put block yellow on TABLE at 40.0 300.0)")
    assert out[5:] == [
        "MP 40.0,300.0,65.0,-90.0,0.0",
        "MS 40.0,300.0,15.0,-90.0,0.0",
        "GO",
        "MS 40.0,300.0,65.0,-90.0,0.0",
    ]


def test_table_placement_goes_through_the_robot_base_transform() -> None:
    moved = CELL.replace("(deflayout cell", "(deflayout cell (robot-base 10 20 0 0)")
    out = lines("(pick_up block yellow) (put block yellow on TABLE at 40.0 300.0)", moved)
    assert out[0] == "MP -10.0,200.0,65.0,-90.0,0.0"
    assert out[6] == "MS 30.0,280.0,15.0,-90.0,0.0"


def test_figure_6_loads_verbatim_and_moves_to_the_red_pole() -> None:
    rs = default_ruleset(("figure6.vrl", FIGURE6))
    exp = Engine(rs).expand(["(move_to pole red)"], World.from_layout(layout(), rs))
    # The red pole stands at (120, 330); position-get is its grasp pose, 0.9 * 120 up.
    assert [p.command() for p in exp.program] == ["MP 120.0,330.0,108.0,-90.0,0.0"]
    assert exp.derivations[0].rule_name == "move_to_pole"


def test_figure_6_put_ring_to_pole_uses_the_pole() -> None:
    rs = default_ruleset(("figure6.vrl", FIGURE6))
    exp = Engine(rs).expand(
        ["(pick_up ring blue)", "(put ring blue to pole green)"], World.from_layout(layout(), rs)
    )
    assert [p.command() for p in exp.program][5:] == [
        "MS 18.5,300.0,5.0,-90.0,0.0",
        "GO",
        "MS 18.5,300.0,175.0,-90.0,0.0",
    ]


def test_case_insensitive_part_references() -> None:
    assert lines("(PICK_UP PEG GREEN)") == lines("(pick_up peg green)")


def test_program_round_trips_through_text() -> None:
    program = expand(
        "(pick_up peg green) (put peg green into hole red) (pick_up block yellow)"
        " (put block yellow on block red and block green)"
    ).program
    again = parse_program(program.to_text())
    assert [(p.command(), p.mode) for p in again] == [(p.command(), p.mode) for p in program]


def test_expansion_is_deterministic() -> None:
    text = "(pick_up ring blue) (put ring blue on pole green)"
    first, second = expand(text), expand(text)
    assert first.program.to_text() == second.program.to_text()
    assert first.explain() == second.explain()


@pytest.mark.parametrize(
    ("kind", "message"),
    [("peg", "grasp-pose"), ("pole", "grasp-pose"), ("ring", "grasp-pose")],
)
def test_same_message_answers_per_class(kind: str, message: str) -> None:
    w = World.from_layout(layout(), rules())
    color = {"peg": "green", "pole": "green", "ring": "blue"}[kind]
    pose = w.part(kind, color).send(message)
    expected = {"peg": [100, 250, 48], "pole": [0, 300, 108], "ring": [-101.5, 220, 5]}[kind]
    assert list(pose[:3]) == expected  # type: ignore[index]
