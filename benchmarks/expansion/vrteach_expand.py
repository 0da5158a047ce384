"""The expansion as a vrteach ruleset, run by vrteach's rule engine.

``rules.vrl`` (next to this module) holds the part classes, primitives and
rules; the world is a :class:`~vrteach.world.layout.Layout` of the workload's
parts. ``load`` reads the command texts into forms; ``expand`` runs
:meth:`vrteach.rules.Engine.expand` over them and reads the primitives back
as command lines (:meth:`~vrteach.rules.Expansion.lines`, the engine's own
way to the program text). The firing count is the engine's own.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

from benchmarks.expansion.workload import Part
from vrteach.lang.forms import Form
from vrteach.lang.reader import read
from vrteach.rules import Engine, Expansion, ExpansionLimits, Ruleset, load_ruleset
from vrteach.world.layout import Layout, PartSpec
from vrteach.world.state import World

RULES = Path(__file__).with_name("rules.vrl")
"""The benchmark's ruleset file."""


def ruleset() -> Ruleset:
    """The benchmark's compiled ruleset."""
    return load_ruleset(RULES)


def layout(parts: Sequence[Part]) -> Layout:
    """The workload's parts as a layout (a part's depth is its width)."""
    specs = tuple(
        PartSpec(p.kind, p.color, (p.x, p.y, p.z), (p.width, p.width, p.height)) for p in parts
    )
    return Layout("expansion-benchmark", specs, table_size=(1200.0, 1200.0))


class VrteachExpansion:
    """An engine with the benchmark's rules and the workload's world."""

    def __init__(self, parts: Sequence[Part], rules: Ruleset | None = None) -> None:
        self.rules = rules if rules is not None else ruleset()
        self.world = World.from_layout(layout(parts), self.rules)
        # The benchmark expands every command in one call; the per-command bounds stay default.
        self.engine = Engine(self.rules, ExpansionLimits())
        self.commands: list[Form] = []
        self.expansion: Expansion | None = None

    def load(self, commands: Sequence[str]) -> None:
        """Read the command texts into forms."""
        self.commands = read("\n".join(commands), "<workload>")

    def expand(self) -> tuple[list[str], int]:
        """Expand every command; the primitive lines in program order and the firing count."""
        # The expansion (program, derivations, final world) stays with the runner, as
        # CLIPS's environment keeps its facts: both are freed with the runner, untimed.
        self.expansion = self.engine.expand(self.commands, self.world)
        return self.expansion.lines(), self.expansion.firings


class VrteachChangingWorld(VrteachExpansion):
    """The same, with the world changed before every command, as assembly rules' effects do.

    The benchmark's rules have no effects, so the parts' remembered answers
    stay valid for the whole run; real assembly commands move the parts they
    name, after their expansion. Here, before every command, the parts the
    previous command named are said to have changed (``World.touch``): every
    answer that may depend on them is forgotten and computed again when
    asked, as after a real move, without changing the output.
    """

    def __init__(self, parts: Sequence[Part], rules: Ruleset | None = None) -> None:
        super().__init__(parts, rules)
        self.named: list[tuple[int, ...]] = []

    def load(self, commands: Sequence[str]) -> None:
        """Read the command texts into forms, and which parts (their indices) each one names."""
        super().load(commands)
        part = self.world.part
        named: list[tuple[int, ...]] = []
        for text in commands:
            w = text.strip("()").split()
            keys = ((w[1], w[2]),) if w[0] == "pick_up" else ((w[1], w[2]), (w[4], w[5]))
            named.append(tuple(part(*key).index for key in keys))
        self.named = named

    def expand(self) -> tuple[list[str], int]:
        """Expand every command over a world that changes in between."""
        world = self.world.copy()
        parts = world.parts
        named = self.named

        def commands() -> Iterator[Form]:
            for i, command in enumerate(self.commands):
                if i:
                    world.touch(*[parts[j] for j in named[i - 1]])
                yield command

        self.expansion = self.engine.expand(commands(), world, in_place=True)
        return self.expansion.lines(), self.expansion.firings
