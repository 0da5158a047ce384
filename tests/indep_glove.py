"""A second glove-recording generator, independent of ``vrteach.teach.operator``.

Written from the documented ``vrteach-glove/1`` format (docs/teaching.md: a header line,
then ``{"t", "pos" (tool tip, mm), "rot" (w, x, y, z), "fingers" (ten flex angles: thumb
MCP, thumb IP, index MCP, index PIP, … little PIP)}``) and the task vocabulary only; it
shares no code with the scripted operator, so what the recogniser is tuned on is not
what it is measured on here. It writes JSON Lines text, which the tests read back with
``read_glove_text`` like any recording.

The model, from what hands and trackers do rather than from the recogniser:

* the hand: minimum-jerk reaches (duration by Fitts-like distance, curved by a lateral
  bump), a slower last approach, hesitations part-way through a transport, tremor
  (8–12 Hz, wandering amplitude), idle fidgeting (0.3–1.5 Hz wander of the hand and the
  fingers), slight wrist tilts;
* the fingers: one grasp aperture (0 open … 1 fist) drives ten joints, each through its
  own first-order lag (15–60 ms) and gain, ring and little coupled to their neighbours,
  MCP leading PIP (a concave and a convex bend curve); grasps close to 0.8–0.97 of the
  fist (a virtual part does not stop the fingers), the open hand relaxes to 0–0.12;
* re-grips: half open the hand right out (0–0.2) for 0.1–0.25 s while shifting 1–6 mm,
  the rest relax into 0.42–0.55 and close again; the part never moves;
* releases 0–2 mm above a support, 0–3 mm inside a bore's rim, rings let go 0–3 mm below
  a pole's top while the hand still slides them down; a part put under an overhang is
  brought in low from the front;
* the tracker: slow correlated drift (Ornstein–Uhlenbeck, τ 0.5–3 s) plus white jitter,
  together ``tracker_mm`` σ per axis; orientation noise; 0.01 mm / 0.1° quantisation;
* feedback (``Conditions.feedback``): ``"none"`` is an open-loop recording (a glove over
  real parts, no display): the hand goes where the parts really are, the tracker's drift
  is an error, and the truth is where the part really was let go. ``"visual"`` is the VR
  teaching workspace: the operator sees the virtual hand and part where the *tracker* puts
  them and steers them onto the virtual targets, so the hand cancels the drift it sees,
  late and partly — a visuomotor delay of 0.15–0.25 s, a first-order lag of 0.15–0.3 s
  and a gain of 0.85–1.0 per operator, drawn from the seed; the truth is where the part
  was in the virtual scene when let go (the tracker's slow position: what the operator
  saw and accepted), its white jitter excluded. Both share every other draw of a seed, so
  the two are paired;
* the glove: finger noise (white plus a slow bias), a header calibration off by
  ``calibration_deg`` per sensor; 30/60/90/120 Hz with timestamp jitter and runs of
  dropped samples (never longer than 0.4 s).

Ground truth is the script as performed: each table placement where the part really was
let go (open loop), or where the virtual scene had it when let go (visual feedback).
Everything is drawn from one seed: the same arguments give the same text.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from vrteach.lang.forms import List
from vrteach.teach.commands import Command, parse_command
from vrteach.teach.glove import GloveStream, read_glove_text
from vrteach.world.layout import Layout, read_layouts

Key = tuple[str, str]
FINE = 1000.0
"""Hz of the true motion the recording samples."""


@dataclass(frozen=True, slots=True)
class Conditions:
    """How the operator moves and what the glove and tracker make of it."""

    rate_hz: float = 60.0
    tracker_mm: float = 1.2
    drift_share: float = 0.5
    """The share of the tracker's variance that is slow drift (the rest is jitter)."""
    fingers_deg: float = 2.5
    calibration_deg: float = 2.0
    rot_deg: float = 0.5
    time_jitter: float = 0.04
    dropouts_per_s: float = 0.3
    dropout_max_s: float = 0.2
    regrasp: float = 0.5
    hesitation: float = 0.3
    fidget_mm: float = 2.0
    tremor_mm: float = 0.8
    aim_mm: float = 1.0
    speed: float = 1.0
    feedback: str = "none"
    """``"none"`` (open loop, no display) or ``"visual"`` (the operator sees the tracked
    hand and closes the loop on it): see the module documentation."""


FEEDBACK = ("none", "visual")

REALISTIC = Conditions()
HARD = Conditions(
    tracker_mm=2.0,
    fingers_deg=4.0,
    calibration_deg=3.0,
    rot_deg=1.0,
    time_jitter=0.06,
    dropouts_per_s=0.6,
    dropout_max_s=0.4,
    regrasp=0.7,
    hesitation=0.4,
    fidget_mm=3.0,
    tremor_mm=1.3,
    aim_mm=1.5,
)


RATES = (30.0, 60.0, 90.0, 120.0)


def varied(base: Conditions, seed: int) -> Conditions:
    """``base`` at one of the four glove rates (by seed) and a speed of 0.6–1.8 (drawn
    from the seed): slow and fast operators, slow and fast gloves."""
    rng = np.random.default_rng([seed, 7])
    return replace(base, rate_hz=RATES[seed % 4], speed=float(rng.uniform(0.6, 1.8)))


@dataclass(frozen=True, slots=True)
class Recording:
    """A generated recording: the JSONL text, its stream, and what was really done."""

    text: str
    stream: GloveStream
    truth: list[List]
    regrasps: int
    hand: np.ndarray
    """The planned tool-tip path at 1 kHz (row i is t = i ms), to diagnose a miss: where
    the hand really went (open loop), or where the operator meant the tracked hand to go
    (visual feedback)."""
    slow: np.ndarray
    """The tracker's slow error at each sample as it shows in the stream: the drift (open
    loop) or what the operator's correction left of it (visual feedback)."""
    moves: tuple[tuple[int, Key, float, float, str, tuple[float, float]], ...] = ()
    """Each put: (truth index, part, grasp time, release time, kind, planned xy)."""


@dataclass(slots=True)
class _Body:
    kind: str
    color: str
    x: float
    y: float
    z: float
    size: tuple[float, float, float]
    yaw: float
    bore: float | None
    inner: float | None
    on: tuple[Key, ...] = ()
    fixed: bool = False

    @property
    def top(self) -> float:
        return self.z + self.size[2]


# --- the true motion, at 1 kHz -------------------------------------------------------


def _minjerk(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, max(n, 2))
    return 10 * s**3 - 15 * s**4 + 6 * s**5


@dataclass
class _Timeline:
    rng: np.random.Generator
    pos: list[np.ndarray] = field(default_factory=list)
    yaw: list[np.ndarray] = field(default_factory=list)
    aperture: list[np.ndarray] = field(default_factory=list)
    idle: list[np.ndarray] = field(default_factory=list)
    p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    w: float = 0.0
    a: float = 0.05

    def _push(self, p: np.ndarray, w: np.ndarray, a: np.ndarray, idle: float = 0.0) -> None:
        self.pos.append(p)
        self.yaw.append(w)
        self.aperture.append(a)
        self.idle.append(np.full(len(a), idle))
        self.p, self.w, self.a = p[-1].copy(), float(w[-1]), float(a[-1])

    @property
    def now(self) -> float:
        return sum(len(a) for a in self.aperture) / FINE

    def move(
        self,
        to: Sequence[float],
        dur: float,
        yaw: float | None = None,
        bump: float = 0.0,
        aperture: tuple[float, float, float] | None = None,
    ) -> None:
        """A minimum-jerk reach to ``to``; ``aperture`` = (level, start s, duration s)
        changes the grip during the reach."""
        n = max(2, round(dur * FINE))
        s = _minjerk(n)[:, None]
        target = np.asarray(to, dtype=float)
        path = self.p + (target - self.p) * s
        d = target[:2] - self.p[:2]
        if bump and np.hypot(*d) > 1.0:
            perp = np.array([-d[1], d[0], 0.0]) / np.hypot(*d)
            path = path + bump * np.sin(np.pi * s) * perp
        w0 = self.w
        wt = w0 if yaw is None else yaw
        ws = w0 + (wt - w0) * s[:, 0]
        a = np.full(n, self.a)
        if aperture is not None:
            level, start, length = aperture
            i0 = min(n - 1, round(start * FINE))
            m = max(2, round(length * FINE))
            prof = self.a + (level - self.a) * _minjerk(m)
            k = min(m, n - i0)
            a[i0 : i0 + k] = prof[:k]
            a[i0 + k :] = level if k == m else prof[k - 1]
        self._push(path, ws, a)

    def wait(self, dur: float, fidget: float = 0.0) -> None:
        n = max(2, round(dur * FINE))
        path = np.repeat(self.p[None, :], n, axis=0)
        a = np.full(n, self.a)
        if fidget:
            t = np.arange(n) / FINE
            window = np.sin(np.pi * np.arange(n) / (n - 1)) ** 2
            for axis in range(3):
                for _ in range(2):
                    f, ph = self.rng.uniform(0.3, 1.5), self.rng.uniform(0, 2 * np.pi)
                    amp = fidget * self.rng.uniform(0.2, 0.6) * (0.5 if axis == 2 else 1.0)
                    path[:, axis] += amp * window * np.sin(2 * np.pi * f * t + ph)
            f, ph = self.rng.uniform(0.3, 1.2), self.rng.uniform(0, 2 * np.pi)
            a = np.clip(a + self.rng.uniform(0.03, 0.12) * window * np.sin(2 * np.pi * f * t + ph)
                        , 0.0, 0.3)  # fmt: skip
        self._push(path, np.full(n, self.w), a, 1.0 if fidget else 0.0)

    def grip(self, level: float, dur: float) -> None:
        n = max(2, round(dur * FINE))
        a = self.a + (level - self.a) * _minjerk(n)
        self._push(np.repeat(self.p[None, :], n, axis=0), np.full(n, self.w), a)


# --- the operator ---------------------------------------------------------------------


class _Operator:
    def __init__(self, layout: Layout, cond: Conditions, rng: np.random.Generator) -> None:
        self.cond = cond
        self.rng = rng
        self.opening = layout.gripper.opening if layout.gripper else 60.0
        start = layout.gripper.position if layout.gripper else (0.0, 150.0, 200.0)
        self.bodies: dict[Key, _Body] = {}
        for p in layout.parts:
            bore, inner = p.attr("bore"), p.attr("inner")
            self.bodies[p.key] = _Body(
                p.kind,
                p.color,
                p.position[0],
                p.position[1],
                p.position[2],
                p.size,
                p.yaw,
                bore[0] if bore else None,
                inner[0] if inner else None,
            )
        self.tl = _Timeline(rng, p=np.array(start, dtype=float))
        self.truth: list[List] = []
        self.regrasps = 0
        self.grasped_at = self.released_at = 0.0
        self.moves: list[tuple[int, Key, float, float, str, tuple[float, float]]] = []
        """(truth index, part, grasp time, release time, "table" / "on" / "snap" (into a
        bore, onto a pole), planned xy) of each put: what the visual loop's residual
        shifts in the virtual scene."""

    def u(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def dur(self, dist: float) -> float:
        base = 0.25 + 0.18 * math.log2(1.0 + dist / 10.0)
        return base * self.u(0.85, 1.15) / self.cond.speed

    def reach(self, to: Sequence[float], yaw: float | None = None, curve: bool = True) -> None:
        dist = float(np.linalg.norm(np.asarray(to) - self.tl.p))
        bump = self.u(-0.06, 0.06) * dist if curve else 0.0
        if dist > 120 and self.rng.random() < self.cond.hesitation:
            f = self.u(0.3, 0.7)
            mid = self.tl.p + (np.asarray(to) - self.tl.p) * f
            mid[2] = max(mid[2], to[2])
            half = None if yaw is None else self.tl.w + (yaw - self.tl.w) * f
            self.tl.move(mid, self.dur(dist * f), half, bump * f)
            self.tl.wait(self.u(0.15, 0.5) / self.cond.speed)
            self.tl.move(to, self.dur(dist * (1 - f)), yaw, bump * (1 - f))
        else:
            self.tl.move(to, self.dur(dist), yaw, bump)

    def idle(self, lo: float, hi: float) -> None:
        self.tl.wait(self.u(lo, hi) / self.cond.speed, self.cond.fidget_mm)

    def aim(self) -> np.ndarray:
        return self.rng.normal(0.0, self.cond.aim_mm, 2)

    # geometry ------------------------------------------------------------------------

    def grasp_depth(self, b: _Body) -> float:
        """Tool tip height above the part's bottom when holding it."""
        h = b.size[2]
        return max(h / 2.0, h - 15.0)

    def hand_yaw(self, b: _Body) -> float:
        w, d, _ = b.size
        return b.yaw + (90.0 if w > self.opening and d <= self.opening else 0.0)

    def clear_z(self, skip: Key) -> float:
        tops = [b.top for k, b in self.bodies.items() if k != skip]
        return max([0.0, *tops])

    def overhang(self, key: Key, x: float, y: float) -> bool:
        held = self.bodies[key]
        r = max(held.size[:2]) / 2.0
        for k, b in self.bodies.items():
            if k == key or b.z < held.size[2]:
                continue
            hw, hd = b.size[0] / 2 + r, b.size[1] / 2 + r
            if abs(x - b.x) < hw and abs(y - b.y) < hd:
                return True
        return False

    # one pick and place ---------------------------------------------------------------

    def pick(self, key: Key) -> tuple[float, float, float]:
        b = self.bodies[key]
        c = self.cond
        yaw = self.hand_yaw(b)
        ax, ay = self.aim() * 0.6
        gz = b.z + self.grasp_depth(b)
        above = self.u(35, 60)
        self.reach((b.x + ax, b.y + ay, gz + above), yaw)
        self.tl.move((b.x + ax, b.y + ay, gz), self.u(0.3, 0.5) / c.speed)
        self.tl.wait(self.u(0.05, 0.2) / c.speed)
        grip = self.u(0.8, 0.97)
        closing = self.u(0.15, 0.35) / c.speed
        self.grasped_at = self.tl.now + closing / 2
        self.tl.grip(grip, closing)
        self.tl.wait(self.u(0.1, 0.25) / c.speed)
        if self.rng.random() < c.regrasp:
            self.regrasps += 1
            if self.rng.random() < 0.5:
                # Right out: open, shift a few mm while open, close again.
                shift = self.rng.normal(0, 1, 2)
                shift = shift / max(np.hypot(*shift), 1e-9) * self.u(1.0, 6.0)
                out = self.u(0.1, 0.25) / c.speed
                to = self.tl.p + np.array([shift[0], shift[1], self.u(-2.0, 2.0)])
                self.tl.move(to, out + 0.1, None, 0.0, (self.u(0.0, 0.2), 0.0, 0.1))
                closing = self.u(0.15, 0.3) / c.speed
                self.grasped_at = self.tl.now + closing / 2
                self.tl.grip(grip, closing)
            else:
                # Relaxed: into the hysteresis band and back.
                self.tl.grip(self.u(0.47, 0.57), self.u(0.1, 0.2))
                self.tl.wait(self.u(0.0, 0.1))
                # The hand never opened: the virtual part stays attached as it was.
                self.tl.grip(grip, self.u(0.1, 0.2))
            self.tl.wait(self.u(0.05, 0.2) / c.speed)
        off = np.array([b.x, b.y, b.z]) - self.tl.p
        return float(off[0]), float(off[1]), float(off[2])

    def carry_to(
        self, key: Key, off: tuple[float, float, float], x: float, y: float, z: float, ring: bool
    ) -> tuple[float, float]:
        """Bring the held part's bottom centre to (x, y, z) and let go; where it went."""
        c = self.cond
        travel = self.clear_z(key) - off[2] + self.u(20, 50)
        lift = self.tl.p + np.array([0.0, 0.0, self.u(30, 60)])
        lift[2] = min(lift[2], travel)
        self.tl.move(lift, self.u(0.3, 0.5) / c.speed)
        hx, hy, hz = x - off[0], y - off[1], z - off[2]
        if ring:
            start = hz + self.u(15, 25)
            self.reach((hx, hy, max(travel, start)))
            self.tl.move((hx, hy, start), self.u(0.3, 0.5) / c.speed)
            # Sliding down the pole; let go while still moving down.
            below = self.u(0.0, 3.0)
            speed = self.u(20.0, 60.0) * c.speed
            run = (start - (hz - below)) / speed
            self.tl.move((hx, hy, hz - below), run, None, 0.0)
            self.released_at = self.tl.now
            self.tl.move(
                (hx, hy, hz - below - speed * 0.15),
                0.3,
                None,
                0.0,
                (self.u(0.0, 0.12), 0.0, self.u(0.15, 0.3) / c.speed),
            )
            return x, y
        drop = self.u(0.0, 2.0)
        if self.overhang(key, x, y):
            front = (hx, hy - self.u(80, 110), hz + drop + 1.0)
            self.reach((front[0], front[1], travel))
            self.tl.move(front, self.u(0.5, 0.8) / c.speed)
            self.tl.move((hx, hy, hz + drop), self.u(0.6, 0.9) / c.speed)
        else:
            self.reach((hx, hy, travel))
            near = hz + drop + self.u(10, 20)
            self.tl.move((hx, hy, near), self.u(0.3, 0.5) / c.speed)
            self.tl.move((hx, hy, hz + drop), self.u(0.3, 0.5) / c.speed)
        self.tl.wait(self.u(0.05, 0.15) / c.speed)
        level, opening = self.u(0.0, 0.12), self.u(0.15, 0.3) / c.speed
        self.released_at = self.tl.now + opening / 2
        self.tl.grip(level, opening)
        self.tl.wait(self.u(0.1, 0.2) / c.speed)
        return x, y

    def retreat(self) -> None:
        self.tl.move(
            self.tl.p + np.array([0.0, 0.0, self.u(40, 80)]),
            self.u(0.3, 0.5) / self.cond.speed,
            None,
        )

    def perform(self, script: Sequence[List]) -> None:
        self.idle(0.5, 1.0)
        held: Key | None = None
        off = (0.0, 0.0, 0.0)
        for form in script:
            cmd = parse_command(form)
            if cmd.relation == "pick_up":
                held = _key(cmd.part, self.bodies)
                off = self.pick(held)
                self.truth.append(form)
                continue
            assert held is not None
            b = self.bodies[held]
            ax, ay = self.aim()
            ring = False
            if cmd.relation == "table":
                assert cmd.xy is not None
                x, y, z, on = cmd.xy[0] + ax, cmd.xy[1] + ay, 0.0, ()
            elif cmd.relation == "into":
                hole = self.bodies[_key(cmd.targets[0], self.bodies)]
                x, y = hole.x + ax * 0.5, hole.y + ay * 0.5
                z = hole.top - self.u(0.0, 3.0)
                on = ((hole.kind, hole.color),)
                b.fixed = True
            else:
                sups = [self.bodies[_key(t, self.bodies)] for t in cmd.targets]
                if b.inner is not None and len(sups) == 1 and sups[0].inner is None:
                    pole = sups[0]
                    x, y = pole.x + ax * 0.5, pole.y + ay * 0.5
                    z, ring = pole.top, True
                    b.fixed = True
                else:
                    x = float(np.mean([s.x for s in sups])) + ax
                    y = float(np.mean([s.y for s in sups])) + ay
                    z = max(s.top for s in sups)
                on = tuple((s.kind, s.color) for s in sups)
            got = self.carry_to(held, off, x, y, z, ring)
            snaps = ring or cmd.relation == "into"
            kind = "snap" if snaps else cmd.relation
            self.moves.append((len(self.truth), held, self.grasped_at, self.released_at, kind, got))
            # Where it settles: table, supports, the bore floor, down the pole.
            b.x, b.y = got
            if cmd.relation == "table":
                b.z, b.on = 0.0, ()
                self.truth.append(replace(cmd, xy=(round(got[0], 1), round(got[1], 1))).to_form())
            elif cmd.relation == "into":
                hole = self.bodies[on[0]]
                b.z, b.on = hole.z + 0.2 * hole.size[2], on
                self.truth.append(form)
            elif ring:
                pole = self.bodies[on[0]]
                stack = [o.top for o in self.bodies.values() if o.on == on and o is not b]
                b.z, b.on = max([pole.z, *stack]), on
                self.truth.append(form)
            else:
                b.z, b.on = z, on
                self.truth.append(form)
            held = None
            self.retreat()
            self.idle(0.2, 0.8)
        self.idle(0.4, 0.8)


def _key(part: Key, bodies: dict[Key, _Body]) -> Key:
    for k in bodies:
        if k[0].lower() == part[0].lower() and k[1].lower() == part[1].lower():
            return k
    raise KeyError(part)


# --- hand, glove and tracker ------------------------------------------------------------

# Open and fist flex angles (°) of the ten sensors of a typical hand, and how far apart.
_OPEN = np.array([8.0, 10.0, 7.0, 10.0, 6.0, 9.0, 6.0, 10.0, 7.0, 11.0])
_FIST = np.array([48.0, 65.0, 80.0, 95.0, 82.0, 98.0, 80.0, 96.0, 78.0, 92.0])


def _fingers(tl: _Timeline, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """True flex angles at 1 kHz from the aperture, lags, gains and coupling; and the
    hand's true open and fist angles."""
    a = np.concatenate(tl.aperture)
    n = a.size
    lagged = np.empty((5, n))
    for f in range(5):
        tau = rng.uniform(0.015, 0.06)
        k = 1.0 - math.exp(-1.0 / (tau * FINE))
        out = np.empty(n)
        acc = a[0]
        for i in range(n):  # a first-order lag; 1 kHz, a few seconds: fast enough
            acc += k * (a[i] - acc)
            out[i] = acc
        lagged[f] = out * rng.uniform(0.88, 1.04)
    lagged[3] = 0.75 * lagged[3] + 0.25 * lagged[2]  # ring follows middle
    lagged[4] = 0.6 * lagged[4] + 0.4 * lagged[3]  # little follows ring
    lagged = np.clip(lagged, 0.0, 1.05)
    hand_open = _OPEN + rng.normal(0, 2.0, 10)
    fist = _FIST + rng.normal(0, 4.0, 10)
    out = np.empty((n, 10))
    for f in range(5):
        mcp, pip = 2 * f, 2 * f + 1
        out[:, mcp] = hand_open[mcp] + (fist[mcp] - hand_open[mcp]) * lagged[f] ** 0.8
        out[:, pip] = hand_open[pip] + (fist[pip] - hand_open[pip]) * lagged[f] ** 1.25
    return out, hand_open, fist


def _ou(n: int, dt: np.ndarray, sigma: float, tau: float, rng: np.random.Generator) -> np.ndarray:
    out = np.empty(n)
    x = rng.normal(0.0, sigma)
    for i in range(n):
        if i:
            r = math.exp(-dt[i - 1] / tau)
            x = x * r + rng.normal(0.0, sigma * math.sqrt(1.0 - r * r))
        out[i] = x
    return out


def _tremor(t: np.ndarray, amp: float, rng: np.random.Generator) -> np.ndarray:
    out = np.zeros((t.size, 3))
    env = 1.0 + 0.4 * np.sin(2 * np.pi * rng.uniform(0.1, 0.4) * t + rng.uniform(0, 6.3))
    for axis in range(3):
        for _ in range(2):
            f = rng.uniform(8.0, 12.0)
            out[:, axis] += 0.5 * amp * env * np.sin(2 * np.pi * f * t + rng.uniform(0, 6.3))
    return out


def _sample_times(total: float, cond: Conditions, rng: np.random.Generator) -> np.ndarray:
    period = 1.0 / cond.rate_hz
    k = np.arange(int(total / period))
    jitter = np.clip(rng.normal(0.0, cond.time_jitter, k.size), -0.3, 0.3)
    t = (k + jitter) * period
    t = t[(t >= 0.0) & (t < total - 0.002)]
    keep = np.ones(t.size, dtype=bool)
    i = 0
    longest = max(2, int(cond.dropout_max_s / period))
    while i < t.size:
        if rng.random() < cond.dropouts_per_s * period:
            run = int(rng.integers(2, longest + 1))
            keep[i : i + run] = False
            i += run + 1
        i += 1
    keep[:3] = True
    keep[-3:] = True
    return np.round(t[keep], 4)


def record(
    layout: Layout, script: Sequence[List], seed: int, cond: Conditions = REALISTIC
) -> Recording:
    """The glove recording of an operator performing ``script`` over ``layout``."""
    rng = np.random.default_rng([seed, 16])
    op = _Operator(layout, cond, rng)
    op.perform(script)
    tl = op.tl
    fine_pos = np.concatenate(tl.pos)
    fine_yaw = np.concatenate(tl.yaw)
    fine_fingers, hand_open, fist = _fingers(tl, rng)
    total = fine_yaw.size / FINE
    t = _sample_times(total, cond, rng)
    idx = np.clip(np.round(t * FINE).astype(int), 0, fine_yaw.size - 1)
    pos = fine_pos[idx] + _tremor(t, cond.tremor_mm, rng)
    dt = np.diff(t)
    share = cond.drift_share
    drift = np.empty((t.size, 3))
    for axis in range(3):
        tau = rng.uniform(0.5, 3.0)
        drift[:, axis] = _ou(t.size, dt, cond.tracker_mm * math.sqrt(share), tau, rng)
    truth = list(op.truth)
    slow = drift
    if cond.feedback == "visual":
        # The hand cancels what the operator sees of the drift, late and partly; the part
        # lands in the virtual scene where the residual left it.
        residual = drift - _correction(t, drift, np.random.default_rng([seed, 17]))
        truth = _virtual_truth(op, truth, t, residual)
        pos += residual
        slow = residual
    elif cond.feedback == "none":
        pos += drift
    else:
        raise ValueError(f"feedback must be one of {FEEDBACK}, not {cond.feedback!r}")
    pos += rng.normal(0.0, cond.tracker_mm * math.sqrt(1.0 - share), pos.shape)
    yaw = np.radians(fine_yaw[idx] + rng.normal(0.0, cond.rot_deg, t.size))
    tilt_x = np.radians(3.0 * np.sin(2 * np.pi * 0.2 * t + rng.uniform(0, 6.3)))
    tilt_y = np.radians(2.0 * np.sin(2 * np.pi * 0.13 * t + rng.uniform(0, 6.3)))
    quats = _quaternions(yaw, tilt_x, tilt_y)
    bias = np.stack([_ou(t.size, dt, 0.3 * cond.fingers_deg, 2.0, rng) for _ in range(10)], 1)
    fingers = fine_fingers[idx] + bias + rng.normal(0.0, cond.fingers_deg, (t.size, 10))
    header = {
        "format": "vrteach-glove/1",
        "rate_hz": cond.rate_hz,
        "device": "independent-sim",
        "calibration": {
            "open": [
                round(float(v), 1) for v in hand_open + rng.normal(0, cond.calibration_deg, 10)
            ],
            "closed": [round(float(v), 1) for v in fist + rng.normal(0, cond.calibration_deg, 10)],
        },
    }
    lines = [json.dumps(header)]
    for i in range(t.size):
        lines.append(
            json.dumps(
                {
                    "t": float(t[i]),
                    "pos": [round(float(v), 2) for v in pos[i]],
                    "rot": [round(float(v), 5) for v in quats[i]],
                    "fingers": [round(float(v), 1) for v in fingers[i]],
                }
            )
        )
    text = "\n".join(lines) + "\n"
    stream = read_glove_text(text, f"indep-{seed}.glove.jsonl")
    return Recording(text, stream, truth, op.regrasps, fine_pos, slow, tuple(op.moves))


def _correction(t: np.ndarray, drift: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """What a visually guided hand takes off the drift it sees: the drift ``delay`` s ago,
    through a first-order lag, times a gain below 1 (one operator's values)."""
    delay, lag, gain = rng.uniform(0.15, 0.25), rng.uniform(0.15, 0.3), rng.uniform(0.85, 1.0)
    seen = np.stack([np.interp(t - delay, t, drift[:, a]) for a in range(3)], 1)
    out = np.empty_like(drift)
    acc = gain * seen[0]
    out[0] = acc
    for i in range(1, t.size):
        acc = acc + (1.0 - math.exp(-(t[i] - t[i - 1]) / lag)) * (gain * seen[i] - acc)
        out[i] = acc
    return out


def _virtual_truth(
    op: _Operator, truth: list[List], t: np.ndarray, residual: np.ndarray
) -> list[List]:
    """The table placements where the virtual scene had the parts: the plan moved by the
    loop's residual between each (re)grasp and release, added up over a part's moves
    (a part snapped into a bore or onto a pole starts afresh)."""
    out = list(truth)
    shift: dict[Key, np.ndarray] = {}
    for index, key, grasped, released, kind, xy in op.moves:
        at = [np.interp([grasped, released], t, residual[:, a]) for a in (0, 1)]
        moved = np.array([at[0][1] - at[0][0], at[1][1] - at[1][0]])
        if kind == "snap":
            shift[key] = np.zeros(2)
            continue
        shift[key] = shift.get(key, np.zeros(2)) + moved
        if kind == "table":
            cmd = parse_command(truth[index])
            x, y = xy[0] + shift[key][0], xy[1] + shift[key][1]
            out[index] = replace(cmd, xy=(round(float(x), 1), round(float(y), 1))).to_form()
    return out


def _quaternions(yaw: np.ndarray, rx: np.ndarray, ry: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of yaw about z, then small tilts about x and y."""
    out = np.empty((yaw.size, 4))
    for i in range(yaw.size):
        cz, sz = math.cos(yaw[i] / 2), math.sin(yaw[i] / 2)
        cx, sx = math.cos(rx[i] / 2), math.sin(rx[i] / 2)
        cy, sy = math.cos(ry[i] / 2), math.sin(ry[i] / 2)
        # q = qz * qy * qx
        w = cz * cy * cx + sz * sy * sx
        x = cz * cy * sx - sz * sy * cx
        y = cz * sy * cx + sz * cy * sx
        z = sz * cy * cx - cz * sy * sx
        out[i] = (w, x, y, z)
    return out


# --- random tasks over random layouts ---------------------------------------------------

_BLOCKS = [(40.0, 40.0, 40.0), (40.0, 40.0, 30.0), (50.0, 40.0, 30.0), (100.0, 40.0, 30.0)]
_COLOURS = ["red", "green", "blue", "yellow", "orange", "purple", "white", "black"]


def random_task(seed: int) -> tuple[Layout, list[List]]:
    """A random layout (blocks, a peg and hole, rings and a pole) and a feasible random
    sequence of 3–6 pick-and-place moves over it."""
    rng = np.random.default_rng([seed, 61])
    # 100 mm apart: a 100 mm block placed 8 mm off its spot still clears its neighbours.
    spots = [(x, y) for x in (-250.0, -150.0, -50.0, 50.0, 150.0, 250.0) for y in (200, 310)]
    order = rng.permutation(len(spots))
    free = [spots[i] for i in order]
    colours = {k: list(rng.permutation(_COLOURS)) for k in ("block", "peg", "hole", "pole", "ring")}
    parts: list[str] = []
    kinds: dict[Key, str] = {}

    def add(kind: str, size: tuple[float, float, float], extra: str = "") -> Key:
        colour = str(colours[kind].pop())
        x, y = free.pop()
        sx, sy, sz = size
        parts.append(
            f"(part {kind} {colour} (position {x:g} {y:g} 0) (size {sx:g} {sy:g} {sz:g}){extra})"
        )
        kinds[(kind, colour)] = kind
        return (kind, colour)

    n_blocks = int(rng.integers(2, 5))
    blocks = [add("block", _BLOCKS[int(rng.integers(0, len(_BLOCKS)))]) for _ in range(n_blocks)]
    peg = hole = pole = None
    rings: list[Key] = []
    if rng.random() < 0.6:
        peg = add("peg", (20.0, 20.0, 60.0))
        hole = add("hole", (60.0, 60.0, 30.0), " (bore 22)")
    if rng.random() < 0.6 and len(free) >= 3:
        pole = add("pole", (20.0, 20.0, 120.0))
        rings = [
            add("ring", (50.0, 50.0, 10.0), " (inner 24)") for _ in range(int(rng.integers(1, 3)))
        ]
    text = (
        f"(deflayout random-{seed} (table (size 600 400)) (gripper (position 0 150 200) "
        "(opening 60) (finger 10 20 40)) " + " ".join(parts) + ")"
    )
    layout = read_layouts(text)[0]
    # What rests on what, to keep the moves feasible.
    on: dict[Key, tuple[Key, ...]] = {k: () for k in kinds}
    size = {p.key: p.size for p in layout.parts}
    where = {p.key: (p.position[0], p.position[1]) for p in layout.parts}
    table_free = [s for s in spots if s not in where.values()]
    script: list[List] = []
    moves = int(rng.integers(3, 7))
    tasks: list[tuple[str, Key]] = []
    if peg and hole:
        tasks.append(("into", peg))
    tasks += [("ring", r) for r in rings]
    for _ in range(moves):
        tasks.append(("block", blocks[int(rng.integers(0, len(blocks)))]))
    rng.shuffle(tasks)  # type: ignore[arg-type]
    done: set[Key] = set()
    for what, part in tasks[:moves]:
        if part in done or any(part in v for v in on.values()):
            continue  # fixed in place, or something rests on it
        script.append(Command("pick_up", part).to_form())
        if what == "into":
            assert hole is not None
            script.append(Command("into", part, (hole,)).to_form())
            done.add(part)
        elif what == "ring":
            assert pole is not None
            script.append(Command("on", part, (pole,)).to_form())
            done.add(part)
        else:
            bases = [
                b
                for b in blocks
                if b != part
                and not any(b in v for v in on.values())
                and on.get(b) == ()
                and size[b][0] >= size[part][0]
                and size[b][1] >= size[part][1]
            ]
            old, was_on = where[part], on[part]
            if bases and rng.random() < 0.4:
                base = bases[int(rng.integers(0, len(bases)))]
                script.append(Command("on", part, (base,)).to_form())
                on[part] = (base,)
                where[part] = where[base]
            else:
                spot = table_free.pop(int(rng.integers(0, len(table_free))))
                xy = (spot[0] + float(rng.uniform(-8, 8)), spot[1] + float(rng.uniform(-8, 8)))
                script.append(Command("table", part, (), (round(xy[0]), round(xy[1]))).to_form())
                on[part] = ()
                where[part] = spot
            # A part that was on another part leaves that part's spot taken, not free.
            if on.get(part) == () and was_on == () and old not in table_free and old in spots:
                table_free.append(old)
    return layout, script
