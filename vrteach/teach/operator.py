"""The scripted operator: realistic glove streams from a task script over a layout.

A *task script* is the list of task-level commands the operator performs,
optionally wrapped in a ``defscript`` form naming the layout it was written
for::

    (defscript peg-in-hole
      (layout peg-in-hole-teach)
      (pick_up PEG GREEN)
      (put PEG GREEN into HOLE RED))

A file of bare commands is a script too. The operator plans every command on
its own copy of the scene (so a script that cannot be performed is a
:class:`~vrteach.teach.errors.ScriptError` naming the command) and produces
the hand's motion:

* minimum-jerk reaches (lift, transport at a travel height that clears every
  part, descend), their durations growing with distance and scaled by a
  random speed factor each time; a part put under an overhang (the bridge's
  block D under C) is brought in low from the front and slid into place;
* grasp closure and release profiles (minimum-jerk in the closure, each finger
  with its own small delay), a grip of 80–95 % of the user's fist;
* physiological tremor (8–12 Hz), Gaussian sensor noise on position, angles
  and orientation, aiming errors on placements;
* hesitations (a pause part-way through a transport) and the occasional
  re-grasp (the grip relaxes to between the recogniser's bands, or twitches
  open for a few tens of milliseconds, and tightens again);
* all drawn from one seeded generator: the same seed gives the same stream.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vrteach.lang.forms import Form, List, Symbol
from vrteach.lang.printer import pretty, to_text
from vrteach.lang.reader import read, read_file
from vrteach.teach.commands import Command, parse_command
from vrteach.teach.errors import ScriptError
from vrteach.teach.glove import Calibration, GloveHeader, GloveStream, make_stream
from vrteach.world.geometry import Box, overlap_area
from vrteach.world.layout import Layout
from vrteach.world.scene import TABLE, PartState, Scene, SceneError, SupportKind

Array = NDArray[np.float64]
Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Script:
    """A named task script: the commands, and the layout it was written for (if said)."""

    name: str
    commands: tuple[List, ...]
    layout: str | None = None

    def to_text(self) -> str:
        """The script as a ``defscript`` form (reads back to an equal script)."""
        items: list[Form] = [Symbol("defscript"), Symbol(self.name)]
        if self.layout:
            items.append(List((Symbol("layout"), Symbol(self.layout))))
        items.extend(self.commands)
        return pretty(List(tuple(items)), 78) + "\n"

    def parsed(self) -> list[Command]:
        """The commands, parsed."""
        return [parse_command(c) for c in self.commands]


def script_from_forms(forms: Sequence[Form], name: str = "script") -> list[Script]:
    """Scripts in forms: each ``defscript``, or all the forms as one script of commands."""
    scripts = [f for f in forms if isinstance(f, List) and f.head_key == "defscript"]
    if not scripts:
        commands = []
        for f in forms:
            parse_command(f)
            assert isinstance(f, List)
            commands.append(f)
        return [Script(name, tuple(commands))]
    out = []
    for f in scripts:
        assert isinstance(f, List)
        if len(f.items) < 2 or not isinstance(f.items[1], Symbol):
            raise ScriptError("defscript needs a name", f.span, code="teach/script")
        layout = None
        commands = []
        for item in f.items[2:]:
            if isinstance(item, List) and item.head_key == "layout":
                if len(item.items) != 2 or not isinstance(item.items[1], Symbol):
                    raise ScriptError(
                        "(layout NAME) names one layout", item.span, code="teach/script"
                    )
                layout = item.items[1].name
                continue
            parse_command(item)
            assert isinstance(item, List)
            commands.append(item)
        out.append(Script(f.items[1].name, tuple(commands), layout))
    return out


def read_scripts(text: str, name: str = "<script>") -> list[Script]:
    """Every script in a text."""
    return script_from_forms(read(text, name), Path(name).stem.split(".")[0] or "script")


def load_script(path: str | Path, name: str | None = None) -> Script:
    """The script in a file (the one called ``name`` when it has several)."""
    scripts = script_from_forms(read_file(path), Path(path).stem.split(".")[0])
    if name is None:
        if len(scripts) > 1:
            names = ", ".join(s.name for s in scripts)
            raise ScriptError(f"{path}: several scripts ({names}); say which", code="teach/script")
        return scripts[0]
    for s in scripts:
        if s.name.lower() == name.lower():
            return s
    raise ScriptError(f"{path}: no script named {name!r}", code="teach/script")


@dataclass(frozen=True, slots=True)
class OperatorParams:
    """How the scripted operator moves (mm, degrees, seconds)."""

    rate_hz: float = 60.0
    noise_mm: float = 0.5
    """Position sensor noise (σ)."""
    noise_deg: float = 1.5
    """Finger angle sensor noise (σ)."""
    rot_noise_deg: float = 0.5
    """Orientation noise (σ, each axis)."""
    tremor_mm: float = 0.6
    """Physiological tremor amplitude per axis."""
    tremor_hz: tuple[float, float] = (8.0, 12.0)
    aim_mm: float = 1.0
    """Aiming error of placements (σ, x and y)."""
    speed: float = 1.0
    """Mean speed factor (2 = twice as fast)."""
    speed_jitter: float = 0.2
    """σ of the log speed factor of each reach."""
    hesitation: float = 0.15
    """Probability of a pause part-way through a transport."""
    regrasp: float = 0.15
    """Probability of a re-grasp after each grasp."""
    clearance: float = 40.0
    """Travel height above the tallest part."""
    drop: float = 2.0
    """Height above its resting place from which a part is released."""
    calibration: Calibration | None = None
    """The user's reference hands (default: drawn from the seed)."""


@dataclass(slots=True)
class _Track:
    """The hand's trajectory under construction: ``(x, y, z, yaw°)`` and closure per sample."""

    dt: float
    pos: list[Array] = field(default_factory=list)
    closure: list[Array] = field(default_factory=list)
    marks: list[tuple[int, str]] = field(default_factory=list)

    @property
    def here(self) -> Array:
        last: Array = self.pos[-1][-1]
        return last

    @property
    def grip(self) -> float:
        return float(self.closure[-1][-1])

    @property
    def count(self) -> int:
        return sum(len(p) for p in self.pos)

    def _n(self, duration: float) -> int:
        return max(1, round(duration / self.dt))

    def hold(self, duration: float) -> None:
        n = self._n(duration)
        self.pos.append(np.repeat(self.here[None, :], n, axis=0))
        self.closure.append(np.full(n, self.grip))

    def reach(self, target: Sequence[float] | Array, duration: float) -> None:
        n = self._n(duration)
        s = _minjerk(n)
        p0, p1 = self.here, np.asarray(target, dtype=np.float64)
        self.pos.append(p0[None, :] + s[:, None] * (p1 - p0)[None, :])
        self.closure.append(np.full(n, self.grip))

    def close_to(self, level: float, duration: float) -> None:
        n = self._n(duration)
        s = _minjerk(n)
        c0 = self.grip
        self.pos.append(np.repeat(self.here[None, :], n, axis=0))
        self.closure.append(c0 + s * (level - c0))


def _minjerk(n: int) -> Array:
    tau = np.arange(1, n + 1, dtype=np.float64) / n
    out: Array = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    return out


class ScriptedOperator:
    """Performs a script over a layout and records the glove stream it would produce."""

    def __init__(self, layout: Layout, params: OperatorParams | None = None, seed: int = 0):
        self.layout = layout
        self.params = params or OperatorParams()
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    # --- planning -----------------------------------------------------------------------

    def _duration(self, distance: float) -> float:
        p = self.params
        factor = p.speed * math.exp(float(self.rng.normal(0.0, p.speed_jitter)))
        return (0.3 + 0.04 * math.sqrt(max(distance, 0.0))) / factor

    def _move(self, track: _Track, to: Sequence[float] | Array, *, hesitate: bool = False) -> None:
        target = np.asarray(to, dtype=np.float64)
        dist = float(np.linalg.norm(target[:3] - track.here[:3]))
        if dist < 0.5 and abs(float(target[3] - track.here[3])) < 0.5:
            return
        if hesitate and self.rng.random() < self.params.hesitation:
            frac = float(self.rng.uniform(0.35, 0.7))
            mid = track.here + frac * (target - track.here)
            track.reach(mid, self._duration(frac * dist))
            track.hold(float(self.rng.uniform(0.25, 0.6)))
            dist = float(np.linalg.norm(target[:3] - mid[:3]))
        track.reach(target, self._duration(dist))

    def _travel_z(self, scene: Scene, below_tip: float) -> float:
        tops = [st.top for st in scene if not st.held]
        return max([0.0, *tops]) + self.params.clearance + below_tip

    def _aim(self) -> Array:
        e = self.rng.normal(0.0, self.params.aim_mm, 2)
        return np.array([e[0], e[1], 0.0])

    def perform(self, script: Script | Sequence[Form]) -> GloveStream:
        """The glove stream of the operator performing ``script`` (seeded, deterministic)."""
        commands = list(script.commands if isinstance(script, Script) else script)
        p = self.params
        rng = self.rng
        scene = Scene.from_layout(self.layout)
        track = _Track(1.0 / p.rate_hz)
        start = np.array([*scene.gripper.position, 0.0], dtype=np.float64)
        relaxed = float(rng.uniform(0.02, 0.08))
        track.pos.append(start[None, :].copy())
        track.closure.append(np.array([relaxed]))
        track.hold(float(rng.uniform(0.4, 0.7)))
        holding: Command | None = None
        for form in commands:
            cmd = parse_command(form)
            if cmd.relation == "pick_up":
                if holding is not None:
                    raise _fail(form, f"the hand already holds '{_n(holding.part)}'")
                self._pick(scene, track, cmd, form)
                holding = cmd
            else:
                if holding is None or holding.part != cmd.part:
                    raise _fail(form, f"'{_n(cmd.part)}' is put without being picked up first")
                self._put(scene, track, cmd, form, relaxed)
                holding = None
        up = track.here + np.array([0.0, 0.0, 60.0, 0.0])
        self._move(track, up)
        self._move(track, start)
        track.hold(float(rng.uniform(0.4, 0.7)))
        return self._render(track)

    def _pick(self, scene: Scene, track: _Track, cmd: Command, form: Form) -> None:
        rng = self.rng
        try:
            st = scene.part(cmd.part)
        except SceneError as exc:
            raise _fail(form, exc.message) from None
        depth = min(15.0, 0.5 * st.spec.size[2])
        # Turn the hand across a part too long for the opening.
        w, d, _ = st.spec.size
        yaw = st.yaw if w <= scene.gripper.spec.opening - 5.0 or d > w else st.yaw + 90.0
        grasp = np.array([st.position[0], st.position[1], st.top - depth, yaw])
        grasp[:3] += self._aim() * 0.5
        travel = self._travel_z(scene, 0.0)
        here = track.here
        if here[2] < travel - 1.0:
            lift = max(here[2] + 40.0, min(travel, here[2] + 80))
            self._move(track, (here[0], here[1], lift, here[3]))
        self._move(track, (grasp[0], grasp[1], max(travel, grasp[2] + 60.0), yaw), hesitate=True)
        self._move(track, grasp)
        track.hold(float(rng.uniform(0.2, 0.45)))
        level = float(rng.uniform(0.8, 0.95))
        track.close_to(level, float(rng.uniform(0.25, 0.45)))
        track.hold(float(rng.uniform(0.2, 0.4)))
        if rng.random() < self.params.regrasp:
            if rng.random() < 0.6:
                # Loosen into the recogniser's hysteresis band and tighten again.
                track.close_to(float(rng.uniform(0.42, 0.52)), float(rng.uniform(0.15, 0.25)))
                track.hold(float(rng.uniform(0.1, 0.25)))
                track.close_to(level, float(rng.uniform(0.15, 0.25)))
            else:
                # A twitch open and shut, shorter than the recogniser's dwell.
                track.close_to(float(rng.uniform(0.15, 0.25)), 0.03)
                track.close_to(level, 0.05)
            track.hold(float(rng.uniform(0.15, 0.3)))
        track.marks.append((track.count - 1, "grasp"))
        h = track.here
        scene.move_gripper((float(h[0]), float(h[1]), float(h[2])), float(h[3]))
        scene.grasp(cmd.part)

    def _put(self, scene: Scene, track: _Track, cmd: Command, form: Form, relaxed: float) -> None:
        rng = self.rng
        st = scene.part(cmd.part)
        hand = np.array(scene.gripper.position)
        yaw = scene.gripper.yaw
        offset = np.array(st.position) - hand  # part bottom relative to the tool tip
        try:
            rest_xy, rest_z = self._target(scene, cmd)
        except ScriptError as exc:
            raise _fail(form, exc.message) from None
        aim = self._aim() if cmd.relation == "table" else self._aim() * 0.5
        part_at = np.array([rest_xy[0], rest_xy[1], rest_z + self.params.drop]) + aim
        tip = np.array([*(part_at - offset), yaw])
        below_tip = -float(offset[2])
        travel = self._travel_z(scene, below_tip)
        here = track.here
        self._move(track, (here[0], here[1], max(travel, here[2]), yaw))
        overhang = self._overhang(scene, st, part_at)
        if overhang is None:
            self._move(track, (tip[0], tip[1], max(travel, tip[2]), yaw), hesitate=True)
            self._move(track, tip)
        else:
            side = tip - np.array([0.0, overhang, 0.0, 0.0])
            self._move(track, (side[0], side[1], max(travel, side[2]), yaw), hesitate=True)
            self._move(track, side)
            track.hold(float(rng.uniform(0.1, 0.3)))
            self._move(track, tip)
        # Check on the operator's own scene that the part lands as the command says.
        scene.move_gripper((float(tip[0]), float(tip[1]), float(tip[2])), yaw)
        support = scene.predict_release()
        expected = {
            "table": SupportKind.TABLE,
            "into": SupportKind.INTO,
        }.get(cmd.relation)
        ok = (
            support.kind is expected
            if expected is not None
            else support.kind in (SupportKind.PARTS, SupportKind.AROUND)
            and set(support.targets) == set(cmd.targets)
        )
        if not ok:
            got = (
                "the table"
                if support.kind is SupportKind.TABLE
                else " and ".join(_n(k) for k in support.targets)
            )
            raise _fail(form, f"released there, '{_n(cmd.part)}' would land {support.kind} {got}")
        track.hold(float(rng.uniform(0.3, 0.5)))
        track.close_to(relaxed, float(rng.uniform(0.2, 0.4)))
        track.marks.append((track.count - 1, "release"))
        track.hold(float(rng.uniform(0.15, 0.3)))
        scene.release()
        self._move(track, track.here + np.array([0.0, 0.0, float(rng.uniform(50.0, 70.0)), 0.0]))

    def _target(self, scene: Scene, cmd: Command) -> tuple[tuple[float, float], float]:
        """Where the part's bottom centre should end up (xy) and the height it rests at."""
        if cmd.relation == "table":
            assert cmd.xy is not None
            return cmd.xy, 0.0
        targets = [scene.part(k) for k in cmd.targets]
        if cmd.relation == "into":
            hole = targets[0]
            return (hole.position[0], hole.position[1]), hole.top
        if len(targets) == 1 and targets[0].spec.attr("inner") is None:
            t = targets[0]
            held = scene.part(cmd.part)
            if held.spec.attr("inner") and not t.spec.attr("bore"):
                # A ring onto a pole: released just above the pole's top.
                return (t.position[0], t.position[1]), t.top
        xs = [t.position[0] for t in targets]
        ys = [t.position[1] for t in targets]
        top = max(t.top for t in targets)
        if any(abs(t.top - top) > 1.0 for t in targets):
            raise ScriptError(
                "the targets' tops are not at one height", code="teach/script-infeasible"
            )
        return (sum(xs) / len(xs), sum(ys) / len(ys)), top

    def _overhang(self, scene: Scene, held: PartState, part_at: Array) -> float | None:
        """How far in front of the target to lower a part that goes under another."""
        w, d, h = held.spec.size
        foot = Box(float(part_at[0]), float(part_at[1]), 0.0, h, w, d, held.yaw)
        over = [
            o
            for o in scene
            if not o.held and o.position[2] >= part_at[2] + h - 5.0 and overlap_area(foot, o.box())
        ]
        if not over:
            return None
        shift = 0.0
        while shift < 1000.0:
            shift += 5.0
            moved = Box(foot.x, foot.y - shift, 0.0, h, w, d, held.yaw)
            if all(overlap_area(moved, o.box()) <= 0.0 for o in over):
                return shift + 25.0
        return None

    # --- rendering -------------------------------------------------------------------------

    def _render(self, track: _Track) -> GloveStream:
        p = self.params
        rng = self.rng
        path = np.concatenate(track.pos)
        pos = path[:, :3]
        closure = np.concatenate(track.closure)
        n = len(pos)
        t = np.arange(n, dtype=np.float64) / p.rate_hz
        cal = p.calibration or Calibration(
            tuple(round(float(v), 2) for v in rng.uniform(3.0, 12.0, 10)),
            tuple(round(float(v), 2) for v in rng.uniform(65.0, 88.0, 10)),
        )
        o = np.array(cal.open)
        c = np.array(cal.closed)
        # Each finger follows the closure with its own small lag and gain.
        fingers = np.empty((n, 10))
        for j in range(10):
            lag = int(rng.integers(0, max(2, round(0.03 * p.rate_hz))))
            cj = np.concatenate([np.full(lag, closure[0]), closure[: n - lag]]) if lag else closure
            gain = float(rng.uniform(0.95, 1.05))
            fingers[:, j] = o[j] + np.clip(cj * gain, 0.0, 1.1) * (c[j] - o[j])
        fingers += rng.normal(0.0, p.noise_deg, fingers.shape)
        # Tremor: two sinusoids per axis in the physiological band.
        tremor = np.zeros((n, 3))
        if p.tremor_mm > 0:
            for axis in range(3):
                for _ in range(2):
                    f = float(rng.uniform(*p.tremor_hz))
                    phase = float(rng.uniform(0.0, 2 * math.pi))
                    tremor[:, axis] += (p.tremor_mm / 2.0) * np.sin(2 * math.pi * f * t + phase)
        hand = pos + tremor + rng.normal(0.0, p.noise_mm, (n, 3))
        yaw = np.radians(path[:, 3] + rng.normal(0.0, p.rot_noise_deg, n))
        pitch = np.radians(rng.normal(0.0, p.rot_noise_deg, n))
        roll = np.radians(rng.normal(0.0, p.rot_noise_deg, n))
        rot = _quaternion(roll, pitch, yaw)
        header = GloveHeader(
            p.rate_hz,
            "vrteach-scripted-operator",
            cal,
            (("seed", self.seed), ("layout", self.layout.name)),
        )
        return make_stream(t, hand, rot, fingers, header, name=f"<operator seed {self.seed}>")


def _quaternion(roll: Array, pitch: Array, yaw: Array) -> Array:
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    q = np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=1,
    )
    out: Array = q / np.linalg.norm(q, axis=1, keepdims=True)
    return out


def _n(k: tuple[str, str]) -> str:
    return "table" if k == TABLE else f"{k[0]} {k[1]}"


def _fail(form: Form, message: str) -> ScriptError:
    return ScriptError(
        f"the scripted operator cannot perform {to_text(form)}: {message}",
        form.span,
        code="teach/script-infeasible",
    )


def simulate(
    script: Script | Sequence[Form],
    layout: Layout,
    seed: int = 0,
    params: OperatorParams | None = None,
) -> GloveStream:
    """The glove stream of the scripted operator performing ``script`` over ``layout``."""
    return ScriptedOperator(layout, params, seed).perform(script)
