"""Binding: the taught commands, carried over to the parts the camera found in the task cell.

Every part the commands name is bound to the located part of the same kind
and colour; its size and position are then the task cell's. A part that the
commands need but the cell lacks, a part seen twice, or a part in the cell
that the teaching environment never had is an error here, before anything
is planned or executed.

Table placements
----------------
``(put K C on TABLE at X Y)`` was taught at a place in the *teaching*
frame, which means little in a cell whose parts stand elsewhere. The
placement is carried over relative to the parts it was placed beside: the
(up to two) nearest parts standing on the table within ``radius`` mm of it
that stay where they are for the rest of the task. With two such parts A and
B the place keeps its fraction along A→B and its offset across it (so a
block put between A and B lands between them however far apart they are);
with one it keeps its offset from that part; with none it keeps its table
coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from vrteach.lang.forms import Float, Form, List
from vrteach.lang.printer import to_text
from vrteach.task.errors import BindError
from vrteach.task.network import Key, Operation, operations, part_label
from vrteach.world.layout import Layout, PartSpec

RADIUS = 120.0
"""mm: how far from a placement a part still counts as "beside" it (footprint gap)."""


@dataclass(frozen=True, slots=True)
class Placement:
    """How one table placement was carried over."""

    op: str
    part: Key
    taught: tuple[float, float]
    bound: tuple[float, float]
    relative_to: tuple[Key, ...]

    def to_json(self) -> dict[str, object]:
        """The placement as a JSON-ready mapping."""
        return {
            "op": self.op,
            "part": " ".join(self.part),
            "taught": list(self.taught),
            "bound": list(self.bound),
            "relative_to": [" ".join(k) for k in self.relative_to],
        }

    def describe(self) -> str:
        """One line: where it was taught, where it goes and why."""
        how = (
            "relative to " + " and ".join(part_label(k) for k in self.relative_to)
            if self.relative_to
            else "at the same table coordinates (no part stays beside it)"
        )
        return (
            f"{self.op}: {part_label(self.part)} taught at ({self.taught[0]:.1f}, "
            f"{self.taught[1]:.1f}) goes to ({self.bound[0]:.1f}, {self.bound[1]:.1f}) {how}"
        )


@dataclass
class Binding:
    """The commands bound to the task cell."""

    commands: list[Form]
    """The commands with table placements carried over into the task frame."""
    mapping: dict[Key, PartSpec]
    """Every part the commands name → the task cell's part."""
    layout: Layout
    """The task layout the commands now refer to."""
    placements: list[Placement] = field(default_factory=list)

    def to_json(self) -> dict[str, object]:
        """The binding as a JSON-ready mapping."""
        return {
            "layout": self.layout.name,
            "commands": [to_text(c) for c in self.commands],
            "mapping": {
                " ".join(k): {
                    "position": list(p.position),
                    "size": list(p.size),
                    "yaw": p.yaw,
                }
                for k, p in sorted(self.mapping.items())
            },
            "placements": [p.to_json() for p in self.placements],
        }

    def __str__(self) -> str:
        lines = [f"bound {len(self.mapping)} parts to layout {self.layout.name!r}:"]
        for k, p in sorted(self.mapping.items()):
            x, y, z = p.position
            lines.append(f"  {part_label(k):<14} at ({x:.1f}, {y:.1f}, {z:.1f})")
        lines.extend("  " + p.describe() for p in self.placements)
        return "\n".join(lines)


def _check_unique(layout: Layout, what: str) -> dict[Key, PartSpec]:
    parts: dict[Key, PartSpec] = {}
    for p in layout.parts:
        if p.key in parts:
            raise BindError(
                f"duplicated part: {part_label(p.key)} appears twice in the {what} "
                f"layout {layout.name!r}",
                p.span,
                code="bind/duplicated-part",
                hint="each part must have a unique kind and colour",
            )
        parts[p.key] = p
    return parts


def bind(
    commands: Sequence[Form],
    teach_layout: Layout,
    task_layout: Layout,
    *,
    radius: float = RADIUS,
    unlocated: Mapping[Key, str] | None = None,
) -> Binding:
    """Bind the taught ``commands`` to the parts of ``task_layout``.

    ``unlocated`` (a partial location's :attr:`~vrteach.task.locate.Location.missing`)
    names the parts the camera could not locate and why: one the commands need is a
    ``bind/missing-part`` error with that reason; one they do not need is no matter.
    """
    ops = operations(commands)
    teach = _check_unique(teach_layout, "teaching")
    task = _check_unique(task_layout, "task")
    named: list[Key] = []
    for op in ops:
        for key in (op.part, *op.targets):
            if key not in named:
                named.append(key)
    for key in named:
        span = next((o.put.span for o in ops if key in (o.part, *o.targets) and o.put), None)
        if key not in teach:
            raise BindError(
                f"unexpected part: the commands name {part_label(key)}, which the teaching "
                f"layout {teach_layout.name!r} does not have",
                span,
                code="bind/unexpected-part",
            )
        if key not in task and unlocated and key in unlocated:
            raise BindError(
                f"missing part: the commands need {part_label(key)}, but the camera did not "
                f"locate it in the task cell {task_layout.name!r}: {unlocated[key]}",
                span,
                code="bind/missing-part",
                hint="look at the locator's debug overlay (vrteach locate --overlay OUT.png)",
            )
        if key not in task:
            raise BindError(
                f"missing part: the commands need {part_label(key)}, but the task cell "
                f"{task_layout.name!r} has none",
                span,
                code="bind/missing-part",
                hint="is it out of the camera's view, or is it another colour in the cell?",
            )
    for key, p in task.items():
        if key not in teach:
            raise BindError(
                f"unexpected part: the task cell {task_layout.name!r} has {part_label(key)}, "
                f"which the teaching layout {teach_layout.name!r} does not have",
                p.span,
                code="bind/unexpected-part",
                hint="take it out of the cell, or add it to the teaching layout",
            )

    teach_at: dict[Key, PartSpec | None] = {k: p for k, p in teach.items() if p.position[2] <= 0.5}
    task_at: dict[Key, PartSpec | None] = {k: p for k, p in task.items() if p.position[2] <= 0.5}
    last_move = {op.part: op.index for op in ops}
    out: list[Form] = []
    placements: list[Placement] = []
    by_put = {id(op.put): op for op in ops}
    for form in commands:
        found = by_put.get(id(form))
        if found is None or found.relation != "table":
            out.append(form)
            if found is not None:
                teach_at[found.part] = None
                task_at[found.part] = None
            continue
        op = found
        assert op.at is not None
        refs = _beside(op, teach, teach_at, task_at, last_move, radius)
        bound = _carry(op.at, [teach_at[k] for k in refs], [task_at[k] for k in refs])
        bound = (round(bound[0], 1), round(bound[1], 1))
        placements.append(Placement(op.name, op.part, op.at, bound, tuple(refs)))
        assert isinstance(form, List)
        items = list(form.items)
        items[-2], items[-1] = Float(bound[0]), Float(bound[1])
        out.append(List(tuple(items), form.span))
        teach_at[op.part] = teach[op.part].moved((op.at[0], op.at[1], 0.0))
        task_at[op.part] = task[op.part].moved((bound[0], bound[1], 0.0))
    mapping = {k: task[k] for k in named}
    return Binding(out, mapping, task_layout, placements)


def _gap(a: PartSpec, at: tuple[float, float], b: PartSpec) -> float:
    ax, ay = at
    bx, by = b.position[0], b.position[1]
    dx = abs(ax - bx) - (max(a.size[:2]) + max(b.size[:2])) / 2
    dy = abs(ay - by) - (max(a.size[:2]) + max(b.size[:2])) / 2
    return max(dx, dy, 0.0)


def _beside(
    op: Operation,
    teach: dict[Key, PartSpec],
    teach_at: dict[Key, PartSpec | None],
    task_at: dict[Key, PartSpec | None],
    last_move: dict[Key, int],
    radius: float,
) -> list[Key]:
    assert op.at is not None
    me = teach[op.part]
    cands = []
    for key, p in teach_at.items():
        if key == op.part or p is None or task_at.get(key) is None:
            continue
        if last_move.get(key, -1) > op.index:
            continue  # it will move away: no reference for where this part goes
        if _gap(me, op.at, p) <= radius:
            d = math.hypot(p.position[0] - op.at[0], p.position[1] - op.at[1])
            cands.append((d, key))
    cands.sort()
    return [k for _, k in cands[:2]]


def _carry(
    at: tuple[float, float],
    taught: Sequence[PartSpec | None],
    task: Sequence[PartSpec | None],
) -> tuple[float, float]:
    px, py = at
    if not taught:
        return at
    a, a2 = taught[0], task[0]
    assert a is not None and a2 is not None
    ax, ay = a.position[0], a.position[1]
    qx, qy = a2.position[0], a2.position[1]
    if len(taught) == 1:
        return (qx + px - ax, qy + py - ay)
    b, b2 = taught[1], task[1]
    assert b is not None and b2 is not None
    ux, uy = b.position[0] - ax, b.position[1] - ay
    vx, vy = b2.position[0] - qx, b2.position[1] - qy
    lu, lv = math.hypot(ux, uy), math.hypot(vx, vy)
    if lu < 1e-6 or lv < 1e-6:
        return (qx + px - ax, qy + py - ay)
    alpha = ((px - ax) * ux + (py - ay) * uy) / (lu * lu)
    beta = ((px - ax) * -uy + (py - ay) * ux) / lu
    return (qx + alpha * vx - beta * vy / lv, qy + alpha * vy + beta * vx / lv)
