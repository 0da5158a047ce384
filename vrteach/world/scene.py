"""The geometric scene: parts and a two-finger gripper over a layout.

Used by the teaching environment (the operator's hand drives the virtual
gripper) and by the robot's simulated controller. Each part is an upright box
(:mod:`vrteach.world.geometry`) with a state: its pose (bottom centre and
yaw), whether the gripper holds it, the set of things it rests on, and the
hole it is inserted in or the pole it is threaded on.

The gripper's ``position`` is the *tool tip*: the point between the
fingertips. Its two fingers hang from the palm, ``opening`` apart, along the
gripper's own x axis (turned by ``yaw``); they span z from the tip up to the
tip plus the finger length. A grasped part keeps the offset it had from the
tip when it was grasped and moves (and turns) with the gripper.

On :meth:`Scene.release` the held part drops straight down and settles:

* into a hole's bore (a part with a ``bore`` attribute) when it is thinner
  than the bore and its axis lies over the bore's opening — it slides to the
  bore axis and rests on the bore floor (0.2 of the hole's height);
* around a pole, when the released part has an ``inner`` diameter larger than
  the pole and its centre is over the pole — it slides down the pole onto
  what lies below (the table or rings already there);
* otherwise on the highest parts whose footprints overlap its own (one part,
  or several at the same height, as a block across two blocks), or on the
  table.

Parts resting on a part that is picked up stay where they are (the scene does
not model stacks falling); a released part is not checked for tipping over.
Collision feedback follows the paper: the gripper or the grasped part in a
collision is marked white, the part it collides with grey.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

from vrteach.lang.errors import UserError
from vrteach.world.geometry import (
    Box,
    Vec3,
    box_distance,
    box_penetration,
    boxes_within,
    overlap_area,
    point_box_distance,
    rotate_xy,
    to_local,
    wrap_degrees,
)
from vrteach.world.layout import GripperSpec, Layout, PartSpec

Key = tuple[str, str]
"""A part's identity: ``(kind, colour)`` in lower case."""

TABLE: Key = ("table", "")
"""The table, as a member of a support set."""

GRIPPER = "gripper"
"""The gripper's name in collisions and feedback."""

WHITE = "white"
GREY = "grey"


class SceneError(UserError):
    """An operation the scene cannot do (grasp while holding, release with nothing held…)."""


class SupportKind(StrEnum):
    """How a released part came to rest."""

    TABLE = "table"
    """On the table top."""
    PARTS = "parts"
    """On top of one part or several parts at the same height."""
    INTO = "into"
    """Inserted into a hole's bore."""
    AROUND = "around"
    """Threaded onto a pole (resting on the table or on what is already on the pole)."""


@dataclass(frozen=True, slots=True)
class Support:
    """Where a released part settled.

    ``targets`` are the parts a task-level command names: the supporting parts
    (``PARTS``), the hole (``INTO``), the pole (``AROUND``), none (``TABLE``).
    ``resting_on`` is what physically carries it (:data:`TABLE` or parts).
    """

    kind: SupportKind
    part: Key
    targets: tuple[Key, ...]
    resting_on: tuple[Key, ...]
    position: Vec3
    yaw: float
    note: str = ""
    """Set when a test passed only by its tolerance (what, how far, the tolerance)."""

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping."""
        out: dict[str, Any] = {
            "kind": str(self.kind),
            "part": _name(self.part),
            "targets": [_name(k) for k in self.targets],
            "resting_on": [_name(k) for k in self.resting_on],
            "position": [_r(v) for v in self.position],
            "yaw": _r(self.yaw),
        }
        if self.note:
            out["note"] = self.note
        return out


@dataclass(frozen=True, slots=True)
class PartState:
    """One part's state: pose, held, support set, inserted-in / threaded-on."""

    spec: PartSpec
    position: Vec3
    """Bottom centre of the footprint, table frame."""
    yaw: float = 0.0
    held: bool = False
    support: tuple[Key, ...] = (TABLE,)
    """What it rests on: ``(TABLE,)``, one or more part keys, or ``()`` while held."""
    inserted_in: Key | None = None
    around: Key | None = None
    geo: tuple[float, ...] = field(default=(), init=False, compare=False, repr=False)
    """x, y, z0, z1, half width, half depth, cos yaw, sin yaw, footprint radius: computed
    once, for the queries that run on every event."""

    def __post_init__(self) -> None:
        x, y, z = self.position
        w, d, h = self.spec.size
        rad = math.radians(self.yaw)
        geo = (x, y, z, z + h, w / 2, d / 2, math.cos(rad), math.sin(rad), math.hypot(w, d) / 2)
        object.__setattr__(self, "geo", geo)

    @property
    def key(self) -> Key:
        """``(kind, colour)``."""
        return self.spec.key

    @property
    def name(self) -> str:
        """``"peg green"``."""
        return self.spec.name

    @property
    def top(self) -> float:
        """z of the top face."""
        return self.position[2] + self.spec.size[2]

    def box(self) -> Box:
        """The part's solid."""
        x, y, z = self.position
        w, d, h = self.spec.size
        return Box(x, y, z, z + h, w, d, self.yaw)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping."""
        return {
            "part": self.name,
            "position": [_r(v) for v in self.position],
            "yaw": _r(self.yaw),
            "size": [_r(v) for v in self.spec.size],
            "held": self.held,
            "support": [_name(k) for k in self.support],
            "inserted_in": _name(self.inserted_in) if self.inserted_in else None,
            "around": _name(self.around) if self.around else None,
        }


@dataclass(frozen=True, slots=True)
class GripperState:
    """The gripper: tool-tip position, yaw, current opening, and the held part."""

    spec: GripperSpec
    position: Vec3
    yaw: float = 0.0
    opening: float = 60.0
    holding: Key | None = None
    grasp_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Held part's bottom centre relative to the tip, in the gripper's frame."""
    grasp_yaw: float = 0.0
    """Held part's yaw minus the gripper's yaw."""

    def boxes(self) -> list[Box]:
        """The gripper's solids: left finger, right finger, palm."""
        x, y, z = self.position
        fw, fd, fl = self.spec.finger
        half = self.opening / 2.0 + fw / 2.0
        out = []
        for side in (-1.0, 1.0):
            dx, dy = rotate_xy(side * half, 0.0, self.yaw)
            out.append(Box(x + dx, y + dy, z, z + fl, fw, fd, self.yaw))
        out.append(Box(x, y, z + fl, z + fl + 15.0, self.opening + 2 * fw, fd, self.yaw))
        return out

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping."""
        return {
            "position": [_r(v) for v in self.position],
            "yaw": _r(self.yaw),
            "opening": _r(self.opening),
            "holding": _name(self.holding) if self.holding else None,
        }


@dataclass(frozen=True, slots=True)
class Collision:
    """Two solids interpenetrating by ``depth`` mm; ``a`` is the gripper or the held part."""

    a: str
    b: str
    depth: float

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping."""
        return {"a": self.a, "b": self.b, "depth": _r(self.depth)}


@dataclass(slots=True)
class SceneConfig:
    """Tolerances of the scene (mm).

    The geometric tests a release goes through (over a pole's axis, over a bore,
    above a support, back where it was grasped) compare positions estimated from
    the tracker, so each carries a tolerance tied to the tracker's noise:
    :meth:`from_tracker_noise` derives them from the tracker's σ; the defaults are
    those of σ = 2 mm, the noisiest tracker the recogniser is specified for.
    """

    near_distance: float = 30.0
    """Default distance of :meth:`Scene.near` and the near-queries."""
    collision_tolerance: float = 0.5
    """Interpenetration up to this depth is contact, not collision."""
    contact_tolerance: float = 1.0
    """Solids closer than this are in contact."""
    settle_tolerance: float = 5.0
    """A released part may sink this far into what it lands on (the operator's hand is
    not precise); anything whose top is higher is not below it."""
    same_height: float = 1.0
    """Supports whose tops differ by less than this carry the part together."""
    min_overlap: float = 4.0
    """Footprints sharing less area (mm²) do not support each other."""
    grasp_distance: float = 5.0
    """:meth:`Scene.graspable` takes a part within this distance of the tool tip."""
    position_tolerance: float = 3.0
    """How far an estimated position may lie outside a geometric test and still pass:
    a ring's centre this much beyond its hole's reach of a pole's axis, or its bottom
    this much below the pole's foot; a part's axis this much beyond a bore's rim."""
    still_distance: float = 6.0
    """A part let go within this distance of where it was grasped, on the same support,
    did not move (:meth:`Scene.unmoved`): a re-grip, not a placement."""

    @classmethod
    def from_tracker_noise(
        cls, sigma: float, drift: float = 0.0, **overrides: float
    ) -> SceneConfig:
        """The tolerances for a tracker whose single-sample position noise is ``sigma`` mm of
        white jitter and ``drift`` mm of slow drift (σ per axis of each; see
        :func:`equivalent_noise`).

        An event's pose is a mean over a 0.1 s window (six samples at 60 Hz), so its
        error is about σ/2.4 plus what tremor leaves; ``position_tolerance`` is 1.5 σ
        (≥ 1 mm) — over 3σ of a pose — and ``still_distance`` 3 σ (≥ 3 mm) and
        ``settle_tolerance`` 2.5 σ (≥ 5 mm) — over 3σ and 4σ of the difference of two
        poses (grasp and release); with drift, σ is :func:`equivalent_noise`.
        ``overrides`` set any field directly.
        """
        for what, value in (("tracker noise", sigma), ("tracker drift", drift)):
            if not (math.isfinite(value) and value >= 0):
                raise SceneError(
                    f"the {what} must be a non-negative number of mm, not {value!r}",
                    code="scene/tolerance",
                )
        sigma = equivalent_noise(sigma, drift)
        config = cls(
            settle_tolerance=max(5.0, 2.5 * sigma),
            position_tolerance=max(1.0, 1.5 * sigma),
            still_distance=max(3.0, 3 * sigma),
        )
        for name, value in overrides.items():
            setattr(config, name, float(value))
        return config


POSE_SAMPLES = 6
"""Samples an event's pose averages at 60 Hz (0.1 s): what white jitter is divided by."""


def equivalent_noise(jitter: float, drift: float = 0.0) -> float:
    """The white single-sample noise σ (mm) that puts a grasp-to-release displacement as far
    off as ``jitter`` mm of white jitter plus ``drift`` mm of slow drift do.

    A displacement is the difference of two pose means of :data:`POSE_SAMPLES` samples:
    white jitter averages down in each (2 σ²/6 per axis), drift slower than the window does
    not, and between a grasp and a release seconds apart it is independent at the two
    ends (2 d²). So √(σ² + 6 d²): with drift 0 it is ``jitter`` itself."""
    return math.sqrt(jitter * jitter + POSE_SAMPLES * drift * drift)


@dataclass(slots=True)
class Scene:
    """The mutable geometric scene over a layout (see the module documentation)."""

    layout: Layout
    parts: dict[Key, PartState]
    gripper: GripperState
    config: SceneConfig = field(default_factory=SceneConfig)
    version: int = 0
    """Counts changes (moves, grasps, releases): a cache key for queries."""
    grasped_from: PartState | None = None
    """The held part's state just before it was grasped (``None`` when nothing is held):
    what :meth:`unmoved` compares with and :meth:`put_back` restores."""

    # --- construction -------------------------------------------------------------------

    @classmethod
    def from_layout(cls, layout: Layout, config: SceneConfig | None = None) -> Scene:
        """The scene at the start: every part on what lies under it, the gripper open and
        empty at the layout's gripper position (a default gripper when the layout has none)."""
        spec = layout.gripper or GripperSpec()
        gripper = GripperState(spec, spec.position, 0.0, spec.opening)
        parts = {p.key: PartState(p, p.position, p.yaw) for p in layout.parts}
        scene = cls(layout, parts, gripper, config or SceneConfig())
        for key in list(scene.parts):
            scene.parts[key] = replace(scene.parts[key], support=scene._resting_support(key))
        return scene

    def copy(self) -> Scene:
        """An independent copy (states are immutable; the dicts are copied)."""
        config = replace(self.config)
        return Scene(
            self.layout, dict(self.parts), self.gripper, config, self.version, self.grasped_from
        )

    # --- look-up -----------------------------------------------------------------------

    def key(self, part: Key | str | PartSpec | PartState) -> Key:
        """A part's key from a key, a name (``"peg green"``) or a spec/state; must exist."""
        if isinstance(part, (PartSpec, PartState)):
            k = part.key
        elif isinstance(part, str):
            words = part.split()
            if len(words) != 2:
                raise SceneError(
                    f"a part is named by kind and colour ('peg green'), not {part!r}",
                    code="scene/bad-name",
                )
            k = (words[0].lower(), words[1].lower())
        else:
            k = (part[0].lower(), part[1].lower())
        if k not in self.parts:
            names = ", ".join(_name(p) for p in self.parts) or "none"
            raise SceneError(
                f"the scene has no part '{_name(k)}' (it has: {names})", code="scene/no-part"
            )
        return k

    def part(self, part: Key | str) -> PartState:
        """A part's state."""
        return self.parts[self.key(part)]

    def __iter__(self) -> Iterator[PartState]:
        return iter(self.parts.values())

    def box(self, part: Key | str) -> Box:
        """A part's solid."""
        return self.part(part).box()

    @property
    def holding(self) -> Key | None:
        """The held part, or ``None``."""
        return self.gripper.holding

    # --- the gripper ---------------------------------------------------------------------

    def move_gripper(self, position: Vec3, yaw: float | None = None) -> None:
        """Move the tool tip (and turn to ``yaw``°); a held part moves with it."""
        g = self.gripper
        new_yaw = g.yaw if yaw is None else float(yaw)
        pos = (float(position[0]), float(position[1]), float(position[2]))
        self.version += 1
        # Built directly: dataclasses.replace is slow on this hot path.
        self.gripper = GripperState(
            g.spec, pos, new_yaw, g.opening, g.holding, g.grasp_offset, g.grasp_yaw
        )
        if g.holding is not None:
            self._carry()

    def _carry(self) -> None:
        g = self.gripper
        assert g.holding is not None
        ox, oy = rotate_xy(g.grasp_offset[0], g.grasp_offset[1], g.yaw)
        x, y, z = g.position
        st = self.parts[g.holding]
        self.parts[g.holding] = PartState(
            st.spec,
            (x + ox, y + oy, z + g.grasp_offset[2]),
            wrap_degrees(g.yaw + g.grasp_yaw),
            st.held,
            st.support,
            st.inserted_in,
            st.around,
        )

    def graspable(self) -> Key | None:
        """The part the closed fingers would take: the nearest within ``grasp_distance`` of
        the tool tip that fits the opening; ``None`` when there is none."""
        g = self.gripper
        best: tuple[float, Key] | None = None
        for st in self.parts.values():
            if st.held:
                continue
            dist = point_box_distance(g.position, st.box())
            fits = dist <= self.config.grasp_distance and self._extent(st) <= g.spec.opening
            if fits and (best is None or dist < best[0]):
                best = (dist, st.key)
        return best[1] if best else None

    def across(self, part: Key | str) -> float:
        """A part's width along the gripper's finger axis (what the fingers must span)."""
        return self._extent(self.part(part))

    def _extent(self, st: PartState) -> float:
        # Boxes, as everywhere in the scene: a ring turned 45° is wider across the fingers.
        w, d, _ = st.spec.size
        rel = math.radians(st.yaw - self.gripper.yaw)
        return abs(math.cos(rel)) * w + abs(math.sin(rel)) * d

    def grasp(self, part: Key | str | None = None) -> Key:
        """Take ``part`` (default: :meth:`graspable`) in the fingers; it keeps its offset
        from the tool tip. Returns its key."""
        if self.gripper.holding is not None:
            raise SceneError(
                f"the gripper already holds '{_name(self.gripper.holding)}'",
                code="scene/already-holding",
            )
        if part is None:
            found = self.graspable()
            if found is None:
                raise SceneError(
                    "there is no part between the fingers to grasp", code="scene/nothing-to-grasp"
                )
            k = found
        else:
            k = self.key(part)
        st = self.parts[k]
        g = self.gripper
        self.version += 1
        x, y, z = g.position
        lx, ly = rotate_xy(st.position[0] - x, st.position[1] - y, -g.yaw)
        self.gripper = replace(
            g,
            holding=k,
            opening=min(self._extent(st), g.spec.opening),
            grasp_offset=(lx, ly, st.position[2] - z),
            grasp_yaw=wrap_degrees(st.yaw - g.yaw),
        )
        self.grasped_from = st
        self.parts[k] = replace(st, held=True, support=(), inserted_in=None, around=None)
        return k

    def unmoved(self) -> bool:
        """Whether the held part, released now, would settle where it was grasped from: on
        the same support (the same hole, pole or parts) and within ``still_distance`` of
        its old position. ``False`` when nothing is held."""
        k, before = self.gripper.holding, self.grasped_from
        if k is None or before is None:
            return False
        s = self.predict_release()
        if s.kind is SupportKind.INTO:
            same = before.inserted_in == s.targets[0]
        elif s.kind is SupportKind.AROUND:
            same = before.around == s.targets[0]
        else:
            same = before.inserted_in is None and before.around is None
            same = same and set(s.resting_on) == set(before.support)
        x, y, z = s.position
        bx, by, bz = before.position
        return same and math.sqrt((x - bx) ** 2 + (y - by) ** 2 + (z - bz) ** 2) <= (
            self.config.still_distance
        )

    def put_back(self) -> Key:
        """Open the fingers and leave the held part exactly as it was before the grasp (a
        re-grip, or a part set down where it came from: see :meth:`unmoved`). Its key."""
        k, before = self.gripper.holding, self.grasped_from
        if k is None or before is None:
            raise SceneError("put back: the gripper holds nothing", code="scene/not-holding")
        self.version += 1
        self.parts[k] = before
        self.grasped_from = None
        g = self.gripper
        self.gripper = replace(
            g, holding=None, opening=g.spec.opening, grasp_offset=(0.0, 0.0, 0.0), grasp_yaw=0.0
        )
        return k

    def release(self) -> Support:
        """Open the fingers: the held part settles (see the module doc). Returns where."""
        k = self.gripper.holding
        if k is None:
            raise SceneError("release: the gripper holds nothing", code="scene/not-holding")
        support = self.predict_release()
        self.version += 1
        st = self.parts[k]
        self.parts[k] = replace(
            st,
            position=support.position,
            held=False,
            support=support.resting_on,
            inserted_in=support.targets[0] if support.kind is SupportKind.INTO else None,
            around=support.targets[0] if support.kind is SupportKind.AROUND else None,
        )
        self.grasped_from = None
        g = self.gripper
        self.gripper = replace(
            g, holding=None, opening=g.spec.opening, grasp_offset=(0.0, 0.0, 0.0), grasp_yaw=0.0
        )
        return support

    def predict_release(self) -> Support:
        """Where the held part would settle if released now (the scene is unchanged)."""
        k = self.gripper.holding
        if k is None:
            raise SceneError("the gripper holds nothing", code="scene/not-holding")
        return self._settle(k)

    # --- settling ------------------------------------------------------------------------

    def _settle(self, k: Key) -> Support:
        st = self.parts[k]
        x, y, z0 = st.position
        box = st.box()
        cfg = self.config
        tol = cfg.position_tolerance
        others = [o for o in self.parts.values() if o.key != k and not o.held]
        width = max(st.spec.size[0], st.spec.size[1])
        # A ring threads onto a pole whose axis it is over.
        inner = st.spec.attr("inner")
        if inner:
            for pole in others:
                pw = max(pole.spec.size[0], pole.spec.size[1])
                dist = math.hypot(pole.position[0] - x, pole.position[1] - y)
                if pw < inner[0] and dist <= inner[0] / 2.0 + tol and z0 >= pole.position[2] - tol:
                    on = [
                        o
                        for o in others
                        if o.around == pole.key and o.top <= z0 + cfg.settle_tolerance
                    ]
                    rest = max([pole.position[2], *[o.top for o in on]])
                    resting = tuple(o.key for o in on if o.top >= rest - cfg.same_height)
                    note = ""
                    if dist > inner[0] / 2.0:
                        note = (
                            f"{st.name} let go {dist:.1f} mm from the axis of {pole.name}, "
                            f"beyond its hole's {inner[0] / 2.0:g} mm but within the "
                            f"{_mm(tol)} mm tolerance: threaded on"
                        )
                    elif z0 < pole.position[2]:
                        note = (
                            f"{st.name} let go {pole.position[2] - z0:.1f} mm below the foot "
                            f"of {pole.name}, within the {_mm(tol)} mm tolerance: threaded on"
                        )
                    # With nothing on the pole yet it rests on what the pole stands on.
                    return Support(
                        SupportKind.AROUND,
                        k,
                        (pole.key,),
                        resting or pole.support,
                        (pole.position[0], pole.position[1], rest),
                        st.yaw,
                        note,
                    )
        below = self._below(k, box, others)
        rest = max([0.0, *[o.top for o in below]])
        # A thin part over a free bore goes in, unless something higher is in the way.
        for hole in others:
            bore = hole.spec.attr("bore")
            if not bore or width >= bore[0]:
                continue
            dist = math.hypot(hole.position[0] - x, hole.position[1] - y)
            floor = hole.position[2] + 0.2 * hole.spec.size[2]
            occupied = any(o.inserted_in == hole.key for o in others)
            if (
                dist <= bore[0] / 2.0 + tol
                and z0 >= floor - cfg.settle_tolerance
                and not occupied
                and rest <= hole.top + cfg.same_height
            ):
                note = ""
                if dist > bore[0] / 2.0:
                    note = (
                        f"{st.name} let go {dist:.1f} mm from the axis of {hole.name}'s bore, "
                        f"beyond its {bore[0] / 2.0:g} mm radius but within the {_mm(tol)} mm "
                        "tolerance: inserted"
                    )
                return Support(
                    SupportKind.INTO,
                    k,
                    (hole.key,),
                    (hole.key,),
                    (hole.position[0], hole.position[1], floor),
                    st.yaw,
                    note,
                )
        resting = tuple(o.key for o in below if o.top >= rest - cfg.same_height)
        if not resting or rest <= cfg.same_height:
            return Support(SupportKind.TABLE, k, (), (TABLE,), (x, y, 0.0), st.yaw)
        note = ""
        deep = [o for o in below if o.top - z0 > cfg.settle_tolerance]
        if deep:
            note = (
                f"{st.name} let go {deep[0].top - z0:.1f} mm into {deep[0].name}, beyond the "
                f"{_mm(cfg.settle_tolerance)} mm tolerance but over it and in its upper half: "
                "put on it"
            )
        return Support(SupportKind.PARTS, k, resting, resting, (x, y, rest), st.yaw, note)

    def _below(self, k: Key, box: Box, others: Iterable[PartState]) -> list[PartState]:
        cfg = self.config
        # A ring's box is not its solid: what it overlaps may be in its hole.
        solid = not self.parts[k].spec.attr("inner")
        out = []
        for o in others:
            other = o.box()
            area = overlap_area(box, other)
            if area < cfg.min_overlap:
                continue
            if o.top <= box.z0 + cfg.settle_tolerance:
                out.append(o)
                continue
            # A part cannot be inside another: let go deeper than the tolerance, but in
            # the upper half of a part it mostly covers (half the smaller footprint), it
            # was on it and the estimate is low (two noisy poses); beside a part, or
            # under an overhang, it covers little or is far lower.
            smaller = min(box.w * box.d, other.w * other.d)
            if solid and o.top - box.z0 <= other.height / 2.0 and area >= 0.5 * smaller:
                out.append(o)
        return out

    def _resting_support(self, k: Key) -> tuple[Key, ...]:
        st = self.parts[k]
        if st.position[2] <= self.config.same_height:
            return (TABLE,)
        box = st.box()
        out = []
        for o in self.parts.values():
            if o.key == k:
                continue
            if abs(o.top - st.position[2]) <= self.config.same_height and (
                overlap_area(box, o.box()) >= self.config.min_overlap
            ):
                out.append(o.key)
        return tuple(out) or (TABLE,)

    def below(self) -> tuple[Key, ...]:
        """What the held part would rest on if released now (``()`` when nothing is held;
        ``(TABLE,)`` for the table)."""
        if self.gripper.holding is None:
            return ()
        s = self.predict_release()
        return s.targets if s.kind in (SupportKind.INTO, SupportKind.AROUND) else s.resting_on

    # --- nearness, contact, collision ------------------------------------------------------

    def near(
        self, point: Vec3, distance: float | None = None, *, exclude: Iterable[Key] = ()
    ) -> list[Key]:
        """Parts whose solid lies within ``distance`` (default ``config.near_distance``) of
        ``point``, nearest first (ties in layout order)."""
        limit = self.config.near_distance if distance is None else distance
        skip = set(exclude)
        px, py, pz = point
        found = []
        for i, (key, st) in enumerate(self.parts.items()):
            if key in skip:
                continue
            # point_box_distance, inlined: this runs on every recognised event.
            x, y, z0, z1, hw, hd, c, s, _ = st.geo
            dx, dy = px - x, py - y
            ex = abs(c * dx + s * dy) - hw
            ey = abs(-s * dx + c * dy) - hd
            ez = z0 - pz if pz < z0 else pz - z1
            ex = ex if ex > 0.0 else 0.0
            ey = ey if ey > 0.0 else 0.0
            ez = ez if ez > 0.0 else 0.0
            dist = math.sqrt(ex * ex + ey * ey + ez * ez)
            if dist <= limit:
                found.append((dist, i, key))
        return [k for _, _, k in sorted(found)]

    def near_gripper(self, distance: float | None = None) -> list[Key]:
        """Parts near the tool tip, nearest first; the held part does not count."""
        held = () if self.gripper.holding is None else (self.gripper.holding,)
        return self.near(self.gripper.position, distance, exclude=held)

    def near_held(self, distance: float | None = None) -> list[Key]:
        """Parts near the held part's solid, nearest first (``[]`` when nothing is held)."""
        k = self.gripper.holding
        if k is None:
            return []
        limit = self.config.near_distance if distance is None else distance
        held = self.parts[k]
        box = held.box()
        hg = held.geo
        hx, hy, hz0, hz1, hr = hg[0], hg[1], hg[2], hg[3], hg[8]
        found = []
        for i, (key, st) in enumerate(self.parts.items()):
            if key == k:
                continue
            g = st.geo
            # Quick rejection by bounding circles and z before the exact test.
            if (
                math.hypot(hx - g[0], hy - g[1]) - hr - g[8] > limit
                or g[2] - hz1 > limit
                or hz0 - g[3] > limit
            ):
                continue
            other = st.box()
            if boxes_within(box, other, limit):
                found.append((box_distance(box, other), i, key))
        return [key for _, _, key in sorted(found)]

    def _solids(self) -> list[tuple[str, Box, Key | None]]:
        out: list[tuple[str, Box, Key | None]] = [(GRIPPER, b, None) for b in self.gripper.boxes()]
        out.extend((st.name, st.box(), st.key) for st in self.parts.values())
        return out

    def _exempt(self, a: Key | None, b: Key | None) -> bool:
        # The gripper and what it holds, a peg and its hole, a ring and its pole.
        if a is None or b is None:
            other = b if a is None else a
            return other is not None and other == self.gripper.holding
        sa, sb = self.parts[a], self.parts[b]
        return sa.inserted_in == b or sb.inserted_in == a or sa.around == b or sb.around == a

    def collisions(self) -> list[Collision]:
        """Interpenetrating pairs, deepest first. ``a`` is the moving side (the gripper or
        the held part) when one is involved; the table counts (``b == "table"``)."""
        solids = self._solids()
        found: dict[tuple[str, str], float] = {}
        held = self.gripper.holding
        for i, (na, ba, ka) in enumerate(solids):
            if ba.z0 < -self.config.collision_tolerance:
                pair = (na, "table")
                found[pair] = max(found.get(pair, 0.0), -ba.z0)
            for nb, bb, kb in solids[i + 1 :]:
                if na == nb or self._exempt(ka, kb):
                    continue
                depth = box_penetration(ba, bb)
                if depth > self.config.collision_tolerance:
                    # The moving side first.
                    if kb is not None and (ka is not None and kb == held):
                        pair = (nb, na)
                    else:
                        pair = (na, nb)
                    found[pair] = max(found.get(pair, 0.0), depth)
        items = sorted(found.items(), key=lambda kv: (-kv[1], kv[0]))
        return [Collision(a, b, d) for (a, b), d in items]

    def contacts(self) -> list[tuple[str, str]]:
        """Pairs of solids that touch (gap ≤ ``contact_tolerance``) without colliding;
        parts on the table touch ``"table"``."""
        tol = self.config.contact_tolerance
        solids = self._solids()
        out: set[tuple[str, str]] = set()
        for i, (na, ba, ka) in enumerate(solids):
            if abs(ba.z0) <= tol:
                out.add((na, "table"))
            for nb, bb, kb in solids[i + 1 :]:
                if na == nb or self._exempt(ka, kb):
                    continue
                if box_distance(ba, bb) <= tol and (
                    box_penetration(ba, bb) <= self.config.collision_tolerance
                ):
                    out.add((na, nb) if na < nb else (nb, na))
        return sorted(out)

    def feedback(self) -> dict[str, str]:
        """The paper's visual feedback: for each solid in a collision, ``"white"`` (the
        gripper or the grasped part) or ``"grey"`` (the part it collides with)."""
        out: dict[str, str] = {}
        for c in self.collisions():
            out[c.a] = WHITE
            if c.b != "table":
                out.setdefault(c.b, GREY)
        return out

    # --- output ---------------------------------------------------------------------------

    def to_json(self) -> dict[str, Any]:
        """The whole state as a JSON-ready mapping (deterministic order and rounding)."""
        return {
            "layout": self.layout.name,
            "gripper": self.gripper.to_json(),
            "parts": [st.to_json() for st in self.parts.values()],
            "collisions": [c.to_json() for c in self.collisions()],
        }

    def local(self, part: Key | str, x: float, y: float) -> tuple[float, float]:
        """A table-frame point in a part's footprint frame."""
        return to_local(self.box(part), x, y)


def _name(k: Key) -> str:
    return "table" if k == TABLE else f"{k[0]} {k[1]}"


def part_name(k: Key) -> str:
    """``"peg green"`` for ``("peg", "green")``; ``"table"`` for :data:`TABLE`."""
    return _name(k)


def _r(v: float) -> float:
    return round(float(v), 3) + 0.0


def _mm(v: float) -> str:
    # Tolerances derived from a noise figure are long decimals; notes show 0.1 mm.
    return f"{round(v, 1):g}"
