"""``where`` expressions compiled once into Python closures, for the common shapes.

The evaluator walks forms every time a rule is tried; most ``where`` clauses
are a few ``setq`` of arithmetic on message sends, so each is compiled here
into nested closures over the bindings dict:

* numbers, strings, booleans, ``nil``, ``?x`` and bare symbols;
* ``[receiver message arg…]`` when the receiver is a part (anything else
  falls back);
* ``(builtin arg…)`` for any builtin of the core registry with a fitting
  arity — called through the *same* builtin function after the same
  argument-type check the evaluator makes;
* ``(setq ?x value …)``.

Anything else (``let``, ``if``, …) is not compiled. At run time a closure
raises :class:`Fallback` instead of handling anything unusual (a wrong type,
a failing builtin, an unbound variable, a receiver that is no part); the
engine then evaluates that expression with the evaluator, which gives the
answer or the error exactly as it always does. Expressions are pure (``setq``
binds only the rule's own variables), so evaluating one again is harmless.
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from typing import Any

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Call, Environment, Evaluator, Fallback
from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, Send, Str, Symbol, Var
from vrteach.lang.registry import CORE, Fail
from vrteach.lang.specials import let_bindings
from vrteach.lang.values import Value, Vector
from vrteach.world.parts import Part

__all__ = [
    "FALLBACK",
    "Compiled",
    "Fallback",
    "checked",
    "compile_expression",
    "compile_where",
]

Compiled = Callable[[dict[str, Value], Evaluator], Value]

_EMPTY = Environment()


FALLBACK = Fallback()
"""The one instance closures raise (raising a prebuilt exception is cheaper)."""
_FALLBACK = FALLBACK


def compile_expression(form: Form) -> Compiled | None:
    """A closure computing ``form``'s value from the bindings, or ``None`` if not compilable."""
    kind = type(form)
    if kind in (Int, Float, Str, Bool):
        value = form.value  # type: ignore[union-attr]
        return lambda b, ev: value
    if kind is Nil:
        return lambda b, ev: None
    if kind is Var:
        name = form.name  # type: ignore[union-attr]

        def var(b: dict[str, Value], ev: Evaluator) -> Value:
            try:
                return b[name]
            except KeyError:
                raise _FALLBACK from None

        return var
    if kind is Symbol:
        key = form.name.lower()  # type: ignore[union-attr]
        constant = CORE.constants.get(key)
        default: Value = constant.value if constant is not None else form  # type: ignore[assignment]
        return lambda b, ev: b.get(key, default)
    if kind is Send:
        return _compile_send(form)  # type: ignore[arg-type]
    if kind is List:
        return _compile_call(form)  # type: ignore[arg-type]
    return None


def _compile_send(form: Send) -> Compiled | None:
    if type(form.message) is not Symbol:
        return None
    receiver = compile_expression(form.receiver)
    args = [compile_expression(a) for a in form.args]
    if receiver is None or any(a is None for a in args):
        return None
    key = form.message.name.lower()
    calls: dict[int, Call] = {}
    if type(form.receiver) is Var and not form.args:
        return _send0(form, form.receiver.name, key)
    if type(form.receiver) is Symbol and not form.args:
        # [self message] in a method body: ``self`` is a binding like any variable (unbound,
        # the receiver is no part and the evaluator reports it).
        return _send0(form, form.receiver.name.lower(), key)

    def send(b: dict[str, Value], ev: Evaluator) -> Value:
        target = receiver(b, ev)
        if type(target) is not Part or key not in target._messages:
            raise _FALLBACK
        values = [a(b, ev) for a in args]  # type: ignore[misc]
        ev.steps += 1  # see _count_send (inline: one call less per send)
        if ev.steps > ev._max_steps:
            raise _FALLBACK
        call = calls.get(id(ev))
        if call is None or call.evaluator is not ev:
            call = calls[id(ev)] = Call(ev, _EMPTY, form)
        try:
            result = target.vrteach_send(key, values, call)
        except UserError:
            raise
        except Exception:  # the evaluator reports a failing receiver as a bug
            raise _FALLBACK from None
        return checked(result)

    return send


def _send0(form: Send, name: str, key: str) -> Compiled:
    """``[?A message]``: the commonest send, answered from the part's memory when it can."""
    last: list[Call | None] = [None]

    def send0(b: dict[str, Value], ev: Evaluator) -> Value:
        target = b.get(name)
        if type(target) is not Part:
            raise _FALLBACK
        part: Part = target
        # A remembered answer means the part understood the message: test that first.
        value: Value = part._cache.get(key, _MISSING)
        if type(value) in _PLAIN:
            return value
        if value is not _MISSING:
            return checked(value)
        if key not in part._messages:
            raise _FALLBACK
        ev.steps += 1  # see _count_send (inline: one call less per send)
        if ev.steps > ev._max_steps:
            raise _FALLBACK
        call = last[0]
        if call is None or call.evaluator is not ev:
            call = last[0] = Call(ev, _EMPTY, form)
        try:
            result = part.answer(key, call)
        except UserError:
            raise
        except Exception:  # the evaluator reports a failing receiver as a bug
            raise _FALLBACK from None
        return result if type(result) in _PLAIN else checked(result)

    return send0


# _count_send: a send that runs a method is a step of the evaluator's, as it is
# evaluated there. Compiled bodies count nothing else, so without it a method that
# recurses through sends would escape Limits.max_steps; past the limit the evaluator
# takes over and reports it. Written inline in the two send closures.


_MISSING: Any = object()
"""Marks an answer not remembered (its type is no DSL value's)."""

_PLAIN = frozenset({int, float, str, bool, type(None), Symbol, Vector, tuple, Part})


def checked(result: Value) -> Value:
    """``result`` when it is a DSL value as it stands; else :class:`Fallback`.

    The evaluator normalises what receivers answer (numpy scalars, lists);
    rather than copy that, anything not plainly a value goes back to it.
    """
    if type(result) in _PLAIN:
        return result
    raise _FALLBACK


def _compile_call(form: List) -> Compiled | None:
    items = form.items
    if not items or type(items[0]) is not Symbol:
        return None
    head = items[0].name.lower()
    if head == "setq":
        return _compile_setq(form)
    special = CORE.specials.get(head)
    if special is not None:
        count = len(items) - 1
        if count < special.min_args or count > special.max_count:
            return None  # the evaluator reports the arity
        if head == "if":
            return _compile_if(form)
        if head == "let":
            return _compile_let(form)
        return None
    builtin = CORE.builtins.get(head)
    if builtin is None:
        return None
    count = len(items) - 1
    if count < builtin.min_args or (builtin.max_args is not None and count > builtin.max_args):
        return None
    args = [compile_expression(a) for a in items[1:]]
    if any(a is None for a in args):
        return None
    types = [builtin.arg_type(i) for i in range(count)]
    accepted = tuple(t.types if t is not None else None for t in types)
    fn = builtin.fn
    fop = _FLOAT2.get(head) if count == 2 else None

    if count == 2 and accepted[0] is not None and accepted[1] is not None:
        first, second = args
        ta, tb = accepted
        literal = _literal(items[2])
        # (+ [?P z] 50.0): the literal is checked once, here.
        if literal is not None and type(literal[0]) in tb:  # type: ignore[operator]
            y0 = literal[0]
            if head == "nth" and type(y0) is int and y0 >= 0:
                return _nth_constant(first, y0, fn, ta)  # type: ignore[arg-type]
            remembered = _remembered_send(items[1])
            if remembered is not None:
                return _call2k_remembered(remembered, first, ta, y0, fn, fop)  # type: ignore[arg-type]

            fast = fop if type(y0) is float else None

            def call2k(b: dict[str, Value], ev: Evaluator) -> Value:
                x = first(b, ev)  # type: ignore[misc]
                if fast is not None and type(x) is float:
                    r = fast(x, y0)  # type: ignore[arg-type]
                    if r - r == 0.0:  # finite
                        return r
                return _apply2(fn, x, y0, ta, None)

            return call2k

        left, right = _remembered_send(items[1]), _remembered_send(items[2])
        if left is not None and right is not None:
            return _call2_remembered(left, right, first, second, ta, tb, fn, fop)  # type: ignore[arg-type]

        def call2(b: dict[str, Value], ev: Evaluator) -> Value:
            x = first(b, ev)  # type: ignore[misc]
            y = second(b, ev)  # type: ignore[misc]
            if fop is not None and type(x) is float and type(y) is float:
                r = fop(x, y)
                if r - r == 0.0:  # finite
                    return r
            return _apply2(fn, x, y, ta, tb)

        return call2

    def call(b: dict[str, Value], ev: Evaluator) -> Value:
        values = [a(b, ev) for a in args]  # type: ignore[misc]
        for value, allowed in zip(values, accepted, strict=True):
            if allowed is not None and type(value) not in allowed:
                raise _FALLBACK
        try:
            return fn(*values)
        except (Fail, OverflowError):
            raise _FALLBACK from None

    return call


def _nth_constant(first: Compiled, index: int, fn: Callable[..., Value], ta: Any) -> Compiled:
    """``(nth sequence 2)``: the element read in place when the index is in range."""

    def nth(b: dict[str, Value], ev: Evaluator) -> Value:
        x = first(b, ev)
        kind = type(x)
        if (kind is Vector or kind is tuple) and index < len(x):  # type: ignore[arg-type]
            return x[index]  # type: ignore[index]
        return _apply2(fn, x, index, ta, None)  # the builtin reports it

    return nth


def _remembered_send(form: Form) -> tuple[str, str] | None:
    """``(variable, message)`` of a ``[?A message]`` send, else ``None``."""
    if (
        type(form) is Send
        and type(form.receiver) is Var
        and not form.args
        and type(form.message) is Symbol
    ):
        return (form.receiver.name, form.message.name.lower())
    return None


_FLOAT2: dict[str, Callable[[float, float], float]] = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
}
"""Builtins whose answer for two floats is the one IEEE operation (when it is finite).

``+`` folds left and ``*`` starts from 1, so for two floats each is exactly
``x + y``, ``x - y``, ``x * y`` — the closures below compute that directly and
leave every other case (ints, non-finite results, wrong types) to the builtin.
"""


def _call2k_remembered(
    send: tuple[str, str],
    first: Compiled,
    ta: frozenset[type],
    y0: Value,
    fn: Callable[..., Value],
    fop: Callable[[float, float], float] | None = None,
) -> Compiled:
    """``(builtin [?A message] literal)`` reading the part's remembered answer in place.

    Only an answer whose type the builtin takes and that is plainly a value is
    read here; anything else goes through the send's own closure. With two
    floats and a :data:`_FLOAT2` builtin the IEEE operation is the answer.
    """
    name, key = send
    plain = ta & _PLAIN
    fast = fop if type(y0) is float else None

    def call2k(b: dict[str, Value], ev: Evaluator) -> Value:
        part = b.get(name)
        if type(part) is Part:
            x = part._cache.get(key, _MISSING)
            if type(x) not in plain:
                x = first(b, ev)
        else:
            x = first(b, ev)
        if type(x) is float and fast is not None:
            r = fast(x, y0)  # type: ignore[arg-type]
            if r - r == 0.0:  # finite
                return r
        return _apply2(fn, x, y0, ta, None)

    return call2k


def _call2_remembered(
    left: tuple[str, str],
    right: tuple[str, str],
    first: Compiled,
    second: Compiled,
    ta: frozenset[type],
    tb: frozenset[type],
    fn: Callable[..., Value],
    fop: Callable[[float, float], float] | None = None,
) -> Compiled:
    """``(builtin [?A m] [?B n])`` reading both remembered answers in place (see above)."""
    name_a, key_a = left
    name_b, key_b = right
    plain_a = ta & _PLAIN
    plain_b = tb & _PLAIN

    def call2(b: dict[str, Value], ev: Evaluator) -> Value:
        part = b.get(name_a)
        if type(part) is Part:
            x = part._cache.get(key_a, _MISSING)
            if type(x) not in plain_a:
                x = first(b, ev)
        else:
            x = first(b, ev)
        part = b.get(name_b)
        if type(part) is Part:
            y = part._cache.get(key_b, _MISSING)
            if type(y) not in plain_b:
                y = second(b, ev)
        else:
            y = second(b, ev)
        if fop is not None and type(x) is float and type(y) is float:
            r = fop(x, y)
            if r - r == 0.0:  # finite
                return r
        return _apply2(fn, x, y, ta, tb)

    return call2


def _apply2(fn: Callable[..., Value], x: Value, y: Value, ta: Any, tb: Any) -> Value:
    """A two-argument builtin the way the evaluator applies it (``tb`` None: ``y`` checked)."""
    if type(x) not in ta or (tb is not None and type(y) not in tb):
        raise _FALLBACK
    try:
        return fn(x, y)
    except (Fail, OverflowError):
        raise _FALLBACK from None


def _literal(form: Form) -> tuple[Value] | None:
    """``(value,)`` for a number, string or boolean literal; else ``None``."""
    if type(form) in (Int, Float, Str, Bool):
        return (form.value,)  # type: ignore[union-attr]
    return None


def compile_where(forms: tuple[Form, ...]) -> Compiled | None:
    """The closure of a one-expression where clause, or ``None``.

    On :class:`Fallback` the caller runs the clause as before (the evaluator
    takes the expression), exactly what a failing closure always led to. A
    clause of several expressions goes expression by expression, so that none
    is evaluated twice.
    """
    if len(forms) != 1:
        return None
    return compile_expression(forms[0])


def _compile_if(form: List) -> Compiled | None:
    """``(if test then [else])``: only ``false`` and ``nil`` are false."""
    items = form.items
    parts = [compile_expression(item) for item in items[1:]]
    if any(p is None for p in parts):
        return None
    test, then = parts[0], parts[1]
    otherwise = parts[2] if len(parts) == 3 else None

    def if_(b: dict[str, Value], ev: Evaluator) -> Value:
        value = test(b, ev)  # type: ignore[misc]
        if value is not None and value is not False:
            return then(b, ev)  # type: ignore[misc]
        return otherwise(b, ev) if otherwise is not None else None

    return if_


def _compile_let(form: List) -> Compiled | None:
    """``(let ((?a value) (b value) …) body…)``: sequential bindings in a scope of their own.

    The scope is a copy of the bindings, so what the body binds is gone after
    it, as in the evaluator. Only a ``let`` with no ``setq`` inside is compiled:
    a ``setq`` of an outer variable would change the outer scope there.
    """
    items = form.items
    bindings = let_bindings(form)
    if bindings is None or _has_setq(form):
        return None
    targets: list[tuple[str, Compiled]] = []
    for name, value_form in bindings:
        value = compile_expression(value_form)
        if value is None:
            return None
        targets.append((name, value))
    body = [compile_expression(item) for item in items[2:]]
    if any(part is None for part in body):
        return None
    pairs = tuple(targets)
    every = tuple(body)

    def let(b: dict[str, Value], ev: Evaluator) -> Value:
        scope = dict(b)
        for name, value in pairs:
            scope[name] = value(scope, ev)
        result: Value = None
        for part in every:
            result = part(scope, ev)  # type: ignore[misc]
        return result

    return let


def _has_setq(form: Form) -> bool:
    if type(form) is List:
        items = form.items
        if items and type(items[0]) is Symbol and items[0].key == "setq":
            return True
        return any(_has_setq(item) for item in items)
    if type(form) is Send:
        return _has_setq(form.receiver) or any(_has_setq(a) for a in form.args)
    return False


def _compile_setq(form: List) -> Compiled | None:
    items = form.items
    if len(items) < 3 or len(items) % 2 == 0:
        return None
    pairs: list[tuple[str, Compiled]] = []
    for i in range(1, len(items), 2):
        target = items[i]
        value = compile_expression(items[i + 1])
        if type(target) is not Var or value is None:
            return None
        pairs.append((target.name, value))

    if len(pairs) == 1:
        ((target1, value1),) = pairs

        def setq1(b: dict[str, Value], ev: Evaluator) -> Value:
            result = b[target1] = value1(b, ev)
            return result

        return setq1

    def setq(b: dict[str, Value], ev: Evaluator) -> Value:
        result: Value = None
        for name, value in pairs:
            result = value(b, ev)
            b[name] = result
        return result

    return setq
