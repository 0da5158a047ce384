"""The shipped-rules benchmark: each round puts every part back, so rounds repeat exactly."""

from __future__ import annotations

import pytest

from benchmarks.bench_rules import EXPERIMENTS, run, workload
from vrteach.rules import Engine, default_ruleset


@pytest.mark.parametrize("name", list(EXPERIMENTS))
def test_every_round_gives_the_same_program(name: str) -> None:
    rules = default_ruleset()
    world, commands = workload(name, 2, rules)
    before = [(p.name, p.position) for p in world.parts]
    expansion = Engine(rules).expand(commands, world)
    lines = expansion.lines()
    half = len(lines) // 2
    assert half > 0 and lines[:half] == lines[half:]
    # Every part is back where it was (resting on the table now, which it did before
    # without the world saying so).
    assert [(p.name, p.position) for p in expansion.world.parts] == before


def test_rows() -> None:
    rows = run(quick=True)
    assert [r["figure"] for r in rows] == [
        f"{name}, effects after every command" for name in EXPERIMENTS
    ]
    assert all(r["unit"] == "firings/s" and r["value"] > 0 for r in rows)
