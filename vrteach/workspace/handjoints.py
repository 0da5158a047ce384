"""WebXR hand tracking → ``vrteach-glove/1`` samples: a pure mapping, no I/O.

The page (``static/xr-input.js``) sends, per XR frame and tracked hand, the
poses WebXR reports for the 25 joints of the WebXR Hand Input module::

    {"wrist": {"p": [x, y, z], "q": [x, y, z, w]}, "thumb-metacarpal": {...}, ...}

positions in metres in the XR reference space (y up, -z forward, as WebXR
gives them), orientations as WebXR's ``DOMPointReadOnly`` (x, y, z, w).
:func:`joints_from_json` validates such a payload; :func:`sample_from_joints`
turns a validated hand into one glove sample:

* ``fingers``: the ten flex angles of the glove format, each the angle (degrees,
  0 … 180) between two consecutive bones: MCP between the metacarpal and the
  proximal phalanx, PIP between the proximal and the intermediate phalanx; for
  the thumb, MCP between its metacarpal and proximal phalanx and IP between its
  proximal and distal phalanx (:data:`ANGLE_BONES`).
* ``pos``: the hand's tool point in mm in the teaching frame (:class:`XRTableFrame`):
  by default the point midway between the thumb tip and the index tip; with
  ``point="grip"`` a point in the palm that stays put while the fingers close
  (:func:`tool_point`).
* ``rot``: the wrist's orientation in the teaching frame, a unit quaternion
  (w, x, y, z) with w ≥ 0.

A frame that lacks one of :data:`REQUIRED_JOINTS` raises :class:`HandJointsError`
with code ``xr/missing-joint`` (WebXR reports a whole hand or none, but a page
may send a partial one); the caller skips that frame and the stream goes on
(the glove format's ``max_gap`` tells when too many frames went missing).
``docs/workspace-xr.md`` explains the mapping with a worked example.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from vrteach.teach.errors import TeachError
from vrteach.teach.glove import Sample

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

JOINT_NAMES: tuple[str, ...] = (
    "wrist",
    "thumb-metacarpal",
    "thumb-phalanx-proximal",
    "thumb-phalanx-distal",
    "thumb-tip",
    "index-finger-metacarpal",
    "index-finger-phalanx-proximal",
    "index-finger-phalanx-intermediate",
    "index-finger-phalanx-distal",
    "index-finger-tip",
    "middle-finger-metacarpal",
    "middle-finger-phalanx-proximal",
    "middle-finger-phalanx-intermediate",
    "middle-finger-phalanx-distal",
    "middle-finger-tip",
    "ring-finger-metacarpal",
    "ring-finger-phalanx-proximal",
    "ring-finger-phalanx-intermediate",
    "ring-finger-phalanx-distal",
    "ring-finger-tip",
    "pinky-finger-metacarpal",
    "pinky-finger-phalanx-proximal",
    "pinky-finger-phalanx-intermediate",
    "pinky-finger-phalanx-distal",
    "pinky-finger-tip",
)
"""The 25 ``XRHandJoint`` names, in the WebXR Hand Input module's order."""


def _finger(name: str) -> tuple[tuple[str, str, str], tuple[str, str, str]]:
    m, p, i, d = (
        f"{name}-finger-metacarpal",
        f"{name}-finger-phalanx-proximal",
        f"{name}-finger-phalanx-intermediate",
        f"{name}-finger-phalanx-distal",
    )
    return (m, p, i), (p, i, d)


ANGLE_BONES: tuple[tuple[str, str, str], ...] = (
    ("thumb-metacarpal", "thumb-phalanx-proximal", "thumb-phalanx-distal"),
    ("thumb-phalanx-proximal", "thumb-phalanx-distal", "thumb-tip"),
    *_finger("index"),
    *_finger("middle"),
    *_finger("ring"),
    *_finger("pinky"),
)
"""Per glove sensor (thumb MCP, thumb IP, index MCP, … little PIP): the joints
``(a, b, c)`` whose bones ``a → b`` and ``b → c`` make the angle."""

REQUIRED_JOINTS: tuple[str, ...] = tuple(
    n
    for n in JOINT_NAMES
    if n in {"wrist", "thumb-tip", "index-finger-tip"} or any(n in abc for abc in ANGLE_BONES)
)
"""The joints :func:`sample_from_joints` reads (all but the middle, ring and little tips)."""

QUATERNION_TOLERANCE = 0.01
"""Largest ``| |q| - 1 |`` accepted from the page (orientations are normalised)."""

MIN_BONE = 1e-4
"""Metres: two joints closer than this make no bone (a tracking glitch)."""


class HandJointsError(TeachError):
    """A hand-joint payload that breaks the format, or a hand the mapping cannot read."""


@dataclass(frozen=True, slots=True)
class JointPose:
    """One joint as WebXR reports it: metres in the XR reference space (y up), the
    orientation as (x, y, z, w), the joint's radius in metres when known."""

    position: Vec3
    orientation: Quat
    radius: float | None = None


def _qmul(a: Quat, b: Quat) -> Quat:
    """Hamilton product of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _rotate(q: Quat, v: Vec3) -> Vec3:
    """``v`` rotated by the unit (w, x, y, z) quaternion ``q``."""
    w, x, y, z = q
    # v + 2w (u × v) + 2 u × (u × v), u = (x, y, z): no normalisation, no trigonometry.
    cx, cy, cz = y * v[2] - z * v[1], z * v[0] - x * v[2], x * v[1] - y * v[0]
    dx, dy, dz = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx
    return (v[0] + 2 * (w * cx + dx), v[1] + 2 * (w * cy + dy), v[2] + 2 * (w * cz + dz))


_HALF = math.sqrt(0.5)
_XR_TO_TABLE: Quat = (_HALF, _HALF, 0.0, 0.0)
"""+90° about x: XR's (x, y up, -z forward) onto the table's (x, forward y, up z)."""


@dataclass(frozen=True)
class XRTableFrame:
    """Where the teaching frame (DESIGN §5: mm, x right, y away from the robot, z up,
    table top z = 0) lies in the XR reference space.

    ``origin`` is the teaching frame's (0, 0, 0) in XR metres; ``yaw`` (degrees)
    turns the table about the vertical, counter-clockwise seen from above: at 0 the
    table's +y is XR's forward (-z) and its +x is XR's +x; at 90 its +y points to
    XR's -x. The default suits a ``local-floor`` reference space (y = 0 on the
    floor, origin where the operator stood when the session began): the table
    top 0.75 m above the floor, its origin (the robot's base) 0.2 m in front of
    the operator, so the shipped layouts' parts (y 150 … 400 mm) lie 0.35 …
    0.6 m ahead, within reach, and left and right as the robot sees them.
    """

    origin: Vec3 = (0.0, 0.75, -0.2)
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (*self.origin, self.yaw)):
            raise HandJointsError(
                "the XR table frame's origin and yaw must be finite numbers",
                code="xr/frame",
            )

    @property
    def rotation(self) -> Quat:
        """The (w, x, y, z) quaternion taking XR directions to teaching-frame directions."""
        half = math.radians(self.yaw) / 2.0
        return _qmul((math.cos(half), 0.0, 0.0, -math.sin(half)), _XR_TO_TABLE)

    def point(self, p: Vec3) -> Vec3:
        """An XR point (metres) in the teaching frame (mm)."""
        d = (p[0] - self.origin[0], p[1] - self.origin[1], p[2] - self.origin[2])
        x, y, z = _rotate(self.rotation, d)
        return (x * 1000.0, y * 1000.0, z * 1000.0)

    def xr_point(self, p: Vec3) -> Vec3:
        """A teaching-frame point (mm) in the XR reference space (metres): the inverse
        of :meth:`point`, for placing the table in the XR scene."""
        w, x, y, z = self.rotation
        dx, dy, dz = _rotate((w, -x, -y, -z), (p[0] / 1000.0, p[1] / 1000.0, p[2] / 1000.0))
        return (dx + self.origin[0], dy + self.origin[1], dz + self.origin[2])

    def quaternion(self, q: Quat) -> Quat:
        """An XR orientation (x, y, z, w) as a teaching-frame unit quaternion (w, x, y, z)
        with w ≥ 0.

        The hand's own axes are renamed as the room's are at yaw 0 (x stays, -z becomes
        y, y becomes z), so the identity is a hand palm down with its fingers along
        the table's +y; a hand pointing along XR's forward has yaw ``-self.yaw``.
        """
        n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        local: Quat = (q[3] / n, q[0] / n, q[1] / n, q[2] / n)
        b = _XR_TO_TABLE
        # Room axes turned by the whole frame, the hand's own axes only renamed.
        w, x, y, z = _qmul(_qmul(self.rotation, local), (b[0], -b[1], -b[2], -b[3]))
        s = 1.0 if w >= 0.0 else -1.0
        m = math.sqrt(w * w + x * x + y * y + z * z)
        return (s * w / m + 0.0, s * x / m + 0.0, s * y / m + 0.0, s * z / m + 0.0)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping (what the page needs to place the table)."""
        return {"origin": list(self.origin), "yaw": self.yaw}


DEFAULT_FRAME = XRTableFrame()
"""The default placement of the table in a ``local-floor`` XR space (see :class:`XRTableFrame`)."""


# --- validation -------------------------------------------------------------------------

_SHAPE = '{"p": [x, y, z], "q": [x, y, z, w]}'


def _fail(message: str, code: str, hint: str) -> HandJointsError:
    return HandJointsError(message, code=code, hint=hint)


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numbers(name: str, obj: Mapping[str, Any], key: str, count: int) -> tuple[float, ...]:
    value = obj[key]
    what = "[x, y, z]" if key == "p" else "[x, y, z, w]"
    if not isinstance(value, list) or len(value) != count or not all(map(_is_number, value)):
        raise _fail(
            f"hand joint {name!r}: {key!r} must be a list of {count} numbers {what}",
            "xr/joint-shape",
            f"send each joint as {_SHAPE}",
        )
    out = tuple(float(v) for v in value)
    if not all(math.isfinite(v) for v in out):
        raise _fail(
            f"hand joint {name!r}: {key!r} holds NaN or infinity",
            "xr/not-finite",
            "send only the joints whose pose WebXR reports (getJointPose gave a pose)",
        )
    return out


def _joint(name: str, value: object) -> JointPose:
    if not isinstance(value, dict):
        raise _fail(
            f"hand joint {name!r} must be an object {_SHAPE}",
            "xr/joint-shape",
            f"send each joint as {_SHAPE}",
        )
    for key in value:
        if key not in ("p", "q", "r"):
            raise _fail(
                f"hand joint {name!r}: unknown field {key!r}",
                "xr/joint-shape",
                "a joint has 'p' (metres), 'q' (x, y, z, w) and optionally 'r' (radius, metres)",
            )
    for key in ("p", "q"):
        if key not in value:
            raise _fail(
                f"hand joint {name!r} has no {key!r}",
                "xr/joint-shape",
                f"send each joint as {_SHAPE}",
            )
    p = _numbers(name, value, "p", 3)
    q = _numbers(name, value, "q", 4)
    norm = math.sqrt(sum(v * v for v in q))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise _fail(
            f"hand joint {name!r}: 'q' is not a unit quaternion (length {norm:.3f})",
            "xr/quaternion",
            "send the pose's orientation as WebXR gives it, [x, y, z, w]",
        )
    radius: float | None = None
    if "r" in value:
        r = value["r"]
        if not _is_number(r) or not math.isfinite(float(r)) or float(r) <= 0.0:
            raise _fail(
                f"hand joint {name!r}: 'r' must be a positive number (metres)",
                "xr/joint-shape",
                "send the XRJointPose's radius, or leave 'r' out",
            )
        radius = float(r)
    return JointPose((p[0], p[1], p[2]), (q[0], q[1], q[2], q[3]), radius)


def missing_joints(joints: Mapping[str, object]) -> list[str]:
    """The :data:`REQUIRED_JOINTS` absent from ``joints``, in WebXR order."""
    return [n for n in REQUIRED_JOINTS if n not in joints]


def _check_complete(joints: Mapping[str, object]) -> None:
    missing = missing_joints(joints)
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise _fail(
            f"the hand lacks joint {missing[0]!r}{more}",
            "xr/missing-joint",
            "the tracker lost part of the hand: skip this frame",
        )


def joints_from_json(obj: object) -> dict[str, JointPose]:
    """The joints of one hand from the page's payload ``{name: {"p": …, "q": …}}``.

    Raises :class:`HandJointsError` for a payload that is not such a mapping, a
    joint name WebXR does not define, a joint without ``p`` or ``q``, numbers that
    are not finite, an orientation that is not a unit quaternion (within
    :data:`QUATERNION_TOLERANCE`), and a hand lacking one of :data:`REQUIRED_JOINTS`
    (code ``xr/missing-joint``: skip the frame).
    """
    if not isinstance(obj, dict):
        raise _fail(
            "the hand joints must be a JSON object {joint name: " + _SHAPE + "}",
            "xr/not-an-object",
            "send the 'joints' of one hand, keyed by WebXR joint name",
        )
    out: dict[str, JointPose] = {}
    for name, value in obj.items():
        if name not in JOINT_NAMES:
            close = difflib.get_close_matches(str(name), JOINT_NAMES, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise _fail(
                f"unknown hand joint {name!r}",
                "xr/unknown-joint",
                hint + "joint names are WebXR's XRHandJoint names: wrist, thumb-metacarpal, …",
            )
        out[name] = _joint(name, value)
    _check_complete(out)
    return {n: out[n] for n in JOINT_NAMES if n in out}


# --- the mapping ------------------------------------------------------------------------


def _bone(joints: Mapping[str, JointPose], a: str, b: str) -> Vec3:
    pa, pb = joints[a].position, joints[b].position
    v = (pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2])
    if math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) < MIN_BONE:
        raise _fail(
            f"hand joints {a!r} and {b!r} coincide (a bone shorter than {MIN_BONE * 1000:g} mm)",
            "xr/degenerate-bone",
            "a tracking glitch: skip this frame",
        )
    return v


def bend(u: Vec3, v: Vec3) -> float:
    """The angle between two vectors in degrees, 0 … 180 (atan2: exact near 0 and 180)."""
    cx, cy, cz = u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]
    dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    return math.degrees(math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot))


def finger_angles(joints: Mapping[str, JointPose]) -> tuple[float, ...]:
    """The ten flex angles (degrees) in glove order (:data:`ANGLE_BONES`).

    They depend on the joints' positions only, so they do not change when the
    whole hand moves or turns. A bent-back (hyperextended) joint reads as bent by
    the same angle, and a spread finger adds its spread to its MCP angle.
    """
    _check_complete(joints)
    return tuple(bend(_bone(joints, a, b), _bone(joints, b, c)) for a, b, c in ANGLE_BONES)


GRIP_DEPTH = 0.035
"""Metres out of the palm from the middle knuckle to the ``grip`` point."""


def tool_point(joints: Mapping[str, JointPose], point: str = "pinch") -> Vec3:
    """The hand's tool point in XR metres.

    ``"pinch"``: midway between the thumb tip and the index tip. ``"grip"``: where a
    power grasp holds a part, :data:`GRIP_DEPTH` out of the palm (along the middle
    metacarpal's -Y) from the middle knuckle; unlike the pinch point it stays put
    while the fingers close.
    """
    if point == "pinch":
        a = joints["thumb-tip"].position
        b = joints["index-finger-tip"].position
        return ((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0)
    if point == "grip":
        k = joints["middle-finger-phalanx-proximal"].position
        x, y, z, w = joints["middle-finger-metacarpal"].orientation
        n = math.sqrt(x * x + y * y + z * z + w * w)
        px, py, pz = _rotate((w / n, x / n, y / n, z / n), (0.0, -GRIP_DEPTH, 0.0))
        return (k[0] + px, k[1] + py, k[2] + pz)
    raise HandJointsError(
        f"unknown tool point {point!r}", code="xr/tool-point", hint="use 'pinch' or 'grip'"
    )


def sample_from_joints(
    joints: Mapping[str, JointPose],
    t: float,
    frame: XRTableFrame = DEFAULT_FRAME,
    *,
    point: str = "pinch",
) -> Sample:
    """One glove sample at time ``t`` (seconds) from one tracked hand; ``pos`` is the
    :func:`tool_point` ``point`` in the teaching frame.

    Raises :class:`HandJointsError` when a joint of :data:`REQUIRED_JOINTS` is
    missing (``xr/missing-joint``) or two joints of a bone coincide
    (``xr/degenerate-bone``): the caller skips that frame.
    """
    fingers = finger_angles(joints)
    return Sample(
        float(t),
        frame.point(tool_point(joints, point)),
        frame.quaternion(joints["wrist"].orientation),
        fingers,
    )
