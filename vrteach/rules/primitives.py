"""``defprimitive``: robot commands with typed, bounded arguments.

::

    (defprimitive MP "Move to a pose with joint interpolation."
      (x number -1000 1000 mm)
      (y number -1000 1000 mm)
      (z number -1000 1000 mm)
      (pitch number -90 90 deg)
      (roll number -180 180 deg))
    (defprimitive SP "Set the speed." (speed int 0 9) (accel flag (H L) optional))
    (defprimitive GC "Close the hand.")

An argument clause is ``(name number low high [unit] [optional])``,
``(name int low high [unit] [optional])`` or ``(name flag (A B …) [optional])``;
optional arguments come last. ``(resolution 0.1)`` sets the rounding step of
``number`` arguments (default 0.1: the RV-M1's 0.1 mm / 0.1°); values are
rounded half-to-even on that step and then checked against the range.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

from vrteach.lang.forms import Float, Form, Int, List, Str, Symbol
from vrteach.lang.span import Span
from vrteach.lang.values import Value, describe
from vrteach.rules.errors import RuleSyntaxError
from vrteach.rules.program import Arg, format_number

__all__ = ["ArgProblem", "ParamSpec", "PrimitiveSpec", "compile_defprimitive", "rounded"]

KINDS = ("number", "int", "flag")


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One argument of a primitive: its name, kind, bounds or flags, unit and optionality."""

    name: str
    kind: str  # "number", "int" or "flag"
    low: float | None = None
    high: float | None = None
    flags: tuple[str, ...] = ()
    unit: str = ""
    optional: bool = False

    def describe(self) -> str:
        """``x (mm, -1000.0..1000.0)``, ``accel (H or L, optional)``."""
        if self.kind == "flag":
            text = " or ".join(self.flags)
        else:
            text = f"{_num(self.low)}..{_num(self.high)}"
            if self.kind == "int":
                text = f"integer {text}"
            if self.unit:
                text = f"{self.unit}, {text}"
        if self.optional:
            text += ", optional"
        return f"{self.name} ({text})"


def _num(value: float | None) -> str:
    if value is None:
        return "?"
    return str(int(value)) if float(value).is_integer() else repr(float(value))


class ArgProblem(Exception):
    """Raised by :meth:`PrimitiveSpec.build`: ``code`` and a message without context."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


@dataclass(frozen=True)
class PrimitiveSpec:
    """A declared robot primitive."""

    name: str
    params: tuple[ParamSpec, ...]
    resolution: float = 0.1
    doc: str = ""
    span: Span | None = None
    formats: dict[int, str] = field(init=False, repr=False, compare=False, default_factory=dict)
    """The ``%`` format of the command text per argument count (``MP %.1f,…``)."""

    def __post_init__(self) -> None:
        # Precomputed once: the hot loop of the engine reads these.
        required = sum(1 for p in self.params if not p.optional)
        object.__setattr__(self, "_min", required)
        object.__setattr__(self, "_max", len(self.params))
        object.__setattr__(
            self, "_numbers", all(p.kind == "number" and not p.optional for p in self.params)
        )
        fast = None
        if all(p.kind == "number" and not p.optional for p in self.params):
            fast = _fast_checker(
                tuple(float(p.low) for p in self.params),  # type: ignore[arg-type]
                tuple(float(p.high) for p in self.params),  # type: ignore[arg-type]
            )
        object.__setattr__(self, "_fast", fast)
        formats: dict[int, str] = {}
        for count in range(required, len(self.params) + 1):
            codes = [
                "%.1f" if p.kind == "number" else "%d" if p.kind == "int" else "%s"
                for p in self.params[:count]
            ]
            formats[count] = f"{self.name} {','.join(codes)}" if codes else self.name
        object.__setattr__(self, "formats", formats)
        # %.1f of a number is its text rounded to 0.1 already (half to even, as round()).
        exact = self.resolution in (0.1, 0.0)
        object.__setattr__(self, "_exact", exact)
        # Lines repeat (the same move computed again after the world changed): per argument
        # count of numbers only, each distinct line is kept under the exact bytes of its
        # numbers (-0.0 equals 0.0 but prints differently, so equal tuples would not do).
        packers = {
            count: struct.Struct(f"{count}d").pack
            for count in formats
            if exact and count and all(p.kind == "number" for p in self.params[:count])
        }
        object.__setattr__(self, "_packers", packers)
        object.__setattr__(self, "_lines", {})
        object.__setattr__(self, "_liners", {})

    @property
    def key(self) -> str:
        """The lower-case name primitives are looked up by."""
        return self.name.lower()

    @property
    def min_args(self) -> int:
        """The number of required arguments."""
        return self._min  # type: ignore[attr-defined,no-any-return]

    def line(self, args: tuple[Arg, ...]) -> str:
        """The command text of checked but not yet rounded ``args``, rounded as the program is."""
        return self.liner(len(args))(args)

    def liner(self, count: int) -> Callable[[tuple[Arg, ...]], str]:
        """:meth:`line` for ``count`` arguments (one function per count, made on first use)."""
        liners: dict[int, Callable[[tuple[Arg, ...]], str]] = self._liners  # type: ignore[attr-defined]
        found = liners.get(count)
        if found is None:
            found = liners[count] = self._make_liner(count)
        return found

    def _make_liner(self, count: int) -> Callable[[tuple[Arg, ...]], str]:
        text = self.formats[count]
        if not self._exact:  # type: ignore[attr-defined]
            step = self.resolution
            return lambda args: text % rounded(step, args)
        pack = self._packers.get(count)  # type: ignore[attr-defined]
        if pack is None:
            return lambda args: text % args
        lines: dict[bytes, str] = self._lines  # type: ignore[attr-defined]

        def line(args: tuple[Arg, ...]) -> str:
            key = pack(*args)
            found = lines.get(key)
            if found is None:
                if len(lines) >= _MAX_LINES:  # a bound on what a long session keeps
                    lines.clear()
                found = lines[key] = text % args
            return found

        return line

    def check(self, values: Sequence[Value]) -> tuple[Arg, ...]:
        """Like :meth:`build` but without rounding (the engine rounds when it materialises).

        Floats within the declared bounds are passed through; a bound on the
        0.1 grid keeps a value rounded onto that grid within it, so only
        values outside the bounds need the exact (rounded) check.
        """
        fast = self._fast  # type: ignore[attr-defined]
        if fast is not None:
            checked = fast(values)
            if checked is not None:
                return checked  # type: ignore[no-any-return]
        return self.build(values)

    def signature(self) -> str:
        """``MP x,y,z,pitch,roll`` (optional arguments in brackets)."""
        names = [f"[{p.name}]" if p.optional else p.name for p in self.params]
        return f"{self.name} {','.join(names)}" if names else self.name

    def build(self, values: Sequence[Value]) -> tuple[Arg, ...]:
        """Check, round and convert argument values; :class:`ArgProblem` when they do not fit."""
        params = self.params
        if len(values) > len(params) or len(values) < self.min_args:
            want = (
                str(len(params))
                if self.min_args == len(params)
                else f"{self.min_args} to {len(params)}"
            )
            raise ArgProblem(
                "rule/primitive-arity",
                f"{self.name} takes {want} argument{'s' if want != '1' else ''} "
                f"({self.signature()}), got {len(values)}",
            )
        convert = self._convert
        return tuple([convert(param, value) for param, value in zip(params, values, strict=False)])

    def check_first(self, values: Sequence[Value]) -> None:
        """Check the first arguments of a call whose others are not known yet (``vrteach
        check``): :class:`ArgProblem` when they already cannot fit."""
        if len(values) > len(self.params):
            self.build(values)  # the arity error
        for param, value in zip(self.params, values, strict=False):
            self._convert(param, value)

    def _convert(self, param: ParamSpec, value: Value) -> Arg:
        """One argument checked, rounded and converted."""
        step = self.resolution
        kind = param.kind
        tv = type(value)
        if kind == "number":
            if tv is not float and tv is not int:
                raise self._type(param, value, "a number")
            v = float(value)  # type: ignore[arg-type]
            if not math.isfinite(v):
                raise self._type(param, value, "a finite number")
            if step == 0.1:
                v = round(v, 1)
            elif step > 0:
                v = round(v / step) * step
            if not (param.low <= v <= param.high):  # type: ignore[operator]
                raise self._range(param, v)
            return v
        if kind == "int":
            if tv is float and value.is_integer():  # type: ignore[union-attr]
                value = int(value)  # type: ignore[arg-type]
            elif tv is not int:
                raise self._type(param, value, "an integer")
            if not (param.low <= value <= param.high):  # type: ignore[operator]
                raise self._range(param, value)  # type: ignore[arg-type]
            return value  # type: ignore[return-value]
        name = value.name.upper() if tv is Symbol else value if tv is str else None  # type: ignore[union-attr]
        if name is None or name.upper() not in param.flags:  # type: ignore[union-attr]
            raise ArgProblem(
                "rule/primitive-type",
                f"{self.name} argument {param.name} must be one of "
                f"{', '.join(param.flags)}, not {describe(value)}",
            )
        return name.upper()  # type: ignore[union-attr]

    def _type(self, param: ParamSpec, value: Value, want: str) -> ArgProblem:
        return ArgProblem(
            "rule/primitive-type",
            f"{self.name} argument {param.name} must be {want}, not {describe(value)}",
        )

    def _range(self, param: ParamSpec, value: float | int) -> ArgProblem:
        shown = format_number(value)
        unit = f" {param.unit}" if param.unit else ""
        return ArgProblem(
            "rule/primitive-range",
            f"{self.name} argument {param.name} = {shown} is out of range "
            f"{_num(param.low)}..{_num(param.high)}{unit}",
        )


FastCheck = Callable[[Sequence[Value]], "tuple[Arg, ...] | None"]


def _fast_checker(lows: tuple[float, ...], highs: tuple[float, ...]) -> FastCheck:
    """A check for all-float arguments within bounds; ``None`` sends the caller to the full check.

    Unrolled for three and five arguments (MT/DW and MP/MS/PD), where the
    engine spends its time; a loop otherwise.
    """
    f = float
    if len(lows) == 5:
        l0, l1, l2, l3, l4 = lows
        h0, h1, h2, h3, h4 = highs

        def check5(values: Sequence[Value]) -> tuple[Arg, ...] | None:
            if len(values) != 5:
                return None
            a, b, c, d, e = values
            if (
                type(a) is f
                and type(b) is f
                and type(c) is f
                and type(d) is f
                and type(e) is f
                and l0 <= a <= h0
                and l1 <= b <= h1
                and l2 <= c <= h2
                and l3 <= d <= h3
                and l4 <= e <= h4
            ):
                return (a, b, c, d, e)
            return None

        return check5
    if len(lows) == 3:
        l0, l1, l2 = lows
        h0, h1, h2 = highs

        def check3(values: Sequence[Value]) -> tuple[Arg, ...] | None:
            if len(values) != 3:
                return None
            a, b, c = values
            if (
                type(a) is f
                and type(b) is f
                and type(c) is f
                and l0 <= a <= h0
                and l1 <= b <= h1
                and l2 <= c <= h2
            ):
                return (a, b, c)
            return None

        return check3
    count = len(lows)

    def check(values: Sequence[Value]) -> tuple[Arg, ...] | None:
        if len(values) != count:
            return None
        for value, low, high in zip(values, lows, highs, strict=True):
            if type(value) is not f or not (low <= value <= high):
                return None
        return tuple(values)  # type: ignore[arg-type]

    return check


def _syntax(message: str, span: Span | None, hint: str | None = None) -> RuleSyntaxError:
    return RuleSyntaxError(message, span, code="rule/syntax", hint=hint)


_ARG_HINT = (
    "an argument is (name number low high [unit] [optional]), (name int low high [optional]) "
    "or (name flag (A B) [optional])"
)


def _number(form: Form, what: str) -> float:
    if type(form) in (Int, Float):
        return float(form.value)  # type: ignore[union-attr]
    raise _syntax(f"{what} must be a number", form.span, _ARG_HINT)


def compile_defprimitive(form: List) -> PrimitiveSpec:
    """Build a :class:`PrimitiveSpec` from a ``(defprimitive NAME ["doc"] clause…)`` form."""
    items = form.items
    if len(items) < 2 or type(items[1]) is not Symbol:
        raise _syntax(
            'defprimitive needs a name: (defprimitive NAME ["doc"] (arg kind …) …)', form.span
        )
    name = items[1].name
    rest = list(items[2:])
    doc = ""
    if rest and type(rest[0]) is Str:
        doc = cast(Str, rest.pop(0)).value
    params: list[ParamSpec] = []
    resolution = 0.1
    seen: set[str] = set()
    for clause in rest:
        if type(clause) is not List or not clause.items or type(clause.items[0]) is not Symbol:
            raise _syntax(
                f"defprimitive {name}: expected an argument clause", clause.span, _ARG_HINT
            )
        parts = clause.items
        head = parts[0].name  # type: ignore[union-attr]
        if head.lower() == "resolution" and len(parts) == 2 and type(parts[1]) in (Int, Float):
            resolution = float(parts[1].value)  # type: ignore[union-attr]
            if resolution < 0:
                raise _syntax("resolution must not be negative", parts[1].span)
            continue
        if len(parts) < 2 or type(parts[1]) is not Symbol or parts[1].key not in KINDS:
            raise _syntax(
                f"defprimitive {name}: argument '{head}' needs a kind: number, int or flag",
                clause.span,
                _ARG_HINT,
            )
        if head.lower() in seen:
            raise _syntax(f"defprimitive {name}: argument '{head}' appears twice", clause.span)
        seen.add(head.lower())
        kind = parts[1].key
        tail = list(parts[2:])
        optional = False
        if tail and type(tail[-1]) is Symbol and tail[-1].key == "optional":
            optional = True
            tail.pop()
        if params and params[-1].optional and not optional:
            raise _syntax(
                f"defprimitive {name}: required argument '{head}' after an optional one",
                clause.span,
            )
        if kind == "flag":
            if len(tail) != 1 or type(tail[0]) is not List or not tail[0].items:
                raise _syntax(
                    f"defprimitive {name}: flag '{head}' lists its values: ({head} flag (A B))",
                    clause.span,
                )
            flags = []
            for f in tail[0].items:
                if type(f) is not Symbol:
                    raise _syntax("a flag value is a symbol", f.span)
                flags.append(f.name.upper())
            params.append(ParamSpec(head, kind, flags=tuple(flags), optional=optional))
            continue
        if len(tail) not in (2, 3):
            raise _syntax(
                f"defprimitive {name}: argument '{head}' needs its range: "
                f"({head} {kind} low high [unit])",
                clause.span,
                _ARG_HINT,
            )
        low = _number(tail[0], "the low bound")
        high = _number(tail[1], "the high bound")
        if low > high:
            raise _syntax(f"defprimitive {name}: argument '{head}' has low > high", clause.span)
        unit = ""
        if len(tail) == 3:
            if type(tail[2]) is not Symbol:
                raise _syntax("a unit is a symbol (mm, deg, s…)", tail[2].span, _ARG_HINT)
            unit = tail[2].name
        params.append(ParamSpec(head, kind, low, high, unit=unit, optional=optional))
    return PrimitiveSpec(name.upper(), tuple(params), resolution, doc, form.span)


_MAX_LINES = 1 << 16
"""At most this many distinct lines are kept per primitive (see :meth:`PrimitiveSpec.line`)."""


def rounded(step: float, args: tuple[Any, ...]) -> tuple[Any, ...]:
    """The arguments rounded to a primitive's resolution ``step`` (floats only; 0: as they are)."""
    if not step:
        return args
    return tuple(
        (round(a, 1) if step == 0.1 else round(a / step) * step) if type(a) is float else a
        for a in args
    )
