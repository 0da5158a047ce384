"""WebXR hand joints → glove samples: the mapping, its validation, the page module, and a
round trip through the real recogniser and automaton.

The joint sets come from a small forward-kinematic hand model (below): a wrist pose and
ten flex angles in, 25 WebXR joint poses out, oriented as the WebXR Hand Input module
says (-Z along the bone towards the tips, -Y out of the palm).
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vrteach.workspace.handjoints as hj
from vrteach.teach.glove import (
    DEFAULT_CALIBRATION,
    FINGERS,
    GloveHeader,
    GloveStream,
    read_glove_text,
)
from vrteach.teach.recogniser import MotionParams, ThresholdParams, ThresholdRecogniser, closure
from vrteach.teach.session import load_case, recognise
from vrteach.workspace.handjoints import (
    DEFAULT_FRAME,
    JOINT_NAMES,
    REQUIRED_JOINTS,
    HandJointsError,
    JointPose,
    XRTableFrame,
    finger_angles,
    joints_from_json,
    sample_from_joints,
)

DATA = Path(__file__).parent / "data" / "workspace"
FIXTURE = DATA / "peg-in-hole.xrhands.json"
JS = Path(hj.__file__).parent / "static" / "xr-input.js"

# --- a forward-kinematic hand ------------------------------------------------------------

# Right hand, in the wrist's WebXR frame: +x towards the little finger, +y out of the back
# of the hand, -z towards the fingers. Metres (an adult hand).
_FINGERS = {
    # metacarpal joint, proximal joint (the knuckle), phalanx lengths (proximal, …, to tip)
    "index": ((-0.020, 0.0, -0.025), (-0.032, 0.0, -0.090), (0.040, 0.024, 0.020)),
    "middle": ((-0.007, 0.0, -0.025), (-0.010, 0.0, -0.092), (0.044, 0.028, 0.021)),
    "ring": ((0.006, 0.0, -0.024), (0.012, 0.0, -0.086), (0.041, 0.026, 0.021)),
    "pinky": ((0.018, 0.0, -0.022), (0.032, 0.0, -0.076), (0.032, 0.019, 0.019)),
}
_THUMB = ((-0.020, -0.012, -0.018), (-0.55, -0.25, -0.80), (0.046, 0.032, 0.025))
"""Metacarpal joint, metacarpal direction, bone lengths (metacarpal, proximal, distal)."""
_THUMB_PALM = (0.6, -0.8, 0.0)
"""Where the thumb flexes to: across the palm."""

Angles = tuple[float, ...]
OPEN: Angles = (6.0, 4.0, 8.0, 10.0, 7.0, 9.0, 6.0, 11.0, 5.0, 12.0)
FIST: Angles = (48.0, 62.0, 86.0, 101.0, 88.0, 104.0, 87.0, 100.0, 84.0, 96.0)
PINCH: Angles = (32.0, 24.0, 38.0, 46.0, 12.0, 14.0, 10.0, 12.0, 9.0, 11.0)


def _unit(v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a)


def _turn(axis: Any, v: np.ndarray, deg: float) -> np.ndarray:
    """``v`` turned by ``deg`` about the unit ``axis`` (Rodrigues)."""
    k = _unit(axis)
    t = math.radians(deg)
    out: np.ndarray = (
        v * math.cos(t) + np.cross(k, v) * math.sin(t) + k * np.dot(k, v) * (1 - math.cos(t))
    )
    return out


def _quat_of(m: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix (columns: the frame's axes), w ≥ 0 (Shepperd)."""
    t = m[0, 0] + m[1, 1] + m[2, 2]
    i = int(np.argmax([t, m[0, 0], m[1, 1], m[2, 2]]))
    if i == 0:
        r = math.sqrt(1.0 + t)
        q = [r / 2, (m[2, 1] - m[1, 2]) / (2 * r), (m[0, 2] - m[2, 0]) / (2 * r)]
        q.append((m[1, 0] - m[0, 1]) / (2 * r))
    else:
        a, b, c = (i - 1, i % 3, (i + 1) % 3)
        r = math.sqrt(1.0 + m[a, a] - m[b, b] - m[c, c])
        v = [0.0, 0.0, 0.0]
        v[a] = r / 2
        v[b] = (m[b, a] + m[a, b]) / (2 * r)
        v[c] = (m[c, a] + m[a, c]) / (2 * r)
        q = [(m[c, b] - m[b, c]) / (2 * r), *v]
    out: np.ndarray = np.array(q) * (1 if q[0] >= 0 else -1)
    return out / np.linalg.norm(out)


def _matrix(q: Any) -> np.ndarray:
    """The rotation matrix of a unit (w, x, y, z) quaternion."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _axis_quat(axis: Any, deg: float) -> np.ndarray:
    a = _unit(axis)
    h = math.radians(deg) / 2
    return np.array([math.cos(h), *(a * math.sin(h))])


def _qmul(a: Any, b: Any) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _bone_frame(e: np.ndarray, a: np.ndarray) -> np.ndarray:
    """A joint's orientation: -Z along its bone ``e``, -Y to the palm side (``a × e``)."""
    y = np.cross(e, a)
    z = -e
    return np.column_stack([np.cross(y, z), y, z])


@dataclass(frozen=True)
class Hand:
    """A hand pose: flex angles (glove order), spread of the fingers, wrist pose in XR."""

    angles: Angles = OPEN
    spread: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """Abduction (degrees) of index … little at the MCP joint."""
    wrist: tuple[float, float, float] = (0.0, 1.0, -0.4)
    rotation: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """The wrist's orientation in XR, (w, x, y, z)."""
    handedness: str = "right"

    def local(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Joint positions and orientation matrices in the wrist's frame."""
        mirror = np.array([-1.0, 1.0, 1.0]) if self.handedness == "left" else np.ones(3)
        out: dict[str, tuple[np.ndarray, np.ndarray]] = {"wrist": (np.zeros(3), np.eye(3))}
        palm = np.array([0.0, -1.0, 0.0])
        base, direction, lengths = _THUMB
        e = _unit(np.array(direction) * mirror)
        a = _unit(np.cross(e, _unit(np.array(_THUMB_PALM) * mirror)))
        p = np.array(base) * mirror
        chain = [("thumb-metacarpal", 0.0), ("thumb-phalanx-proximal", self.angles[0])]
        chain += [("thumb-phalanx-distal", self.angles[1])]
        for (name, flex), length in zip(chain, lengths, strict=True):
            e = _turn(a, e, flex)
            out[name] = (p, _bone_frame(e, a))
            p = p + e * length
        out["thumb-tip"] = (p, _bone_frame(e, a))
        for k, (finger, (base, knuckle, lengths)) in enumerate(_FINGERS.items()):
            mcp, pip = self.angles[2 + 2 * k], self.angles[3 + 2 * k]
            dip = pip * 2 / 3  # the distal joint follows the middle one in a real finger
            b, kn = np.array(base) * mirror, np.array(knuckle) * mirror
            e = _unit(kn - b)
            a = _unit(np.cross(e, palm))
            out[f"{finger}-finger-metacarpal"] = (b, _bone_frame(e, a))
            spread = self.spread[k] * (1 if self.handedness == "right" else -1)
            e, a = _turn(palm, e, spread), _turn(palm, a, spread)
            p = kn
            names = ("phalanx-proximal", "phalanx-intermediate", "phalanx-distal")
            for name, flex, length in zip(names, (mcp, pip, dip), lengths, strict=True):
                e = _turn(a, e, flex)
                out[f"{finger}-finger-{name}"] = (p, _bone_frame(e, a))
                p = p + e * length
            out[f"{finger}-finger-tip"] = (p, _bone_frame(e, a))
        return out

    def poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Joint positions (XR metres) and orientations (w, x, y, z)."""
        r = _matrix(self.rotation)
        w = np.array(self.wrist)
        return {
            n: (w + r @ p, _quat_of(r @ m))
            for n, (p, m) in sorted(self.local().items(), key=lambda kv: JOINT_NAMES.index(kv[0]))
        }

    def joints(self) -> dict[str, JointPose]:
        """The hand as :func:`joints_from_json` gives it."""
        return joints_from_json(self.payload())

    def payload(self, digits: int | None = None) -> dict[str, Any]:
        """The page's JSON for this hand (``q`` as x, y, z, w)."""
        out: dict[str, Any] = {}
        for name, (p, q) in self.poses().items():
            pl = [float(v) for v in p]
            ql = [float(q[1]), float(q[2]), float(q[3]), float(q[0])]
            if digits is not None:
                pl, ql = [round(v, digits) for v in pl], [round(v, digits) for v in ql]
            out[name] = {"p": pl, "q": ql}
        return out


def _pinch_xr(hand: Hand) -> np.ndarray:
    poses = hand.poses()
    out: np.ndarray = (poses["thumb-tip"][0] + poses["index-finger-tip"][0]) / 2
    return out


# --- a demonstration: peg into hole, as joint frames ---------------------------------------

RATE = 60.0
TILT = _axis_quat((1.0, 0.0, 0.0), -35.0)
"""Fingers forward and 35° down, palm down: how a hand reaches for a part on a table."""


def _smooth(s: float) -> float:
    """Minimum-jerk profile 0 → 1."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10 - 15 * s + 6 * s * s)


def _wrist_for(
    target_mm: tuple[float, float, float], rotation: Any, frame: XRTableFrame, point: str
) -> Any:
    """The wrist position (XR) that puts the open hand's tool point at ``target_mm``."""
    hand = Hand(OPEN, wrist=(0.0, 0.0, 0.0), rotation=tuple(rotation))
    offset = np.array(hj.tool_point(hand.joints(), point))
    return np.array(frame.xr_point(target_mm)) - offset


# (seconds, the open hand's tool point in the teaching frame (mm), closure 0 open … 1 grasp):
# aimed as an operator aims the grip point, at the part's middle and over the hole.
PEG_IN_HOLE = (
    (0.0, (0.0, 150.0, 200.0), 0.0),
    (0.5, (0.0, 150.0, 200.0), 0.0),
    (1.5, (-80.0, 260.0, 120.0), 0.0),
    (1.8, (-80.0, 260.0, 120.0), 0.0),
    (2.4, (-80.0, 260.0, 40.0), 0.0),
    (2.8, (-80.0, 260.0, 40.0), 0.0),
    (3.1, (-80.0, 260.0, 40.0), 1.0),
    (3.5, (-80.0, 260.0, 40.0), 1.0),
    (4.1, (-80.0, 260.0, 140.0), 1.0),
    (5.1, (80.0, 300.0, 140.0), 1.0),
    (5.7, (80.0, 300.0, 75.0), 1.0),
    (6.0, (80.0, 300.0, 75.0), 1.0),
    (6.3, (80.0, 300.0, 75.0), 0.0),
    (6.7, (80.0, 300.0, 75.0), 0.0),
    (7.3, (80.0, 300.0, 180.0), 0.0),
    (8.0, (80.0, 300.0, 180.0), 0.0),
)


def _shifted(keys: Any, after: float, by: tuple[float, float, float]) -> Any:
    return tuple(
        (t, tuple(v + d for v, d in zip(p, by, strict=True)) if t > after else p, c)
        for t, p, c in keys
    )


PEG_IN_HOLE_PINCH = _shifted(PEG_IN_HOLE, 4.5, (-7.0, 15.0, -5.0))
"""The same, aimed with the pinch point: the pinch point slides ~76 mm towards the palm as
the hand closes, so the grasped peg hangs off it and the operator (watching the peg)
places the hand 7 mm left, 15 mm further and 5 mm lower to get the peg over the bore."""


def demonstration(
    keys: tuple[tuple[float, tuple[float, float, float], float], ...] = PEG_IN_HOLE_PINCH,
    frame: XRTableFrame = DEFAULT_FRAME,
    rotation: Any = TILT,
    point: str = "pinch",
) -> list[tuple[float, Hand]]:
    """Hands at ``RATE`` Hz along the key frames; the wrist stays put while the hand closes
    or opens (so the pinch point moves with the fingers, as a real hand's does)."""
    out: list[tuple[float, Hand]] = []
    n = round(keys[-1][0] * RATE)
    for i in range(n + 1):
        t = i / RATE
        k = max(j for j in range(len(keys)) if keys[j][0] <= t + 1e-9)
        k = min(k, len(keys) - 2)
        (t0, p0, c0), (t1, p1, c1) = keys[k], keys[k + 1]
        s = _smooth((t - t0) / (t1 - t0))
        pinch = tuple(a + (b - a) * s for a, b in zip(p0, p1, strict=True))
        c = c0 + (c1 - c0) * s
        angles = tuple(o + (f - o) * c for o, f in zip(OPEN, FIST, strict=True))
        wrist = _wrist_for(pinch, rotation, frame, point)  # type: ignore[arg-type]
        out.append((t, Hand(angles, wrist=tuple(wrist), rotation=tuple(rotation))))
    return out


def stream_of(samples: list[Any], rate: float = RATE) -> GloveStream:
    """The samples as a ``vrteach-glove/1`` stream at ``rate`` Hz, written and read back."""
    header = GloveHeader(rate, "webxr-hands")
    text = GloveStream.from_samples(header, samples).to_jsonl()
    return read_glove_text(text, "<xr>")


# --- the recorded-style fixture -------------------------------------------------------------

FIXTURE_RATE = 30.0
FIXTURE_SEED = 15
FIXTURE_FILE_SEED = 22
"""Chosen among seeds 16 … 39 because its grasp holds every case: lost hands, frames
lacking needed joints, and a frame lacking only a tip the mapping does not use."""
FIXTURE_WINDOW = (2.2, 3.7)
"""The fixture holds the grasp (seconds of the demonstration): small enough to read."""


def noisy_frames(
    seed: int = FIXTURE_SEED,
    rate: float = FIXTURE_RATE,
    point: str = "grip",
    *,
    drop: float = 0.04,
    lose: float = 0.01,
) -> list[dict[str, Any]]:
    """The peg-in-hole demonstration as a headset would report it, aimed with ``point``:
    the whole hand wanders (σ 5 mm, smoothed over 0.25 s like a tracker's filter), each
    joint jitters (σ 1 mm), the wrist turns by σ 1°; a share ``drop`` of the frames lose
    one to three joints and ``lose`` lose the hand; positions rounded to 0.1 mm and
    orientations to 1e-3, as a page might send them."""
    rng = np.random.default_rng(seed)
    step = round(RATE / rate)
    demo = demonstration(PEG_IN_HOLE if point == "grip" else PEG_IN_HOLE_PINCH, point=point)
    demo = demo[::step]
    n = len(demo)
    alpha = 1.0 - math.exp(-1.0 / (rate * 0.25))
    wander = np.zeros((n, 3))
    state = rng.normal(0.0, 0.005, 3)
    # A first-order filter of white noise, scaled to keep σ at 5 mm.
    gain = math.sqrt((2.0 - alpha) / alpha)
    for i in range(n):
        state = state + alpha * (rng.normal(0.0, 0.005 * gain, 3) - state)
        wander[i] = state
    out: list[dict[str, Any]] = []
    for i, (t, hand) in enumerate(demo):
        if rng.random() < lose:
            continue  # the hand is lost for this frame: the page sends nothing
        turn = _axis_quat(rng.normal(0.0, 1.0, 3), float(rng.normal(0.0, 1.0)))
        moved = Hand(
            hand.angles,
            wrist=tuple(np.array(hand.wrist) + wander[i]),
            rotation=tuple(_qmul(turn, hand.rotation)),
        )
        joints: dict[str, Any] = {}
        for name, (p, q) in moved.poses().items():
            p = p + rng.normal(0.0, 0.001, 3)
            joints[name] = {
                "p": [round(float(v), 4) + 0.0 for v in p],
                "q": [round(float(v), 3) + 0.0 for v in (q[1], q[2], q[3], q[0])],
            }
        if rng.random() < drop:
            for k in rng.choice(len(JOINT_NAMES), int(rng.integers(1, 4)), replace=False):
                del joints[JOINT_NAMES[int(k)]]
        out.append({"t": round(t, 4), "handedness": "right", "joints": joints})
    return out


def fixture_frames() -> list[dict[str, Any]]:
    """The fixture's frames: the grasp, with joints dropped more often than usual (12 %)
    so that the few frames hold every case."""
    lo, hi = FIXTURE_WINDOW
    frames = noisy_frames(FIXTURE_FILE_SEED, drop=0.12, lose=0.04)
    return [f for f in frames if lo <= f["t"] <= hi]


def fixture_text(frames: list[dict[str, Any]]) -> str:
    """The fixture file: a header object, then one frame a line (readable diffs)."""
    head = {"format": "vrteach-xrhands-test/1", "rate_hz": FIXTURE_RATE, "seed": FIXTURE_FILE_SEED}
    head["layout"] = "peg-in-hole-teach"
    head["note"] = "generated by tests/test_workspace_handjoints.py (run it to regenerate)"
    lines = [json.dumps(f, separators=(",", ":")) for f in frames]
    return json.dumps(head)[:-1] + ', "frames": [\n' + ",\n".join(lines) + "\n]}\n"


def samples_of(frames: list[dict[str, Any]], point: str = "pinch") -> tuple[list[Any], list[str]]:
    """Samples from page frames, skipping (and listing) those the mapping refuses."""
    samples, skipped = [], []
    for f in frames:
        try:
            samples.append(sample_from_joints(joints_from_json(f["joints"]), f["t"], point=point))
        except HandJointsError as exc:
            skipped.append(f"{f['t']:g} {exc.code}: {exc.message}")
    return samples, skipped


# --- the joint names ----------------------------------------------------------------------


def test_joint_names_are_webxrs_25_in_spec_order() -> None:
    fingers = ("index", "middle", "ring", "pinky")
    parts = ("metacarpal", "phalanx-proximal", "phalanx-intermediate", "phalanx-distal", "tip")
    expected = ["wrist", "thumb-metacarpal", "thumb-phalanx-proximal", "thumb-phalanx-distal"]
    expected += ["thumb-tip"] + [f"{f}-finger-{p}" for f in fingers for p in parts]
    assert list(JOINT_NAMES) == expected
    assert len(set(JOINT_NAMES)) == 25
    unused = {"middle-finger-tip", "ring-finger-tip", "pinky-finger-tip"}
    assert list(REQUIRED_JOINTS) == [n for n in JOINT_NAMES if n not in unused]
    assert len(hj.ANGLE_BONES) == len(FINGERS) == 10


# --- angles of constructed hands -------------------------------------------------------------


@pytest.mark.parametrize("angles", [OPEN, FIST, PINCH], ids=["open", "fist", "pinch"])
@pytest.mark.parametrize("handedness", ["right", "left"])
def test_constructed_hands_give_their_angles(angles: Angles, handedness: str) -> None:
    got = finger_angles(Hand(angles, handedness=handedness).joints())
    assert got == pytest.approx(angles, abs=1e-9)


@pytest.mark.parametrize("sensor", range(10), ids=list(FINGERS))
def test_each_sensor_bent_alone_moves_only_itself(sensor: int) -> None:
    angles = list(OPEN)
    angles[sensor] = 70.0
    got = finger_angles(Hand(tuple(angles)).joints())
    assert got == pytest.approx(angles, abs=1e-9)


def test_a_spread_finger_adds_its_spread_to_the_mcp_angle() -> None:
    hand = Hand((0.0,) * 10, spread=(15.0, 0.0, -10.0, 0.0))
    got = finger_angles(hand.joints())
    assert got[2] == pytest.approx(15.0, abs=1e-9)
    assert got[6] == pytest.approx(10.0, abs=1e-9)
    bent = finger_angles(Hand((0.0, 0.0, 40.0, 0.0, *(0.0,) * 6), spread=(15.0, 0, 0, 0)).joints())
    cos = math.cos(math.radians(40.0)) * math.cos(math.radians(15.0))
    assert bent[2] == pytest.approx(math.degrees(math.acos(cos)), abs=1e-9)
    assert bent[3] == pytest.approx(0.0, abs=1e-9)


PINNED_CLOSURES = (-0.003, 1.1582, 0.191)
"""(mean angle - 8°) / 67°: the default calibration is 8° open, 75° closed."""


def test_open_hand_fist_and_pinch_fall_where_the_default_recogniser_expects() -> None:
    params = ThresholdParams()
    shapes = {"open": OPEN, "fist": FIST, "pinch": PINCH}
    c = {
        k: float(closure(np.array([finger_angles(Hand(a).joints())]), DEFAULT_CALIBRATION)[0])
        for k, a in shapes.items()
    }
    assert c["open"] < 0.0 < params.open_at
    assert c["fist"] > 1.0 > params.close_at
    # A pinch is a fine-motion hand shape, not a grasp: it stays below the open threshold.
    assert c["pinch"] < params.open_at
    assert (round(c["open"], 4), round(c["fist"], 4), round(c["pinch"], 4)) == PINNED_CLOSURES


def test_the_pinch_point_slides_as_the_hand_closes_and_the_grip_point_does_not() -> None:
    open_hand, fist = Hand(OPEN).joints(), Hand(FIST).joints()

    def moved(point: str) -> float:
        a = np.array(hj.tool_point(open_hand, point))
        b = np.array(hj.tool_point(fist, point))
        return float(np.linalg.norm(a - b) * 1000)

    assert moved("pinch") == pytest.approx(75.79, abs=0.01)
    assert moved("grip") == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(HandJointsError, match="unknown tool point 'palm'"):
        hj.tool_point(open_hand, "palm")


# --- properties ----------------------------------------------------------------------------

unit_quats = st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(v * v for v in q) > 0.1)
angle_sets = st.tuples(*[st.floats(0.0, 110.0)] * 10)
places = st.tuples(st.floats(-2, 2), st.floats(0, 2.5), st.floats(-2, 2))


@settings(max_examples=60, deadline=None)
@given(angles=angle_sets, q=unit_quats, where=places)
def test_finger_angles_do_not_change_under_rigid_motion(
    angles: Angles, q: tuple[float, ...], where: tuple[float, float, float]
) -> None:
    rotation = tuple(np.array(q) / np.linalg.norm(q))
    moved = Hand(angles, wrist=where, rotation=rotation)  # type: ignore[arg-type]
    got = finger_angles(moved.joints())
    assert got == pytest.approx(angles, abs=1e-6)
    sample = sample_from_joints(moved.joints(), 1.0)
    assert sample.pos == pytest.approx(DEFAULT_FRAME.point(tuple(_pinch_xr(moved))), abs=1e-6)
    assert math.isclose(sum(v * v for v in sample.rot), 1.0, abs_tol=1e-12)
    assert sample.rot[0] >= 0.0


points = st.tuples(*[st.floats(-1, 1)] * 3)


@settings(max_examples=100, deadline=None)
@given(u=points, v=points)
def test_bend_is_an_angle_in_0_180(u: tuple[float, ...], v: tuple[float, ...]) -> None:
    if np.linalg.norm(u) < 1e-3 or np.linalg.norm(v) < 1e-3:
        return
    a = hj.bend(u, v)  # type: ignore[arg-type]
    assert 0.0 <= a <= 180.0
    cos = np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v))
    assert a == pytest.approx(math.degrees(math.acos(max(-1.0, min(1.0, cos)))), abs=1e-5)
    assert hj.bend(u, u) == 0.0  # type: ignore[arg-type]
    assert hj.bend(u, tuple(-x for x in u)) == pytest.approx(180.0)  # type: ignore[arg-type]


@settings(max_examples=60, deadline=None)
@given(p=st.tuples(*[st.floats(-3000, 3000)] * 3), yaw=st.floats(-360, 360), o=places)
def test_table_frame_point_and_xr_point_are_inverse(
    p: tuple[float, float, float], yaw: float, o: tuple[float, float, float]
) -> None:
    frame = XRTableFrame(o, yaw)
    assert frame.point(frame.xr_point(p)) == pytest.approx(p, abs=1e-6)


# --- the table frame ------------------------------------------------------------------------


def test_default_frame_places_the_table_ahead_of_the_operator_at_table_height() -> None:
    f = DEFAULT_FRAME
    assert (f.origin, f.yaw) == ((0.0, 0.75, -0.2), 0.0)
    assert f.point((0.0, 0.75, -0.2)) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert f.point((0.1, 0.75, -0.2)) == pytest.approx((100.0, 0.0, 0.0), abs=1e-9)
    assert f.point((0.0, 0.75, -0.5)) == pytest.approx((0.0, 300.0, 0.0), abs=1e-9)
    assert f.point((0.0, 0.95, -0.2)) == pytest.approx((0.0, 0.0, 200.0), abs=1e-9)
    assert f.xr_point((-80.0, 260.0, 0.0)) == pytest.approx((-0.08, 0.75, -0.46), abs=1e-12)
    assert f.to_json() == {"origin": [0.0, 0.75, -0.2], "yaw": 0.0}


def test_a_turned_frame_turns_points_and_orientations() -> None:
    f = XRTableFrame((1.0, 0.8, 0.0), 90.0)
    # Turned 90° counter-clockwise: the table's +y points to XR's -x, its +x forward.
    assert f.point((0.9, 0.8, 0.0)) == pytest.approx((0.0, 100.0, 0.0), abs=1e-9)
    assert f.point((1.0, 0.8, -0.1)) == pytest.approx((100.0, 0.0, 0.0), abs=1e-9)
    # A hand pointing forward in XR points along the table's +x: yaw -90° in the table.
    rot = f.quaternion((0.0, 0.0, 0.0, 1.0))
    stream = GloveStream.from_samples(GloveHeader(), [hj.Sample(0.0, (0, 0, 0), rot, OPEN)])
    assert float(stream.yaw()[0]) == pytest.approx(-90.0, abs=1e-9)
    with pytest.raises(HandJointsError, match="must be finite numbers"):
        XRTableFrame((0.0, math.nan, 0.0))


@pytest.mark.parametrize(
    ("axis", "deg", "expected"),
    [
        ((0, 1, 0), 30.0, (math.cos(math.radians(15)), 0.0, 0.0, math.sin(math.radians(15)))),
        ((1, 0, 0), -90.0, (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)),
        ((0, 0, 1), 20.0, (math.cos(math.radians(10)), 0.0, -math.sin(math.radians(10)), 0.0)),
    ],
    ids=["turn-left", "point-down", "roll"],
)
def test_wrist_turns_map_onto_the_teaching_axes(
    axis: tuple[float, float, float], deg: float, expected: tuple[float, ...]
) -> None:
    # XR up (+y) is the table's +z, XR +x its +x, XR +z (backwards) its -y.
    q = _axis_quat(axis, deg)
    got = DEFAULT_FRAME.quaternion((float(q[1]), float(q[2]), float(q[3]), float(q[0])))
    assert got == pytest.approx(expected, abs=1e-12)


def test_sample_from_joints_reads_pose_and_time() -> None:
    hand = Hand(PINCH, wrist=(0.05, 0.95, -0.45), rotation=tuple(_axis_quat((0, 1, 0), 30.0)))
    s = sample_from_joints(hand.joints(), 2.5)
    assert s.t == 2.5
    assert s.fingers == pytest.approx(PINCH, abs=1e-9)
    assert s.pos == pytest.approx(DEFAULT_FRAME.point(tuple(_pinch_xr(hand))), abs=1e-9)
    half = math.radians(15.0)
    assert s.rot == pytest.approx((math.cos(half), 0.0, 0.0, math.sin(half)), abs=1e-9)
    assert sample_from_joints(hand.joints(), 2.5) == s  # pure: same in, same out
    grip = sample_from_joints(hand.joints(), 2.5, point="grip")
    assert grip.fingers == s.fingers and grip.rot == s.rot and grip.pos != s.pos


# --- validation ------------------------------------------------------------------------------


def _payload() -> dict[str, Any]:
    return Hand(OPEN).payload()


def _broken(edit: Any) -> dict[str, Any]:
    p = _payload()
    edit(p)
    return p


ERRORS = [
    (
        lambda p: None,
        "[]",
        "xr/not-an-object",
        'the hand joints must be a JSON object {joint name: {"p": [x, y, z], "q": [x, y, z, w]}}',
        "send the 'joints' of one hand, keyed by WebXR joint name",
    ),
    (
        lambda p: p.__setitem__("index-tip", p.pop("index-finger-tip")),
        None,
        "xr/unknown-joint",
        "unknown hand joint 'index-tip'",
        "did you mean 'index-finger-tip'? joint names are WebXR's XRHandJoint names: "
        "wrist, thumb-metacarpal, …",
    ),
    (
        lambda p: p.__setitem__("palm", p["wrist"]),
        None,
        "xr/unknown-joint",
        "unknown hand joint 'palm'",
        "joint names are WebXR's XRHandJoint names: wrist, thumb-metacarpal, …",
    ),
    (
        lambda p: p.__setitem__("wrist", [0, 1, 0]),
        None,
        "xr/joint-shape",
        'hand joint \'wrist\' must be an object {"p": [x, y, z], "q": [x, y, z, w]}',
        'send each joint as {"p": [x, y, z], "q": [x, y, z, w]}',
    ),
    (
        lambda p: p["wrist"].pop("q"),
        None,
        "xr/joint-shape",
        "hand joint 'wrist' has no 'q'",
        'send each joint as {"p": [x, y, z], "q": [x, y, z, w]}',
    ),
    (
        lambda p: p["thumb-tip"].__setitem__("v", [0, 0, 0]),
        None,
        "xr/joint-shape",
        "hand joint 'thumb-tip': unknown field 'v'",
        "a joint has 'p' (metres), 'q' (x, y, z, w) and optionally 'r' (radius, metres)",
    ),
    (
        lambda p: p["thumb-tip"].__setitem__("p", [0, 1]),
        None,
        "xr/joint-shape",
        "hand joint 'thumb-tip': 'p' must be a list of 3 numbers [x, y, z]",
        'send each joint as {"p": [x, y, z], "q": [x, y, z, w]}',
    ),
    (
        lambda p: p["thumb-tip"].__setitem__("q", [0, 0, True, 1]),
        None,
        "xr/joint-shape",
        "hand joint 'thumb-tip': 'q' must be a list of 4 numbers [x, y, z, w]",
        'send each joint as {"p": [x, y, z], "q": [x, y, z, w]}',
    ),
    (
        lambda p: p["ring-finger-tip"]["p"].__setitem__(1, math.nan),
        None,
        "xr/not-finite",
        "hand joint 'ring-finger-tip': 'p' holds NaN or infinity",
        "send only the joints whose pose WebXR reports (getJointPose gave a pose)",
    ),
    (
        lambda p: p["wrist"].__setitem__("q", [0, 0, 0, math.inf]),
        None,
        "xr/not-finite",
        "hand joint 'wrist': 'q' holds NaN or infinity",
        "send only the joints whose pose WebXR reports (getJointPose gave a pose)",
    ),
    (
        lambda p: p["wrist"].__setitem__("q", [0, 0, 0, 0.5]),
        None,
        "xr/quaternion",
        "hand joint 'wrist': 'q' is not a unit quaternion (length 0.500)",
        "send the pose's orientation as WebXR gives it, [x, y, z, w]",
    ),
    (
        lambda p: p["wrist"].__setitem__("r", -0.01),
        None,
        "xr/joint-shape",
        "hand joint 'wrist': 'r' must be a positive number (metres)",
        "send the XRJointPose's radius, or leave 'r' out",
    ),
    (
        lambda p: p.pop("wrist"),
        None,
        "xr/missing-joint",
        "the hand lacks joint 'wrist'",
        "the tracker lost part of the hand: skip this frame",
    ),
    (
        lambda p: [p.pop(n) for n in ("index-finger-tip", "thumb-tip", "ring-finger-tip")],
        None,
        "xr/missing-joint",
        "the hand lacks joint 'thumb-tip' (and 1 more)",
        "the tracker lost part of the hand: skip this frame",
    ),
]


@pytest.mark.parametrize(("edit", "raw", "code", "message", "hint"), ERRORS)
def test_validation_errors_say_what_where_and_what_to_do(
    edit: Any, raw: str | None, code: str, message: str, hint: str
) -> None:
    obj = json.loads(raw) if raw is not None else _broken(edit)
    with pytest.raises(HandJointsError) as info:
        joints_from_json(obj)
    err = info.value
    assert (err.code, err.message, err.hint) == (code, message, hint)
    assert err.render() == f"{message}\nhint: {hint}"
    assert isinstance(err, hj.TeachError)


def test_valid_payloads_are_read_whole_in_webxr_order() -> None:
    p = _payload()
    p["wrist"]["r"] = 0.02
    p["wrist"]["q"] = [0.0, 0.0, 0.0, 1.004]  # within the tolerance of a rounded payload
    reordered = dict(reversed(list(p.items())))
    joints = joints_from_json(reordered)
    assert list(joints) == list(JOINT_NAMES)
    assert joints["wrist"] == JointPose(tuple(p["wrist"]["p"]), (0.0, 0.0, 0.0, 1.004), 0.02)
    assert joints["thumb-tip"].radius is None
    assert sample_from_joints(joints, 0.0).rot == (1.0, 0.0, 0.0, 0.0)


def test_a_hand_without_the_unused_tips_still_maps() -> None:
    p = _payload()
    for n in ("middle-finger-tip", "ring-finger-tip", "pinky-finger-tip"):
        del p[n]
    joints = joints_from_json(p)
    assert hj.missing_joints(joints) == []
    assert sample_from_joints(joints, 0.0) == sample_from_joints(Hand(OPEN).joints(), 0.0)


def test_mapping_a_hand_with_a_missing_joint_raises_so_the_frame_is_skipped() -> None:
    joints = dict(Hand(OPEN).joints())
    del joints["middle-finger-phalanx-distal"]
    with pytest.raises(HandJointsError) as info:
        sample_from_joints(joints, 0.0)
    assert info.value.code == "xr/missing-joint"
    assert info.value.message == "the hand lacks joint 'middle-finger-phalanx-distal'"


def test_coinciding_joints_are_a_glitch_not_an_angle() -> None:
    joints = dict(Hand(OPEN).joints())
    joints["ring-finger-phalanx-intermediate"] = joints["ring-finger-phalanx-proximal"]
    with pytest.raises(HandJointsError) as info:
        finger_angles(joints)
    assert (info.value.code, info.value.message) == (
        "xr/degenerate-bone",
        "hand joints 'ring-finger-phalanx-proximal' and 'ring-finger-phalanx-intermediate' "
        "coincide (a bone shorter than 0.1 mm)",
    )
    assert info.value.hint == "a tracking glitch: skip this frame"


# --- round trips through the recogniser and the automaton ------------------------------------

PEG_COMMANDS = ["(pick_up PEG GREEN)", "(put PEG GREEN into HOLE RED)"]


def test_a_tracked_demonstration_is_recognised_as_peg_into_hole() -> None:
    frames = [{"t": t, "joints": h.payload()} for t, h in demonstration()]
    samples, skipped = samples_of(frames)
    assert skipped == []
    stream = stream_of(samples)
    assert len(stream) == 481
    result = recognise(stream, load_case("peg-in-hole").layout)
    assert result.texts() == PEG_COMMANDS
    assert result.complete
    symbols = [f"{e.symbol}{'-' + e.detail if e.detail else ''}" for e in result.events]
    # Closing and opening slide the pinch point (the wrist is still), hence the
    # movements around both.
    assert symbols == [
        "moving-start", "moving-stop",            # to above the peg
        "moving-start", "moving-stop",            # down to it
        "moving-start", "close", "moving-stop",   # the fingers close round it
        "moving-start", "moving-stop",            # lift
        "moving-start", "moving-stop",            # carry over the hole
        "moving-start", "moving-stop",            # lower
        "moving-start", "open", "moving-stop",    # let go
        "moving-start", "moving-stop",            # withdraw
    ]  # fmt: skip
    grasp = next(e for e in result.events if e.symbol == "close")
    assert (round(grasp.t, 4), grasp.index) == (2.9667, 178)


def test_a_grip_point_demonstration_aims_at_the_parts_themselves() -> None:
    demo = demonstration(PEG_IN_HOLE, point="grip")
    samples, _ = samples_of([{"t": t, "joints": h.payload()} for t, h in demo], "grip")
    result = recognise(stream_of(samples), load_case("peg-in-hole").layout)
    assert result.texts() == PEG_COMMANDS
    close = next(e for e in result.events if e.symbol == "close")
    # The grip point does not move while the hand closes: the grasp is where it aimed.
    assert close.pos == pytest.approx((-80.0, 260.0, 40.0), abs=0.01)


def test_the_same_hands_anywhere_in_the_room_give_the_same_stream() -> None:
    frame = XRTableFrame((1.5, 0.9, 2.0), 135.0)
    turn = _axis_quat((0.0, 1.0, 0.0), 135.0)  # the operator faces the turned table
    here = [sample_from_joints(h.joints(), t) for t, h in demonstration()[::20]]
    there = [
        sample_from_joints(h.joints(), t, frame)
        for t, h in demonstration(frame=frame, rotation=_qmul(turn, TILT))[::20]
    ]
    for a, b in zip(here, there, strict=True):
        assert b.pos == pytest.approx(a.pos, abs=1e-6)
        assert b.fingers == pytest.approx(a.fingers, abs=1e-6)
    # The hand turned with the table, so its yaw in the table frame is the same.
    yaws = [GloveStream.from_samples(GloveHeader(), s).yaw() for s in (here, there)]
    assert yaws[0] == pytest.approx(yaws[1], abs=1e-6)


# --- the recorded-style fixture and a noisy demonstration -------------------------------------


def test_the_fixture_is_what_the_generator_makes() -> None:
    assert FIXTURE.read_text(encoding="utf-8") == fixture_text(fixture_frames())


def test_fixture_frames_lacking_needed_joints_are_skipped_and_the_rest_map() -> None:
    frames = json.loads(FIXTURE.read_text(encoding="utf-8"))["frames"]
    assert len(frames) == 44  # of 46 at 30 Hz: the tracker lost the hand twice
    samples, skipped = samples_of(frames, "grip")
    assert skipped == [
        "2.8 xr/missing-joint: the hand lacks joint 'thumb-tip' (and 2 more)",
        "2.8333 xr/missing-joint: the hand lacks joint 'wrist'",
        "3.2 xr/missing-joint: the hand lacks joint 'ring-finger-metacarpal'",
        "3.4 xr/missing-joint: the hand lacks joint 'thumb-phalanx-distal' (and 2 more)",
        "3.5 xr/missing-joint: the hand lacks joint 'thumb-phalanx-proximal' (and 2 more)",
    ]
    # A frame lacking only a tip the mapping does not read is kept.
    tipless = next(f for f in frames if f["t"] == 2.4333)
    assert sorted(set(JOINT_NAMES) - set(tipless["joints"])) == ["pinky-finger-tip"]
    assert 2.4333 in [s.t for s in samples]
    assert len(samples) == 39


def test_fixture_angles_follow_the_true_hand_within_tracking_noise() -> None:
    frames = json.loads(FIXTURE.read_text(encoding="utf-8"))["frames"]
    samples, _ = samples_of(frames, "grip")
    truth = {round(t, 4): h.angles for t, h in demonstration(PEG_IN_HOLE, point="grip")}
    err = np.array([np.subtract(s.fingers, truth[s.t]) for s in samples])
    # 1 mm of joint jitter on 20 … 45 mm bones: a few degrees, now and then over ten.
    assert round(float(np.sqrt((err**2).mean())), 2) == 3.59
    assert round(float(np.abs(err).max()), 2) == 14.34
    closures = closure(np.array([s.fingers for s in samples]), DEFAULT_CALIBRATION)
    assert float(closures[0]) < 0.1 and float(closures[-1]) > 1.0


def test_fixture_grasp_is_recognised() -> None:
    frames = json.loads(FIXTURE.read_text(encoding="utf-8"))["frames"]
    samples, _ = samples_of(frames, "grip")
    result = recognise(stream_of(samples, FIXTURE_RATE), load_case("peg-in-hole").layout)
    assert result.texts() == ["(pick_up PEG GREEN)"]
    assert [(str(e.symbol), e.detail, round(e.t, 4)) for e in result.events] == [
        ("moving", "start", 2.2333),
        ("close", "", 2.9667),
        ("moving", "stop", 3.4333),
        ("moving", "start", 3.5667),
    ]


def test_a_noisy_tracked_demonstration_gives_the_same_commands() -> None:
    frames = noisy_frames()
    samples, skipped = samples_of(frames, "grip")
    assert (len(frames), len(samples), len(skipped)) == (239, 229, 10)
    result = recognise(stream_of(samples, FIXTURE_RATE), load_case("peg-in-hole").layout)
    assert result.texts() == PEG_COMMANDS
    # 5 mm of wander is faster than the default "at rest" speed (30 mm/s): the hand seems
    # to move from the start and never to rest, yet close and open carry the task.
    assert [(str(e.symbol), e.detail, round(e.t, 4)) for e in result.events] == [
        ("moving", "start", 0.0333),
        ("close", "", 2.9667),
        ("open", "", 6.2),
    ]
    # Thresholds above the jitter (150 / 75 mm/s) see the movements a still tracker shows.
    clean, _ = samples_of(
        [{"t": t, "joints": h.payload()} for t, h in demonstration(PEG_IN_HOLE, point="grip")],
        "grip",
    )
    rec = ThresholdRecogniser(ThresholdParams(motion=MotionParams(150.0, 75.0)))
    layout = load_case("peg-in-hole").layout
    noisy = recognise(stream_of(samples, FIXTURE_RATE), layout, recogniser=rec)
    still = recognise(stream_of(clean[::2], FIXTURE_RATE), layout)
    assert noisy.texts() == still.texts() == PEG_COMMANDS
    assert [(e.symbol, e.detail) for e in noisy.events] == [
        (e.symbol, e.detail) for e in still.events
    ]
    assert len(noisy.events) == 14


# --- the page module ---------------------------------------------------------------------------


def test_the_page_module_exports_the_interface_and_the_same_joint_names() -> None:
    text = JS.read_text(encoding="utf-8")
    exported = re.findall(r"^export (?:async )?(?:function|const) (\w+)", text, re.M)
    assert exported == ["JOINT_NAMES", "xrSupported", "startXRHands"]
    block = re.search(r"JOINT_NAMES = Object\.freeze\(\[(.*?)\]\)", text, re.S)
    assert block is not None
    assert tuple(re.findall(r'"([a-z-]+)"', block.group(1))) == JOINT_NAMES
    assert "import " not in text  # three.js comes through the renderer argument
    assert '"hand-tracking"' in text and '"immersive-vr"' in text


NODE_DRIVER = r"""
const calls = [];
const listeners = {};
let ended = 0, frameCallbacks = [], cancelled = [], handles = 0;
const pose = (i) => ({ transform: {
  position: { x: i, y: 1 + i / 100, z: -0.5 },
  orientation: { x: 0, y: 0, z: 0, w: 1 } } });
const hand = (known) => ({ get: (name) => ({ jointName: name, known: known(name) }) });
const session = {
  inputSources: [
    { handedness: "left", hand: hand(() => true) },
    { handedness: "right", hand: null },
    { handedness: "right", hand: hand((n) => n !== "wrist") },
    { handedness: "none", hand: hand(() => false) },
  ],
  requestAnimationFrame(cb) { frameCallbacks.push(cb); return ++handles; },
  cancelAnimationFrame(h) { cancelled.push(h); },
  addEventListener(type, cb) { listeners[type] = cb; },
  removeEventListener(type, cb) { if (listeners[type] === cb) delete listeners[type]; },
  end() { ended += 1; if (listeners.end) listeners.end(); return Promise.resolve(); },
};
let requested = null;
globalThis.navigator = { xr: {
  isSessionSupported: async (mode) => mode === "immersive-vr",
  requestSession: async (mode, init) => { requested = { mode, init }; return session; },
} };
const space = { name: "space" };
const renderer = { xr: {
  enabled: false, type: null, session: null,
  setReferenceSpaceType(t) { this.type = t; },
  async setSession(s) { this.session = s; },
  getReferenceSpace() { return this.session ? space : null; },
} };
const frame = { getJointPose(joint, base) {
  if (base !== space) throw new Error("wrong space");
  return joint.known ? pose(mod.JOINT_NAMES.indexOf(joint.jointName)) : null;
} };
const mod = await import(process.argv[2]);
const supported = await mod.xrSupported();
let endCalls = 0;
const stop = await mod.startXRHands(renderer, (h) => calls.push(h), { onEnd: () => endCalls++ });
frameCallbacks.shift()(1500, frame);
const afterOne = frameCallbacks.length;
stop();
stop();
for (const cb of frameCallbacks.splice(0)) cb(1516, frame);
delete globalThis.navigator.xr;
console.log(JSON.stringify({
  supported, unsupported: await mod.xrSupported(), requested, enabled: renderer.xr.enabled,
  type: renderer.xr.type, calls, afterOne, ended, endCalls, cancelled,
}));
"""


@pytest.mark.skipif(shutil.which("node") is None, reason="needs Node.js to run the page module")
def test_the_page_module_reports_known_joints_per_hand_and_stops(tmp_path: Path) -> None:
    module = tmp_path / "xr-input.mjs"
    module.write_text(JS.read_text(encoding="utf-8"), encoding="utf-8")
    driver = tmp_path / "driver.mjs"
    driver.write_text(NODE_DRIVER, encoding="utf-8")
    run = subprocess.run(
        ["node", str(driver), module.as_uri()], capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["supported"] is True and out["unsupported"] is False
    assert out["requested"] == {
        "mode": "immersive-vr",
        "init": {"requiredFeatures": ["hand-tracking"], "optionalFeatures": ["local-floor"]},
    }
    assert (out["enabled"], out["type"]) == (True, "local-floor")
    left, right = out["calls"]  # the hand-less source and the untracked hand send nothing
    assert (left["t"], left["handedness"], right["handedness"]) == (1.5, "left", "right")
    assert list(left["joints"]) == list(JOINT_NAMES)
    assert list(right["joints"]) == list(JOINT_NAMES[1:])
    assert left["joints"]["thumb-tip"] == {"p": [4, 1.04, -0.5], "q": [0, 0, 0, 1]}
    # stop() ends the session once, cancels the pending frame, and no report follows.
    assert (out["afterOne"], out["ended"], out["endCalls"], out["cancelled"]) == (1, 1, 1, [2])


# --- the documentation -------------------------------------------------------------------------

DOC = Path(__file__).resolve().parent.parent / "docs" / "workspace-xr.md"


def _doc_rows(first: str) -> list[list[str]]:
    """The rows of the doc's table whose header starts with ``first``."""
    text = DOC.read_text(encoding="utf-8")
    start = text.index(f"| {first} |")
    rows = []
    for line in text[start:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def test_the_docs_bone_table_is_the_mapping() -> None:
    rows = _doc_rows("sensor")
    assert [r[0] for r in rows] == list(FINGERS)
    for (sensor, first, second), (a, b, c) in zip(rows, hj.ANGLE_BONES, strict=True):
        assert (first, second) == (f"{a} → {b}", f"{b} → {c}"), sensor


def test_the_docs_worked_example_numbers_are_what_the_mapping_gives() -> None:
    text = DOC.read_text(encoding="utf-8")
    code = re.search(r"## Worked example.*?```python\n(.*?)```", text, re.S)
    assert code is not None
    namespace: dict[str, Any] = {"print": lambda *a: None}
    exec(compile(code.group(1), str(DOC), "exec"), namespace)
    sample = namespace["sample"]
    table = {r[0]: r[1] for r in _doc_rows("quantity")}
    for name, value in [
        ("index MCP", sample.fingers[2]),
        ("index PIP", sample.fingers[3]),
        ("thumb MCP", sample.fingers[0]),
        ("thumb IP", sample.fingers[1]),
        ("pos x (mm)", sample.pos[0]),
        ("pos y (mm)", sample.pos[1]),
        ("pos z (mm)", sample.pos[2]),
    ]:
        assert table[name] == f"{value:.1f}", name
    assert sample.rot == (1.0, 0.0, 0.0, 0.0) and table["rot"] == "(1, 0, 0, 0)"
    assert namespace["payload"].keys() == set(JOINT_NAMES)


if __name__ == "__main__":  # regenerate the fixture
    FIXTURE.write_text(fixture_text(fixture_frames()), encoding="utf-8")
