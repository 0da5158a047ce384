"""The shipped assembly rules' semantics for the generated assembly, as one hand-written loop.

What ``parts.vrl`` and ``assembly.vrl`` compute for the commands
:func:`benchmarks.expansion.assembly.generate` makes — ``pick_up``, ``put …
into hole``, ``put ring … on pole``, ``put … on … and …`` and ``put … on TABLE
at X Y`` — written out in Python, with the same binary operations in the same
order (``(+ a b c)`` is a left fold, ``(v+ a b)`` element by element, ``atan2``
in degrees, ``mod`` Python's ``%``), so the ``%.1f`` texts are the engine's.
The world is kept as the effects keep it: the held part, each part's bottom
centre and what it rests on; the robot frame is the table frame (the
generated layouts have no robot-base offset). A firing is one replaced task,
counted as the engine counts them (pick_up 6, each put 3).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from vrteach.world.layout import PartSpec

GRASP_FRACTION = {"peg": 0.8, "pole": 0.9}
"""``grasp-fraction`` where a class overrides ``part``'s 0.5."""
PITCH = -90.0
ROLL = 0.0
APPROACH = 50.0
FLOOR_FRACTION = 0.2
DROP_HEIGHT = 5.0
_MOVE = "%s %.1f,%.1f,%.1f,%.1f,%.1f"


class LoopPart:
    """A part as the loop keeps it: geometry, grasp constants, where it is, what holds it up."""

    __slots__ = ("d", "gf", "h", "heading", "kind", "supports", "w", "x", "y", "yaw", "z")

    def __init__(
        self,
        kind: str,
        position: tuple[float, float, float],
        size: tuple[float, float, float],
        yaw: float,
    ) -> None:
        self.kind = kind
        self.x, self.y, self.z = position
        self.w, self.d, self.h = size
        self.yaw = yaw
        self.gf = GRASP_FRACTION.get(kind, 0.5)
        # finger-heading: a ring closes along its yaw; others across the narrower side.
        self.heading = yaw if kind == "ring" or self.w <= self.d else yaw + 90.0
        self.supports: tuple[LoopPart, ...] = ()


class AssemblyLoop:
    """The generated assembly's world and the loop over its commands."""

    def __init__(self, parts: Sequence[PartSpec]) -> None:
        self.specs = tuple(parts)
        self.commands: list[list[str]] = []

    def load(self, commands: Sequence[str]) -> None:
        """Split the command texts into words."""
        self.commands = [text.strip("()").split() for text in commands]

    def expand(self) -> tuple[list[str], int]:
        """Every command in order, the world changed by each; lines and firings."""
        parts = {(s.kind, s.color): LoopPart(s.kind, s.position, s.size, s.yaw) for s in self.specs}
        every = list(parts.values())
        out: list[str] = []
        emit = out.append
        atan2, degrees = math.atan2, math.degrees
        firings = 0
        for w in self.commands:
            a = parts[w[1], w[2]]
            g = a.h * a.gf
            if w[0] == "pick_up":
                # approach / descend / retreat: the grasp point and its roll.
                gx, gy, gz = a.x + 0, a.y + 0, a.z + g
                roll = ((a.heading + ROLL + degrees(atan2(gx, gy)) + 90.0) % 180.0) - 90.0
                up = gz + APPROACH
                emit(_MOVE % ("MP", gx + 0, gy + 0, up, PITCH, roll))
                emit("GO")
                emit(_MOVE % ("MS", gx, gy, gz, PITCH, roll))
                emit("GC")
                emit(_MOVE % ("MS", gx + 0, gy + 0, up, PITCH, roll))
                a.supports = ()  # (hold ?A)
                firings += 6
                continue
            if w[3] == "into":  # put part ?A into hole ?B: on the bore's floor
                b = parts[w[4], w[5]]
                r = (b.x + 0, b.y + 0, b.z + (b.h * FLOOR_FRACTION))
                drop, clear, rest = r, b.z + b.h, r
                supports: tuple[LoopPart, ...] = (b,)
            elif w[4] == "TABLE":  # put part ?A on table ?T at X Y: the table top is z 0
                r = (float(w[6]), float(w[7]), 0.0)
                drop, clear, rest = r, 0.0, r
                supports = ()
            elif len(w) == 9:  # put part ?A on part ?B and part ?C
                b, c = parts[w[4], w[5]], parts[w[7], w[8]]
                p = _rest_position(b, a, every)
                q = _rest_position(c, a, every)
                r = ((p[0] + q[0]) / 2, (p[1] + q[1]) / 2, max(p[2], q[2]))
                drop, clear, rest = r, max(b.z + b.h, c.z + c.h), r
                supports = (b, c)
            else:  # put ring ?A on pole ?B: let go above the pole's top, rest on its stack
                b = parts[w[4], w[5]]
                tops = [o.z + o.h for o in every if b in o.supports]
                rest = (b.x, b.y, max(tops) if tops else b.z)
                drop = (rest[0], rest[1], (b.z + b.h) + DROP_HEIGHT)
                clear, supports = b.z + b.h, (b,)
            # place ?A at drop clear: MP above, MS down, release (GO), MS above.
            ax, ay = drop[0] + 0 + 0, drop[1] + 0 + 0
            az = (max(drop[2], clear) + g) + APPROACH
            above = ((a.heading + ROLL + degrees(atan2(ax, ay)) + 90.0) % 180.0) - 90.0
            tx, ty, tz = drop[0] + 0, drop[1] + 0, drop[2] + g
            at = ((a.heading + ROLL + degrees(atan2(tx, ty)) + 90.0) % 180.0) - 90.0
            emit(_MOVE % ("MP", ax, ay, az, PITCH, above))
            emit(_MOVE % ("MS", tx, ty, tz, PITCH, at))
            emit("GO")
            emit(_MOVE % ("MS", ax, ay, az, PITCH, above))
            a.x, a.y, a.z = rest  # (rest ?A on …) / (insert ?A into ?B)
            a.supports = supports
            firings += 3
        return out, firings


def _rest_position(
    b: LoopPart, other: LoopPart, every: list[LoopPart]
) -> tuple[float, float, float]:
    """``[b rest-position other]``: b's centre, on its top or on what else rests there."""
    tops = [o.z + o.h for o in every if b in o.supports and o is not other]
    return (b.x, b.y, max([b.z + b.h, *tops]))
