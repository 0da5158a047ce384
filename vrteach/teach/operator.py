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
* hesitations (a pause part-way through a transport) and re-grips right after
  a grasp: the hand opens right out for 0.1–0.25 s and shifts a few mm while
  the part stays, or the grip relaxes to between the recogniser's bands, or
  twitches open for a few tens of milliseconds, and tightens again;
* releases 0–2 mm above the support or slightly inside a bore, rings let go at
  or just below the pole's top while the hand still slides them down;
* what a real glove adds: calibration error, timestamp jitter, runs of
  dropped samples, idle fidgeting of the waiting hand (see
  :class:`OperatorParams`, with :meth:`~OperatorParams.realistic` and
  :meth:`~OperatorParams.hard` presets), for fast and slow operators;
* all drawn from one seeded generator: the same seed gives the same stream.

The recogniser is not tuned to this generator: its tolerances come from the
tracker's noise (:class:`~vrteach.world.scene.SceneConfig`), and the generator
only says what a hand does.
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
    """How the scripted operator moves and what the glove makes of it (mm, degrees, s).

    The defaults are a careful operator with a good glove; :meth:`realistic` and
    :meth:`hard` are the two ends the recogniser is specified for (``make bench``).
    """

    rate_hz: float = 60.0
    noise_mm: float = 0.5
    """Position sensor noise (σ, each axis)."""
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
    """Mean speed factor (2 = twice as fast): reaches, holds and grip changes all scale."""
    speed_jitter: float = 0.2
    """σ of the log speed factor of each reach."""
    hesitation: float = 0.15
    """Probability of a pause part-way through a transport."""
    regrasp: float = 0.15
    """Probability of a re-grip after each grasp."""
    full_regrasp: float = 0.5
    """Share of re-grips that open the hand fully (well past the recogniser's ``open``
    band, 0.1–0.25 s) and shift it by ``regrasp_shift_mm`` before closing again; the
    others relax into the hysteresis band or twitch open shorter than the dwell."""
    regrasp_shift_mm: tuple[float, float] = (1.0, 6.0)
    """How far the open hand shifts sideways during a full re-grip (it also moves up or
    down by up to ``regrasp_lift_mm``)."""
    regrasp_lift_mm: float = 5.0
    clearance: float = 40.0
    """Travel height above the tallest part."""
    drop: tuple[float, float] = (0.0, 2.0)
    """Height range above its support from which a part is released."""
    bore_depth: tuple[float, float] = (0.0, 3.0)
    """How far inside a bore (below the hole's top) a peg is let go."""
    pole_slide: tuple[float, float] = (0.0, 3.0)
    """How far below the pole's top a ring is let go; the hand is still sliding it down."""
    calibration: Calibration | None = None
    """The user's reference hands (default: drawn from the seed)."""
    calibration_error_deg: float = 0.0
    """σ of the error of the header's calibration against the hand's true open and
    closed angles, per sensor (an old or sloppy calibration)."""
    time_jitter: float = 0.0
    """σ of the timestamp jitter, as a share of the sample period."""
    dropouts: float = 0.0
    """Runs of dropped samples per second of recording."""
    dropout_samples: tuple[int, int] = (2, 12)
    """How many samples a run drops (inclusive range)."""
    fidget_mm: float = 0.0
    """Amplitude of slow (0.3–1.5 Hz) wander of the hand, and of finger fidgeting
    (up to a 0.25 closure when open) while the hand waits."""

    @classmethod
    def realistic(cls, **changes: object) -> OperatorParams:
        """A realistic operator and glove: tracker σ 1.2 mm, fingers σ 2.5°, calibration
        off by 2°, 4 % timestamp jitter, dropped runs, re-grips (half of them fully
        open), hesitations and fidgeting."""
        base = cls(
            noise_mm=1.2,
            noise_deg=2.5,
            tremor_mm=1.0,
            calibration_error_deg=2.0,
            time_jitter=0.04,
            dropouts=0.3,
            fidget_mm=2.0,
            regrasp=0.5,
            hesitation=0.3,
        )
        return _replace(base, changes)

    @classmethod
    def hard(cls, **changes: object) -> OperatorParams:
        """The hard end: tracker σ 2 mm, fingers σ 4°, orientation 1°, calibration off by
        3°, 6 % jitter, more and longer dropped runs (up to 0.4 s), a re-grip after most
        grasps, more tremor and fidgeting."""
        base = cls(
            noise_mm=2.0,
            noise_deg=4.0,
            tremor_mm=1.5,
            calibration_error_deg=3.0,
            time_jitter=0.06,
            dropouts=0.6,
            fidget_mm=3.0,
            regrasp=0.7,
            hesitation=0.4,
            aim_mm=1.5,
            rot_noise_deg=1.0,
            dropout_samples=(2, 24),
            regrasp_lift_mm=8.0,
        )
        return _replace(base, changes)


def _replace(params: OperatorParams, changes: dict[str, object]) -> OperatorParams:
    from dataclasses import replace

    return replace(params, **changes)  # type: ignore[arg-type]


@dataclass(slots=True)
class _Track:
    """The hand's trajectory under construction: ``(x, y, z, yaw°)`` and closure per sample."""

    dt: float
    pos: list[Array] = field(default_factory=list)
    closure: list[Array] = field(default_factory=list)
    marks: list[tuple[int, str]] = field(default_factory=list)
    idle: list[tuple[int, int]] = field(default_factory=list)
    """Sample ranges where the empty hand waits (and fidgets)."""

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

    def wait(self, duration: float) -> None:
        """The empty hand waits (it may fidget: see ``OperatorParams.fidget_mm``)."""
        start = self.count
        self.hold(duration)
        self.idle.append((start, self.count))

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

    def reach_closing(self, target: Sequence[float] | Array, level: float, duration: float) -> None:
        """Move and change the grip at once (a ring let go while it slides down a pole,
        a hand that drifts while it re-grips)."""
        n = self._n(duration)
        s = _minjerk(n)
        p0, p1 = self.here, np.asarray(target, dtype=np.float64)
        c0 = self.grip
        self.pos.append(p0[None, :] + s[:, None] * (p1 - p0)[None, :])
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
        self.performed: list[Form] = []
        """What the operator really did in the last :meth:`perform`: the script, with each
        table placement at the position the part was actually let go (aim included)."""

    # --- planning -----------------------------------------------------------------------

    def _wait(self, lo: float, hi: float) -> float:
        # Holds and grip changes scale less than reaches: a fast operator still has to
        # let the fingers settle.
        return float(self.rng.uniform(lo, hi)) / math.sqrt(max(self.params.speed, 0.1))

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
        track.wait(float(rng.uniform(0.4, 0.7)))
        holding: Command | None = None
        self.performed = []
        for form in commands:
            cmd = parse_command(form)
            if cmd.relation == "pick_up":
                if holding is not None:
                    raise _fail(form, f"the hand already holds '{_n(holding.part)}'")
                self._pick(scene, track, cmd, form)
                self.performed.append(form)
                holding = cmd
            else:
                if holding is None or holding.part != cmd.part:
                    raise _fail(form, f"'{_n(cmd.part)}' is put without being picked up first")
                self._put(scene, track, cmd, form, relaxed)
                holding = None
        up = track.here + np.array([0.0, 0.0, 60.0, 0.0])
        self._move(track, up)
        self._move(track, start)
        track.wait(float(rng.uniform(0.4, 0.7)))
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
        track.hold(self._wait(0.2, 0.45))
        level = float(rng.uniform(0.8, 0.95))
        track.close_to(level, self._wait(0.25, 0.45))
        track.hold(self._wait(0.2, 0.4))
        p = self.params
        if rng.random() < p.regrasp:
            kind = rng.random()
            if kind < p.full_regrasp:
                # The hand opens right out, shifts a few mm over the part (which stays
                # put), and closes on it again.
                at = track.here.copy()
                angle = float(rng.uniform(0.0, 2 * math.pi))
                shift = float(rng.uniform(*p.regrasp_shift_mm))
                to = at + np.array([shift * math.cos(angle), shift * math.sin(angle), 0.0, 0.0])
                to[2] += float(rng.uniform(-p.regrasp_lift_mm, p.regrasp_lift_mm))
                track.close_to(float(rng.uniform(0.0, 0.2)), float(rng.uniform(0.06, 0.12)))
                track.reach_closing(to, track.grip, float(rng.uniform(0.1, 0.25)))
                track.close_to(level, float(rng.uniform(0.1, 0.2)))
            elif kind < p.full_regrasp + (1.0 - p.full_regrasp) * 0.6:
                # Loosen into the recogniser's hysteresis band and tighten again.
                track.close_to(float(rng.uniform(0.42, 0.52)), float(rng.uniform(0.15, 0.25)))
                track.hold(float(rng.uniform(0.1, 0.25)))
                track.close_to(level, float(rng.uniform(0.15, 0.25)))
            else:
                # A twitch open and shut, shorter than the recogniser's dwell.
                track.close_to(float(rng.uniform(0.15, 0.25)), 0.03)
                track.close_to(level, 0.05)
            track.hold(self._wait(0.15, 0.3))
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
        p = self.params
        aim = self._aim() if cmd.relation == "table" else self._aim() * 0.5
        sliding = self._onto_pole(scene, cmd)
        if cmd.relation == "into":
            height = -float(rng.uniform(*p.bore_depth))
        elif sliding:
            height = -float(rng.uniform(*p.pole_slide))
        else:
            height = float(rng.uniform(*p.drop))
        part_at = np.array([rest_xy[0], rest_xy[1], rest_z + height]) + aim
        if sliding:
            # Brought over the pole's top first, then slid down it while letting go.
            part_at[2] = rest_z + float(rng.uniform(3.0, 8.0))
        let_go_at = np.array([part_at[0], part_at[1], rest_z + height])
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
        release_tip = let_go_at - offset
        scene.move_gripper(
            (float(release_tip[0]), float(release_tip[1]), float(release_tip[2])), yaw
        )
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
        if sliding:
            # The grip gives way about two thirds into the slide (minimum-jerk closure
            # crosses the recogniser's open band near s = 0.65): end the slide so that
            # the hand is at the let-go height then.
            track.hold(self._wait(0.1, 0.3))
            z0 = float(tip[2])
            z_let = float(release_tip[2])
            end = tip.copy()
            end[2] = max(z0 + (z_let - z0) / 0.65, z_let - 10.0)
            track.reach_closing(end, relaxed, self._wait(0.3, 0.5))
        else:
            track.hold(self._wait(0.3, 0.5))
            track.close_to(relaxed, self._wait(0.2, 0.4))
        track.marks.append((track.count - 1, "release"))
        track.hold(self._wait(0.15, 0.3))
        scene.release()
        if cmd.relation == "table":
            done = Command(
                "table",
                cmd.part,
                (),
                (round(float(let_go_at[0]), 1), round(float(let_go_at[1]), 1)),
            )
            self.performed.append(done.to_form())
        else:
            self.performed.append(form)
        self._move(track, track.here + np.array([0.0, 0.0, float(rng.uniform(50.0, 70.0)), 0.0]))
        if self.params.fidget_mm > 0:
            track.wait(self._wait(0.3, 1.2))

    def _onto_pole(self, scene: Scene, cmd: Command) -> bool:
        if cmd.relation != "on" or len(cmd.targets) != 1:
            return False
        target = scene.part(cmd.targets[0])
        held = scene.part(cmd.part)
        return bool(
            held.spec.attr("inner")
            and target.spec.attr("inner") is None
            and not target.spec.attr("bore")
        )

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
        if p.fidget_mm > 0:
            # Idle fidgeting: the empty hand wanders while it waits (a hand holding a part
            # does not: the part would move with it); the gate is smoothed over 0.3 s so
            # fidgeting starts and stops gently.
            idle = np.zeros(n)
            for a, b in track.idle:
                idle[a:b] = 1.0
            gate = _smooth(idle, round(0.3 * p.rate_hz))
            wander = np.zeros((n, 3))
            for axis in range(3):
                f = float(rng.uniform(0.3, 1.5))
                phase = float(rng.uniform(0.0, 2 * math.pi))
                wander[:, axis] = p.fidget_mm * np.sin(2 * math.pi * f * t + phase)
            pos = pos + wander * gate[:, None]
            f = float(rng.uniform(0.3, 1.5))
            twitch = 0.5 + 0.5 * np.sin(2 * math.pi * f * t + float(rng.uniform(0, 6.3)))
            closure = closure + gate * twitch * min(0.25, 0.25 * p.fidget_mm / 3.0)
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
        if p.time_jitter > 0:
            t = t + rng.normal(0.0, p.time_jitter / p.rate_hz, n)
            # Jitter never reorders samples: a clock stamps them in order.
            t = np.maximum.accumulate(t) + np.arange(n) * 1e-9
        keep = np.ones(n, dtype=bool)
        if p.dropouts > 0 and n > 40:
            runs = int(rng.poisson(p.dropouts * n / p.rate_hz))
            lo, hi = p.dropout_samples
            for _ in range(runs):
                start = int(rng.integers(10, n - 20))
                stop = min(start + int(rng.integers(lo, hi + 1)), n - 1)
                # Runs are apart: one gap is never longer than the longest run.
                if keep[max(0, start - 2) : stop + 2].all():
                    keep[start:stop] = False
        told = cal
        if p.calibration_error_deg > 0:
            e = p.calibration_error_deg
            told = Calibration(
                tuple(round(float(v), 2) for v in o + rng.normal(0.0, e, 10)),
                tuple(round(float(v), 2) for v in c + rng.normal(0.0, e, 10)),
            )
        header = GloveHeader(
            p.rate_hz,
            "vrteach-scripted-operator",
            told,
            (("seed", self.seed), ("layout", self.layout.name)),
        )
        return make_stream(
            t[keep],
            hand[keep],
            rot[keep],
            fingers[keep],
            header,
            name=f"<operator seed {self.seed}>",
        )


def _smooth(x: Array, k: int) -> Array:
    if k <= 1:
        return x
    kernel = np.ones(k) / k
    out: Array = np.convolve(np.pad(x, (k // 2, k - 1 - k // 2), mode="edge"), kernel, "valid")
    return out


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
