"""Programs: what the rule engine produces and the robot backends execute.

A :class:`Program` is a sequence of :class:`Primitive` commands (``MP``,
``MS``, ``GC``…), each carrying the force-torque :class:`Mode` ranges that
guard it and where it came from. Programs print as RV-M1 text, one command a
line, and read back to equal programs::

    ; vrteach program/1
    MP 120.0,45.5,130.0,-90.0,0.0
    MS 120.0,45.5,80.0,-90.0,0.0  @mode fz=-20.0..2.0 tz=-1.0..1.0
    GC

Numbers are formatted deterministically: floats with one decimal (the RV-M1's
0.1 mm / 0.1° resolution), ints as ints, flags (``O``/``C``, ``H``/``L``) as
written.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from vrteach.lang.errors import UserError
from vrteach.lang.span import Source, Span, span_of_offsets

AXES: tuple[str, ...] = ("fx", "fy", "fz", "tx", "ty", "tz")
"""Force (N) and torque (N·m) axes of a wrist force-torque sensor, in the tool frame."""

HEADER = "; vrteach program/1"

Arg = float | int | str


class ProgramError(UserError):
    """A program text or JSON document that cannot be read."""


def format_number(value: float | int) -> str:
    """``%.1f`` for floats (``-0.0`` stays ``-0.0``), decimal for ints."""
    if isinstance(value, bool):
        raise TypeError("a boolean is not a primitive argument")
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        raise ValueError(f"{value!r} is not a finite number")
    return format(value, ".1f")


@dataclass(frozen=True, slots=True)
class Range:
    """An allowable closed interval ``[low, high]`` for one sensor axis."""

    low: float
    high: float

    def __contains__(self, value: object) -> bool:
        return isinstance(value, (int, float)) and self.low <= value <= self.high


@dataclass(frozen=True, slots=True)
class Mode:
    """Force-torque ranges that guard a motion: a reading outside any range stops it.

    Axes not listed are unguarded. ``rule`` names the rule whose ``mode``
    clause set the ranges (for error reports).
    """

    ranges: tuple[tuple[str, Range], ...]
    rule: str | None = field(default=None, compare=False)

    @classmethod
    def of(cls, ranges: Mapping[str, tuple[float, float]], rule: str | None = None) -> Mode:
        """Build a mode from ``{"fz": (-20.0, 2.0), …}``; axes are sorted into AXES order."""
        unknown = sorted(set(ranges) - set(AXES))
        if unknown:
            raise ValueError(f"unknown force-torque axes {unknown}; the axes are {', '.join(AXES)}")
        items = tuple(
            (a, Range(float(ranges[a][0]), float(ranges[a][1]))) for a in AXES if a in ranges
        )
        return cls(items, rule)

    def get(self, axis: str) -> Range | None:
        """The range of ``axis``, or ``None`` when it is unguarded."""
        for name, rng in self.ranges:
            if name == axis:
                return rng
        return None

    def violation(self, reading: Mapping[str, float]) -> tuple[str, float, Range] | None:
        """The first axis whose reading is out of range, as ``(axis, value, range)``."""
        for axis, rng in self.ranges:
            value = reading.get(axis)
            if value is not None and not (rng.low <= value <= rng.high):
                return axis, value, rng
        return None

    def to_text(self) -> str:
        """``fz=-20.0..2.0 tz=-1.0..1.0``."""
        return " ".join(
            f"{a}={format_number(r.low)}..{format_number(r.high)}" for a, r in self.ranges
        )

    def to_json(self) -> dict[str, list[float]]:
        """``{"fz": [-20.0, 2.0], …}``."""
        return {a: [r.low, r.high] for a, r in self.ranges}


@dataclass(frozen=True, slots=True)
class Primitive:
    """One robot command: ``name`` (upper-case mnemonic) and its arguments.

    ``mode`` guards the motion; ``origin`` describes the task-level command
    and rule that produced it; ``span`` points at the rule text.
    """

    name: str
    args: tuple[Arg, ...] = ()
    mode: Mode | None = None
    origin: str | None = field(default=None, compare=False)
    span: Span | None = field(default=None, compare=False, repr=False)

    def command(self) -> str:
        """The RV-M1 command text without mode: ``MP 1.0,2.0,3.0,-90.0,0.0``."""
        if not self.args:
            return self.name
        parts = [a if isinstance(a, str) else format_number(a) for a in self.args]
        return f"{self.name} {','.join(parts)}"

    def to_line(self) -> str:
        """The program line, with its mode annotation when guarded."""
        text = self.command()
        if self.mode is not None and self.mode.ranges:
            text += f"  @mode {self.mode.to_text()}"
        return text

    def to_json(self) -> dict[str, Any]:
        """The primitive as a JSON-ready mapping."""
        out: dict[str, Any] = {"name": self.name, "args": list(self.args), "text": self.command()}
        if self.mode is not None:
            out["mode"] = self.mode.to_json()
        if self.origin is not None:
            out["origin"] = self.origin
        if self.span is not None:
            out["span"] = self.span.to_json()
        return out


@dataclass(frozen=True, slots=True)
class Program:
    """An ordered sequence of primitives."""

    primitives: tuple[Primitive, ...]

    def __iter__(self) -> Iterator[Primitive]:
        return iter(self.primitives)

    def __len__(self) -> int:
        return len(self.primitives)

    def __getitem__(self, index: int) -> Primitive:
        return self.primitives[index]

    def __add__(self, other: Program) -> Program:
        return Program(self.primitives + other.primitives)

    @classmethod
    def of(cls, primitives: Iterable[Primitive]) -> Program:
        """A program from any iterable of primitives."""
        return cls(tuple(primitives))

    def to_text(self) -> str:
        """The program file text (header line, one command a line, final newline)."""
        return HEADER + "\n" + "".join(p.to_line() + "\n" for p in self.primitives)

    def to_json(self) -> dict[str, Any]:
        """``{"format": "vrteach-program/1", "primitives": [...]}``."""
        return {"format": "vrteach-program/1", "primitives": [p.to_json() for p in self.primitives]}


_LINE = re.compile(r"\s*([A-Za-z]{1,3})(?:[ \t]+([^@;]*?))?\s*(?:@mode\s+([^;]*?))?\s*(?:;.*)?\Z")
_RANGE = re.compile(r"\s*(fx|fy|fz|tx|ty|tz)=([+-]?[0-9.]+)\.\.([+-]?[0-9.]+)\s*")
_INT = re.compile(r"[+-]?[0-9]+\Z")
_FLOAT = re.compile(r"[+-]?(?:[0-9]+\.[0-9]*|\.[0-9]+)\Z")


def _parse_arg(text: str) -> Arg:
    if _INT.match(text):
        return int(text)
    if _FLOAT.match(text):
        return float(text)
    return text


def parse_program(text: str, name: str = "<program>") -> Program:
    """Read a program text (as :meth:`Program.to_text` writes it).

    Blank lines and ``;`` comments are skipped; every other line must be a
    command. A malformed line is a :class:`ProgramError` at its position.
    """
    source = Source(name, text)
    primitives: list[Primitive] = []
    offset = 0
    for raw in text.splitlines(keepends=True):
        line = raw.rstrip("\r\n")
        start = offset
        offset += len(raw)
        stripped = line.strip()
        if not stripped or stripped.startswith(";"):
            continue
        match = _LINE.match(line)
        if match is None:
            lead = len(line) - len(line.lstrip())
            raise ProgramError(
                f"not a program line: {stripped!r}",
                span_of_offsets(source, start + lead, start + len(line)),
                code="program/syntax",
                hint="a line is a command such as 'MP 1.0,2.0,3.0,-90.0,0.0' or 'GC'",
            )
        mnemonic, args_text, mode_text = match.groups()
        args: tuple[Arg, ...] = ()
        if args_text:
            args = tuple(_parse_arg(a.strip()) for a in args_text.split(","))
        mode = None
        if mode_text:
            ranges: dict[str, tuple[float, float]] = {}
            pos = 0
            while pos < len(mode_text):
                rm = _RANGE.match(mode_text, pos)
                if rm is None:
                    at = start + match.start(3) + pos
                    raise ProgramError(
                        f"bad mode range {mode_text[pos:].split()[0]!r}",
                        span_of_offsets(source, at, start + match.end(3)),
                        code="program/bad-mode",
                        hint="write ranges as fz=-20.0..2.0, axes fx fy fz tx ty tz",
                    )
                ranges[rm.group(1)] = (float(rm.group(2)), float(rm.group(3)))
                pos = rm.end()
            mode = Mode.of(ranges)
        span = span_of_offsets(source, start, start + len(line))
        primitives.append(Primitive(mnemonic.upper(), args, mode, span=span))
    return Program(tuple(primitives))


def program_from_json(data: Mapping[str, Any]) -> Program:
    """Rebuild a program from :meth:`Program.to_json` output."""
    if data.get("format") != "vrteach-program/1":
        raise ProgramError(
            f"unknown program format {data.get('format')!r}; expected 'vrteach-program/1'",
            code="program/format",
        )
    prims: list[Primitive] = []
    for item in data.get("primitives", []):
        mode = None
        if "mode" in item:
            mode = Mode.of({a: (float(r[0]), float(r[1])) for a, r in item["mode"].items()})
        args = tuple(
            a if isinstance(a, (int, float, str)) else str(a) for a in item.get("args", [])
        )
        prims.append(Primitive(str(item["name"]), args, mode, origin=item.get("origin")))
    return Program(tuple(prims))


def dumps_json(program: Program) -> str:
    """The program as deterministic JSON text."""
    return json.dumps(program.to_json(), indent=2, sort_keys=True) + "\n"


def programs_equal(a: Sequence[Primitive], b: Sequence[Primitive]) -> bool:
    """Equality of command text and mode, the way the robot sees a program."""
    return len(a) == len(b) and all(
        x.command() == y.command() and x.mode == y.mode for x, y in zip(a, b, strict=True)
    )
