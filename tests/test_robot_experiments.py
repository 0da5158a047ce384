"""The paper's three experiments run on the simulated controller; the final part states."""

from __future__ import annotations

from pathlib import Path

import pytest
from robot_cases import CASES, part

from vrteach.robot.executor import run_program
from vrteach.robot.journal import read_journal


@pytest.mark.parametrize("url", ["movemaster+sim://", "sim://"])
def test_peg_into_hole(url: str, tmp_path: Path) -> None:
    layout, program = CASES["peg"]
    result = run_program(program, url, layout=layout, journal=tmp_path / "j.jsonl", time_scale=0)
    assert result.completed and result.scene is not None
    peg = part(result.scene, "peg green")
    assert peg["inserted_in"] == "hole red"
    assert peg["support"] == ["hole red"]
    assert peg["position"] == [100.0, 300.0, 6.0]  # on the bore floor, 0.2 × 30 mm up
    assert not peg["held"]
    assert result.scene["collisions"] == []
    assert result.executed == read_journal(tmp_path / "j.jsonl").confirmed_executed()


def test_rings_stack_on_the_pole(tmp_path: Path) -> None:
    layout, program = CASES["rings"]
    result = run_program(program, "movemaster+sim://", layout=layout, time_scale=0)
    assert result.scene is not None
    blue, red = part(result.scene, "ring blue"), part(result.scene, "ring red")
    assert blue["around"] == "pole green" and red["around"] == "pole green"
    assert blue["position"] == [0.0, 300.0, 0.0]
    assert red["position"] == [0.0, 300.0, 10.0]  # the second ring lands on the first
    assert red["support"] == ["ring blue"]


def test_block_on_two_blocks(tmp_path: Path) -> None:
    layout, program = CASES["blocks"]
    result = run_program(program, "movemaster+sim://", layout=layout, time_scale=0)
    assert result.scene is not None
    yellow = part(result.scene, "block yellow")
    assert sorted(yellow["support"]) == ["block green", "block red"]
    assert yellow["position"] == [0.0, 320.0, 40.0]
    assert not yellow["held"]
