"""Glove streams: the ``vrteach-glove/1`` JSON Lines format, read, validated and written.

::

    {"format": "vrteach-glove/1", "rate_hz": 60, "device": "...", "calibration": {...}}
    {"t": 0.0, "pos": [x, y, z], "rot": [w, x, y, z], "fingers": [10 angles]}
    ...

``pos`` is the hand (tool-tip) position in mm in the teaching frame (table top
z = 0), ``rot`` a unit quaternion, ``fingers`` ten flex angles in degrees:
thumb MCP, thumb IP, index MCP, index PIP, middle MCP, middle PIP, ring MCP,
ring PIP, little MCP, little PIP. The optional ``calibration`` holds the
user's reference hands: ``{"open": [10 angles], "closed": [10 angles]}``.

Every line is validated. Under the default policy ``"raise"`` the first bad
line raises :class:`~vrteach.teach.errors.GloveError` naming the file, line
and column. Under ``"drop"`` a bad sample line is dropped and counted
(:attr:`GloveStream.dropped`, :attr:`GloveStream.issues`); a gap longer than
``max_gap`` is recorded as an issue but its sample kept, since no sample is
wrong. A bad header is always an error.
"""

from __future__ import annotations

import json
import math
from array import array
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from vrteach.lang.span import Source, Span
from vrteach.teach.errors import GloveError

FORMAT = "vrteach-glove/1"
"""The format name and version this module reads and writes."""

FINGERS = (
    "thumb MCP",
    "thumb IP",
    "index MCP",
    "index PIP",
    "middle MCP",
    "middle PIP",
    "ring MCP",
    "ring PIP",
    "little MCP",
    "little PIP",
)
"""The ten flex sensors, in stream order."""

Array = NDArray[np.float64]


class Policy(StrEnum):
    """What to do with a bad sample line."""

    RAISE = "raise"
    """Stop at the first bad line with a :class:`GloveError`."""
    DROP = "drop"
    """Drop bad sample lines, count them and record why (gaps: record, keep the sample)."""


@dataclass(frozen=True, slots=True)
class Calibration:
    """A user's reference hands: finger angles (degrees) of the open hand and the fist."""

    open: tuple[float, ...]
    closed: tuple[float, ...]

    def to_json(self) -> dict[str, list[float]]:
        """A JSON-ready mapping."""
        return {"open": [float(v) for v in self.open], "closed": [float(v) for v in self.closed]}

    @classmethod
    def from_samples(cls, open_hand: Array, fist: Array) -> Calibration:
        """The calibration from recordings of the open hand and the fist (mean per sensor)."""
        o = np.asarray(open_hand, dtype=np.float64).reshape(-1, 10).mean(axis=0)
        c = np.asarray(fist, dtype=np.float64).reshape(-1, 10).mean(axis=0)
        return cls(tuple(round(float(v), 3) for v in o), tuple(round(float(v), 3) for v in c))


DEFAULT_CALIBRATION = Calibration((8.0,) * 10, (75.0,) * 10)
"""A typical hand (DESIGN §5: open ≈ 0–15°, fist ≈ 60–90°) for streams without one."""


@dataclass(frozen=True, slots=True)
class GloveHeader:
    """The first line of a stream."""

    rate_hz: float = 60.0
    device: str = "unknown"
    calibration: Calibration | None = None
    extra: tuple[tuple[str, Any], ...] = ()
    """Other header fields, kept and written back in order."""

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping (the header line)."""
        out: dict[str, Any] = {"format": FORMAT, "rate_hz": self.rate_hz, "device": self.device}
        if self.calibration is not None:
            out["calibration"] = self.calibration.to_json()
        out.update(dict(self.extra))
        return out


@dataclass(frozen=True, slots=True)
class Sample:
    """One glove sample."""

    t: float
    pos: tuple[float, float, float]
    rot: tuple[float, float, float, float]
    fingers: tuple[float, ...]

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping (one sample line), rounded to the format's resolution."""
        return {
            "t": round(self.t, 4),
            "pos": [round(v, 2) + 0.0 for v in self.pos],
            "rot": [round(v, 5) + 0.0 for v in self.rot],
            "fingers": [round(v, 2) + 0.0 for v in self.fingers],
        }


@dataclass(frozen=True, slots=True)
class GloveIssue:
    """A problem found on one line (kept under the ``drop`` policy)."""

    line: int
    code: str
    message: str

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping."""
        return {"line": self.line, "code": self.code, "message": self.message}


@dataclass(slots=True)
class GloveStream:
    """A whole demonstration: header and samples as arrays (one row per sample)."""

    header: GloveHeader
    t: Array
    pos: Array
    rot: Array
    fingers: Array
    name: str = "<glove>"
    dropped: int = 0
    issues: tuple[GloveIssue, ...] = field(default=())
    lines: NDArray[np.int64] | None = None
    """The file line of each sample (when read from a file or text), for messages."""

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def line_of(self, i: int) -> int | None:
        """The line sample ``i`` was read from, or ``None`` (a stream made in memory)."""
        if self.lines is None or not 0 <= i < self.lines.shape[0]:
            return None
        return int(self.lines[i])

    @property
    def calibration(self) -> Calibration:
        """The header's calibration, or :data:`DEFAULT_CALIBRATION`."""
        return self.header.calibration or DEFAULT_CALIBRATION

    @property
    def duration(self) -> float:
        """Seconds from the first sample to the last."""
        return float(self.t[-1] - self.t[0]) if len(self) else 0.0

    def sample(self, i: int) -> Sample:
        """Sample ``i``."""
        return Sample(
            float(self.t[i]),
            (float(self.pos[i, 0]), float(self.pos[i, 1]), float(self.pos[i, 2])),
            (
                float(self.rot[i, 0]),
                float(self.rot[i, 1]),
                float(self.rot[i, 2]),
                float(self.rot[i, 3]),
            ),
            tuple(float(v) for v in self.fingers[i]),
        )

    def __iter__(self) -> Iterator[Sample]:
        for i in range(len(self)):
            yield self.sample(i)

    def index_at(self, t: float) -> int:
        """The index of the last sample at or before time ``t`` (0 before the start)."""
        return max(int(np.searchsorted(self.t, t, side="right")) - 1, 0)

    def yaw(self) -> Array:
        """The hand's yaw about z (degrees) per sample, from the quaternion."""
        w, x, y, z = self.rot[:, 0], self.rot[:, 1], self.rot[:, 2], self.rot[:, 3]
        out: Array = np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
        return out

    def to_jsonl(self) -> str:
        """The stream as ``vrteach-glove/1`` text."""
        lines = [json.dumps(self.header.to_json())]
        t = np.round(self.t, 4)
        pos = np.round(self.pos, 2) + 0.0
        rot = np.round(self.rot, 5) + 0.0
        fingers = np.round(self.fingers, 2) + 0.0
        for i in range(len(self)):
            lines.append(
                json.dumps(
                    {
                        "t": float(t[i]),
                        "pos": pos[i].tolist(),
                        "rot": rot[i].tolist(),
                        "fingers": fingers[i].tolist(),
                    }
                )
            )
        return "\n".join(lines) + "\n"

    def write(self, path: str | Path) -> None:
        """Write the stream to ``path`` (whole file at once: never half-written)."""
        p = Path(path)
        tmp = p.with_name(p.name + ".tmp")
        try:
            tmp.write_text(self.to_jsonl(), encoding="utf-8")
            tmp.replace(p)
        except OSError as exc:
            raise GloveError(f"{p}: cannot write: {exc.strerror}", code="glove/write") from None

    @classmethod
    def from_samples(
        cls, header: GloveHeader, samples: Iterable[Sample], name: str = "<glove>"
    ) -> GloveStream:
        """A stream from samples (already valid)."""
        rows = list(samples)
        return cls(
            header,
            np.array([s.t for s in rows], dtype=np.float64).reshape(-1),
            np.array([s.pos for s in rows], dtype=np.float64).reshape(-1, 3),
            np.array([s.rot for s in rows], dtype=np.float64).reshape(-1, 4),
            np.array([s.fingers for s in rows], dtype=np.float64).reshape(-1, 10),
            name,
        )


@dataclass(slots=True)
class Limits:
    """Validation limits."""

    max_gap: float = 0.5
    """Longest allowed time between two samples (s)."""
    quaternion_tolerance: float = 0.05
    """Largest allowed ``| |rot| - 1 |``."""


class LineRef:
    """A line of a stream (file, number, text), for error spans; the source text is
    only built when an error needs it."""

    __slots__ = ("name", "number", "text", "whole")

    def __init__(self, name: str, number: int, text: str, whole: str | None) -> None:
        self.name, self.number, self.text, self.whole = name, number, text, whole

    def span(self, key: str | None = None) -> Span:
        """The span of the line, or of ``"key"`` in it."""
        column = 0
        if key is not None:
            found = self.text.find(f'"{key}"')
            column = max(found, 0)
        source = Source(self.name, self.whole if self.whole is not None else "")
        if self.whole is None:
            # No whole text (a live stream): a one-line source numbered like the stream.
            source = Source(self.name, "\n" * (self.number - 1) + self.text)
        start = source.offset(self.number, 1) + column
        end = start + (len(key) + 2 if key is not None else len(self.text))
        return Span(source, start, end)


class Validator:
    """Checks sample lines one by one (shared by the file reader and the live source)."""

    def __init__(
        self,
        policy: Policy | str = Policy.RAISE,
        limits: Limits | None = None,
        name: str = "<glove>",
    ) -> None:
        self.policy = Policy(policy)
        self.limits = limits or Limits()
        self.name = name
        self.last_t: float | None = None
        self.dropped = 0
        self.issues: list[GloveIssue] = []

    def _fail(self, where: LineRef, code: str, message: str, key: str | None = None) -> None:
        if self.policy is Policy.RAISE:
            raise GloveError(message, where.span(key), code=code, line=where.number)
        self.issues.append(GloveIssue(where.number, code, message))

    def check(self, obj: Any, where: LineRef) -> Sample | None:
        """The sample in a parsed line, or ``None`` when it is dropped (``drop`` policy)."""
        sample = self._sample(obj, where)
        if sample is None:
            self.dropped += 1
            return None
        if self.last_t is not None:
            if sample.t <= self.last_t:
                what = "goes backwards" if sample.t < self.last_t else "repeats"
                self._fail(
                    where,
                    "glove/time-order",
                    f"time {what}: t = {sample.t:g} after t = {self.last_t:g}",
                    "t",
                )
                self.dropped += 1
                return None
            gap = sample.t - self.last_t
            if gap > self.limits.max_gap:
                self._fail(
                    where,
                    "glove/gap",
                    f"gap of {gap:.3f} s before this sample (limit {self.limits.max_gap:g} s)",
                    "t",
                )
        self.last_t = sample.t
        return sample

    def _sample(self, obj: Any, where: LineRef) -> Sample | None:
        if not isinstance(obj, dict):
            self._fail(where, "glove/not-an-object", "a sample line must be a JSON object")
            return None
        for key in ("t", "pos", "rot", "fingers"):
            if key not in obj:
                self._fail(where, "glove/missing-field", f"sample has no {key!r} field")
                return None
        t = obj["t"]
        if not _is_number(t):
            self._fail(where, "glove/not-a-number", "'t' must be a number", "t")
            return None
        vectors: dict[str, tuple[float, ...]] = {}
        for key, count in (("pos", 3), ("rot", 4), ("fingers", 10)):
            value = obj[key]
            if not isinstance(value, list) or not all(_is_number(v) for v in value):
                self._fail(where, "glove/not-a-number", f"{key!r} must be a list of numbers", key)
                return None
            if len(value) != count:
                code = "glove/finger-count" if key == "fingers" else "glove/length"
                what = "finger angles" if key == "fingers" else "numbers"
                self._fail(where, code, f"{key!r} has {len(value)} {what}, expected {count}", key)
                return None
            vectors[key] = tuple(float(v) for v in value)
        for key, values in (("t", (float(t),)), *vectors.items()):
            if not all(math.isfinite(v) for v in values):
                self._fail(where, "glove/not-finite", f"{key!r} holds NaN or infinity", key)
                return None
        rot = vectors["rot"]
        norm = math.sqrt(sum(v * v for v in rot))
        if abs(norm - 1.0) > self.limits.quaternion_tolerance:
            self._fail(
                where,
                "glove/quaternion",
                f"'rot' is not a unit quaternion (length {norm:.3f})",
                "rot",
            )
            return None
        p = vectors["pos"]
        if abs(norm - 1.0) > 1e-4:
            # Within rounding of unit length the written values are kept, so that
            # reading and writing a stream round-trips exactly.
            rot = (rot[0] / norm, rot[1] / norm, rot[2] / norm, rot[3] / norm)
        return Sample(
            float(t), (p[0], p[1], p[2]), (rot[0], rot[1], rot[2], rot[3]), vectors["fingers"]
        )


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def parse_header(obj: Any, where: LineRef) -> GloveHeader:
    """The header from the parsed first line (any problem is an error)."""

    def fail(code: str, message: str, key: str | None = None, hint: str | None = None) -> None:
        raise GloveError(
            message,
            where.span(key),
            code=code,
            hint=hint,
            line=where.number,
        )

    if not isinstance(obj, dict) or "format" not in obj:
        fail(
            "glove/no-header",
            'the first line must be the header {"format": "vrteach-glove/1", …}',
        )
    fmt = obj["format"]
    if fmt != FORMAT:
        fail(
            "glove/format",
            f"unknown format {fmt!r}; this vrteach reads {FORMAT!r}",
            "format",
            hint="convert the recording, or update vrteach",
        )
    rate = obj.get("rate_hz", 60.0)
    if not _is_number(rate) or not math.isfinite(float(rate)) or float(rate) <= 0:
        fail("glove/header", "'rate_hz' must be a positive number", "rate_hz")
    device = obj.get("device", "unknown")
    calibration = None
    if "calibration" in obj and obj["calibration"] is not None:
        cal = obj["calibration"]
        ok = isinstance(cal, dict) and all(
            isinstance(cal.get(k), list)
            and len(cal[k]) == 10
            and all(_is_number(v) and math.isfinite(float(v)) for v in cal[k])
            for k in ("open", "closed")
        )
        if not ok:
            fail(
                "glove/calibration",
                '\'calibration\' must be {"open": [10 angles], "closed": [10 angles]}',
                "calibration",
            )
        calibration = Calibration(
            tuple(float(v) for v in cal["open"]), tuple(float(v) for v in cal["closed"])
        )
        if sum(calibration.closed) - sum(calibration.open) < 10.0:
            fail(
                "glove/calibration",
                "the calibration's closed hand is not more bent than its open hand",
                "calibration",
            )
    known = {"format", "rate_hz", "device", "calibration"}
    extra = tuple((k, v) for k, v in obj.items() if k not in known)
    return GloveHeader(float(rate), str(device), calibration, extra)


def _loads(text: str, where: LineRef) -> Any:
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        msg = exc.msg if isinstance(exc, json.JSONDecodeError) else "nested too deeply"
        raise GloveError(
            f"not JSON ({msg})",
            where.span(),
            code="glove/bad-json",
            line=where.number,
        ) from None


class _Columns:
    """Samples packed as they are read, one flat array per field: memory grows with the
    samples kept, never with the text read, and the arrays become the stream's without
    a copy."""

    __slots__ = ("fingers", "lines", "pos", "rot", "t")

    def __init__(self) -> None:
        self.t, self.pos, self.rot, self.fingers = array("d"), array("d"), array("d"), array("d")
        self.lines = array("q")

    def add(self, s: Sample, line: int) -> None:
        self.lines.append(line)
        self.t.append(s.t)
        self.pos.extend(s.pos)
        self.rot.extend(s.rot)
        self.fingers.extend(s.fingers)

    def stream(self, header: GloveHeader, name: str) -> GloveStream:
        def view(a: array[float], width: int) -> Array:
            out: Array = np.frombuffer(a, dtype=np.float64).reshape(-1, width)
            return out

        return GloveStream(
            header,
            view(self.t, 1).reshape(-1),
            view(self.pos, 3),
            view(self.rot, 4),
            view(self.fingers, 10),
            name,
            lines=np.frombuffer(self.lines, dtype=np.int64),
        )


def _read_lines(
    lines: Iterable[tuple[int, str | None, int, str]],
    name: str,
    policy: Policy | str,
    limits: Limits | None,
    whole: str | None,
) -> GloveStream:
    """The reader shared by text and files: ``lines`` yields ``(number, text, column,
    shown)``; ``text`` is ``None`` for a line that is not UTF-8, ``column`` then the
    0-based character column of its first bad byte in ``shown`` (the line with the bad
    bytes replaced)."""
    validator = Validator(policy, limits, name)
    header: GloveHeader | None = None
    columns = _Columns()
    for number, line, bad, shown in lines:
        if line is None:
            where = LineRef(name, number, shown, whole)
            whole_line = where.span()
            at = min(whole_line.start + bad, whole_line.end)
            error = GloveError(
                f"line {number} is not UTF-8 text (a bad byte at column {bad + 1})",
                Span(whole_line.source, at, min(at + 1, whole_line.end)),
                code="glove/not-utf8",
                hint="re-export the recording as UTF-8, or drop the line with --drop-bad-lines",
                line=number,
            )
            if header is None or validator.policy is Policy.RAISE:
                raise error
            validator.issues.append(GloveIssue(number, error.code, error.message))
            validator.dropped += 1
            continue
        stripped = line.strip()
        if not stripped:
            continue
        where = LineRef(name, number, line.rstrip("\r"), whole)
        if header is None:
            header = parse_header(_loads(stripped, where), where)
            continue
        try:
            obj = _loads(stripped, where)
        except GloveError as exc:
            if validator.policy is Policy.RAISE:
                raise
            validator.issues.append(GloveIssue(number, exc.code, exc.message))
            validator.dropped += 1
            continue
        sample = validator.check(obj, where)
        if sample is not None:
            columns.add(sample, number)
    if header is None:
        raise GloveError(f"{name}: empty glove stream (no header line)", code="glove/empty")
    stream = columns.stream(header, name)
    stream.dropped = validator.dropped
    stream.issues = tuple(validator.issues)
    return stream


def read_glove_text(
    text: str,
    name: str = "<glove>",
    *,
    policy: Policy | str = Policy.RAISE,
    limits: Limits | None = None,
) -> GloveStream:
    """Read and validate a stream from its text."""
    lines = ((n, line, 0, "") for n, line in enumerate(text.split("\n"), start=1))
    return _read_lines(lines, name, policy, limits, text)


def _file_lines(f: BinaryIO) -> Iterator[tuple[int, str | None, int, str]]:
    for number, raw in enumerate(f, start=1):
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            shown = raw.decode("utf-8", "replace").rstrip("\r\n")
            yield number, None, len(raw[: exc.start].decode("utf-8", "replace")), shown
            continue
        yield number, text.rstrip("\n"), 0, ""


def read_glove(
    path: str | Path, *, policy: Policy | str = Policy.RAISE, limits: Limits | None = None
) -> GloveStream:
    """Read and validate a ``*.glove.jsonl`` file, line by line: memory grows with the
    samples kept, not with the file (a line that is not UTF-8 is a bad line like any
    other: an error naming it, or dropped under the ``drop`` policy)."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            return _read_lines(_file_lines(f), str(p), policy, limits, None)
    except FileNotFoundError:
        raise GloveError(f"{p}: no such file", code="glove/no-file") from None
    except IsADirectoryError:
        raise GloveError(f"{p}: is a directory, not a glove stream", code="glove/no-file") from None
    except OSError as exc:
        raise GloveError(f"{p}: cannot read: {exc.strerror}", code="glove/no-file") from None


def make_stream(
    t: Sequence[float] | Array,
    pos: Array,
    rot: Array,
    fingers: Array,
    header: GloveHeader | None = None,
    name: str = "<glove>",
) -> GloveStream:
    """A stream from arrays (the scripted operator's output)."""
    return GloveStream(
        header or GloveHeader(),
        np.asarray(t, dtype=np.float64).reshape(-1),
        np.asarray(pos, dtype=np.float64).reshape(-1, 3),
        np.asarray(rot, dtype=np.float64).reshape(-1, 4),
        np.asarray(fingers, dtype=np.float64).reshape(-1, 10),
        name,
    )
