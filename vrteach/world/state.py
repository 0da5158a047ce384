"""The world model the rule engine interprets commands over.

A :class:`World` holds one :class:`~vrteach.world.parts.Part` object per part
of a :class:`~vrteach.world.layout.Layout` (plus the ``table``), the part in
the gripper, what each part rests on and what is inserted where. Task-level
commands change it through the *effects* their rules declare:

=====================================  ==========================================
effect                                 change
=====================================  ==========================================
``(hold ?A)``                          ?A is in the gripper; it rests on nothing
``(release)``                          the gripper is empty (the part stays put)
``(rest ?A on ?B …)``                  ?A leaves the gripper and rests on ?B (…);
                                       its position is ``[?B rest-position ?A]``
                                       (several supports: the mean x, y and the
                                       highest z)
``(rest ?A on ?B … at ?P)``            the same, at robot-frame point ?P (x y z)
``(insert ?A into ?B)``                ?A leaves the gripper and stands in ?B at
                                       ``[?B insert-position ?A]``
``(insert ?A into ?B at ?P)``          the same, at robot-frame point ?P
=====================================  ==========================================

Positions are stored in the table frame (as in the layout); parts answer
messages in the robot frame.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, ClassVar, Protocol

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Evaluator, Limits
from vrteach.lang.values import Value, Vector, describe
from vrteach.world.layout import Layout, PartSpec
from vrteach.world.parts import FORGOTTEN, ROOT, ClassRegistry, Part

__all__ = ["World", "WorldError", "forgetting_everything"]

Vec3 = tuple[float, float, float]


class WorldError(UserError):
    """A change to the world that cannot happen (putting a part that is not held…)."""


class _HasClasses(Protocol):
    @property
    def classes(self) -> ClassRegistry: ...


class World:
    """Parts, the gripper and the support relations; changed by rule effects.

    Build one with :meth:`from_layout`; :meth:`copy` gives an independent
    world with its own part objects.

    A world lists its parts: ``iter(world)`` (``for part in world``) gives
    every :class:`~vrteach.world.parts.Part`, the ``table`` first, then the
    layout's parts in layout order; ``len(world)`` counts them, and
    :meth:`part` finds one by kind and colour::

        names = [p.name for p in world]          # ["table", "peg green", …]
        standing = [p for p in world if p.inserted_in is not None]

    A change forgets only the remembered answers it may make untrue: those of
    the parts it moved (and of parts whose memories were computed from theirs),
    and every answer that read more than its own part's state (the gripper, the
    parts resting on one, another part's answers). :func:`forgetting_everything`
    turns that off: every change forgets every part's answers (the reference).
    """

    precise: ClassVar[bool] = True
    """Forget only what a change may make untrue (``False``: everything, at every change)."""

    def __init__(self, layout: Layout, classes: ClassRegistry) -> None:
        self.layout = layout
        self.classes = classes
        self._identity = layout.robot_base == (0.0, 0.0, 0.0, 0.0)
        self._evaluator: Evaluator | None = None
        self.version = 0
        self.volatile_answers = 0
        self._remembering: list[Part] = []  # parts whose memories read more than their own state
        self.held: Part | None = None
        self.parts: list[Part] = []
        self._by_key: dict[tuple[str, str], Part] = {}
        self._by_kind: dict[str, Part] = {}
        self._by_words: dict[tuple[str, str], Part] = {}
        width, depth = layout.table_size
        table = PartSpec("table", "", (0.0, depth / 2.0, 0.0), (width, depth, 0.0))
        for spec in (table, *layout.parts):
            self._add(spec)

    @classmethod
    def from_layout(cls, layout: Layout, ruleset: _HasClasses | ClassRegistry) -> World:
        """The world of ``layout`` with part classes from ``ruleset`` (or a registry).

        A part's class is the class named by its kind (``peg`` → ``peg``);
        kinds without a class get ``part`` (or ``object`` when there is no
        ``part`` class).
        """
        classes = ruleset if isinstance(ruleset, ClassRegistry) else ruleset.classes
        return cls(layout, classes)

    def _add(self, spec: PartSpec) -> Part:
        cls = self.classes.get(spec.kind) or self.classes.get("part") or self.classes[ROOT]
        part = Part(cls, spec, self, len(self.parts))
        self.parts.append(part)
        self._by_key[part.key] = part
        if not spec.color:
            self._by_kind[spec.kind] = part
        return part

    # --- look-up --------------------------------------------------------------

    def __iter__(self) -> Iterator[Part]:
        return iter(self.parts)

    def __len__(self) -> int:
        return len(self.parts)

    def lookup(self, kind: str, color: str) -> Part | None:
        """The part ``kind colour`` (lower-case keys), or ``None``."""
        return self._by_key.get((kind, color))

    def lookup_words(self, kind: str, color: str) -> Part | None:
        """The part named by two words as written (any case: ``PEG Green``), or ``None``."""
        found = self._by_words.get((kind, color))
        if found is None:
            found = self._by_key.get((kind.lower(), color.lower()))
            if found is not None:  # commands spell a part one way or few: remember each
                self._by_words[(kind, color)] = found
        return found

    def lookup_single(self, name: str) -> Part | None:
        """A part named by one word (``table``), or ``None``."""
        return self._by_kind.get(name)

    def part(self, kind: str, color: str = "") -> Part:
        """The part ``kind colour`` (case-insensitive); :class:`WorldError` when absent."""
        key = (kind.lower(), color.lower())
        found = self._by_key.get(key)
        if found is None:
            names = ", ".join(p.name for p in self.parts)
            raise WorldError(
                f"the world has no part '{' '.join(k for k in key if k)}' (it has: {names})",
                code="world/no-part",
            )
        return found

    @property
    def table(self) -> Part:
        """The table (a part of class ``table`` when the ruleset defines one)."""
        return self._by_kind["table"]

    # --- the WorldView protocol the parts use ----------------------------------

    def table_to_robot(self, point: Vec3) -> Vec3:
        """A table-frame point in the robot frame."""
        return point if self._identity else self.layout.table_to_robot(point)

    def robot_to_table(self, point: Vec3) -> Vec3:
        """A robot-frame point in the table frame."""
        return point if self._identity else self.layout.robot_to_table(point)

    def resting_on(self, part: Part) -> tuple[Part, ...]:
        """The parts resting directly on ``part``, in layout order."""
        return tuple(p for p in self.parts if part in p.supports)

    def inserted_into(self, part: Part) -> tuple[Part, ...]:
        """The parts inserted into ``part``, in layout order."""
        return tuple(p for p in self.parts if p.inserted_in is part)

    def held_part(self) -> Part | None:
        """The part in the gripper, or ``None``."""
        return self.held

    @property
    def evaluator(self) -> Evaluator:
        """The evaluator DSL methods use when sent from Python rather than from an expression."""
        if self._evaluator is None:
            self._evaluator = Evaluator(Limits(), registry=self.classes.functions)
        return self._evaluator

    # --- effects ----------------------------------------------------------------

    def hold(self, part: Part) -> None:
        """``(hold ?A)``: the gripper takes ``part`` off whatever it rested on."""
        self._own(part)
        if part is self._by_kind.get("table"):
            raise WorldError("the table cannot be picked up", code="world/not-movable")
        if self.held is not None and self.held is not part:
            raise WorldError(
                f"cannot pick up {part.name}: the gripper already holds {self.held.name}",
                code="world/already-holding",
                hint="put the held part down first",
            )
        self.held = part
        part.supports = ()
        part.inserted_in = None
        self._changed((part,))

    def release(self) -> None:
        """``(release)``: the gripper lets go; the part stays where it is."""
        self.held = None
        self._changed()

    def rest(self, part: Part, supports: Sequence[Part], at: Value = None) -> None:
        """``(rest ?A on ?B …)``: ``part`` leaves the gripper and rests on ``supports``."""
        self._own(part)
        if not supports:
            raise WorldError(f"{part.name} must rest on at least one part", code="world/no-support")
        for s in supports:
            self._own(s)
            if s is part:
                raise WorldError(f"{part.name} cannot rest on itself", code="world/self-support")
        self._check_held(part, "put")
        if at is None:
            points = [_point(s.send("rest-position", part), "rest-position") for s in supports]
            n = float(len(points))
            x = sum(p[0] for p in points) / n
            y = sum(p[1] for p in points) / n
            target: Vec3 = (x, y, max(p[2] for p in points))
        else:
            target = _point(at, "the effect's 'at' point")
        part.position = self.robot_to_table(target)
        part.supports = tuple(supports)
        part.inserted_in = None
        self.held = None
        self._changed((part,))

    def insert(self, part: Part, hole: Part, at: Value = None) -> None:
        """``(insert ?A into ?B)``: ``part`` leaves the gripper and stands in ``hole``."""
        self._own(part)
        self._own(hole)
        if hole is part:
            raise WorldError(
                f"{part.name} cannot be inserted into itself", code="world/self-support"
            )
        self._check_held(part, "insert")
        if at is None:
            target = _point(hole.send("insert-position", part), "insert-position")
        else:
            target = _point(at, "the effect's 'at' point")
        part.position = self.robot_to_table(target)
        part.supports = (hole,)
        part.inserted_in = hole
        self.held = None
        self._changed((part,))

    def _check_held(self, part: Part, verb: str) -> None:
        if self.held is not part:
            what = f"the gripper holds {self.held.name}" if self.held else "nothing is held"
            raise WorldError(
                f"cannot {verb} {part.name}: {what}",
                code="world/not-held",
                hint=f"pick up {part.name} first",
            )

    def touch(self, *parts: Part) -> None:
        """Say that ``parts`` moved outside the effects (none named: anything may have changed).

        A move is what effects change: a part's position, what it rests on and
        what it stands in. Forgets the answers that may make untrue, as an
        effect does; with no parts, every answer of every part, those of its
        shape (size, yaw, slots and attributes, which no move changes) too.
        """
        for part in parts:
            if part.world is not self:
                self._own(part)  # says whose it is
        if not parts:  # anything: the parts' shapes too
            for part in self.parts:
                if len(part._seed) != part._seed_size:
                    part._seed = part._slot_seed()
        self._changed(parts if parts else self.parts)

    def remembers(self, part: Part) -> None:
        """``part``'s memory read more than its state (see :meth:`WorldView.remembers`)."""
        self._remembering.append(part)

    def _changed(self, moved: Iterable[Part] = ()) -> None:
        """The state changed (``moved``: the parts whose own state did): a new version.

        Forgotten: the memories of the moved parts and of every part whose
        memory read more than its own state, and the firings of rules of two
        parts computed from their answers (``Part._readers``).
        """
        self.version += 1
        forget = self._remembering
        self._remembering = []
        forget.extend(moved if World.precise else self.parts)
        for part in forget:
            part._cache = FORGOTTEN
            part._global = False
            if part._readers:
                for x, memory, key in part._readers:
                    if x._cache is memory:  # else that memory is forgotten already
                        memory[key].pop(part, None)
                part._readers = []

    def _own(self, part: Part) -> None:
        if part.world is not self:
            raise WorldError(f"{part.name} belongs to another world", code="world/foreign-part")

    # --- copies and output --------------------------------------------------------

    def copy(self) -> World:
        """An independent world in the same state, with its own part objects."""
        other = World.__new__(World)
        other.layout = self.layout
        other.classes = self.classes
        other._identity = self._identity
        other._evaluator = None
        other.version = self.version
        other.volatile_answers = 0
        other._remembering = []
        other.parts = []
        other._by_key = {}
        other._by_kind = {}
        other._by_words = {}
        mapping: dict[int, Part] = {}
        for p in self.parts:
            q = Part.__new__(Part)
            for slot in Part.__slots__:
                setattr(q, slot, getattr(p, slot))
            q.world = other
            q._cache = FORGOTTEN
            q._global = False
            q._readers = []
            q._seed = q._slot_seed()  # its own: the other world's may grow
            mapping[id(p)] = q
            other.parts.append(q)
            other._by_key[q.key] = q
            if not q.color:
                other._by_kind[q.kind] = q
        for q in other.parts:
            q.supports = tuple(mapping[id(s)] for s in q.supports)
            q.inserted_in = mapping[id(q.inserted_in)] if q.inserted_in is not None else None
        other.held = mapping[id(self.held)] if self.held is not None else None
        return other

    def to_json(self) -> dict[str, Any]:
        """The state as a JSON-ready mapping (positions in the table frame, 0.1 mm)."""
        return {
            "layout": self.layout.name,
            "held": self.held.name if self.held is not None else None,
            "parts": [
                {
                    "name": p.name,
                    "class": p.cls.name,
                    "position": [round(v, 1) for v in p.position],
                    "on": [s.name for s in p.supports],
                    "in": p.inserted_in.name if p.inserted_in is not None else None,
                }
                for p in self.parts
                if p.color
            ],
        }

    def to_text(self) -> str:
        """One line per part: name, class, position, what it rests on (for the REPL)."""
        lines = [f"world {self.layout.name}: holding {self.held.name if self.held else 'nothing'}"]
        for p in self.parts:
            if not p.color:
                continue
            x, y, z = (format(round(v, 1), ".1f") for v in p.position)
            where = f" on {', '.join(s.name for s in p.supports)}" if p.supports else ""
            if p.inserted_in is not None:
                where = f" in {p.inserted_in.name}"
            lines.append(f"  {p.name} ({p.cls.name}) at {x} {y} {z}{where}")
        return "\n".join(lines) + "\n"


def _point(value: Value, what: str) -> Vec3:
    if type(value) is Vector and len(value) >= 3:
        return (float(value[0]), float(value[1]), float(value[2]))
    raise WorldError(f"{what} must be a vector (x y z), not {describe(value)}", code="world/point")


@contextmanager
def forgetting_everything() -> Iterator[None]:
    """Within the block, every change forgets every part's answers (the reference behaviour).

    For tests: what a world remembers must not change any answer, so a run
    within the block and one outside it agree byte for byte.
    """
    before = World.precise
    World.precise = False
    try:
        yield
    finally:
        World.precise = before
