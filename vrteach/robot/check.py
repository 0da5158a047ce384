"""The whole-program check: everything that can be known before the first byte is sent.

:func:`check_program` walks the program through the host's model
(:class:`~vrteach.robot.model.Tracker`) and, given a layout, through a copy of
the geometric scene, and lists every violation: arguments the RV-M1 would
refuse, targets out of reach or past a joint limit (along straight paths
too), guarded motions without a force-torque sensor, and clearance — the
gripper or the held part below the table or inside a part, except for the
contact a program intends: a guarded motion (the sensor watches it), the
fingers at the part the next ``GC`` grasps, the held part on what the next
``GO`` puts it on, a part thin enough going down a hole's bore, a ring going
down a pole. Paths between targets are checked on the straight line (the
joint-interpolated path of a short move stays close to it).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

from vrteach.robot.commands import DEFAULT_LIMITS, Command, Kind, Limits, make_command
from vrteach.robot.errors import RobotError
from vrteach.robot.kinematics import Pose, reach_problem
from vrteach.robot.model import Tracker
from vrteach.robot.movemaster.physics import Physics
from vrteach.rules.program import Primitive, Program
from vrteach.world.layout import Layout
from vrteach.world.scene import Scene, SupportKind


@dataclass(frozen=True, slots=True)
class CheckConfig:
    """What the check looks at and how finely."""

    limits: Limits = DEFAULT_LIMITS
    clearance: bool = True
    """Check collisions with the table and the parts (needs a layout)."""
    tolerance: float = 1.0
    """Interpenetration (mm) accepted as touching."""
    path_step: float = 10.0
    """Sample straight paths every this many mm."""
    straight_points: int = 10
    """``k`` of the ``MS n,k`` a straight program motion becomes."""
    scratch_position: int = 629
    """The position a straight program motion (``MS x,y,z,p,r``) is defined in."""
    require_sensor: bool = True
    roll_frame: str = "arm"
    """How the clearance model turns the fingers (see :func:`.physics.gripper_yaw`)."""


def where(index: int, primitive: Primitive) -> str:
    """``command 3 (prog:4:1): MP 1.0,… [from pick_up PEG GREEN]`` for messages: the
    command's place in the program, where its text came from (the program file or the
    rule that produced it), the command and its origin."""
    text = f"command {index + 1}"
    if primitive.span is not None:
        text += f" ({primitive.span.location()})"
    text += f": {primitive.command()}"
    if primitive.origin:
        text += f" [from {primitive.origin}]"
    return text


def is_straight_pose(primitive: Primitive) -> bool:
    """``MS x,y,z,p,r``: the program's straight move to a pose (five numbers, not RV-M1)."""
    return (
        primitive.name.upper() == "MS"
        and len(primitive.args) == 5
        and not any(isinstance(a, str) for a in primitive.args)
        and any(isinstance(a, float) for a in primitive.args)
    )


def to_commands(primitive: Primitive, config: CheckConfig) -> list[Command]:
    """The RV-M1 commands an unguarded primitive becomes (validated)."""
    if is_straight_pose(primitive):
        n = config.scratch_position
        return [
            make_command("PD", [n, *primitive.args], limits=config.limits),
            make_command("MS", [n, config.straight_points], limits=config.limits),
        ]
    return [make_command(primitive.name, list(primitive.args), limits=config.limits)]


def straight(start: Pose, end: Pose, step: float) -> Iterator[Pose]:
    """Poses every ``step`` mm from just after ``start`` to ``end`` (at least ``end``)."""
    count = max(1, math.ceil(start.distance(end) / step), math.ceil(abs(end.p - start.p) / 5.0))
    for i in range(1, count + 1):
        t = i / count
        yield Pose(*(s + (e - s) * t for s, e in zip(start, end, strict=True)))


class _Clearance:
    def __init__(self, layout: Layout, tolerance: float, roll_frame: str) -> None:
        self.physics = Physics(layout, roll_frame)
        self.scene: Scene = self.physics.scene
        self.tolerance = tolerance

    def problems(self, pose: Pose, allow: set[tuple[str, str]]) -> list[str]:
        self.physics.move(pose)
        out = []
        held = self.scene.holding
        held_name = self.scene.parts[held].name if held else None
        for c in self.scene.collisions():
            if c.depth <= self.tolerance or (c.a, c.b) in allow:
                continue
            if held_name is not None and c.a == held_name and self._fits(held_name, c.b):
                continue
            who = "the gripper" if c.a == "gripper" else f"the held {c.a}"
            what = "the table" if c.b == "table" else c.b
            out.append(f"{who} would cut {c.depth:.1f} mm into {what}")
        return out

    def _fits(self, held: str, other: str) -> bool:
        if other == "table":
            return False
        h = self.scene.part(held)
        o = self.scene.part(other)
        dist = math.hypot(h.position[0] - o.position[0], h.position[1] - o.position[1])
        width = max(h.spec.size[0], h.spec.size[1])
        bore = o.spec.attr("bore")
        if bore and width < bore[0] and dist <= (bore[0] - width) / 2.0 + 0.5:
            floor = o.position[2] + 0.2 * o.spec.size[2]
            return h.position[2] >= floor - self.tolerance
        inner = h.spec.attr("inner")
        pole = max(o.spec.size[0], o.spec.size[1])
        return bool(inner and pole < inner[0] and dist <= (inner[0] - pole) / 2.0 + 0.5)

    def contacts(self, next_hand: str | None, target: Pose) -> set[tuple[str, str]]:
        """The (mover, part) contacts intended at ``target``: the fingers at the part the
        next GC grasps there, the held part on what the next GO puts it on."""
        self.physics.move(target)
        out: set[tuple[str, str]] = set()
        if next_hand == "GC":
            found = self.scene.graspable()
            if found:
                out.add(("gripper", self.scene.parts[found].name))
        elif next_hand == "GO" and self.scene.holding is not None:
            held = self.scene.parts[self.scene.holding].name
            support = self.scene.predict_release()
            if support.kind is SupportKind.TABLE:
                out.add((held, "table"))
            for k in set(support.resting_on) | set(support.targets):
                if k in self.scene.parts:
                    out.add((held, self.scene.parts[k].name))
        return out

    def grasp_problem(self) -> str | None:
        """Why a GC here would close on nothing, or None when it grasps a part."""
        if self.scene.holding is not None or self.scene.graspable() is not None:
            return None
        near = self.scene.near(self.scene.gripper.position, self.scene.config.grasp_distance)
        if near:
            st = self.scene.parts[near[0]]
            across = self.scene._extent(st)
            return (
                f"{st.name} is {across:.1f} mm across the fingers, which open "
                f"{self.scene.gripper.spec.opening:.1f} mm (turn the roll?)"
            )
        return "no part between the fingers to grasp"

    def hand(self, name: str) -> None:
        if name == "GC":
            self.physics.close_hand()
        elif name == "GO":
            self.physics.open_hand()


def _next_hand(program: Program, index: int) -> str | None:
    for p in program.primitives[index + 1 :]:
        name = p.name.upper()
        if name in ("GC", "GO"):
            return name
        if name in ("MP", "MS", "MO", "MJ", "DW", "MT", "MA", "MC", "IP", "DP", "NT", "OG"):
            return None
    return None


def _missing_position(command: Command, model: Tracker) -> int | None:
    name, a = command.name, command.args
    if name in ("MO", "MS", "MT"):
        wanted = [int(a[0])]
    elif name == "MA":
        wanted = [int(a[0]), int(a[1])]
    elif name == "MC":
        first, last = int(a[0]), int(a[1])
        wanted = list(range(min(first, last), max(first, last) + 1))
    elif name in ("IP", "DP"):
        wanted = [model.pointer + (1 if name == "IP" else -1)]
    else:
        return None
    return next((n for n in wanted if n not in model.positions), None)


def check_program(
    program: Program,
    *,
    tracker: Tracker | None = None,
    layout: Layout | None = None,
    has_sensor: bool = True,
    config: CheckConfig | None = None,
) -> list[str]:
    """Every violation in ``program`` (empty when it may be sent), in program order."""
    config = config or CheckConfig()
    model = tracker.copy() if tracker is not None else Tracker()
    clearance = (
        _Clearance(layout, config.tolerance, config.roll_frame)
        if layout is not None and config.clearance
        else None
    )
    violations: list[str] = []
    dirty = False
    for index, primitive in enumerate(program):
        here = where(index, primitive)
        try:
            commands = to_commands(primitive, config)
        except RobotError as exc:
            violations.append(f"{here}: {exc.message}")
            continue
        guarded = primitive.mode is not None and bool(primitive.mode.ranges)
        if guarded and not has_sensor and config.require_sensor:
            violations.append(f"{here}: a guarded motion needs a force-torque sensor")
        final = commands[-1]
        if final.kind is Kind.MOTION:
            start = model.pose
            if final.name == "MS":
                for c in commands[:-1]:
                    model.apply(c)
            target = model.target(final)
            missing = _missing_position(final, model)
            if missing is not None:
                violations.append(f"{here}: position {missing} is not defined")
            if target is not None:
                problem = reach_problem(target, model.arm)
                if problem is not None:
                    violations.append(f"{here}: unreachable: {problem}")
                elif (final.name == "MS" or guarded) and start is not None:
                    for mid in straight(start, target, config.path_step):
                        problem = reach_problem(mid, model.arm)
                        if problem is not None:
                            violations.append(
                                f"{here}: the straight path leaves the envelope: {problem}"
                            )
                            break
                if clearance is not None and problem is None:
                    allow = clearance.contacts(_next_hand(program, index), target)
                    # After a violation the arm's model is inside something: check only the
                    # next target, so one mistake is reported once.
                    path = [target]
                    if start is not None and not dirty:
                        path = list(straight(start, target, config.path_step))
                    dirty = False
                    for i, pose in enumerate(path):
                        if guarded:
                            break
                        found = clearance.problems(pose, allow)
                        if found:
                            at = "at the target" if i == len(path) - 1 else "on the way"
                            violations.append(f"{here}: {found[0]} {at}")
                            dirty = True
                            break
                    clearance.physics.move(target)
            for c in commands:
                model.apply(c)
        else:
            for c in commands:
                model.apply(c)
            if clearance is not None and final.name in ("GC", "GO"):
                if final.name == "GC":
                    problem = clearance.grasp_problem()
                    if problem is not None:
                        violations.append(f"{here}: {problem}")
                        dirty = True  # the fingers stay around the part: report that once
                clearance.hand(final.name)
    return violations
