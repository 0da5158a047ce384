"""Layouts: which parts stand where, as ``deflayout`` forms.

A layout describes a workspace (the virtual teaching environment or the real
task cell) in the *table frame*: millimetres, x to the right, y forward (away
from the robot base), z up, the table top at z = 0. By default the robot base
frame and the table frame coincide (the RV-M1's origin on its J1 axis at
table height); ``robot-base`` moves it.

::

    (deflayout peg-in-hole
      (table (size 600 400))
      (robot-base 0 0 0 0)             ; x y z yaw° of the robot frame in the table frame
      (gripper (position 0 250 200) (opening 60))
      (part peg green (position 100 250 0) (size 20 20 60))
      (part hole red (position 250 250 0) (size 60 60 30) (bore 22)))

A part's ``position`` is the centre of its footprint at its *bottom*; ``size``
is width (x), depth (y) and height (z) before the ``yaw`` rotation (degrees,
about z). Extra attributes (``bore``, ``inner``…) are kept by name for the
part classes to use. Parts are named kind-then-colour; ``(kind, colour)``
must be unique in a layout (case-insensitive).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from vrteach.lang.errors import UserError
from vrteach.lang.forms import Float, Form, Int, List, Symbol
from vrteach.lang.printer import pretty
from vrteach.lang.reader import read, read_file
from vrteach.lang.span import Span

Vec3 = tuple[float, float, float]


class LayoutError(UserError):
    """A ``deflayout`` form that does not describe a valid layout."""


@dataclass(frozen=True, slots=True)
class PartSpec:
    """One part of a layout: kind and colour name it; geometry in the table frame."""

    kind: str
    color: str
    position: Vec3
    size: Vec3
    yaw: float = 0.0
    attrs: tuple[tuple[str, tuple[float, ...]], ...] = ()
    span: Span | None = field(default=None, compare=False, repr=False)

    @property
    def name(self) -> str:
        """``"peg green"``: kind then colour, lower case."""
        return f"{self.kind} {self.color}"

    @property
    def key(self) -> tuple[str, str]:
        """``(kind, colour)`` in lower case: the part's identity in a layout."""
        return (self.kind, self.color)

    @property
    def top(self) -> float:
        """z of the part's top face."""
        return self.position[2] + self.size[2]

    def attr(self, name: str, default: tuple[float, ...] | None = None) -> tuple[float, ...] | None:
        """An extra attribute's values (``bore`` → ``(22.0,)``), or ``default``."""
        for key, values in self.attrs:
            if key == name:
                return values
        return default

    def moved(self, position: Vec3, yaw: float | None = None) -> PartSpec:
        """The same part at another position (and yaw)."""
        return replace(self, position=position, yaw=self.yaw if yaw is None else yaw)


@dataclass(frozen=True, slots=True)
class GripperSpec:
    """The virtual two-finger gripper the operator's hand drives (teaching layouts)."""

    position: Vec3 = (0.0, 250.0, 200.0)
    opening: float = 60.0
    finger: Vec3 = (10.0, 20.0, 40.0)
    """Finger width (x), depth (y) and length (z) in mm."""


@dataclass(frozen=True, slots=True)
class Layout:
    """A named workspace: the table, the robot base, an optional gripper and the parts."""

    name: str
    parts: tuple[PartSpec, ...]
    table_size: tuple[float, float] = (600.0, 400.0)
    robot_base: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    gripper: GripperSpec | None = None
    span: Span | None = field(default=None, compare=False, repr=False)

    def __iter__(self) -> Iterator[PartSpec]:
        return iter(self.parts)

    def part(self, kind: str, color: str) -> PartSpec:
        """The part named ``kind colour`` (case-insensitive); ``LayoutError`` when absent."""
        key = (kind.lower(), color.lower())
        for p in self.parts:
            if p.key == key:
                return p
        names = ", ".join(p.name for p in self.parts) or "none"
        raise LayoutError(
            f"layout {self.name!r} has no part '{key[0]} {key[1]}' (it has: {names})",
            self.span,
            code="layout/no-part",
        )

    def find(self, kind: str, color: str) -> PartSpec | None:
        """The part named ``kind colour``, or ``None``."""
        key = (kind.lower(), color.lower())
        return next((p for p in self.parts if p.key == key), None)

    def with_parts(self, parts: Iterable[PartSpec]) -> Layout:
        """The same layout with other parts."""
        return replace(self, parts=tuple(parts))

    def table_to_robot(self, point: Vec3) -> Vec3:
        """A table-frame point in the robot base frame."""
        bx, by, bz, yaw = self.robot_base
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        dx, dy, dz = point[0] - bx, point[1] - by, point[2] - bz
        return (c * dx + s * dy, -s * dx + c * dy, dz)

    def robot_to_table(self, point: Vec3) -> Vec3:
        """A robot-frame point in the table frame."""
        bx, by, bz, yaw = self.robot_base
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        x, y, z = point
        return (c * x - s * y + bx, s * x + c * y + by, z + bz)

    def to_form(self) -> List:
        """The layout as a ``deflayout`` form."""
        items: list[Form] = [Symbol("deflayout"), Symbol(self.name)]
        items.append(_clause("table", [_clause("size", _nums(self.table_size))]))
        if self.robot_base != (0.0, 0.0, 0.0, 0.0):
            items.append(_clause("robot-base", _nums(self.robot_base)))
        if self.gripper is not None:
            g = self.gripper
            items.append(
                _clause(
                    "gripper",
                    [
                        _clause("position", _nums(g.position)),
                        _clause("opening", _nums((g.opening,))),
                        _clause("finger", _nums(g.finger)),
                    ],
                )
            )
        for p in self.parts:
            body: list[Form] = [Symbol(p.kind), Symbol(p.color)]
            body.append(_clause("position", _nums(p.position)))
            body.append(_clause("size", _nums(p.size)))
            if p.yaw != 0.0:
                body.append(_clause("yaw", _nums((p.yaw,))))
            for key, values in p.attrs:
                body.append(_clause(key, _nums(values)))
            items.append(_clause("part", body))
        return List(tuple(items))

    def to_text(self) -> str:
        """The layout as pretty-printed ``deflayout`` text (reads back to an equal layout)."""
        return pretty(self.to_form(), 78) + "\n"


def _nums(values: Iterable[float]) -> list[Form]:
    return [Float(float(v)) for v in values]


def _clause(name: str, items: list[Form]) -> List:
    return List((Symbol(name), *items))


def _numbers(form: List, count: int | None, what: str) -> tuple[float, ...]:
    values: list[float] = []
    for item in form.items[1:]:
        if isinstance(item, (Int, Float)) and not isinstance(item.value, bool):
            values.append(float(item.value))
        else:
            raise LayoutError(
                f"{what}: expected a number here",
                item.span or form.span,
                code="layout/not-a-number",
            )
    if count is not None and len(values) != count:
        raise LayoutError(
            f"{what} takes {count} number{'s' if count != 1 else ''}, got {len(values)}",
            form.span,
            code="layout/arity",
        )
    if not all(math.isfinite(v) for v in values):
        raise LayoutError(f"{what}: numbers must be finite", form.span, code="layout/not-finite")
    return tuple(values)


def _clauses(form: List, start: int, what: str) -> Iterator[tuple[str, List]]:
    for item in form.items[start:]:
        if not (isinstance(item, List) and item.items and isinstance(item.items[0], Symbol)):
            raise LayoutError(
                f"{what}: expected a clause such as (position x y z)",
                item.span or form.span,
                code="layout/clause",
            )
        yield item.items[0].key, item


def layout_from_form(form: Form) -> Layout:
    """Build a :class:`Layout` from a ``(deflayout name clause…)`` form."""
    if not (isinstance(form, List) and form.head_key == "deflayout"):
        raise LayoutError("expected (deflayout name …)", form.span, code="layout/not-a-layout")
    if len(form.items) < 2 or not isinstance(form.items[1], Symbol):
        raise LayoutError("deflayout needs a name", form.span, code="layout/name")
    name = form.items[1].name
    table: tuple[float, float] = (600.0, 400.0)
    base: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    gripper: GripperSpec | None = None
    parts: list[PartSpec] = []
    seen: dict[tuple[str, str], PartSpec] = {}
    for key, clause in _clauses(form, 2, "deflayout"):
        if key == "table":
            for sub, c in _clauses(clause, 1, "table"):
                if sub != "size":
                    raise LayoutError(
                        f"unknown table clause {sub!r}; table takes (size w d)",
                        c.span,
                        code="layout/clause",
                    )
                w, d = _numbers(c, 2, "table size")
                table = (w, d)
        elif key == "robot-base":
            x, y, z, yaw = _numbers(clause, 4, "robot-base")
            base = (x, y, z, yaw)
        elif key == "gripper":
            gripper = _gripper(clause)
        elif key == "part":
            part = _part(clause)
            if part.key in seen:
                raise LayoutError(
                    f"part '{part.name}' appears twice in layout {name!r}",
                    clause.span,
                    code="layout/duplicate-part",
                    context=[("its first appearance", seen[part.key].span)],
                    hint="name each part by a unique kind and colour",
                )
            seen[part.key] = part
            parts.append(part)
        else:
            raise LayoutError(
                f"unknown deflayout clause {key!r}",
                clause.span,
                code="layout/clause",
                hint="deflayout takes (table …), (robot-base x y z yaw), (gripper …) "
                "and (part kind colour …)",
            )
    return Layout(name, tuple(parts), table, base, gripper, span=form.span)


def _gripper(clause: List) -> GripperSpec:
    g = GripperSpec()
    for sub, c in _clauses(clause, 1, "gripper"):
        if sub == "position":
            x, y, z = _numbers(c, 3, "gripper position")
            g = replace(g, position=(x, y, z))
        elif sub == "opening":
            (o,) = _numbers(c, 1, "gripper opening")
            g = replace(g, opening=o)
        elif sub == "finger":
            w, d, length = _numbers(c, 3, "gripper finger")
            g = replace(g, finger=(w, d, length))
        else:
            raise LayoutError(
                f"unknown gripper clause {sub!r}; gripper takes (position x y z), "
                "(opening mm), (finger w d l)",
                c.span,
                code="layout/clause",
            )
    return g


def _part(clause: List) -> PartSpec:
    items = clause.items
    if len(items) < 3 or not isinstance(items[1], Symbol) or not isinstance(items[2], Symbol):
        raise LayoutError(
            "a part is (part kind colour (position x y z) (size w d h) …)",
            clause.span,
            code="layout/part",
        )
    kind, color = items[1].key, items[2].key
    position: Vec3 | None = None
    size: Vec3 | None = None
    yaw = 0.0
    attrs: list[tuple[str, tuple[float, ...]]] = []
    for sub, c in _clauses(clause, 3, f"part {kind} {color}"):
        if sub == "position":
            x, y, z = _numbers(c, 3, "position")
            position = (x, y, z)
        elif sub == "size":
            w, d, h = _numbers(c, 3, "size")
            if min(w, d, h) <= 0:
                raise LayoutError("sizes must be positive", c.span, code="layout/size")
            size = (w, d, h)
        elif sub == "yaw":
            (yaw,) = _numbers(c, 1, "yaw")
        else:
            attrs.append((sub, _numbers(c, None, sub)))
    if position is None or size is None:
        missing = "position" if position is None else "size"
        raise LayoutError(
            f"part '{kind} {color}' has no ({missing} …) clause",
            clause.span,
            code="layout/part",
        )
    return PartSpec(kind, color, position, size, yaw, tuple(attrs), span=clause.span)


def read_layouts(text: str, name: str = "<layout>") -> list[Layout]:
    """Every ``deflayout`` in a text (other top-level forms are an error)."""
    return [layout_from_form(f) for f in read(text, name)]


def load_layout(path: str | Path, name: str | None = None) -> Layout:
    """The layout in a file (the one called ``name`` when the file has several)."""
    layouts = [layout_from_form(f) for f in read_file(path) if is_layout_form(f)]
    if not layouts:
        raise LayoutError(f"{path}: no deflayout in this file", code="layout/none")
    if name is None:
        if len(layouts) > 1:
            names = ", ".join(lay.name for lay in layouts)
            raise LayoutError(
                f"{path}: several layouts ({names}); say which one",
                code="layout/ambiguous",
            )
        return layouts[0]
    for lay in layouts:
        if lay.name.lower() == name.lower():
            return lay
    raise LayoutError(f"{path}: no layout named {name!r}", code="layout/none")


def is_layout_form(form: Form) -> bool:
    """Whether ``form`` is a ``(deflayout …)`` (rule files may hold layouts too)."""
    return isinstance(form, List) and form.head_key == "deflayout"


def layout_from_mapping(name: str, parts: Mapping[tuple[str, str], tuple[Vec3, Vec3]]) -> Layout:
    """A layout from ``{(kind, colour): (position, size)}`` (handy in code and tests)."""
    return Layout(
        name,
        tuple(PartSpec(k.lower(), c.lower(), pos, size) for (k, c), (pos, size) in parts.items()),
    )
