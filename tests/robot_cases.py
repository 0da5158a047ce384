"""The paper's three experiments as layouts and RV-M1 programs, for the robot tests.

The programs are written the way the movemaster rules produce them (``MS``
to a pose for straight moves, ``@mode`` on the guarded approach), so the
robot tests do not depend on the rule engine.
"""

from __future__ import annotations

import math
from typing import Any

from vrteach.rules.program import Program, parse_program
from vrteach.world.layout import Layout, read_layouts

PEG_LAYOUT = read_layouts(
    """(deflayout peg-in-hole (table (size 600 400))
  (part peg green (position 0 300 0) (size 20 20 60))
  (part hole red (position 100 300 0) (size 60 60 30) (bore 22)))""",
    "peg.vrl",
)[0]

PEG_PROGRAM = parse_program(
    """; vrteach program/1
NT
SP 5
GO
MP 0.0,300.0,100.0,-90.0,0.0
MS 0.0,300.0,40.0,-90.0,0.0
GC
MS 0.0,300.0,100.0,-90.0,0.0
MP 100.0,300.0,100.0,-90.0,0.0
MS 100.0,300.0,52.0,-90.0,0.0  @mode fz=-20.0..2.0
GO
MS 100.0,300.0,100.0,-90.0,0.0
""",
    "peg.prog",
)

RINGS_LAYOUT = read_layouts(
    """(deflayout rings-on-pole (table (size 600 400))
  (part pole green (position 0 300 0) (size 20 20 120))
  (part ring blue (position 100 280 0) (size 50 50 10) (inner 24))
  (part ring red (position 100 340 0) (size 50 50 10) (inner 24)))""",
    "rings.vrl",
)[0]


def _ring(x: float, y: float) -> str:
    # The roll is relative to the arm plane: r = atan2(x, y) keeps the fingers square to the
    # table's x axis, so they close across the ring's 50 mm (not its diagonal).
    r = math.degrees(math.atan2(x, y))
    return f"""MP {x:.1f},{y:.1f},60.0,-90.0,{r:.1f}
MS {x:.1f},{y:.1f},5.0,-90.0,{r:.1f}
GC
MS {x:.1f},{y:.1f},160.0,-90.0,{r:.1f}
MP 0.0,300.0,160.0,-90.0,0.0
MS 0.0,300.0,130.0,-90.0,0.0  @mode fz=-20.0..2.0
GO
MS 0.0,300.0,160.0,-90.0,0.0
"""


RINGS_PROGRAM = parse_program(
    "; vrteach program/1\nNT\nSP 5\nGO\n" + _ring(100.0, 280.0) + _ring(100.0, 340.0),
    "rings.prog",
)

BLOCKS_LAYOUT = read_layouts(
    """(deflayout block-on-blocks (table (size 600 400))
  (part block red (position -50 320 0) (size 40 40 40))
  (part block green (position 50 320 0) (size 40 40 40))
  (part block yellow (position 0 370 0) (size 160 40 30)))""",
    "blocks.vrl",
)[0]

BLOCKS_PROGRAM = parse_program(
    """; vrteach program/1
NT
SP 5
GO
MP 0.0,370.0,80.0,-90.0,90.0
MS 0.0,370.0,15.0,-90.0,90.0
GC
MS 0.0,370.0,100.0,-90.0,90.0
MP 0.0,320.0,100.0,-90.0,90.0
MS 0.0,320.0,55.0,-90.0,90.0  @mode fz=-20.0..2.0
GO
MS 0.0,320.0,100.0,-90.0,90.0
""",
    "blocks.prog",
)


def part(scene: dict[str, Any], name: str) -> dict[str, Any]:
    """A part's JSON state from a scene snapshot."""
    return next(p for p in scene["parts"] if p["part"] == name)


CASES: dict[str, tuple[Layout, Program]] = {
    "peg": (PEG_LAYOUT, PEG_PROGRAM),
    "rings": (RINGS_LAYOUT, RINGS_PROGRAM),
    "blocks": (BLOCKS_LAYOUT, BLOCKS_PROGRAM),
}
