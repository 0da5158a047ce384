"""Random stacking tasks: layouts and command sequences for property tests and benchmarks.

A task is a number of *structures* on a grid of sites — towers of blocks,
bridges (two piers, a lintel across them, sometimes a block pushed under
the lintel), rings onto a standing pole, a peg into a standing hole — built
from parts that start in a supply area in front. The operator's order
interleaves the structures at random, each built the way a person builds it
in the virtual workspace — bottom up, and the block under a bridge's lintel
slid in *after* the lintel (with probability ``under``), which a
vertical-approach robot cannot do, so replanning has something to do. Every
task is feasible for such a robot in some order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vrteach.lang.forms import Float, Form, List, Symbol
from vrteach.world.layout import Layout, PartSpec

COLORS = ("red", "orange", "yellow", "green", "cyan", "blue", "purple", "magenta")


@dataclass
class Workload:
    """A random task: its layout and the operator's commands."""

    layout: Layout
    commands: list[Form]

    @property
    def operations(self) -> int:
        """How many pick-and-put operations the commands hold."""
        return len(self.commands) // 2


class _Builder:
    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.parts: list[PartSpec] = []
        self.count = 0

    def name(self, kind: str) -> tuple[str, str]:
        # Unique (kind, colour) pairs: kinds keep their meaning, colours carry a number.
        i = self.count
        self.count += 1
        color = COLORS[i % len(COLORS)]
        return (kind, f"{color}{i // len(COLORS)}" if i >= len(COLORS) else color)

    def supply(self, kind: str, size: tuple[float, float, float]) -> PartSpec:
        k = len([p for p in self.parts if p.position[1] < 0])
        x = (k % 40) * 200.0 - 4000.0
        y = -200.0 - (k // 40) * 90.0
        key = self.name(kind)
        p = PartSpec(key[0], key[1], (x, y, 0.0), size)
        self.parts.append(p)
        return p

    def standing(
        self, kind: str, at: tuple[float, float], size: tuple[float, float, float]
    ) -> PartSpec:
        key = self.name(kind)
        p = PartSpec(key[0], key[1], (at[0], at[1], 0.0), size)
        self.parts.append(p)
        return p


def _sym(*words: str) -> list[Form]:
    return [Symbol(w.upper()) for w in words]


def _pick(p: PartSpec) -> List:
    return List(tuple(_sym("pick_up", p.kind, p.color)))


def _on_table(p: PartSpec, x: float, y: float) -> List:
    return List((*_sym("put", p.kind, p.color, "on", "table", "at"), Float(x), Float(y)))


def _on(p: PartSpec, *targets: PartSpec) -> List:
    words: list[Form] = _sym("put", p.kind, p.color, "on")
    for i, t in enumerate(targets):
        if i:
            words.append(Symbol("AND"))
        words.extend(_sym(t.kind, t.color))
    return List(tuple(words))


def _into(p: PartSpec, q: PartSpec) -> List:
    return List(tuple(_sym("put", p.kind, p.color, "into", q.kind, q.color)))


def random_workload(seed: int, n_ops: int, *, under: float = 0.6) -> Workload:
    """A feasible random task of about ``n_ops`` operations (exactly ``n_ops`` when ≥ 4)."""
    rng = np.random.default_rng(seed)
    b = _Builder(rng)
    structures: list[list[list[Form]]] = []
    site = 0
    remaining = n_ops
    while remaining > 0:
        sx = (site % 30) * 220.0 - 3300.0
        sy = 300.0 + (site // 30) * 220.0
        site += 1
        kind = int(rng.integers(0, 4))
        ops: list[list[Form]] = []
        if kind == 0 or remaining < 3:
            height = int(rng.integers(1, min(4, remaining) + 1))
            below: PartSpec | None = None
            for _ in range(height):
                p = b.supply("block", (40.0, 40.0, 40.0))
                put = _on_table(p, sx, sy) if below is None else _on(p, below)
                ops.append([_pick(p), put])
                below = p
        elif kind == 1:
            a = b.supply("block", (40.0, 40.0, 40.0))
            c = b.supply("block", (40.0, 40.0, 40.0))
            lintel = b.supply("beam", (160.0, 40.0, 30.0))
            ops += [[_pick(a), _on_table(a, sx - 60, sy)], [_pick(c), _on_table(c, sx + 60, sy)]]
            ops.append([_pick(lintel), _on(lintel, a, c)])
            if remaining >= 4 and rng.random() < under:
                d = b.supply("block", (40.0, 40.0, 40.0))
                ops.append([_pick(d), _on_table(d, sx, sy)])  # under the lintel, taught last
        elif kind == 2:
            pole = b.standing("pole", (sx, sy), (20.0, 20.0, 120.0))
            for _ in range(int(rng.integers(1, min(3, remaining) + 1))):
                r = b.supply("ring", (50.0, 50.0, 10.0))
                ops.append([_pick(r), _on(r, pole)])
        else:
            hole = b.standing("hole", (sx, sy), (60.0, 60.0, 30.0))
            peg = b.supply("peg", (20.0, 20.0, 60.0))
            ops.append([_pick(peg), _into(peg, hole)])
        ops = ops[:remaining]
        remaining -= len(ops)
        structures.append(ops)
    # Interleave the structures at random, keeping each one's own order.
    queues = [list(s) for s in structures]
    order: list[list[Form]] = []
    while queues:
        k = int(rng.integers(0, len(queues)))
        order.append(queues[k].pop(0))
        if not queues[k]:
            queues.pop(k)
    commands: list[Form] = [f for pair in order for f in pair]
    layout = Layout("random-stacking", tuple(b.parts), table_size=(7000.0, 7000.0))
    return Workload(layout, commands)
