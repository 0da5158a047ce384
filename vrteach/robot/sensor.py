"""A simulated wrist force-torque sensor: readings from contact in the simulated scene.

The reading is the force and torque the environment exerts on the tool,
in the tool frame (z along the approach direction, x along the fingers'
opening), in N and N·m — the frame the ``mode`` ranges use. Contacts are
modelled as springs:

* the held part (or, with empty fingers, the fingers) pressed onto a part's top
  face or the table: a push back of ``stiffness`` N per mm of penetration, so a
  downward press reads negative ``fz``;
* a part thin enough for a hole's bore goes in freely when its axis is within the
  clearance of the bore's axis, and meets the bore floor at the bottom; misaligned,
  it lands on the rim: ``fz`` as above plus a lateral push of ``chamfer`` × the
  vertical force toward the bore axis (in ``fx``/``fy``), and the torque of these
  forces about the sensor (at the hand mounting surface);
* a ring with an ``inner`` diameter slides down a pole that fits through it.

The tool is taken as vertical for the frame conversion (the paper's assembly
motions all approach from above).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Protocol

from vrteach.robot.movemaster.simulator import Controller
from vrteach.world.geometry import Box, overlap_area
from vrteach.world.scene import PartState, Scene

Reading = dict[str, float]


class ForceSensor(Protocol):
    """Anything that gives a force-torque reading (N, N·m, tool frame)."""

    def read(self) -> Reading:
        """The current reading, every axis of ``fx fy fz tx ty tz``."""


def zero_reading() -> Reading:
    """A reading with no load."""
    return {"fx": 0.0, "fy": 0.0, "fz": 0.0, "tx": 0.0, "ty": 0.0, "tz": 0.0}


def contact_reading(
    scene: Scene,
    *,
    tool_length: float,
    stiffness: float = 5.0,
    chamfer: float = 0.5,
) -> Reading:
    """The reading for the scene's current gripper and held part."""
    held = scene.holding
    movers: list[tuple[Box, PartState | None]]
    if held is not None:
        movers = [(scene.parts[held].box(), scene.parts[held])]
    else:
        movers = [(b, None) for b in scene.gripper.boxes()[:2]]
    others = [st for st in scene.parts.values() if not st.held]
    force = [0.0, 0.0, 0.0]
    torque = [0.0, 0.0, 0.0]
    tip = scene.gripper.position
    sensor = (tip[0], tip[1], tip[2] + tool_length)
    for box, state in movers:
        for contact, f in _contacts(box, state, others, stiffness, chamfer):
            r = [c - s for c, s in zip(contact, sensor, strict=True)]
            for i in range(3):
                force[i] += f[i]
            t = _cross(r, f)
            for i in range(3):
                torque[i] += t[i] / 1000.0  # N·mm → N·m
    yaw = math.radians(scene.gripper.yaw)
    x_axis = (math.cos(yaw), math.sin(yaw), 0.0)
    y_axis = (math.sin(yaw), -math.cos(yaw), 0.0)
    z_axis = (0.0, 0.0, -1.0)
    out = {}
    for prefix, vec in (("f", force), ("t", torque)):
        for name, axis in (("x", x_axis), ("y", y_axis), ("z", z_axis)):
            out[prefix + name] = round(sum(a * b for a, b in zip(vec, axis, strict=True)), 3) + 0.0
    return out


def _cross(a: list[float], b: list[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _contacts(
    box: Box,
    state: PartState | None,
    others: Iterable[PartState],
    stiffness: float,
    chamfer: float,
) -> list[tuple[tuple[float, float, float], list[float]]]:
    found: list[tuple[tuple[float, float, float], list[float]]] = []
    if box.z0 < 0.0:
        found.append(((box.x, box.y, box.z0), [0.0, 0.0, stiffness * -box.z0]))
    width = max(box.w, box.d)
    for other in others:
        ob = other.box()
        if overlap_area(box, ob) < 1.0 or box.z0 >= ob.z1 or box.z1 <= ob.z0:
            continue
        dx, dy = box.x - ob.x, box.y - ob.y
        offset = math.hypot(dx, dy)
        bore = other.spec.attr("bore")
        if state is not None and bore and width < bore[0]:
            clearance = (bore[0] - width) / 2.0
            floor = ob.z0 + 0.2 * ob.height
            if offset <= clearance + 1e-9:
                if box.z0 < floor:
                    found.append(((box.x, box.y, box.z0), [0.0, 0.0, stiffness * (floor - box.z0)]))
                continue
            depth = ob.z1 - box.z0
            fz = stiffness * max(depth, 0.0)
            ux, uy = (-dx / offset, -dy / offset) if offset > 1e-9 else (0.0, 0.0)
            found.append(((box.x, box.y, box.z0), [chamfer * fz * ux, chamfer * fz * uy, fz]))
            continue
        inner = state.spec.attr("inner") if state is not None else None
        if inner and max(ob.w, ob.d) < inner[0] and offset <= (inner[0] - max(ob.w, ob.d)) / 2.0:
            continue  # the pole passes through the ring
        found.append(((box.x, box.y, box.z0), [0.0, 0.0, stiffness * (ob.z1 - box.z0)]))
    return found


class SimulatedSensor:
    """The force-torque sensor of a simulated controller's scene."""

    def __init__(self, controller: Controller, *, stiffness: float = 5.0, chamfer: float = 0.5):
        self.controller = controller
        self.stiffness = stiffness
        self.chamfer = chamfer
        self.offset: Reading = zero_reading()
        """Added to every reading (a test's way to fake a disturbance)."""

    def read(self) -> Reading:
        """The current reading (zero without a layout)."""
        with self.controller.lock:
            physics = self.controller.physics
            if physics is None:
                base = zero_reading()
            else:
                base = contact_reading(
                    physics.scene,
                    tool_length=self.controller.arm.tool_length,
                    stiffness=self.stiffness,
                    chamfer=self.chamfer,
                )
        return {k: round(v + self.offset[k], 3) + 0.0 for k, v in base.items()}
