"""RV-M1 commands: specifications, validation, exact formatting and reply parsing.

Each mnemonic has a :class:`Spec` (argument names, kinds and ranges). A
:class:`Command` is a validated instance; :meth:`Command.text` is exactly what
goes on the wire (before the CR)::

    >>> parse_command("mp 120, 300.0, 50,-90,0").text()
    'MP 120.0,300.0,50.0,-90.0,0.0'
    >>> parse_command("10 MO 5,C").text()          # a program line, stored not run
    '10 MO 5,C'

Ranges the project's reference marks uncertain for the RV-M1 (tool length,
MS points, TI units, program length) are fields of :class:`Limits` with the
reference's values as defaults.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from functools import cache

from vrteach.robot.errors import CommandError, ReplyError
from vrteach.robot.kinematics import Pose

Value = float | int | str


class Kind(Enum):
    """What a command does, which decides how the host treats it."""

    MOTION = "motion"
    """Moves the arm; the pose after it is checked by WH on resume."""
    HAND = "hand"
    """Opens or closes the hand."""
    SETTING = "setting"
    """Changes a controller setting (speed, tool length, grip force)."""
    MEMORY = "memory"
    """Defines, stores or clears positions or the program."""
    CONTROL = "control"
    """Timer, reset, program run."""
    QUERY = "query"
    """Answers with one reply line."""


@dataclass(frozen=True, slots=True)
class ArgSpec:
    """One argument: ``kind`` is ``"num"`` (0.1 resolution), ``"int"``, ``"flag"`` or
    ``"len"`` (0.1 resolution, sent as a whole number when it is one: ``TL 150``, the form
    every RV-M1 driver the reference saw sends)."""

    name: str
    kind: str
    low: float = 0.0
    high: float = 0.0
    flags: str = ""

    def signature(self) -> str:
        """The argument as shown in messages: ``n``, ``O|C``."""
        return "|".join(self.flags) if self.kind == "flag" else self.name


@dataclass(frozen=True, slots=True)
class Spec:
    """The shape of one mnemonic."""

    name: str
    args: tuple[ArgSpec, ...]
    required: int
    kind: Kind
    summary: str
    reply: str | None = None
    """``"pose"`` (WH, PR), ``"digit"`` (ER) or ``None`` (no reply at all)."""

    def signature(self) -> str:
        """``n, k[, O|C]``."""
        head = ", ".join(a.signature() for a in self.args[: self.required])
        tail = "".join(f"[, {a.signature()}]" for a in self.args[self.required :])
        return head + tail


@dataclass(frozen=True, slots=True)
class Limits:
    """Numeric ranges of the RV-M1 command language (uncertain ones configurable)."""

    positions: tuple[int, int] = (1, 629)
    speed: tuple[int, int] = (0, 9)
    tool_length: tuple[float, float] = (0.0, 300.0)
    """[U] the CR-series range; the RV-M1's is not known."""
    ms_points: tuple[int, int] = (1, 99)
    """[U] interpolation points of ``MS n,k``."""
    mc_span: int = 99
    """[R] at most this many positions between the ends of ``MC a,b``."""
    timer: tuple[int, int] = (0, 32767)
    """[U] ``TI t`` in 0.1 s steps."""
    program_lines: tuple[int, int] = (1, 2048)
    """[U] program line numbers."""
    coordinate: float = 999.9
    """Largest |value| of a coordinate or distance argument (the reply field width)."""
    grip: tuple[int, int] = (0, 15)
    grip_time: tuple[int, int] = (0, 99)


DEFAULT_LIMITS = Limits()


def _num(name: str, bound: float) -> ArgSpec:
    return ArgSpec(name, "num", -bound, bound)


def _int(name: str, rng: tuple[int, int]) -> ArgSpec:
    return ArgSpec(name, "int", rng[0], rng[1])


@cache
def specs(limits: Limits = DEFAULT_LIMITS) -> dict[str, Spec]:
    """The command table for ``limits``, by mnemonic."""
    c = limits.coordinate
    pos = limits.positions
    hand = ArgSpec("hand", "flag", flags="OC")
    pose = tuple(_num(n, c) for n in ("x", "y", "z", "p", "r"))
    m, h, s, q, k = Kind.MOTION, Kind.HAND, Kind.SETTING, Kind.MEMORY, Kind.CONTROL
    table = [
        Spec("NT", (), 0, m, "nest: drive to the mechanical origin (needed after power-on)"),
        Spec("OG", (), 0, m, "move to the origin posture set by NT"),
        Spec("MP", pose, 5, m, "move to a pose (joint interpolation)"),
        Spec(
            "MJ",
            tuple(
                ArgSpec(n, "num", -w, w)
                for n, w in (("w", 300.0), ("s", 130.0), ("e", 110.0), ("p", 180.0), ("r", 360.0))
            ),
            5,
            m,
            "turn each joint by an angle (waist, shoulder, elbow, pitch, roll)",
        ),
        Spec("DW", tuple(_num(n, c) for n in ("dx", "dy", "dz")), 3, m, "move by a delta"),
        Spec("MO", (_int("n", pos), hand), 1, m, "move to position n"),
        Spec(
            "MS",
            (_int("n", pos), _int("k", limits.ms_points), hand),
            2,
            m,
            "move straight to position n through k interpolation points",
        ),
        Spec("MC", (_int("a", pos), _int("b", pos)), 2, m, "move through positions a…b"),
        Spec(
            "MT",
            (_int("n", pos), _num("d", c), hand),
            2,
            m,
            "move to position n offset by d mm along the tool axis",
        ),
        Spec(
            "MA", (_int("a", pos), _int("b", pos), hand), 2, m, "move to position a displaced by b"
        ),
        Spec("IP", (), 0, m, "move to the next position number"),
        Spec("DP", (), 0, m, "move to the previous position number"),
        Spec("PD", (_int("n", pos), *pose), 6, q, "define position n by coordinates"),
        Spec("HE", (_int("n", pos),), 1, q, "store the current pose as position n"),
        Spec("PC", (_int("a", pos), _int("b", pos)), 1, q, "clear positions a…b"),
        Spec("NW", (), 0, q, "delete the program and all positions"),
        Spec(
            "SP",
            (_int("n", limits.speed), ArgSpec("accel", "flag", flags="HL")),
            1,
            s,
            "speed 0–9 (H/L acceleration)",
        ),
        Spec(
            "TL",
            (ArgSpec("length", "len", limits.tool_length[0], limits.tool_length[1]),),
            1,
            s,
            "tool length in mm",
        ),
        Spec(
            "GP",
            (
                _int("start", limits.grip),
                _int("hold", limits.grip),
                _int("time", limits.grip_time),
            ),
            3,
            s,
            "grip force: starting, retained, starting-force time",
        ),
        Spec("GO", (), 0, h, "open the hand"),
        Spec("GC", (), 0, h, "close the hand"),
        Spec("TI", (_int("t", limits.timer),), 1, k, "wait t × 0.1 s"),
        Spec("RS", (), 0, k, "reset the error state"),
        Spec(
            "RN",
            (_int("a", limits.program_lines), _int("b", limits.program_lines)),
            1,
            k,
            "run the stored program from line a (to b)",
        ),
        Spec("WH", (), 0, Kind.QUERY, "read the current pose", reply="pose"),
        Spec("PR", (_int("n", pos),), 1, Kind.QUERY, "read position n", reply="pose"),
        Spec("ER", (), 0, Kind.QUERY, "read the error state 0/1/2", reply="digit"),
    ]
    return {spec.name: spec for spec in table}


def _fmt(value: Value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, int):
        return str(value)
    # -0.0 would be sent as "-0.0": the controller's number reader need not accept it.
    return format(round(value, 1) + 0.0, ".1f")


@dataclass(frozen=True, slots=True)
class Command:
    """A validated RV-M1 command; ``line`` set makes it a stored program line."""

    name: str
    args: tuple[Value, ...] = ()
    line: int | None = None

    @property
    def spec(self) -> Spec:
        """The command's specification (default limits)."""
        return specs()[self.name]

    @property
    def kind(self) -> Kind:
        """What the command does (a program line is memory)."""
        return Kind.MEMORY if self.line is not None else self.spec.kind

    def text(self) -> str:
        """The exact wire text, without the line ending."""
        body = self.name if not self.args else f"{self.name} {','.join(_fmt(a) for a in self.args)}"
        return body if self.line is None else f"{self.line} {body}"

    def __str__(self) -> str:
        return self.text()


_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)\Z")
_HEAD = re.compile(r"\s*(?:([0-9]+)\s+)?([A-Za-z]{2})(.*)\Z", re.DOTALL)


def _check_arg(name: str, spec: ArgSpec, value: Value) -> Value:
    where = f"{name} {spec.name}"
    if spec.kind == "flag":
        text = str(value).strip().upper()
        if len(text) != 1 or text not in spec.flags:
            choices = " or ".join(spec.flags)
            raise CommandError(
                f"{name} {spec.name} must be {choices}, got {str(value)!r}", code="robot/bad-flag"
            )
        return text
    if isinstance(value, str):
        text = value.strip()
        if not _NUMBER.match(text):
            raise CommandError(f"{where} = {text!r} is not a number", code="robot/not-a-number")
        number: float = float(text)
        integral_text = "." not in text
    elif isinstance(value, bool):
        raise CommandError(f"{where} = {value!r} is not a number", code="robot/not-a-number")
    else:
        number = float(value)
        integral_text = isinstance(value, int)
    if not math.isfinite(number):
        raise CommandError(f"{where} = {number!r} is not a number", code="robot/not-a-number")
    shown = _show(number)
    if spec.kind == "int":
        if number != int(number) or (isinstance(value, str) and not integral_text):
            raise CommandError(f"{where} = {shown} must be a whole number", code="robot/not-int")
        result: Value = int(number)
    else:
        if abs(number * 10.0 - round(number * 10.0)) > 1e-6:
            raise CommandError(
                f"{where} = {shown} is finer than the RV-M1's 0.1 resolution",
                code="robot/resolution",
            )
        result = round(number, 1) + 0.0
        if spec.kind == "len" and result == int(result):
            result = int(result)
    if not (spec.low <= number <= spec.high):
        raise CommandError(
            f"{where} = {shown} is out of range {_show(spec.low)}..{_show(spec.high)}",
            code="robot/out-of-range",
        )
    return result


def _show(number: float) -> str:
    return str(int(number)) if number == int(number) and abs(number) < 1e15 else repr(number)


def make_command(
    name: str,
    args: Sequence[Value] = (),
    line: int | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> Command:
    """A validated :class:`Command`; :class:`CommandError` says what is wrong."""
    key = name.strip().upper()
    table = specs(limits)
    spec = table.get(key)
    if spec is None:
        raise CommandError(
            f"unknown RV-M1 command {name.strip()!r}",
            code="robot/unknown-command",
            hint="known commands: " + " ".join(sorted(table)),
        )
    count, most = len(args), len(spec.args)
    if not (spec.required <= count <= most):
        if spec.required == most:
            want = f"{most} argument{'s' if most != 1 else ''}"
        else:
            want = f"{spec.required} to {most} arguments"
        shape = f" ({spec.signature()})" if most else ""
        raise CommandError(f"{key} takes {want}{shape}, got {count}", code="robot/arity")
    values = tuple(_check_arg(key, a, v) for a, v in zip(spec.args, args, strict=False))
    if key == "MC" and abs(int(values[0]) - int(values[1])) > limits.mc_span:
        raise CommandError(
            f"MC a..b spans {abs(int(values[0]) - int(values[1])) + 1} positions; "
            f"at most {limits.mc_span + 1}",
            code="robot/out-of-range",
        )
    if line is not None:
        low, high = limits.program_lines
        if not (low <= line <= high):
            raise CommandError(
                f"program line {line} is out of range {low}..{high}", code="robot/out-of-range"
            )
        if spec.kind is Kind.QUERY:
            raise CommandError(f"{key} cannot be stored in a program", code="robot/not-storable")
    return Command(key, values, line)


def parse_command(text: str, limits: Limits = DEFAULT_LIMITS) -> Command:
    """Read one command line (``MP 1,2,3,-90,0``, ``GP10, 5, 3``, ``10 MO 5``)."""
    stripped = text.strip()
    if not stripped:
        raise CommandError("empty command", code="robot/empty")
    match = _HEAD.match(stripped)
    if match is None:
        raise CommandError(
            f"not an RV-M1 command: {stripped!r}",
            code="robot/syntax",
            hint="a command is a two-letter mnemonic and comma-separated arguments: MO 5,C",
        )
    line_text, name, rest = match.groups()
    rest = rest.strip()
    if rest and not (rest[0].isdigit() or rest[0] in "+-." or text.strip()[2:3].isspace()):
        raise CommandError(
            f"unknown RV-M1 command {stripped.split()[0]!r}", code="robot/unknown-command"
        )
    args: list[Value] = [a.strip() for a in rest.split(",")] if rest else []
    return make_command(name, args, int(line_text) if line_text else None, limits)


_FIELD = re.compile(r"\s*([+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+))\s*\Z")


def parse_pose(line: str, command: str = "WH") -> Pose:
    """Parse a WH/PR reply: five comma-separated signed decimals, leading zeros optional."""
    fields = line.strip().split(",")
    values: list[float] = []
    for field in fields:
        match = _FIELD.match(field)
        if match is None:
            break
        values.append(float(match.group(1)))
    if len(fields) != 5 or len(values) != 5:
        raise ReplyError(
            f"{command} reply must be 5 comma-separated numbers, got {line.strip()!r}",
            code="robot/bad-reply",
        )
    return Pose(*(v + 0.0 for v in values))


def parse_error_state(line: str) -> int:
    """Parse an ER reply: one digit 0 (no error), 1 (Error Mode I) or 2 (Error Mode II)."""
    text = line.strip()
    if text not in ("0", "1", "2"):
        raise ReplyError(
            f"ER reply must be one digit 0, 1 or 2, got {text!r}", code="robot/bad-reply"
        )
    return int(text)


def _reply_field(value: float) -> str:
    text = format(round(value, 1) + 0.0, "+.1f")
    # The RV-M1 drops a leading zero before the point (reference §2.4): "+.5".
    return text.replace("+0.", "+.").replace("-0.", "-.")


def format_pose_reply(pose: Sequence[float]) -> str:
    """A WH/PR reply line as the controller writes it: ``+51.0,-88.3,+.5,-90.0,+.0``."""
    return ",".join(_reply_field(v) for v in pose)
