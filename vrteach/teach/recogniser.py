"""Hand-shape recognisers: glove samples → Σ events ``close``, ``open``, ``moving``.

A recogniser is task-independent. It turns a glove stream into a time-ordered
list of :class:`Event`\\ s over the alphabet Σ = {close, open, moving} (the
paper's a1, a2, a3). Every event carries its time, its sample index and the
hand's pose then (mean over a short window ending at the onset, which cancels
most tremor; after a gap in the stream, the quieter side of the gap):

* ``close`` when the hand closes, ``open`` when it opens (the hand is taken to
  be open at the start of a stream);
* ``moving`` when the hand starts moving, and again when it comes to rest, so
  that whoever consumes Σ sees the pose at both ends of every movement.

Two recognisers are registered by name (:func:`get_recogniser`):

``threshold`` (default)
    Per-user calibration (open and closed reference hands, from the stream
    header or a calibration recording) maps the ten angles to a closure
    0 (open) … 1 (fist); a hysteresis band (close above ``close_at``, open
    below ``open_at``) and a minimum dwell reject tremor, noise and short
    blips. ``moving`` comes from the hand's speed over a short window, with
    its own hysteresis band and dwell.

``centroid``
    Each sample's ten angles are assigned to the nearer of the two calibrated
    hands (Euclidean), with the same dwell and the same ``moving`` detector.

Each has a batch form (vectorised with numpy: :meth:`Recogniser.recognise`)
and a streaming form (:meth:`Recogniser.online`, one sample at a time) that
produce identical events; the streaming form holds back an event until no
event with an earlier onset can still be confirmed.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from vrteach.teach.errors import TeachError
from vrteach.teach.glove import DEFAULT_CALIBRATION, Calibration, GloveHeader, GloveStream

Array = NDArray[np.float64]


class Sigma(StrEnum):
    """The recogniser's alphabet Σ."""

    CLOSE = "close"
    """The hand closed (the paper's a1)."""
    OPEN = "open"
    """The hand opened (a2)."""
    MOVING = "moving"
    """The hand started moving, or came to rest after moving (a3)."""

    @property
    def paper_name(self) -> str:
        """``a1``, ``a2`` or ``a3``."""
        return {"close": "a1", "open": "a2", "moving": "a3"}[self.value]


@dataclass(frozen=True, slots=True)
class Event:
    """One Σ event: symbol, onset time and sample index, the hand's pose then."""

    symbol: Sigma
    t: float
    index: int
    pos: tuple[float, float, float]
    yaw: float
    detail: str = ""
    """``"start"`` / ``"stop"`` for ``moving``; empty otherwise."""

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping."""
        out: dict[str, Any] = {
            "symbol": str(self.symbol),
            "paper": self.symbol.paper_name,
            "t": round(self.t, 4),
            "index": self.index,
            "pos": [round(v, 2) + 0.0 for v in self.pos],
            "yaw": round(self.yaw, 2) + 0.0,
        }
        if self.detail:
            out["detail"] = self.detail
        return out


class OnlineRecogniser(Protocol):
    """A recogniser fed one sample at a time."""

    def push(
        self, t: float, pos: Sequence[float], rot: Sequence[float], fingers: Sequence[float]
    ) -> list[Event]:
        """Feed one sample; return the events that became final."""
        ...

    def finish(self) -> list[Event]:
        """The stream ended: return the events still held back."""
        ...


class Recogniser(Protocol):
    """A task-independent hand-shape recogniser (see the module documentation)."""

    @property
    def name(self) -> str:
        """The registered name."""
        ...

    def recognise(self, stream: GloveStream) -> list[Event]:
        """Every event of a whole stream, in time order."""
        ...

    def online(self, header: GloveHeader) -> OnlineRecogniser:
        """A streaming recogniser for a stream with this header."""
        ...


@dataclass(frozen=True, slots=True)
class MotionParams:
    """The ``moving`` detector: speed over a window, hysteresis band, dwell."""

    start_speed: float = 60.0
    """mm/s above which the hand is moving."""
    stop_speed: float = 30.0
    """mm/s below which it is at rest."""
    dwell: float = 0.1
    """s a change must last to count."""
    window: float = 0.1
    """s over which speed is measured (displacement / time)."""


@dataclass(frozen=True, slots=True)
class ThresholdParams:
    """The default recogniser's parameters."""

    close_at: float = 0.6
    """Closure (0 open … 1 fist) above which the hand is closed."""
    open_at: float = 0.35
    """Closure below which it is open again."""
    dwell: float = 0.08
    """s a hand-shape change must last to count."""
    pose_window: float = 0.1
    """s of samples averaged for an event's pose."""
    motion: MotionParams = field(default_factory=MotionParams)


# --- shared pieces --------------------------------------------------------------------


def _samples(seconds: float, rate: float) -> int:
    return max(1, round(seconds * rate))


def _closure_weights(cal: Calibration) -> tuple[Array, Array]:
    o = np.array(cal.open, dtype=np.float64)
    span = np.array(cal.closed, dtype=np.float64) - o
    # A sensor the calibration cannot tell apart (open == closed) gets no say.
    w = np.where(np.abs(span) > 1e-6, 1.0 / np.where(np.abs(span) > 1e-6, span, 1.0), 0.0)
    w = w / max(float(np.count_nonzero(w)), 1.0)
    return o, w


def closure(fingers: Array, cal: Calibration) -> Array:
    """Per-sample closure: 0 for the calibrated open hand, 1 for the fist (mean over sensors)."""
    o, w = _closure_weights(cal)
    f = np.asarray(fingers, dtype=np.float64)
    # Column by column, left to right: the streaming form sums in the same order,
    # so both forms agree to the last bit.
    out = (f[:, 0] - o[0]) * w[0]
    for j in range(1, 10):
        out = out + (f[:, j] - o[j]) * w[j]
    result: Array = out
    return result


def hysteresis(high: NDArray[np.bool_], low: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """On after a sample in ``high``, off after one in ``low``; off at the start."""
    idx = np.arange(high.shape[0])
    last_on = np.maximum.accumulate(np.where(high, idx, -1)) if high.size else idx
    last_off = np.maximum.accumulate(np.where(low, idx, -1)) if low.size else idx
    out: NDArray[np.bool_] = last_on > last_off
    return out


CUT_RUN = 3
"""Samples a run cut short by a gap must have for the gap to count (:func:`dwell_changes`)."""


def dwell_changes(
    state: NDArray[np.bool_], t: Array, dwell: float, gap: float | None = None
) -> list[tuple[int, bool]]:
    """The confirmed changes of a boolean state (off at the start): ``(onset index, new
    state)`` for every run that differs from the confirmed state and lasts ``dwell``.

    With ``gap``, a run of :data:`CUT_RUN` samples or more that a gap longer than ``gap``
    s ends counts half the gap too: the state may have lasted into it (a hand opened for
    a re-grip whose end fell into a dropped run), and a blip of noise is one or two
    samples."""
    n = state.shape[0]
    if n == 0:
        return []
    edges = np.flatnonzero(state[1:] != state[:-1]) + 1
    starts = np.concatenate(([0], edges))
    ends = np.concatenate((edges, [n]))
    out: list[tuple[int, bool]] = []
    confirmed = False
    for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
        value = bool(state[s])
        lasted = t[e - 1] - t[s]
        if gap is not None and e < n and e - s >= CUT_RUN and t[e] - t[e - 1] > gap:
            lasted = lasted + 0.5 * (t[e] - t[e - 1])
        if value != confirmed and lasted >= dwell:
            out.append((s, value))
            confirmed = value
    return out


def hand_speed(t: Array, pos: Array, k: int) -> Array:
    """mm/s: displacement from ``k`` samples back (the first sample for early ones)."""
    n = t.shape[0]
    j = np.maximum(np.arange(n) - k, 0)
    dx = pos[:, 0] - pos[j, 0]
    dy = pos[:, 1] - pos[j, 1]
    dz = pos[:, 2] - pos[j, 2]
    dt = t - t[j]
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    out: Array = np.where(dt > 0, dist / np.where(dt > 0, dt, 1.0), 0.0)
    return out


Row = tuple[float, float, float, float, float, float, float]
"""x, y, z, qw, qx, qy, qz of one sample."""


def pose_of(rows: Sequence[Row]) -> tuple[tuple[float, float, float], float]:
    """The mean position and the circular mean yaw (degrees about z) of some samples.

    Plain Python on purpose: the batch and the streaming recognisers both call it on
    the same floats, so their events agree to the last bit.
    """
    n = len(rows)
    sx = sy = sz = ss = sc = 0.0
    for x, y, z, w, qx, qy, qz in rows:
        sx += x
        sy += y
        sz += z
        a = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        ss += math.sin(a)
        sc += math.cos(a)
    return (sx / n, sy / n, sz / n), math.degrees(math.atan2(ss / n, sc / n))


def pose_span(k: int) -> tuple[int, int]:
    """How many samples before and after an event's onset its pose averages (``k`` in
    all with the onset): the window ends at the onset. Hands close and open at rest
    and move once the new shape holds (a part lifted, a hand withdrawn, or a tool point
    between the fingertips that slides as the fingers close), so samples after the
    onset would place the event where the hand went next."""
    return k - 1, 0


PoseRow = tuple[int, float, Row]
"""index, t and the row of one sample."""


def _side_speed(rows: Sequence[PoseRow]) -> float:
    # The least-squares slope over all the side's samples, not its two ends: with a
    # noisy tracker (σ 2 mm) two single samples 0.08 s apart differ by ~60 mm/s at rest.
    n = len(rows)
    if n < 2:
        return 0.0
    tm = sum(r[1] for r in rows) / n
    tt = sum((r[1] - tm) ** 2 for r in rows)
    if tt <= 0.0:
        return 0.0
    out = 0.0
    for axis in range(3):
        pm = sum(r[2][axis] for r in rows) / n
        slope = sum((r[1] - tm) * (r[2][axis] - pm) for r in rows) / tt
        out += slope * slope
    return math.sqrt(out)


GAP_DROP = 10.0
"""mm: sides of a gap this much apart in height are told apart by height (:func:`pose_rows`)."""


def pose_rows(
    onset: int, rows: Sequence[PoseRow], k: int, gap: float, rest_speed: float
) -> list[PoseRow]:
    """The samples an event's pose averages, from ``rows`` (in order, covering ``k``
    samples either side of the onset where the stream has them).

    Normally the :func:`pose_span` window ending at the onset. When the onset comes
    right after a gap longer than ``gap`` s, the hand changed shape somewhere in the
    gap, and either side may be where. A hand closes and opens at the bottom of a
    reach: it comes down to the part (or with it), closes or opens, and goes up again;
    so when the ``k`` samples before the gap and the ``k`` after it are more than
    :data:`GAP_DROP` mm apart in height, the window is the lower side (the hand that
    came to rest above a part and reached down in the gap, or closed and lifted in it).
    Otherwise hands change shape at rest, where they came to rest with the old shape:
    the samples before the gap when the hand was at rest there (slower than
    ``rest_speed`` mm/s, the motion detector's start speed), else the quieter side.
    When the side so chosen is not at rest either, the hand went down and up through
    the event inside the gap, and a window smears along its path: the one sample next
    to the gap on the lower side, nearest the bottom, is the pose. When the onset comes a
    few samples after such a gap, the window holds only the samples of its own span (k
    sample periods), not those before the gap."""
    before, after = pose_span(k)
    prev = [r for r in rows if r[0] < onset]
    t_on = next(r[1] for r in rows if r[0] == onset)
    if prev and t_on - prev[-1][1] > gap:
        pre = prev[-k:]
        post = [r for r in rows if onset <= r[0] < onset + k]
        drop = _height(pre) - _height(post)
        if abs(drop) > GAP_DROP:
            side = post if drop > 0 else pre
        else:
            slow = _side_speed(pre)
            side = pre if slow < rest_speed or slow < _side_speed(post) else post
        if _side_speed(side) < rest_speed:
            return side
        return [pre[-1]] if pre[-1][2][2] <= post[0][2][2] else [post[0]]
    # The window is k samples ending at the onset, and no older than k sample periods (half
    # a period of slack for timestamp jitter): after a gap inside it, samples from before
    # the gap show the hand on its way (one that came down, or slid in, during the gap).
    oldest = t_on - (k - 0.5) * gap / GAP_PERIODS
    return [r for r in rows if onset - before <= r[0] <= onset + after and r[1] >= oldest]


def _height(rows: Sequence[PoseRow]) -> float:
    return sum(r[2][2] for r in rows) / len(rows)


GAP_PERIODS = 3.0
"""Sample periods between two samples that make a gap: timestamp jitter never makes one."""


def _gap(rate: float) -> float:
    return GAP_PERIODS / rate


def _pose(
    stream: GloveStream, i: int, k: int, rest_speed: float
) -> tuple[tuple[float, float, float], float]:
    lo, hi = max(0, i - k), min(len(stream), i + k)
    t = stream.t[lo:hi].tolist()
    pos = stream.pos[lo:hi].tolist()
    rot = stream.rot[lo:hi].tolist()
    rows = [(lo + j, t[j], (*pos[j], *rot[j])) for j in range(hi - lo)]
    chosen = pose_rows(i, rows, k, _gap(stream.header.rate_hz), rest_speed)
    return pose_of([r[2] for r in chosen])


_PRIORITY = {"stop": 0, "": 1, "start": 2}


def _sort(events: list[Event]) -> list[Event]:
    return sorted(events, key=lambda e: (e.index, _PRIORITY[e.detail]))


def _events(
    stream: GloveStream,
    hand_closed: NDArray[np.bool_],
    dwell: float,
    pose_window: float,
    motion: MotionParams,
) -> list[Event]:
    rate = stream.header.rate_hz
    t = stream.t
    kp = _samples(pose_window, rate)
    out: list[Event] = []
    for i, closed in dwell_changes(hand_closed, t, dwell, _gap(rate)):
        pos, y = _pose(stream, i, kp, motion.start_speed)
        out.append(Event(Sigma.CLOSE if closed else Sigma.OPEN, float(t[i]), i, pos, y))
    speed = hand_speed(t, stream.pos, _samples(motion.window, rate))
    moving = hysteresis(speed > motion.start_speed, speed < motion.stop_speed)
    for i, started in dwell_changes(moving, t, motion.dwell):
        pos, y = _pose(stream, i, kp, motion.start_speed)
        out.append(Event(Sigma.MOVING, float(t[i]), i, pos, y, "start" if started else "stop"))
    return _sort(out)


class _Dwell:
    """Streaming form of :func:`dwell_changes` over a raw boolean state."""

    __slots__ = ("candidate", "confirmed", "dwell", "gap", "last_i", "last_t", "onset_t")

    def __init__(self, dwell: float, gap: float | None = None) -> None:
        self.dwell = dwell
        self.gap = gap
        self.confirmed = False
        self.candidate: int | None = None
        self.onset_t = 0.0
        self.last_i, self.last_t = -1, 0.0

    def push(self, i: int, t: float, raw: bool) -> int | None:
        """Feed sample ``i``; the onset index of a change confirmed now, else ``None``."""
        last_i, last_t = self.last_i, self.last_t
        self.last_i, self.last_t = i, t
        if raw == self.confirmed:
            cut = self._cut(last_i, last_t, t)
            self.candidate = None
            if cut is not None:
                # The candidate ran into a gap long enough to count; this sample, back
                # in the old state, is a change of its own.
                self.confirmed = not raw
                self.candidate, self.onset_t = i, t
            return cut
        if self.candidate is None:
            self.candidate, self.onset_t = i, t
        if t - self.onset_t >= self.dwell:
            onset = self.candidate
            self.confirmed, self.candidate = raw, None
            return onset
        return None

    def _cut(self, last_i: int, last_t: float, t: float) -> int | None:
        # As dwell_changes: a run of CUT_RUN samples ended by a gap counts half the gap.
        c, gap = self.candidate, self.gap
        if c is None or gap is None or last_i - c + 1 < CUT_RUN or t - last_t <= gap:
            return None
        if last_t - self.onset_t + 0.5 * (t - last_t) >= self.dwell:
            return c
        return None


class _Online:
    """The streaming recogniser shared by both registered kinds."""

    def __init__(
        self,
        header: GloveHeader,
        classify: Callable[[Sequence[float], bool], bool],
        dwell: float,
        pose_window: float,
        motion: MotionParams,
    ) -> None:
        rate = header.rate_hz
        self.classify = classify
        self.motion = motion
        self.hand = _Dwell(dwell, _gap(rate))
        self.move = _Dwell(motion.dwell)
        self.k = _samples(motion.window, rate)
        self.kp = _samples(pose_window, rate)
        self.base: deque[tuple[float, float, float, float]] = deque(maxlen=self.k + 1)
        # (index, t, row) of the samples an event's pose may still need: trimmed
        # to the pose window before the earliest pending onset.
        self.poses: deque[tuple[int, float, Row]] = deque()
        self.index = -1
        self.raw_closed = False
        self.raw_moving = False
        self.before, self.after = pose_span(self.kp)
        self.gap = _gap(rate)
        # Confirmed events whose pose still waits for samples after their onset.
        self.held: list[tuple[int, int, Sigma, str]] = []

    def _rows(self, onset: int) -> list[PoseRow]:
        return [r for r in self.poses if onset - self.kp <= r[0] < onset + self.kp]

    def _ready(self, onset: int) -> bool:
        """Whether every sample the onset's pose may average has arrived."""
        rows = self._rows(onset)
        prev = [r for r in rows if r[0] < onset]
        t_on = next(r[1] for r in rows if r[0] == onset)
        need = self.kp - 1 if prev and t_on - prev[-1][1] > self.gap else self.after
        return onset + need <= self.index

    def _event(self, symbol: Sigma, onset: int, detail: str = "") -> Event:
        rows = self._rows(onset)
        chosen = pose_rows(onset, rows, self.kp, self.gap, self.motion.start_speed)
        p, y = pose_of([r[2] for r in chosen])
        t = next(r[1] for r in rows if r[0] == onset)
        return Event(symbol, t, onset, p, y, detail)

    def push(
        self, t: float, pos: Sequence[float], rot: Sequence[float], fingers: Sequence[float]
    ) -> list[Event]:
        """Feed one sample; return the events that became final."""
        self.index += 1
        i = self.index
        x, y, z = float(pos[0]), float(pos[1]), float(pos[2])
        self.poses.append(
            (i, t, (x, y, z, float(rot[0]), float(rot[1]), float(rot[2]), float(rot[3])))
        )
        # Speed against k samples back, exactly as hand_speed computes it.
        self.base.append((t, x, y, z))
        bt, bx, by, bz = self.base[0]
        dt = t - bt
        dx, dy, dz = x - bx, y - by, z - bz
        speed = math.sqrt(dx * dx + dy * dy + dz * dz) / dt if dt > 0 else 0.0
        m = self.motion
        if speed > m.start_speed:
            self.raw_moving = True
        elif speed < m.stop_speed:
            self.raw_moving = False
        self.raw_closed = self.classify(fingers, self.raw_closed)
        onset = self.hand.push(i, t, self.raw_closed)
        if onset is not None:
            symbol = Sigma.CLOSE if self.hand.confirmed else Sigma.OPEN
            self.held.append((onset, _PRIORITY[""], symbol, ""))
        onset = self.move.push(i, t, self.raw_moving)
        if onset is not None:
            detail = "start" if self.move.confirmed else "stop"
            self.held.append((onset, _PRIORITY[detail], Sigma.MOVING, detail))
        out = self._release(final=False) if self.held else []
        # Keep the samples a pending or held event's pose may still need.
        keep_from = min([*self._pending(), *(h[0] for h in self.held), i + 1]) - self.kp
        while self.poses and self.poses[0][0] < keep_from:
            self.poses.popleft()
        return out

    def _pending(self) -> list[int]:
        return [d.candidate for d in (self.hand, self.move) if d.candidate is not None]

    def _release(self, final: bool) -> list[Event]:
        self.held.sort()
        pending = self._pending()
        limit = min(pending) if pending and not final else None
        out: list[Event] = []
        while self.held:
            onset, _, symbol, detail = self.held[0]
            if not final and ((limit is not None and onset >= limit) or not self._ready(onset)):
                break
            self.held.pop(0)
            out.append(self._event(symbol, onset, detail))
        return out

    def finish(self) -> list[Event]:
        """The stream ended: return the events still held back."""
        return self._release(final=True)


# --- the two recognisers --------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ThresholdRecogniser:
    """Calibrated closure threshold with hysteresis and dwell; ``moving`` from speed."""

    params: ThresholdParams = field(default_factory=ThresholdParams)
    calibration: Calibration | None = None
    """Overrides the stream header's calibration (e.g. from a calibration recording)."""
    name: str = "threshold"

    def _cal(self, header: GloveHeader) -> Calibration:
        return self.calibration or header.calibration or _default_cal()

    def closed(self, stream: GloveStream) -> NDArray[np.bool_]:
        """The raw (hysteresis, no dwell) closed state per sample."""
        c = closure(stream.fingers, self._cal(stream.header))
        return hysteresis(c > self.params.close_at, c < self.params.open_at)

    def recognise(self, stream: GloveStream) -> list[Event]:
        """Every event of a whole stream, in time order."""
        p = self.params
        return _events(stream, self.closed(stream), p.dwell, p.pose_window, p.motion)

    def online(self, header: GloveHeader) -> OnlineRecogniser:
        """A streaming form giving the same events as :meth:`recognise`."""
        o, w = _closure_weights(self._cal(header))
        ow = list(zip(o.tolist(), w.tolist(), strict=True))
        hi, lo = self.params.close_at, self.params.open_at

        def classify(fingers: Sequence[float], previous: bool) -> bool:
            c = (float(fingers[0]) - ow[0][0]) * ow[0][1]
            for j in range(1, 10):
                c = c + (float(fingers[j]) - ow[j][0]) * ow[j][1]
            if c > hi:
                return True
            if c < lo:
                return False
            return previous

        p = self.params
        return _Online(header, classify, p.dwell, p.pose_window, p.motion)


@dataclass(frozen=True, slots=True)
class CentroidRecogniser:
    """Nearest of the two calibrated hands over the ten angles; dwell; ``moving`` from speed."""

    dwell: float = 0.08
    pose_window: float = 0.1
    motion: MotionParams = field(default_factory=MotionParams)
    calibration: Calibration | None = None
    name: str = "centroid"

    def _cal(self, header: GloveHeader) -> Calibration:
        return self.calibration or header.calibration or _default_cal()

    def recognise(self, stream: GloveStream) -> list[Event]:
        """Every event of a whole stream, in time order."""
        cal = self._cal(stream.header)
        f = stream.fingers
        d_open = _sq_dist(f, np.array(cal.open))
        d_closed = _sq_dist(f, np.array(cal.closed))
        closed = d_closed < d_open
        return _events(stream, closed, self.dwell, self.pose_window, self.motion)

    def online(self, header: GloveHeader) -> OnlineRecogniser:
        """A streaming form giving the same events as :meth:`recognise`."""
        cal = self._cal(header)
        o, c = list(cal.open), list(cal.closed)

        def classify(fingers: Sequence[float], previous: bool) -> bool:
            do = (float(fingers[0]) - o[0]) ** 2
            dc = (float(fingers[0]) - c[0]) ** 2
            for j in range(1, 10):
                do = do + (float(fingers[j]) - o[j]) ** 2
                dc = dc + (float(fingers[j]) - c[j]) ** 2
            return dc < do

        return _Online(header, classify, self.dwell, self.pose_window, self.motion)


def _sq_dist(f: Array, centre: Array) -> Array:
    out = (f[:, 0] - centre[0]) ** 2
    for j in range(1, 10):
        out = out + (f[:, j] - centre[j]) ** 2
    result: Array = out
    return result


def _default_cal() -> Calibration:
    return DEFAULT_CALIBRATION


# --- registry ---------------------------------------------------------------------------

RecogniserFactory = Callable[..., Recogniser]

_REGISTRY: dict[str, RecogniserFactory] = {
    "threshold": ThresholdRecogniser,
    "centroid": CentroidRecogniser,
}


def register_recogniser(name: str, factory: RecogniserFactory) -> None:
    """Make a recogniser selectable by ``name`` (``--recogniser NAME``)."""
    key = name.lower()
    if key in _REGISTRY:
        raise TeachError(f"a recogniser named {name!r} is already registered", code="teach/dup")
    _REGISTRY[key] = factory


def recogniser_names() -> list[str]:
    """The registered names, default first."""
    return list(_REGISTRY)


def get_recogniser(name: str = "threshold", **options: Any) -> Recogniser:
    """A recogniser by registered name, built with ``options``."""
    factory = _REGISTRY.get(name.lower())
    if factory is None:
        raise TeachError(
            f"unknown recogniser {name!r}",
            code="teach/unknown-recogniser",
            hint="known recognisers: " + ", ".join(_REGISTRY),
        )
    return factory(**options)


def with_calibration(recogniser: Recogniser, calibration: Calibration) -> Recogniser:
    """The same recogniser using ``calibration`` instead of the stream header's."""
    if isinstance(recogniser, (ThresholdRecogniser, CentroidRecogniser)):
        return replace(recogniser, calibration=calibration)
    raise TeachError(
        f"recogniser {recogniser.name!r} does not take a calibration", code="teach/calibration"
    )
