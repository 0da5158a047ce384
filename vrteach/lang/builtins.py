"""The builtin functions: arithmetic, comparison, math, vectors, lists, ``error``.

Number rules: ``+ - * mod abs min max`` keep integers when every argument is
an integer; ``/`` always gives a float (``(/ 6 3)`` is ``2.0``), so a
result's type never depends on whether a division happens to be exact.
Integer results beyond ±2**63 and non-finite float results are
``eval/overflow`` errors: nothing evaluates to ``inf`` or ``nan``.
Angles are in degrees (``sin``, ``cos``, ``tan``, ``asin``, ``acos``,
``atan``, ``atan2``); ``sinr``, ``cosr``, ``tanr`` take radians. Booleans
are not numbers.

Vectors (``vec``) are immutable tuples of floats
(:class:`~vrteach.lang.values.Vector`) that only these builtins compute
with, of at most :data:`MAX_VECTOR` elements. Their arithmetic is one IEEE
operation per element, as numpy's was; ``dot`` and ``norm`` still sum with
numpy, so that their results stay the ones they always were.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from decimal import ROUND_HALF_UP, Context, Decimal
from itertools import pairwise
from operator import add, mul, neg, sub

import numpy as np

from vrteach.lang.registry import (
    ANY,
    CORE,
    INTEGER,
    NUM_OR_VECTOR,
    NUMBER,
    SEQUENCE,
    SIZED,
    STRING,
    VECTOR,
    Fail,
)
from vrteach.lang.values import Value, Vector, format_value, new_vector, values_equal

_INT_LIMIT = 2**63
_FLOAT_INT = 2**1023  # an integer within it converts to a float without overflow
MAX_VECTOR = 10_000
"""The longest vector ``vec`` builds."""


def _int(value: int) -> int:
    if -_INT_LIMIT <= value <= _INT_LIMIT:
        return value
    raise Fail(
        "integer result is out of range (beyond ±2**63)",
        code="eval/overflow",
        hint="use floats for very large magnitudes",
    )


def _float(value: float) -> float:
    if math.isfinite(value):
        return value
    raise Fail(
        f"the result is not a finite number ({value!r})",
        code="eval/overflow",
        hint="the numbers are too large for a float",
    )


def _num(value: float) -> int | float:
    if type(value) is float and value - value == 0.0:  # finite (inf - inf and nan are nan)
        return value
    return _int(value) if type(value) is int else _float(value)


def _vec(items: Iterable[float]) -> Vector:
    result = new_vector(Vector, items)
    for x in result:
        if x - x != 0.0:  # inf - inf and nan - nan are nan
            raise Fail("the result has a non-finite element", code="eval/overflow")
    return result


def _to_float(value: int | float, arg: int | None = None) -> float:
    try:
        return float(value)
    except OverflowError:
        raise Fail("integer is too large for a float", code="eval/overflow", arg=arg) from None


# --- arithmetic ------------------------------------------------------------


@CORE.builtin(
    "+",
    rest=NUMBER,
    syntax="(+ number…)",
    doc="The sum, added left to right; `(+)` is 0.",
)
def _add(*args: int | float) -> Value:
    # A left fold, not sum(): sum() turns -0.0 + -0.0 into 0.0 and, from Python 3.12 on,
    # compensates rounding, so the same rule would give other doubles on other Pythons.
    if len(args) == 2:
        x, y = args
        if type(x) is float and type(y) is float:  # the commonest call: one IEEE addition
            r = x + y
            if r - r == 0.0:
                return r
    if not args:
        return 0
    result = args[0]
    for value in args[1:]:
        result = result + value
    return _num(result)


@CORE.builtin(
    "-",
    rest=NUMBER,
    min_args=1,
    syntax="(- number number…)",
    doc="The first number minus the rest; `(- x)` is the negation.",
)
def _sub(first: int | float, *rest: int | float) -> Value:
    if len(rest) == 1 and type(first) is float and type(rest[0]) is float:
        r = first - rest[0]
        if r - r == 0.0:
            return r
    if not rest:
        return _num(-first)
    result = first
    for value in rest:
        result = result - value
    return _num(result)


@CORE.builtin("*", rest=NUMBER, syntax="(* number…)", doc="The product; `(*)` is 1.")
def _mul(*args: int | float) -> Value:
    if len(args) == 2:
        x, y = args
        if type(x) is float and type(y) is float:  # 1 * x * y is x * y for a float x
            r = x * y
            if r - r == 0.0:
                return r
    if not args:
        return 1
    result: int | float = args[0]
    for value in args[1:]:
        result = result * value
        if type(result) is int and not -_INT_LIMIT <= result <= _INT_LIMIT:
            return _int(result)  # stops a chain of huge products early
    return _num(result)


@CORE.builtin(
    "/",
    rest=NUMBER,
    min_args=1,
    syntax="(/ number number…)",
    doc="The first number divided by the rest, always a float; `(/ x)` is 1/x. Dividing "
    "by zero is an error.",
)
def _div(first: int | float, *rest: int | float) -> Value:
    if len(rest) == 1 and type(first) is float:
        y = rest[0]
        if type(y) is float and y != 0.0:
            r = first / y
            if r - r == 0.0:
                return r
    if not rest:
        first, rest = 1, (first,)
        offset = 0
    else:
        offset = 1
    result = _to_float(first, 0)
    for index, value in enumerate(rest):
        if value == 0:
            raise Fail("division by zero", code="eval/division-by-zero", arg=index + offset)
        result = result / _to_float(value, index + offset)
    return _float(result)


@CORE.builtin(
    "mod",
    args=(NUMBER, NUMBER),
    syntax="(mod number divisor)",
    doc="The remainder with the sign of the divisor (`(mod -1 3)` is 2); integer for integers.",
)
def _mod(value: int | float, divisor: int | float) -> Value:
    if divisor == 0:
        raise Fail("division by zero", code="eval/division-by-zero", arg=1)
    return _num(value % divisor)


@CORE.builtin("abs", args=(NUMBER,), syntax="(abs number)", doc="The absolute value.")
def _abs(value: int | float) -> Value:
    return _num(abs(value))


@CORE.builtin(
    "min",
    rest=NUMBER,
    min_args=1,
    syntax="(min number…)",
    doc="The smallest argument (the first of equals), as given.",
)
def _min(*args: int | float) -> Value:
    return min(args)


@CORE.builtin(
    "max",
    rest=NUMBER,
    min_args=1,
    syntax="(max number…)",
    doc="The largest argument (the first of equals), as given.",
)
def _max(*args: int | float) -> Value:
    return max(args)


# Enough digits for any finite double to be quantized exactly.
_WIDE = Context(prec=800, Emax=999_999, Emin=-999_999)


def _decimal(value: int | float) -> Decimal:
    # The shortest decimal text of a float is what people wrote and expect
    # rounded: (round 2.675 2) is 2.68, although the double is 2.67499….
    return Decimal(repr(value)) if type(value) is float else Decimal(value)


@CORE.builtin(
    "round",
    args=(NUMBER, INTEGER),
    min_args=1,
    syntax="(round number [decimals])",
    doc="Round half away from zero: to an integer, or to a float with `decimals` places "
    "(`(round 2.675 2)` is 2.68).",
)
def _round(value: int | float, decimals: int | None = None) -> Value:
    if decimals is None:
        if type(value) is int:
            return value
        exact = _decimal(value).quantize(Decimal(1), rounding=ROUND_HALF_UP, context=_WIDE)
        return _int(int(exact))
    if not 0 <= decimals <= 15:
        raise Fail("decimals must be from 0 to 15", code="eval/domain", arg=1)
    exponent = Decimal(1).scaleb(-decimals)
    exact = _decimal(value).quantize(exponent, rounding=ROUND_HALF_UP, context=_WIDE)
    return _float(float(exact))


@CORE.builtin(
    "floor",
    args=(NUMBER,),
    syntax="(floor number)",
    doc="The largest integer not above the number.",
)
def _floor(value: int | float) -> Value:
    return _int(math.floor(value))


@CORE.builtin(
    "ceil",
    args=(NUMBER,),
    syntax="(ceil number)",
    doc="The smallest integer not below the number.",
)
def _ceil(value: int | float) -> Value:
    return _int(math.ceil(value))


@CORE.builtin(
    "sqrt",
    args=(NUMBER,),
    syntax="(sqrt number)",
    doc="The square root (a float); of a negative number it is an error.",
)
def _sqrt(value: int | float) -> Value:
    if value < 0:
        raise Fail("square root of a negative number", code="eval/domain", arg=0)
    return _float(math.sqrt(value))


# --- trigonometry ------------------------------------------------------------
# Exact at the angles people write: sin 30 is 0.5 and cos 90 is 0, not
# 0.49999999999999994 and 6.1e-17.

_SIN_EXACT = {0: 0.0, 30: 0.5, 90: 1.0, 150: 0.5, 180: 0.0, 210: -0.5, 270: -1.0, 330: -0.5}
_TAN_EXACT = {0: 0.0, 45: 1.0, 135: -1.0, 180: 0.0, 225: 1.0, 315: -1.0}


def _reduce(degrees: int | float) -> float | None:
    """The angle in [0, 360) when it is a whole number of degrees, else ``None``."""
    turned = degrees % 360
    return float(turned) if turned == int(turned) else None


def _sin_degrees(degrees: int | float) -> float:
    exact = _reduce(degrees)
    if exact is not None and int(exact) in _SIN_EXACT:
        return _SIN_EXACT[int(exact)]
    return math.sin(math.radians(degrees))


@CORE.builtin("sin", args=(NUMBER,), syntax="(sin degrees)", doc="The sine of an angle in degrees.")
def _sin(degrees: int | float) -> Value:
    return _sin_degrees(_to_float(degrees, 0))


@CORE.builtin(
    "cos", args=(NUMBER,), syntax="(cos degrees)", doc="The cosine of an angle in degrees."
)
def _cos(degrees: int | float) -> Value:
    return _sin_degrees(_to_float(degrees, 0) + 90)


@CORE.builtin(
    "tan",
    args=(NUMBER,),
    syntax="(tan degrees)",
    doc="The tangent of an angle in degrees; at 90 + k·180 it is an error.",
)
def _tan(degrees: int | float) -> Value:
    angle = _to_float(degrees, 0)
    exact = _reduce(angle)
    if exact is not None:
        if exact in (90.0, 270.0):
            raise Fail("tangent of 90 + k·180 degrees is infinite", code="eval/domain", arg=0)
        if int(exact) in _TAN_EXACT:
            return _TAN_EXACT[int(exact)]
    return _float(math.tan(math.radians(angle)))


@CORE.builtin(
    "sinr", args=(NUMBER,), syntax="(sinr radians)", doc="The sine of an angle in radians."
)
def _sinr(radians: int | float) -> Value:
    return math.sin(_to_float(radians, 0))


@CORE.builtin(
    "cosr", args=(NUMBER,), syntax="(cosr radians)", doc="The cosine of an angle in radians."
)
def _cosr(radians: int | float) -> Value:
    return math.cos(_to_float(radians, 0))


@CORE.builtin(
    "tanr", args=(NUMBER,), syntax="(tanr radians)", doc="The tangent of an angle in radians."
)
def _tanr(radians: int | float) -> Value:
    return _float(math.tan(_to_float(radians, 0)))


# The inverses are exact at the same angles.
_ASIN_EXACT = {0.0: 0.0, 0.5: 30.0, -0.5: -30.0, 1.0: 90.0, -1.0: -90.0}
_ATAN_EXACT = {0.0: 0.0, 1.0: 45.0, -1.0: -45.0}


def _unit_interval(value: int | float, name: str) -> float:
    if not -1 <= value <= 1:
        raise Fail(f"{name} is defined from -1 to 1", code="eval/domain", arg=0)
    return float(value)


@CORE.builtin(
    "asin", args=(NUMBER,), syntax="(asin x)", doc="The arc sine in degrees (x from -1 to 1)."
)
def _asin(value: int | float) -> Value:
    x = _unit_interval(value, "asin")
    return _ASIN_EXACT.get(x, math.degrees(math.asin(x)))


@CORE.builtin(
    "acos", args=(NUMBER,), syntax="(acos x)", doc="The arc cosine in degrees (x from -1 to 1)."
)
def _acos(value: int | float) -> Value:
    x = _unit_interval(value, "acos")
    return 90.0 - _ASIN_EXACT[x] if x in _ASIN_EXACT else math.degrees(math.acos(x))


@CORE.builtin(
    "atan",
    args=(NUMBER, NUMBER),
    min_args=1,
    syntax="(atan x) or (atan y x)",
    doc="The arc tangent in degrees; with two arguments the angle of the point (x, y), as `atan2`.",
)
def _atan(value: int | float, x: int | float | None = None) -> Value:
    if x is None:
        tangent = _to_float(value, 0)
        return _ATAN_EXACT.get(tangent, math.degrees(math.atan(tangent)))
    return _atan2(value, x)


@CORE.builtin(
    "atan2",
    args=(NUMBER, NUMBER),
    syntax="(atan2 y x)",
    doc="The angle of the point (x, y) in degrees, from -180 to 180.",
)
def _atan2(y: int | float, x: int | float) -> Value:
    return math.degrees(math.atan2(_to_float(y, 0), _to_float(x, 1)))


# --- comparison --------------------------------------------------------------


@CORE.builtin(
    "=",
    rest=ANY,
    min_args=2,
    syntax="(= value value…)",
    doc="true when all are equal: numbers by value (1 = 1.0), symbols ignoring case, "
    "strings exactly, vectors and lists item by item, objects by identity; values of "
    "different types are never equal.",
)
def _eq(*args: Value) -> Value:
    first = args[0]
    return all(values_equal(first, other) for other in args[1:])


@CORE.builtin(
    "/=",
    args=(ANY, ANY),
    syntax="(/= value value)",
    doc="true when the two values are not `=`.",
)
def _ne(a: Value, b: Value) -> Value:
    return not values_equal(a, b)


@CORE.builtin(
    "<", rest=NUMBER, min_args=2, syntax="(< number number…)", doc="true when increasing."
)
def _lt(*args: int | float) -> Value:
    if len(args) == 2:
        return args[0] < args[1]
    return all(a < b for a, b in pairwise(args))


@CORE.builtin(
    "<=", rest=NUMBER, min_args=2, syntax="(<= number number…)", doc="true when not decreasing."
)
def _le(*args: int | float) -> Value:
    if len(args) == 2:
        return args[0] <= args[1]
    return all(a <= b for a, b in pairwise(args))


@CORE.builtin(
    ">", rest=NUMBER, min_args=2, syntax="(> number number…)", doc="true when decreasing."
)
def _gt(*args: int | float) -> Value:
    if len(args) == 2:
        return args[0] > args[1]
    return all(a > b for a, b in pairwise(args))


@CORE.builtin(
    ">=", rest=NUMBER, min_args=2, syntax="(>= number number…)", doc="true when not increasing."
)
def _ge(*args: int | float) -> Value:
    if len(args) == 2:
        return args[0] >= args[1]
    return all(a >= b for a, b in pairwise(args))


# --- vectors -----------------------------------------------------------------


@CORE.builtin(
    "vec",
    rest=NUM_OR_VECTOR,
    syntax="(vec x…)",
    doc="A vector of the numbers, vectors spliced in: `(vec ?pos 90 0)` appends two "
    "elements to ?pos. At most 10000 elements.",
)
def _vec_builtin(*args: int | float | Vector) -> Value:
    # The usual cases in one loop: floats, integers a float holds, vectors spliced in;
    # anything else (and a result past the bound) is decided by the loop below.
    parts: list[float] = []
    for value in args:
        kind = type(value)
        if kind is float:
            parts.append(value)  # type: ignore[arg-type]
        elif kind is Vector:
            parts.extend(value)  # type: ignore[arg-type]
            if len(parts) > MAX_VECTOR:
                break
        elif kind is int and -_FLOAT_INT <= value <= _FLOAT_INT:  # type: ignore[operator]
            parts.append(float(value))  # type: ignore[arg-type]
        else:
            break
    else:
        if len(parts) <= MAX_VECTOR:
            return new_vector(Vector, parts)
    parts = []
    for index, value in enumerate(args):
        if type(value) is Vector:
            parts.extend(value)
        else:
            parts.append(_to_float(value, index))  # type: ignore[arg-type]
        if len(parts) > MAX_VECTOR:
            # Splicing a vector into itself doubles it each time: stop before memory goes.
            raise Fail(
                f"a vector of more than {MAX_VECTOR} elements", code="eval/overflow", arg=index
            )
    return new_vector(Vector, parts)


def _same_length(vectors: tuple[Vector, ...]) -> None:
    size = len(vectors[0])
    for index, value in enumerate(vectors[1:], start=1):
        if len(value) != size:
            raise Fail(
                f"vectors of different lengths ({size} and {len(value)})",
                code="eval/length",
                arg=index,
            )


@CORE.builtin(
    "v+",
    rest=VECTOR,
    min_args=1,
    syntax="(v+ vector vector…)",
    doc="The element-wise sum of vectors of one length.",
)
def _vadd(*vectors: Vector) -> Value:
    if len(vectors) == 2 and len(vectors[0]) == len(vectors[1]):
        return _vec(list(map(add, vectors[0], vectors[1])))
    _same_length(vectors)
    result: Iterable[float] = vectors[0]
    for value in vectors[1:]:
        result = list(map(add, result, value))
    return _vec(result)


@CORE.builtin(
    "v-",
    rest=VECTOR,
    min_args=1,
    syntax="(v- vector vector…)",
    doc="The first vector minus the rest; `(v- v)` is the negation.",
)
def _vsub(*vectors: Vector) -> Value:
    _same_length(vectors)
    if len(vectors) == 1:
        return _vec(map(neg, vectors[0]))
    result: Iterable[float] = vectors[0]
    for value in vectors[1:]:
        result = list(map(sub, result, value))
    return _vec(result)


@CORE.builtin(
    "v*",
    args=(NUM_OR_VECTOR, NUM_OR_VECTOR),
    syntax="(v* vector number), (v* number vector) or (v* vector vector)",
    doc="A vector scaled by a number, or the element-wise product of two vectors of one length.",
)
def _vmul(a: int | float | Vector, b: int | float | Vector) -> Value:
    if type(a) is Vector:
        if type(b) is Vector:
            _same_length((a, b))
            return _vec(list(map(mul, a, b)))
        # float() as numpy converts the scalar (OverflowError for a huge integer).
        k = float(b)  # type: ignore[arg-type]
        return _vec([x * k for x in a])
    if type(b) is not Vector:
        raise Fail(
            "one argument must be a vector", code="eval/type", hint="multiply numbers with *"
        )
    k = float(a)  # type: ignore[arg-type]
    return _vec([k * x for x in b])


@CORE.builtin(
    "dot",
    args=(VECTOR, VECTOR),
    syntax="(dot vector vector)",
    doc="The dot product of two vectors of one length.",
)
def _dot(a: Vector, b: Vector) -> Value:
    _same_length((a, b))
    with np.errstate(all="ignore"):
        return _float(float(np.dot(np.array(a), np.array(b))))


@CORE.builtin(
    "cross",
    args=(VECTOR, VECTOR),
    syntax="(cross vector vector)",
    doc="The cross product of two 3-vectors.",
)
def _cross(a: Vector, b: Vector) -> Value:
    for index, value in enumerate((a, b)):
        if len(value) != 3:
            raise Fail(
                f"cross needs 3-vectors, this one has {len(value)} elements",
                code="eval/length",
                arg=index,
            )
    # As numpy computes it: each element one product minus another.
    a0, a1, a2 = a
    b0, b1, b2 = b
    return _vec([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


@CORE.builtin(
    "norm",
    args=(VECTOR,),
    syntax="(norm vector)",
    doc="The Euclidean length of a vector.",
)
def _norm(value: Vector) -> Value:
    with np.errstate(all="ignore"):
        return _float(float(np.linalg.norm(np.array(value))))


# --- sequences ---------------------------------------------------------------


@CORE.builtin(
    "nth",
    args=(SEQUENCE, INTEGER),
    syntax="(nth sequence index)",
    doc="Element `index` (from 0) of a vector or a list.",
)
def _nth(sequence: Vector | tuple[Value, ...], index: int) -> Value:
    if not 0 <= index < len(sequence):
        raise Fail(
            f"index {index} is out of range for {len(sequence)} elements (from 0 to "
            f"{len(sequence) - 1})"
            if len(sequence)
            else f"index {index} is out of range: the sequence is empty",
            code="eval/index",
            arg=1,
        )
    return sequence[index]


@CORE.builtin(
    "len",
    args=(SIZED,),
    syntax="(len sequence)",
    doc="The number of elements of a vector or a list, or of characters of a string.",
)
def _len(sequence: Vector | tuple[Value, ...] | str) -> Value:
    return len(sequence)


@CORE.builtin("list", rest=ANY, syntax="(list value…)", doc="A list of the values.")
def _list(*values: Value) -> Value:
    return values


@CORE.builtin(
    "error",
    args=(STRING,),
    rest=ANY,
    syntax='(error "message" value…)',
    doc="Stop with an `eval/user` error at this form: the message, then the values.",
)
def _error(message: str, *values: Value) -> Value:
    text = " ".join([message, *(format_value(v) for v in values)])
    raise Fail(text, code="eval/user", bare=True)


CORE.constant("pi", math.pi, "π, unless a binding named pi shadows it.")
