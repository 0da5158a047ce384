"""A live glove: samples read from a serial port through pyserial.

The glove (or its interface box) sends one sample per line. Two line formats:

``jsonl``
    The sample lines of ``vrteach-glove/1`` (a header line, if sent first, is
    read as the stream's header).
``csv:FIELDS``
    Separated numbers in a configurable order, e.g. ``csv:t,x,y,z,qw,qx,qy,qz,f0..f9``
    (the default). Fields: ``t`` (seconds; when absent the host clock
    stamps each line), ``x y z`` (mm), ``qw qx qy qz``, ``f0`` … ``f9``
    (degrees, in the stream's finger order); ``_`` skips a column.
    ``csv;:…`` uses ``;`` as the separator (any one character after ``csv``).

Every line is validated as in a file (:class:`~vrteach.teach.glove.Validator`),
with the line's number in errors and the same raise / drop policies. The port
is anything :func:`serial.serial_for_url` opens (``/dev/ttyUSB0``,
``loop://``, a pseudo-terminal) or an already-open serial object.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import serial

from vrteach.teach.errors import GloveError
from vrteach.teach.glove import (
    GloveHeader,
    GloveIssue,
    GloveStream,
    Limits,
    LineRef,
    Policy,
    Sample,
    Validator,
    parse_header,
)

_DEFAULT_FIELDS = ("t", "x", "y", "z", "qw", "qx", "qy", "qz", *(f"f{i}" for i in range(10)))
_KNOWN = {"t", "x", "y", "z", "qw", "qx", "qy", "qz", "_", *(f"f{i}" for i in range(10))}


@dataclass(frozen=True, slots=True)
class LineFormat:
    """How one serial line encodes a sample."""

    kind: str = "csv"
    fields: tuple[str, ...] = _DEFAULT_FIELDS
    separator: str = ","

    @classmethod
    def parse(cls, spec: str) -> LineFormat:
        """``"jsonl"``, ``"csv"`` or ``"csv:t,x,…"`` (``f0..f9`` expands)."""
        text = spec.strip()
        if text.lower() == "jsonl":
            return cls("jsonl", ())
        if not text.lower().startswith("csv"):
            raise GloveError(
                f"unknown line format {spec!r}; use jsonl or csv[:fields]", code="glove/line-format"
            )
        rest = text[3:]
        sep = ","
        if rest and rest[0] != ":":
            sep, rest = rest[0], rest[1:]
        if not rest:
            return cls("csv", _DEFAULT_FIELDS, sep)
        if not rest.startswith(":"):
            raise GloveError(f"bad line format {spec!r}", code="glove/line-format")
        fields: list[str] = []
        for name in rest[1:].split(","):
            name = name.strip().lower()
            if name == "f0..f9":
                fields.extend(f"f{i}" for i in range(10))
            elif name in _KNOWN:
                fields.append(name)
            else:
                raise GloveError(
                    f"unknown field {name!r} in line format {spec!r}", code="glove/line-format"
                )
        needed = _KNOWN - {"t", "_"}
        missing = sorted(needed - set(fields))
        if missing:
            raise GloveError(
                f"line format {spec!r} lacks the fields {', '.join(missing)}",
                code="glove/line-format",
            )
        return cls("csv", tuple(fields), sep)

    def decode(self, text: str, where: LineRef, now: float) -> Any:
        """The sample object (as in a JSON sample line) a line holds."""
        if self.kind == "jsonl":
            try:
                return json.loads(text)
            except json.JSONDecodeError as exc:
                raise GloveError(
                    f"not JSON ({exc.msg})", where.span(), code="glove/bad-json", line=where.number
                ) from None
        cells = text.split(self.separator)
        if len(cells) != len(self.fields):
            raise GloveError(
                f"{len(cells)} values, the line format has {len(self.fields)}",
                where.span(),
                code="glove/finger-count" if len(cells) < len(self.fields) else "glove/length",
                line=where.number,
            )
        values: dict[str, float] = {}
        for name, cell in zip(self.fields, cells, strict=True):
            if name == "_":
                continue
            try:
                values[name] = float(cell)
            except ValueError:
                raise GloveError(
                    f"{cell.strip()!r} is not a number (field {name})",
                    where.span(),
                    code="glove/not-a-number",
                    line=where.number,
                ) from None
        return {
            "t": values.get("t", now),
            "pos": [values["x"], values["y"], values["z"]],
            "rot": [values["qw"], values["qx"], values["qy"], values["qz"]],
            "fingers": [values[f"f{i}"] for i in range(10)],
        }


class LiveGlove:
    """Samples from a serial glove, validated line by line."""

    def __init__(
        self,
        port: str | serial.SerialBase,
        *,
        baudrate: int = 115200,
        line_format: LineFormat | str = "csv",
        header: GloveHeader | None = None,
        policy: Policy | str = Policy.RAISE,
        limits: Limits | None = None,
        timeout: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.format = (
            line_format if isinstance(line_format, LineFormat) else LineFormat.parse(line_format)
        )
        self.header = header or GloveHeader(device=str(port))
        self.clock = clock
        self._t0: float | None = None
        self.lines = 0
        if isinstance(port, str):
            try:
                self.port: serial.SerialBase = serial.serial_for_url(
                    port, baudrate=baudrate, timeout=timeout
                )
            except (serial.SerialException, ValueError) as exc:
                raise GloveError(
                    f"cannot open glove port {port}: {exc}", code="glove/port"
                ) from None
            self.name = port
        else:
            self.port = port
            self.name = str(getattr(port, "port", "<serial>"))
        self.validator = Validator(policy, limits, self.name)

    def close(self) -> None:
        """Close the port."""
        self.port.close()

    def __enter__(self) -> LiveGlove:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _now(self) -> float:
        now = self.clock()
        if self._t0 is None:
            self._t0 = now
        return now - self._t0

    def samples(self, limit: int | None = None, idle: float | None = None) -> Iterator[Sample]:
        """Valid samples as they arrive: ``limit`` of them, or until nothing comes for
        ``idle`` seconds (forever when both are ``None``)."""
        got = 0
        last = time.monotonic()
        buffer = b""
        while limit is None or got < limit:
            try:
                chunk = self.port.readline()
            except serial.SerialException as exc:
                raise GloveError(f"glove port {self.name}: {exc}", code="glove/port") from None
            if not chunk:
                if idle is not None and time.monotonic() - last >= idle:
                    return
                continue
            last = time.monotonic()
            buffer += chunk
            if not buffer.endswith(b"\n"):
                continue  # a partial line: wait for its end
            raw, buffer = buffer, b""
            self.lines += 1
            text = raw.decode("utf-8", "replace").strip()
            if not text:
                continue
            sample = self._line(text)
            if sample is not None:
                got += 1
                yield sample

    def _line(self, text: str) -> Sample | None:
        where = LineRef(self.name, self.lines, text, None)
        if self.format.kind == "jsonl" and self.lines == 1 and '"format"' in text:
            self.header = parse_header(json.loads(text), where)
            return None
        try:
            obj = self.format.decode(text, where, self._now())
        except GloveError as exc:
            if self.validator.policy is Policy.RAISE:
                raise
            self.validator.issues.append(_issue(exc))
            self.validator.dropped += 1
            return None
        return self.validator.check(obj, where)

    def record(self, limit: int | None = None, idle: float | None = 1.0) -> GloveStream:
        """Read samples (see :meth:`samples`) into a stream."""
        rows = list(self.samples(limit, idle))
        stream = GloveStream.from_samples(self.header, rows, self.name)
        stream.dropped = self.validator.dropped
        stream.issues = tuple(self.validator.issues)
        return stream


def _issue(exc: GloveError) -> GloveIssue:
    return GloveIssue(exc.line, exc.code, exc.message)


def format_csv(sample: Sample, fmt: LineFormat | None = None) -> str:
    """A sample as one line of a CSV line format (for simulators and tests)."""
    f = fmt or LineFormat()
    values = {
        "t": sample.t,
        "x": sample.pos[0],
        "y": sample.pos[1],
        "z": sample.pos[2],
        "qw": sample.rot[0],
        "qx": sample.rot[1],
        "qy": sample.rot[2],
        "qz": sample.rot[3],
        **{f"f{i}": v for i, v in enumerate(sample.fingers)},
    }
    cells = ["0" if n == "_" else _num(values[n]) for n in f.fields]
    return f.separator.join(cells) + "\n"


def _num(v: float) -> str:
    return repr(float(v)) if math.isfinite(v) else str(v)
