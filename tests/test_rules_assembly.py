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
    # peg 60 high grasped at 0.8 of its height (48), approached from 50 above; the RV-M1's
    # roll is relative to the arm's plane: atan2(100, 250) = 21.8 degrees keeps the fingers
    # at heading 0 in the table frame.
    assert lines("(pick_up PEG GREEN)") == [
        "MP 100.0,250.0,98.0,-90.0,21.8",
        "GO",
        "MS 100.0,250.0,48.0,-90.0,21.8" + GUARD_DESCEND,
        "GC",
        "MS 100.0,250.0,98.0,-90.0,21.8",
    ]


def test_experiment_1_peg_into_hole() -> None:
    out = lines("(pick_up PEG GREEN) (put PEG GREEN into HOLE RED)")
    # The bore's floor is at 0.2 * 30 = 6; the tool holds the peg 48 above its bottom,
    # so it goes down to 54, from 50 above the point where the peg clears the hole (30+48).
    # Roll atan2(-100, 300) = -18.4.
    assert out[5:] == [
        "MP -100.0,300.0,128.0,-90.0,-18.4" + GUARD_INSERT,
        "MS -100.0,300.0,54.0,-90.0,-18.4" + GUARD_INSERT,
        "GO",
        "MS -100.0,300.0,128.0,-90.0,-18.4" + GUARD_INSERT,
    ]


def test_experiment_1_world_has_the_peg_in_the_hole() -> None:
    final = expand("(pick_up peg green) (put peg green into hole red)").world
    peg = final.part("peg", "green")
    assert peg.position == (-100.0, 300.0, 6.0)
    assert peg.inserted_in is final.part("hole", "red")
    assert final.held is None


def test_experiment_2_rings_are_let_go_above_the_pole() -> None:
    out = lines(
        "(pick_up RING BLUE) (put RING BLUE on POLE GREEN)"
        " (pick_up RING RED) (put RING RED on POLE GREEN)"
    )
    # A ring is grasped centred at half height (5); roll atan2(-120, 220) = -28.6.
    assert out[0] == "MP -120.0,220.0,55.0,-90.0,-28.6"
    # No finger fits between the ring and the pole: the ring is let go 5 above the pole's
    # top (120), so its bottom is at 125 and the tool at 130; approached 50 higher.
    drop = [
        "MP 0.0,300.0,180.0,-90.0,0.0",
        "MS 0.0,300.0,130.0,-90.0,0.0",
        "GO",
        "MS 0.0,300.0,180.0,-90.0,0.0",
    ]
    assert out[5:9] == drop
    assert out[9] == "MP 120.0,220.0,55.0,-90.0,28.6"
    assert out[14:18] == drop


def test_experiment_2_second_ring_lands_on_the_first() -> None:
    final = expand(
        "(pick_up ring blue) (put ring blue on pole green)"
        " (pick_up ring red) (put ring red on pole green)"
    ).world
    pole = final.part("pole", "green")
    assert final.part("ring", "blue").position == (0.0, 300.0, 0.0)
    assert final.part("ring", "red").position == (0.0, 300.0, 10.0)  # the first ring's top
    assert final.resting_on(pole) == (final.part("ring", "blue"), final.part("ring", "red"))
    assert pole.send("stack-top") == 20.0


def test_experiment_3_block_on_two_blocks() -> None:
    out = lines("(pick_up BLOCK YELLOW) (put BLOCK YELLOW on BLOCK RED and BLOCK GREEN)")
    # The 160 x 40 block is taken across its 40 mm side: heading 90, roll -90 at x = 0.
    assert out[:5] == [
        "MP 0.0,220.0,65.0,-90.0,-90.0",
        "GO",
        "MS 0.0,220.0,15.0,-90.0,-90.0" + GUARD_DESCEND,
        "GC",
        "MS 0.0,220.0,65.0,-90.0,-90.0",
    ]
    # Midway between (-30, 350) and (30, 350), on the tops (40); held 15 above its bottom.
    assert out[5:] == [
        "MP 0.0,350.0,105.0,-90.0,-90.0",
        "MS 0.0,350.0,55.0,-90.0,-90.0",
        "GO",
        "MS 0.0,350.0,105.0,-90.0,-90.0",
    ]


def test_experiment_3_block_rests_on_both() -> None:
    final = expand("(pick_up block yellow) (put block yellow on block red and block green)").world
    c = final.part("block", "yellow")
    assert c.position == (0.0, 350.0, 40.0)
    assert c.supports == (final.part("block", "red"), final.part("block", "green"))


def test_put_on_table_at_table_coordinates() -> None:
    out = lines("(pick_up block yellow) (put block yellow on TABLE at 40.0 300.0)")
    # heading 90 (the long side along x), roll 90 + atan2(40, 300) = 97.6, folded to -82.4
    assert out[5:] == [
        "MP 40.0,300.0,65.0,-90.0,-82.4",
        "MS 40.0,300.0,15.0,-90.0,-82.4",
        "GO",
        "MS 40.0,300.0,65.0,-90.0,-82.4",
    ]


def test_table_placement_goes_through_the_robot_base_transform() -> None:
    moved = CELL.replace("(deflayout cell", "(deflayout cell (robot-base 10 20 0 0)")
    out = lines("(pick_up block yellow) (put block yellow on TABLE at 40.0 300.0)", moved)
    # rolls: 90 + atan2(-10, 200) + 90 = 177.1 -> 87.1; 90 + atan2(30, 280) + 90 -> -83.9
    assert out[0] == "MP -10.0,200.0,65.0,-90.0,87.1"
    assert out[6] == "MS 30.0,280.0,15.0,-90.0,-83.9"


def test_figure_6_loads_verbatim_and_moves_to_the_red_pole() -> None:
    rs = default_ruleset(("figure6.vrl", FIGURE6))
    exp = Engine(rs).expand(["(move_to pole red)"], World.from_layout(layout(), rs))
    # The red pole stands at (120, 330); position-get is its grasp pose, 0.9 * 120 up,
    # with the roll atan2(120, 330) = 20.0 that keeps the fingers' heading.
    assert [p.command() for p in exp.program] == ["MP 120.0,330.0,108.0,-90.0,20.0"]
    assert exp.derivations[0].rule_name == "move_to_pole"


def test_figure_6_put_ring_to_pole_uses_the_pole() -> None:
    rs = default_ruleset(("figure6.vrl", FIGURE6))
    exp = Engine(rs).expand(
        ["(pick_up ring blue)", "(put ring blue to pole green)"], World.from_layout(layout(), rs)
    )
    assert [p.command() for p in exp.program][5:] == [
        "MS 0.0,300.0,130.0,-90.0,0.0",
        "GO",
        "MS 0.0,300.0,175.0,-90.0,0.0",  # move_along_up: 50 over the pole's top, plus 5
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
    expected = {"peg": [100, 250, 48], "pole": [0, 300, 108], "ring": [-120, 220, 5]}[kind]
    assert list(pose[:3]) == expected  # type: ignore[index]
