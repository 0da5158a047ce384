"""The shipped assembly rules at scale: a generated assembly of many parts, with effects.

The paper's three tasks — a peg into a hole, two rings on a pole, a block on
two blocks — are one *station* of eight parts; the world has ``stations`` of
them at seeded random places and headings on the table. A *cycle* on a
station does its three tasks (8 commands) and puts the four moved parts back
on the table at new seeded random places (8 more commands); the command list
is cycles on seeded random stations, cut at ``M`` commands. Every command is
valid where it stands (the moved part is held when it is put), and every one
changes the world through the rules' effects, so each command is expanded
against the world the earlier ones left.

``VrteachAssembly`` runs ``rulesets/parts.vrl``, ``movemaster.vrl`` and
``assembly.vrl`` (vrteach's default ruleset) unchanged;
:mod:`benchmarks.expansion.assembly_loop` is the same semantics as one
hand-written loop. Both are :class:`~benchmarks.expansion.bench.Runner`\\ s
(built from the assembly's layout parts).
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from dataclasses import dataclass

from vrteach.lang.forms import Form
from vrteach.lang.reader import read
from vrteach.rules import Engine, Expansion, ExpansionLimits, Ruleset, default_ruleset
from vrteach.world.layout import Layout, PartSpec
from vrteach.world.state import World

DEFAULT_SEED = 1
DEFAULT_STATIONS = 25
SIZES: dict[str, tuple[float, float, float]] = {
    "peg": (20.0, 20.0, 60.0),
    "hole": (60.0, 60.0, 30.0),
    "pole": (20.0, 20.0, 120.0),
    "ring": (50.0, 50.0, 10.0),
    "block": (60.0, 30.0, 30.0),
}
"""Width, depth and height of each kind (a block is longer than deep)."""
STATION: tuple[str, ...] = ("peg", "hole", "pole", "ring", "ring", "block", "block", "block")
"""A station's parts: peg and hole, pole and two rings, a block and the two it goes on."""


@dataclass(frozen=True, slots=True)
class Assembly:
    """A generated assembly: its layout (robot frame = table frame) and command texts."""

    seed: int
    layout: Layout
    commands: tuple[str, ...]

    @property
    def parts(self) -> tuple[PartSpec, ...]:
        """The layout's parts (the :class:`~benchmarks.expansion.bench.Runner` argument)."""
        return self.layout.parts


def _place(rng: random.Random) -> tuple[float, float]:
    # Tenths of a millimetre, within the arm's reach and in front of it (y > 0).
    return rng.randint(-3000, 3000) / 10, rng.randint(1500, 5500) / 10


def generate(m: int, stations: int = DEFAULT_STATIONS, seed: int = DEFAULT_SEED) -> Assembly:
    """``m`` commands over ``stations`` stations, drawn from ``random.Random(seed)``."""
    if stations < 1:
        raise ValueError("an assembly needs at least one station")
    rng = random.Random(seed)
    specs: list[PartSpec] = []
    names: list[list[str]] = []
    counts = dict.fromkeys(SIZES, 0)
    for _ in range(stations):
        station: list[str] = []
        for kind in STATION:
            color = f"c{counts[kind]}"
            counts[kind] += 1
            x, y = _place(rng)
            yaw = rng.randint(0, 1799) / 10
            specs.append(PartSpec(kind, color, (x, y, 0.0), SIZES[kind], yaw))
            station.append(color)
        names.append(station)
    commands: list[str] = []
    while len(commands) < m:
        peg, hole, pole, ring_a, ring_b, block_c, block_a, block_b = names[rng.randrange(stations)]
        commands += [
            f"(pick_up peg {peg})",
            f"(put peg {peg} into hole {hole})",
            f"(pick_up ring {ring_a})",
            f"(put ring {ring_a} on pole {pole})",
            f"(pick_up ring {ring_b})",
            f"(put ring {ring_b} on pole {pole})",
            f"(pick_up block {block_c})",
            f"(put block {block_c} on block {block_a} and block {block_b})",
        ]
        for kind, color in (("peg", peg), ("ring", ring_b), ("ring", ring_a), ("block", block_c)):
            x, y = _place(rng)
            commands += [
                f"(pick_up {kind} {color})",
                f"(put {kind} {color} on TABLE at {x:.1f} {y:.1f})",
            ]
    return Assembly(seed, layout(specs), tuple(commands[:m]))


def layout(parts: Sequence[PartSpec]) -> Layout:
    """The assembly's layout of ``parts`` (no robot-base offset: robot frame = table frame)."""
    return Layout("generated-assembly", tuple(parts), table_size=(800.0, 800.0))


class VrteachAssembly:
    """vrteach's default (shipped) ruleset over the assembly's world, effects and all."""

    def __init__(self, parts: Sequence[PartSpec], rules: Ruleset | None = None) -> None:
        self.rules = rules if rules is not None else default_ruleset()
        self.world = World.from_layout(layout(parts), self.rules)
        self.engine = Engine(self.rules, ExpansionLimits())
        self.commands: list[Form] = []
        self.expansion: Expansion | None = None

    def load(self, commands: Sequence[str]) -> None:
        """Read the command texts into forms."""
        self.commands = read("\n".join(commands), "<assembly>")

    def expand(self) -> tuple[list[str], int]:
        """Expand every command in order (each against the world the last one left)."""
        self.expansion = self.engine.expand(self.commands, self.world)
        return self.expansion.lines(), self.expansion.firings
