"""The plain loop over a world that changes before every command, as effects change it.

:class:`~benchmarks.expansion.reference.Reference` resolves every command's
parts once, in ``load``, and reads them for the whole run: that is only right
while nothing moves. An assembly effect writes new records for the parts its
command moved, so a loop that runs beside such a world keeps what vrteach's
changing world keeps: mutable part records, a world version bumped per
command, the moved parts' positions written (here with the values they had,
so the output stays the benchmark's, as ``rest`` writes ``part.position``),
and each command's parts looked up by kind and colour *after* the change (the change:
the last command's parts moved, as its effect moves them).
The arithmetic and text are the reference's, inline.
"""

from __future__ import annotations

from collections.abc import Sequence

from benchmarks.expansion.reference import _ALIGN, _MOVE, METHODS
from benchmarks.expansion.workload import Part

Step = tuple[str, tuple[str, str], tuple[str, str] | None]
"""A parsed command: verb, its part's key, and the target's key of a put or insert."""


class Record:
    """A part as a changing world keeps it: its fields can be written."""

    __slots__ = ("color", "height", "kind", "width", "x", "y", "z")

    def __init__(self, part: Part) -> None:
        self.kind, self.color = part.kind, part.color
        self.x, self.y, self.z = part.x, part.y, part.z
        self.height, self.width = part.height, part.width


class ChangingReference:
    """The reference loop with the effects' bookkeeping before every command."""

    def __init__(self, parts: Sequence[Part]) -> None:
        self.parts: dict[tuple[str, str], Part] = {(p.kind, p.color): p for p in parts}
        self.version = 0
        self.steps: list[Step] = []

    def load(self, commands: Sequence[str]) -> None:
        """Parse command texts into verbs and part keys (the parts are looked up later)."""
        steps: list[Step] = []
        for text in commands:
            w = text.strip("()").split()
            steps.append((w[0], (w[1], w[2]), None if w[0] == "pick_up" else (w[4], w[5])))
        self.steps = steps

    def expand(self) -> tuple[list[str], int]:
        """Per command: change the world, look its parts up, expand; lines and firings."""
        out: list[str] = []
        emit = out.append
        methods = METHODS
        parts = {key: Record(p) for key, p in self.parts.items()}  # the given world stays
        firings = 0
        last: Step | None = None
        for step in self.steps:
            verb, pk, qk = step
            if last is not None:
                # The last command's effect: a new version, its parts' positions written.
                self.version += 1
                old = parts[last[1]]
                old.x, old.y, old.z = old.x, old.y, old.z
                if last[2] is not None:
                    old = parts[last[2]]
                    old.x, old.y, old.z = old.x, old.y, old.z
            last = step
            p = parts[pk]
            mp = methods[p.kind]
            if qk is None:
                x = p.x + (mp.dx_f * p.width)
                z = p.z + (mp.grasp_f * p.height)
                emit(_MOVE % ("MP", x, p.y, z + 50.0, mp.pitch, mp.roll))
                emit(_MOVE % ("MS", x, p.y, z, mp.pitch, mp.roll))
                emit("GC")
                emit(_MOVE % ("MS", x, p.y, z + 50.0, mp.pitch, mp.roll))
                firings += 4
                continue
            q = parts[qk]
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
