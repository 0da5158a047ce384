"""The plain-Python expansion: the semantics as one hand-written loop.

This is the baseline the rule engines are measured against (the issue's
"hand-written Python loop") and the oracle their output is compared with.
Each command is expanded in place, its subtasks written out in child order,
so the primitives come out in key order (a pre-order walk) without sorting.
Every derived quantity is computed the way SEMANTICS.md §2 orders the
operations, so the doubles — and the ``%.1f`` texts — are the same as the
rule engines'.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from benchmarks.expansion.workload import Part


@dataclass(frozen=True, slots=True)
class Method:
    """A kind's row of the method table (SEMANTICS.md §2)."""

    grasp_f: float
    dx_f: float
    top_f: float
    clear: float
    pitch: float
    roll: float


METHODS: dict[str, Method] = {
    "peg": Method(0.8, 0.0, 1.0, 0.0, -90.0, 0.0),
    "hole": Method(0.5, 0.0, 0.2, 0.5, -90.0, 45.0),
    "pole": Method(0.9, 0.0, 1.0, 2.0, 0.0, 0.0),
    "ring": Method(1.0, 0.5, 1.0, 1.0, -90.0, 90.0),
    "block": Method(0.5, 0.0, 1.0, 0.5, -90.0, 0.0),
}
"""The per-kind method table, shared by every implementation of the benchmark."""

Task = tuple[str, Part, Part | None]
"""A parsed command: verb, its part, and the target part of a put or insert."""

_MOVE = "%s %.1f,%.1f,%.1f,%.1f,%.1f"
_ALIGN = "MT 0.0,0.0,-10.0"


class Reference:
    """The workload's world and the expansion loop; a firing is one replaced task."""

    def __init__(self, parts: Sequence[Part]) -> None:
        self.parts: dict[tuple[str, str], Part] = {(p.kind, p.color): p for p in parts}
        self.tasks: list[Task] = []

    def load(self, commands: Sequence[str]) -> None:
        """Parse command texts into tasks holding their parts."""
        parts = self.parts
        tasks: list[Task] = []
        for text in commands:
            w = text.strip("()").split()
            if w[0] == "pick_up":
                tasks.append((w[0], parts[w[1], w[2]], None))
            else:  # put K C on K2 C2 | insert peg C into hole C2
                tasks.append((w[0], parts[w[1], w[2]], parts[w[4], w[5]]))
        self.tasks = tasks

    def expand(self) -> tuple[list[str], int]:
        """Expand every task; the primitive lines in key order and the firing count."""
        out: list[str] = []
        emit = out.append
        methods = METHODS
        firings = 0
        for verb, p, q in self.tasks:
            mp = methods[p.kind]
            if q is None:
                # pick_up P -> approach P, descend P, GC, retreat P: 4 firings.
                x = p.x + (mp.dx_f * p.width)
                z = p.z + (mp.grasp_f * p.height)
                emit(_MOVE % ("MP", x, p.y, z + 50.0, mp.pitch, mp.roll))
                emit(_MOVE % ("MS", x, p.y, z, mp.pitch, mp.roll))
                emit("GC")
                emit(_MOVE % ("MS", x, p.y, z + 50.0, mp.pitch, mp.roll))
                firings += 4
                continue
            # put P on Q -> approach_place Q, descend_place P Q, GO, retreat Q: 4 firings;
            # insert adds align P Q after approach_place: 5.
            mq = methods[q.kind]
            top = q.z + (mq.top_f * q.height)
            emit(_MOVE % ("MP", q.x, q.y, top + 80.0, mq.pitch, mq.roll))
            if verb == "insert":
                emit(_ALIGN)
                firings += 1
            hold = (mp.grasp_f * p.height) + mp.clear
            emit(_MOVE % ("MS", q.x, q.y, top + hold, mp.pitch, mp.roll))
            emit("GO")
            x = q.x + (mq.dx_f * q.width)
            z = q.z + (mq.grasp_f * q.height)
            emit(_MOVE % ("MS", x, q.y, z + 50.0, mq.pitch, mq.roll))
            firings += 4
        return out, firings


def expand(parts: Sequence[Part], commands: Sequence[str]) -> tuple[list[str], int]:
    """The primitive lines and the firing count of ``commands`` over ``parts``."""
    ref = Reference(parts)
    ref.load(commands)
    return ref.expand()
