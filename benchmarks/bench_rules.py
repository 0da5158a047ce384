"""The shipped rules at work: firings per second on the paper's three experiments.

``bench_expansion`` measures the engine on a synthetic workload whose rules
have no effects. This measures what a user of the shipped rulesets
(``parts.vrl``, ``movemaster.vrl``, ``assembly.vrl``) gets: each experiment's
commands over its teaching layout, then commands that put every part back
where it was, repeated — every task-level command changes the world, so part
answers are computed again each time.

    python -m benchmarks.bench_rules [--cycles N] [--repeat N]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from typing import Any

from vrteach.lang.forms import Form
from vrteach.lang.reader import read
from vrteach.resources import ruleset_path
from vrteach.rules import Engine, Ruleset, default_ruleset
from vrteach.world.layout import load_layout
from vrteach.world.state import World

CYCLES = 200
QUICK_CYCLES = 20
REPEAT = 3

# Per experiment: its layout file and name, the paper's commands, then the way back.
EXPERIMENTS: dict[str, tuple[str, str]] = {
    "peg into hole": (
        "peg-in-hole-teach",
        "(pick_up PEG GREEN) (put PEG GREEN into HOLE RED)"
        " (pick_up PEG GREEN) (put PEG GREEN on TABLE at -80.0 260.0)",
    ),
    "two rings on a pole": (
        "rings-on-pole-teach",
        "(pick_up RING BLUE) (put RING BLUE on POLE GREEN)"
        " (pick_up RING RED) (put RING RED on POLE GREEN)"
        " (pick_up RING RED) (put RING RED on TABLE at 100.0 240.0)"
        " (pick_up RING BLUE) (put RING BLUE on TABLE at -100.0 240.0)",
    ),
    "a block on two blocks": (
        "block-on-blocks-teach",
        "(pick_up BLOCK YELLOW) (put BLOCK YELLOW on BLOCK RED and BLOCK GREEN)"
        " (pick_up BLOCK YELLOW) (put BLOCK YELLOW on TABLE at {x} {y})",
    ),
}


def workload(name: str, cycles: int, rules: Ruleset) -> tuple[World, list[Form]]:
    """The experiment's world (classes from ``rules``) and ``cycles`` rounds of its commands."""
    layout_name, text = EXPERIMENTS[name]
    layout = load_layout(ruleset_path(f"layouts/{layout_name}.vrl"), layout_name)
    if "{x}" in text:  # the block goes back where the layout has it
        block = layout.part("block", "yellow")
        text = text.format(x=f"{block.position[0]:.1f}", y=f"{block.position[1]:.1f}")
    world = World.from_layout(layout, rules)
    return world, read(" ".join([text] * cycles), f"<{layout_name}>")


def measure(name: str, cycles: int, repeat: int) -> tuple[int, float]:
    """Firings and the best expansion time (expand and read the lines back)."""
    rules = default_ruleset()
    world, commands = workload(name, cycles, rules)
    engine = Engine(rules)
    best = float("inf")
    firings = 0
    for _ in range(repeat):
        start = time.perf_counter()
        expansion = engine.expand(commands, world)
        expansion.lines()
        best = min(best, time.perf_counter() - start)
        firings = expansion.firings
    return firings, best


def run(quick: bool = False) -> list[dict[str, Any]]:
    """One row per experiment: the shipped rules' firings per second."""
    rows: list[dict[str, Any]] = []
    for name in EXPERIMENTS:
        firings, seconds = measure(name, QUICK_CYCLES if quick else CYCLES, REPEAT)
        rows.append(
            {
                "benchmark": "shipped rules",
                "figure": f"{name}, effects after every command",
                "value": firings / seconds,
                "unit": "firings/s",
                "anchor": None,
                "target": None,
            }
        )
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Print firings per second for each experiment."""
    ap = argparse.ArgumentParser(description="The shipped rules' firings per second.")
    ap.add_argument("--cycles", type=int, default=CYCLES, help="rounds of each experiment")
    ap.add_argument("--repeat", type=int, default=REPEAT, help="repetitions (best counts)")
    a = ap.parse_args(argv)
    for name in EXPERIMENTS:
        firings, seconds = measure(name, a.cycles, a.repeat)
        print(f"{name}: {firings} firings in {seconds:.3f} s = {firings / seconds:,.0f}/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
