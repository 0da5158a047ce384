"""Run-time values of the expression language and how they print.

A :data:`Value` is one of

==========================  ===================================================
Python type                 DSL meaning
==========================  ===================================================
``int``                     integer (bounded to ±2**63 by the arithmetic)
``float``                   finite float
``str``                     string
``bool``                    ``true`` / ``false``
``None``                    ``nil``
:class:`~forms.Symbol`      a bare word used as data (a colour, a kind)
:class:`Vector`              a *vector*: an immutable tuple of floats
``tuple``                   a *list* of values (exactly ``tuple``, not a subclass)
:class:`Receiver`           an object that answers message sends
==========================  ===================================================

Only ``false`` and ``nil`` are false; every other value (``0``, ``""``,
``()``) is true.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, Any, Protocol, TypeAlias, runtime_checkable

import numpy as np

from vrteach.lang.errors import PrintError
from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, Str, Symbol
from vrteach.lang.printer import to_text

if TYPE_CHECKING:
    from vrteach.lang.evaluator import Call


@runtime_checkable
class Receiver(Protocol):
    """Anything that answers message sends ``[obj message args…]``.

    The evaluator calls :meth:`vrteach_send` only with a message listed by
    :meth:`vrteach_messages`; everything else is an ``eval/unknown-message``
    error. This is the *only* way a DSL expression reaches a Python object.
    """

    def vrteach_messages(self) -> Sequence[str]:
        """The message names understood, as lower-case keys."""
        ...

    def vrteach_send(self, message: str, args: Sequence[Value], call: Call) -> Value:
        """Answer ``message`` (a lower-case key) with evaluated ``args``."""
        ...


class Vector(tuple[float, ...]):
    """A vector value: an immutable tuple of floats (build one with :func:`vector`).

    A tuple so that reading an element, its length and building one cost what
    a tuple does; a class of its own so that it is never taken for a list:
    lists are exactly ``tuple``. It never equals a list (``==`` as the DSL's
    ``=``), and ``+`` and ``*`` are refused rather than concatenating (``list +=
    vector`` too: ``list.extend`` it): vector arithmetic is the builtins' (``v+``,
    ``v*``).
    """

    __slots__ = ()

    def __new__(cls, items: Iterable[float] = ()) -> Vector:
        """A vector of ``items``, each converted with ``float``."""
        return tuple.__new__(cls, [float(x) for x in items])

    def __eq__(self, other: object) -> bool:
        return type(other) is Vector and tuple.__eq__(self, other)

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    __hash__ = tuple.__hash__

    def __add__(self, other: object) -> Any:
        raise TypeError("a vector is not concatenated: add vectors with v+, or build with vector()")

    __radd__ = __add__

    def __mul__(self, other: object) -> Any:
        raise TypeError("a vector is not repeated: scale vectors with v*")

    __rmul__ = __mul__

    def __repr__(self) -> str:
        return f"Vector({list(self)!r})"


Value: TypeAlias = (
    int | float | str | bool | Symbol | Vector | tuple["Value", ...] | Receiver | None
)

new_vector: Callable[[type[Vector], Iterable[float]], Vector] = tuple.__new__
"""``new_vector(Vector, floats)``: a vector of items known to be floats, without converting."""

# Types that are certainly not receivers: checked before the protocol test,
# which is slow.
_PLAIN = frozenset({int, float, str, bool, type(None), Symbol, Vector, tuple})

_receiver_types: dict[type, bool] = {}


def is_receiver(value: object) -> bool:
    """Whether ``value`` implements the :class:`Receiver` protocol."""
    kind = type(value)
    if kind in _PLAIN:
        return False
    known = _receiver_types.get(kind)
    if known is None:
        known = _receiver_types[kind] = isinstance(value, Receiver)
    return known


def vector(items: Iterable[float] | np.ndarray) -> Vector:
    """A vector of ``items`` (numbers, or a 1-D numpy array), each as a float."""
    if type(items) is np.ndarray:
        items = np.asarray(items, dtype=np.float64).tolist()
    return new_vector(Vector, [float(x) for x in items])


def truthy(value: Value) -> bool:
    """The DSL's truth: only ``false`` and ``nil`` are false."""
    return value is not None and value is not False


def type_name(value: object) -> str:
    """The DSL name of a value's type, with its article (``"an integer"``)."""
    kind = type(value)
    if kind is bool:
        return "a boolean"
    if kind is int:
        return "an integer"
    if kind is float:
        return "a float"
    if kind is str:
        return "a string"
    if value is None:
        return "nil"
    if kind is Symbol:
        return "a symbol"
    if kind is Vector:
        return "a vector"
    if kind is tuple:
        return "a list"
    if is_receiver(value):
        return f"a {kind.__name__} object"
    return f"a Python {kind.__name__}"


def describe(value: object, limit: int = 40) -> str:
    """``type_name`` and the printed value, shortened: ``a string ("a")``."""
    if value is None:
        return "nil"
    text = format_value(value, limit)  # type: ignore[arg-type]  # a Python object prints too
    if len(text) > limit:
        text = text[: limit - 1] + "…"
    return f"{type_name(value)} ({text})"


FORMAT_LIMIT = 100_000
"""Characters :func:`format_value` writes before it cuts the text short with ``…``."""

FORM_LIMIT = 1_000_000
"""Nodes :func:`value_to_form` builds before it gives up (``print/too-large``)."""


def _format_float(value: float) -> str:
    # float() first: a numpy float64 a host bound by mistake prints as a float.
    # 'inf' and 'nan' can only come from receivers; they print but never read.
    return repr(float(value))


def _format_atom(value: object) -> str:
    if value is None:
        return "nil"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _format_float(value)
    if isinstance(value, str):
        return to_text(Str(value))
    if isinstance(value, Symbol):
        return to_text(value)
    if type(value) is Vector:
        items = " ".join(map(_format_float, value))
        return f"(vec {items})" if items else "(vec)"
    if type(value).__repr__ is not object.__repr__:
        return f"#<{value!r}>"
    return f"#<{type(value).__name__}>"


def format_value(value: Value, limit: int = FORMAT_LIMIT) -> str:
    """The value as deterministic text, cut short with ``…`` after ``limit`` characters.

    Numbers, strings, booleans, ``nil`` and symbols print as they are written;
    floats as ``repr``; a vector as ``(vec 1.0 2.0)``; a list as ``(a b c)``;
    a receiver as ``#<...>`` with its own ``repr`` when its class defines one.
    Lists are walked without recursion and within the limit, so a list that
    shares its parts (``(list ?l ?l)`` again and again) prints in bounded time.
    """
    return bounded_text(value, limit, _format_atom)


def bounded_text(value: object, limit: int, atom: Callable[[object], str]) -> str:
    """``value`` as text, lists as ``(a b c)`` and everything else by ``atom``, cut short
    with ``…`` after ``limit`` characters.

    Lists are walked without recursion and within the limit, so a list that shares its
    parts (``(list ?l ?l)`` again and again) prints in bounded time.
    """
    if type(value) is not tuple:
        text = atom(value)
        return text if len(text) <= limit else text[:limit] + "…"
    out: list[str] = []
    size = 0
    # Work items: a value to write, or (as a one-element list) literal text.
    work: list[object] = [value]
    while work:
        item = work.pop()
        if type(item) is list:
            text = item[0]
        elif type(item) is tuple:
            work.append([")"])
            for index in range(len(item) - 1, -1, -1):
                work.append(item[index])
                if index:
                    work.append([" "])
            text = "("
        else:
            text = atom(item)
        out.append(text)
        size += len(text)
        if size > limit:
            return "".join(out)[:limit] + "…"
    return "".join(out)


def value_to_form(value: Value, limit: int = FORM_LIMIT) -> Form:
    """A form that prints as the value (spans: none, except a symbol keeps its own).

    A vector becomes ``(vec x y …)``, a list ``(a b …)``. Receivers,
    non-finite floats and values of more than ``limit`` nodes have no form:
    :class:`PrintError`.
    """
    if type(value) is not tuple:
        return _atom_form(value)
    built: list[Form] = []
    work: list[tuple[Value, bool]] = [(value, False)]
    nodes = 0
    while work:
        item, ready = work.pop()
        nodes += 1
        if nodes > limit:
            raise PrintError(
                f"the value has more than {limit} parts to write", code="print/too-large"
            )
        if type(item) is not tuple:
            built.append(_atom_form(item))
        elif not ready:
            work.append((item, True))
            work.extend((part, False) for part in reversed(item))
        else:
            count = len(item)
            items = tuple(built[len(built) - count :])
            del built[len(built) - count :]
            built.append(List(items))
    return built[0]


def _atom_form(value: Value) -> Form:
    if value is None:
        return Nil()
    if isinstance(value, bool):
        return Bool(value)
    if isinstance(value, int):
        return Int(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise PrintError(f"{value!r} has no readable text", code="print/not-finite")
        return Float(float(value))
    if isinstance(value, str):
        return Str(value)
    if isinstance(value, Symbol):
        return value
    if type(value) is Vector:
        return List((Symbol("vec"), *(Float(float(x)) for x in value)))
    raise PrintError(
        f"{type_name(value)} has no form: only data values can be written as text",
        code="print/receiver",
    )


def values_equal(a: Value, b: Value) -> bool:
    """The DSL's ``=``: numbers by value (``1`` = ``1.0``), symbols by key, vectors
    and lists item by item, receivers by identity; values of other types differ.

    Lists are compared without recursion, and a pair of lists met again (parts
    shared by ``(list ?l ?l)``) is not compared twice, so the time stays bounded
    by the number of distinct parts.
    """
    pairs: list[tuple[Value, Value]] = [(a, b)]
    seen: set[tuple[int, int]] = set()
    while pairs:
        x, y = pairs.pop()
        if type(x) is tuple and type(y) is tuple:
            if len(x) != len(y):
                return False
            key = (id(x), id(y))
            if x is y or key in seen:
                continue
            seen.add(key)
            pairs.extend(zip(x, y, strict=True))
        elif not _atoms_equal(x, y):
            return False
    return True


def _atoms_equal(a: Value, b: Value) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a == b
    if type(a) is not type(b):
        return False
    if isinstance(a, Symbol) and isinstance(b, Symbol):
        return a.key == b.key
    if type(a) is Vector:
        # Item by item (not tuple ==, which takes an element for equal to itself: nan).
        return len(a) == len(b) and all(map(operator.eq, a, b))  # type: ignore[arg-type]
    if isinstance(a, str) or a is None:
        return a == b
    return a is b


JSON_LIMIT = 1_000_000
"""The most parts :func:`value_to_json` writes (``print/too-large``)."""

JSON_DEPTH = 100
"""The deepest nesting of lists :func:`value_to_json` writes (JSON tools recurse)."""


def value_to_json(
    value: Value, limit: int = JSON_LIMIT, receiver: Callable[[object], object] | None = None
) -> object:
    """A value as JSON: numbers, strings, booleans and nil as themselves, a symbol as
    ``{"symbol": name}``, a vector as ``{"vector": [...]}``, a list as an array and an
    object as ``{"object": text}`` (or what ``receiver`` makes of it: the rule engine
    writes a part as ``{"part": "peg green"}``).

    Walked without recursion; a value of more than ``limit`` parts (a list that shares
    its parts, ``(list ?l ?l)`` doubled again and again) is a :class:`PrintError`.
    """
    if type(value) is not tuple:
        return _json_atom(value, receiver)
    root: list[object] = []
    work: list[tuple[Value, list[object], int]] = [(value, root, 1)]
    parts = 0
    while work:
        item, into, depth = work.pop()
        parts += 1 if type(item) is not tuple else len(item) + 1
        if parts > limit:
            raise PrintError(
                f"the value has more than {limit} parts to write as JSON",
                code="print/too-large",
                hint="print it as text (without --json), which is cut short instead",
            )
        if type(item) is tuple:
            if depth > JSON_DEPTH:
                # JSON encoders and readers recurse: a deeper array is refused here.
                raise PrintError(
                    f"the value nests lists more than {JSON_DEPTH} deep to write as JSON",
                    code="print/too-large",
                    hint="print it as text (without --json), which has no such bound",
                )
            made: list[object] = []
            into.append(made)
            work.extend((part, made, depth + 1) for part in reversed(item))
        else:
            into.append(_json_atom(item, receiver))
    return root[0]


def _json_atom(value: Value, receiver: Callable[[object], object] | None) -> object:
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if receiver is not None and is_receiver(value):
        return receiver(value)
    if is_receiver(value):
        return {"object": format_value(value)}
    if isinstance(value, Symbol):
        return {"symbol": value.name}
    if type(value) is Vector:
        return {"vector": [float(x) for x in value]}
    return {"object": format_value(value)}
