"""``into`` templates: the commands a rule produces, compiled once.

A template is ``(head argument…)``. Arguments:

==================  ==========================================================
argument            becomes
==================  ==========================================================
``on``, ``12``      itself (a symbol, number, string, boolean or nil)
``?X``              the value bound to ``X`` (a part object stays an object)
``$?X``             the elements of the list bound to ``X``, spliced in
``[?A msg …]``      the answer of the send, evaluated when the rule fires
``(…)``             a list of the instantiated arguments
==================  ==========================================================

When the head is a declared primitive, vectors and lists among the values
are spliced into its arguments: ``(MP ?X)`` with ``?X`` a 5-vector is
``MP x,y,z,pitch,roll``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from operator import itemgetter
from typing import TYPE_CHECKING, Any, cast

from vrteach.lang.evaluator import Environment, Evaluator
from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, SegVar, Send, Str, Symbol, Var
from vrteach.lang.span import Span
from vrteach.lang.values import Value, Vector
from vrteach.rules.errors import ExpansionLimitError, RuleError, RuleSyntaxError
from vrteach.rules.fastpath import FALLBACK, Compiled, Fallback, compile_expression
from vrteach.world.parts import FORGOTTEN, Part

if TYPE_CHECKING:
    from vrteach.rules.primitives import PrimitiveSpec

__all__ = ["Template", "compile_template"]

CONST, VAR, SEG, SEND, NEST = range(5)

_EMPTY_ENV = Environment()


class Template:
    """One compiled child command of an ``into`` clause."""

    __slots__ = (
        "_getter",
        "_pair",
        "_plan",
        "_single",
        "args",
        "constant",
        "form",
        "head",
        "key",
        "primitive",
        "variables",
    )

    @property
    def span(self) -> Span | None:
        """The command's span in its rule (made from the form when asked, not kept)."""
        return self.form.span

    def __init__(self, head: Symbol, args: tuple[tuple[int, object], ...], form: List) -> None:
        self.head = head
        self.key = head.name.lower()
        self.args = args
        self.form = form
        self.primitive: PrimitiveSpec | None = None
        self.constant: tuple[Value, ...] | None = (
            cast("tuple[Value, ...]", (head, *(a[1] for a in args)))
            if all(a[0] == CONST for a in args)
            else None
        )
        names: list[str] = []
        _collect_vars(args, names)
        self.variables = tuple(names)
        # Fast paths for the common shapes: (head ?x) and (head ?x ?y …).
        only_vars = bool(args) and all(a[0] == VAR for a in args)
        arg_names = [a[1][0] for a in args] if only_vars else []  # type: ignore[index]
        self._single: str | None = arg_names[0] if len(arg_names) == 1 else None
        self._pair: tuple[str, str] | None = (
            (arg_names[0], arg_names[1]) if len(arg_names) == 2 else None
        )
        simple = all(
            a[0] in (VAR, CONST) or (a[0] == SEND and a[1][1] is not None)  # type: ignore[index]
            for a in args
        )
        self._plan: tuple[tuple[int, object], ...] | None = (
            tuple(
                (a[0], a[1][0] if a[0] == VAR else _plan_send(a[1]) if a[0] == SEND else a[1])  # type: ignore[index]
                for a in args
            )
            if simple
            else None
        )
        self._getter: Callable[[dict[str, Value]], tuple[Value, ...]] | None = (
            itemgetter(*arg_names) if len(arg_names) > 1 else None
        )

    @property
    def single(self) -> str | None:
        """The variable of a ``(head ?X)`` command, whose instance is ``(head, value of X)``."""
        return self._single

    @property
    def pair(self) -> tuple[str, str] | None:
        """The variables of a ``(head ?X ?Y)`` command, whose instance is ``(head, X, Y)``."""
        return self._pair

    def instantiate(
        self, bindings: dict[str, Value], evaluator: Evaluator, rule: str
    ) -> tuple[Value, ...]:
        """The child command: head first, then the argument values."""
        if self.constant is not None:
            return self.constant
        try:
            if self._single is not None:
                return (self.head, bindings[self._single])
            if self._getter is not None:
                return (self.head, *self._getter(bindings))
        except KeyError:
            pass  # the general path names the unbound variable
        return (self.head, *_values(self.args, bindings, evaluator, rule))

    def fast_args(self) -> FastArgs | None:
        """A closure giving the checked arguments of this primitive command, or ``None``.

        Built when the head is a primitive whose arguments are all required
        numbers, one per template argument, or all of them from one send whose
        answer is a vector spliced in (``(MP [?A approach-pose])``). At run time it
        answers ``None`` for anything unusual (a value that is no float or is
        out of bounds, a fallback, an unbound variable); the caller then takes
        :meth:`primitive_values` and :meth:`PrimitiveSpec.check`, which give
        the answer or the error exactly as before. Values are pure, so
        computing them again there is harmless.
        """
        spec = self.primitive
        plan = self._plan
        if spec is None or plan is None or not plan:
            return None
        params = spec.params
        if not all(p.kind == "number" and not p.optional for p in params):
            return None
        if len(plan) == 1 and plan[0][0] == SEND and len(params) > 1:
            return _spliced(cast("tuple[Compiled | None, Send]", plan[0][1]), spec)
        if len(params) != len(plan):
            return None
        getters: list[Compiled] = []
        for (code, payload), param in zip(plan, params, strict=True):
            if code == CONST:
                if type(payload) is not float or not (param.low <= payload <= param.high):  # type: ignore[operator]
                    return None
                getters.append(_constant(payload))
            elif code == VAR:
                getters.append(_variable(cast(str, payload)))
            else:
                compiled = cast("tuple[Compiled | None, Send]", payload)[0]
                if compiled is None:
                    return None
                getters.append(compiled)
        lows = tuple(float(p.low) for p in params)  # type: ignore[arg-type]
        highs = tuple(float(p.high) for p in params)  # type: ignore[arg-type]
        fused = _fused(tuple(getters), lows, highs)
        return _remembered(plan, fused, spec) or fused

    def primitive_values(
        self, bindings: dict[str, Value], evaluator: Evaluator, rule: str
    ) -> list[Value]:
        """The argument values with vectors and lists spliced in (for a primitive head)."""
        if self._single is not None and self._single in bindings:
            value = bindings[self._single]
            if type(value) is Vector or type(value) is tuple:
                return list(value)
            return [value]
        if self.constant is not None:
            return list(self.constant[1:])
        out: list[Value] = []
        plan = self._plan
        if plan is not None:
            for code, payload in plan:
                if code != CONST:
                    if code == SEND:
                        compiled, form = cast("tuple[Compiled, Send]", payload)
                        try:
                            value = compiled(bindings, evaluator)
                        except Fallback:
                            value = _eval(form, bindings, evaluator)
                    else:
                        try:
                            value = bindings[payload]  # type: ignore[index]
                        except KeyError:
                            break  # the general path names the unbound variable
                    kind = type(value)
                    if kind is Vector or kind is tuple:
                        out.extend(value)  # type: ignore[arg-type]
                    else:
                        out.append(value)
                else:
                    out.append(payload)  # type: ignore[arg-type]
            else:
                return out
            out = []
        for value in _values(self.args, bindings, evaluator, rule):
            kind = type(value)
            if kind is Vector or kind is tuple:
                out.extend(value)  # type: ignore[arg-type]
            else:
                out.append(value)
        return out


FastArgs = Callable[[dict[str, Value], Evaluator], "tuple[float, ...] | None"]


def _constant(value: Value) -> Compiled:
    return lambda b, ev: value


def _variable(name: str) -> Compiled:
    def var(b: dict[str, Value], ev: Evaluator) -> Value:
        try:
            return b[name]
        except KeyError:
            raise FALLBACK from None

    return var


def _fused(
    getters: tuple[Compiled, ...], lows: tuple[float, ...], highs: tuple[float, ...]
) -> FastArgs:
    """The argument values computed and checked in one closure (unrolled for 5 and 3)."""
    f = float
    if len(getters) == 5:
        g0, g1, g2, g3, g4 = getters
        l0, l1, l2, l3, l4 = lows
        h0, h1, h2, h3, h4 = highs

        def args5(b: dict[str, Value], ev: Evaluator) -> tuple[float, ...] | None:
            try:
                a = g0(b, ev)
                c = g1(b, ev)
                d = g2(b, ev)
                e = g3(b, ev)
                g = g4(b, ev)
            except Fallback:
                return None
            if (
                type(a) is f
                and type(c) is f
                and type(d) is f
                and type(e) is f
                and type(g) is f
                and l0 <= a <= h0
                and l1 <= c <= h1
                and l2 <= d <= h2
                and l3 <= e <= h3
                and l4 <= g <= h4
            ):
                return (a, c, d, e, g)
            return None

        return args5
    if len(getters) == 3:
        g0, g1, g2 = getters
        l0, l1, l2 = lows
        h0, h1, h2 = highs

        def args3(b: dict[str, Value], ev: Evaluator) -> tuple[float, ...] | None:
            try:
                a = g0(b, ev)
                c = g1(b, ev)
                d = g2(b, ev)
            except Fallback:
                return None
            if (
                type(a) is f
                and type(c) is f
                and type(d) is f
                and l0 <= a <= h0
                and l1 <= c <= h1
                and l2 <= d <= h2
            ):
                return (a, c, d)
            return None

        return args3
    bounds = tuple(zip(getters, lows, highs, strict=True))

    def args(b: dict[str, Value], ev: Evaluator) -> tuple[float, ...] | None:
        out: list[float] = []
        try:
            for getter, low, high in bounds:
                value = getter(b, ev)
                if type(value) is not f or not (low <= value <= high):
                    return None
                out.append(value)
        except Fallback:
            return None
        return tuple(out)

    return args


def _remembered(
    plan: tuple[tuple[int, object], ...], fused: FastArgs, spec: PrimitiveSpec
) -> FastArgs | None:
    """When every send is ``[?R message]``: the answers read from the parts' memories at once.

    Per receiver, the answers this command needs are picked from the part's
    memory with one ``itemgetter``, checked against the primitive's ranges
    once, and the checked group remembered in the same memory (under a key of
    this template's own), so it is forgotten when the part's answers are. A
    firing then only checks the variables' values. Anything not remembered,
    or a receiver that is no part, goes to ``fused``, which sends as usual.
    """
    if getattr(spec, "_fast", None) is None:
        return None
    params = spec.params
    lows = tuple(float(p.low) for p in params)  # type: ignore[arg-type]
    highs = tuple(float(p.high) for p in params)  # type: ignore[arg-type]
    receivers: dict[str, list[tuple[str, int]]] = {}
    names: list[tuple[str, int]] = []
    constants: list[Value] = []
    where: list[tuple[int, int]] = []  # per argument: (source, index in it)
    for position, (code, payload) in enumerate(plan):
        if code == CONST:
            where.append((0, len(constants)))
            constants.append(cast(Value, payload))
        elif code == VAR:
            where.append((1, len(names)))
            names.append((cast(str, payload), position))
        else:
            form = cast("tuple[object, Send]", payload)[1]
            if type(form.receiver) is not Var or form.args or type(form.message) is not Symbol:
                return None
            keys = receivers.setdefault(form.receiver.name, [])
            where.append((2 + list(receivers).index(form.receiver.name), len(keys)))
            keys.append((form.message.name.lower(), position))
    # Everything is gathered into one tuple: constants, variables, then each receiver's.
    offsets = [0, len(constants), len(constants) + _width(names)]
    for keys in receivers.values():
        offsets.append(offsets[-1] + _width(keys))
    order = itemgetter(*(offsets[source] + index for source, index in where))
    start = tuple(constants)
    variables = _picker([n for n, _ in names])
    f = float
    groups = tuple(
        (
            name,
            cast("Callable[[dict[Any, Value]], tuple[Value, ...]]", _picker([k for k, _ in keys])),
            _GroupKey(),
            # A single answer is picked twice (see _picker): its bounds twice too.
            tuple((lows[i], highs[i]) for _, i in keys) * (2 if len(keys) == 1 else 1),
        )
        for name, keys in receivers.items()
    )
    # The variables' bounds, in their order (a single one is picked twice).
    var_bounds = tuple((lows[i], highs[i]) for _, i in names)

    def gather(b: dict[str, Value]) -> tuple[Value, ...] | None:
        """Every receiver's checked answers, one group after the other (``None``: unusual)."""
        values: tuple[Value, ...] = ()
        for name, pick, key, bounds in groups:
            part = b.get(name)
            if type(part) is not Part or part._cache is FORGOTTEN:
                return None
            cache = part._cache
            got: tuple[Value, ...] | None = cache.get(key)  # type: ignore[assignment]
            if got is None:
                try:
                    got = pick(cache)
                except KeyError:  # not all answered yet: fused sends
                    return None
                for value, (low, high) in zip(got, bounds, strict=True):
                    if type(value) is not f or not low <= value <= high:
                        return None
                cache[key] = got
            values += got
        return values

    def remembered(b: dict[str, Value], ev: Evaluator) -> tuple[float, ...] | None:
        got = gather(b)
        if got is None:
            return fused(b, ev)
        try:
            own = variables(b) if variables is not None else ()
        except KeyError:
            return fused(b, ev)
        for value, (low, high) in zip(own, var_bounds, strict=False):
            if type(value) is not f or not low <= value <= high:
                return None
        return order(start + own + got)  # type: ignore[no-any-return]

    if len(groups) != 1 or constants or len(names) > 1:
        return remembered
    name, key = groups[0][0], groups[0][2]
    if not names:
        # (MS [?A x] [?A y] [?A z] [?A pitch] [?A roll]): the group is the arguments.
        width = _width(receivers[name])
        identity = [offsets[s] + i for s, i in where] == list(range(width))

        def one_group(b: dict[str, Value], ev: Evaluator) -> tuple[float, ...] | None:
            part = b.get(name)
            if type(part) is Part and part._cache is not FORGOTTEN:
                got: tuple[float, ...] | None = part._cache.get(key)  # type: ignore[assignment]
                if got is not None:
                    return got if identity else order(got)
            return remembered(b, ev)

        return one_group
    # (MP [?A x] [?A y] ?Z [?A pitch] [?A roll]): one receiver and one variable.
    var = names[0][0]
    low, high = var_bounds[0]
    start_order = itemgetter(*(_shift(offsets, source, index) for source, index in where))

    def one_receiver(b: dict[str, Value], ev: Evaluator) -> tuple[float, ...] | None:
        part = b.get(name)
        if type(part) is Part and part._cache is not FORGOTTEN:
            got: tuple[Value, ...] | None = part._cache.get(key)  # type: ignore[assignment]
            if got is not None:
                z = b.get(var)
                if type(z) is f and low <= z <= high:
                    return start_order((*got, z))  # type: ignore[no-any-return]
        return remembered(b, ev)

    return one_receiver


def _spliced(payload: tuple[Compiled | None, Send], spec: PrimitiveSpec) -> FastArgs | None:
    """``(MP [?A pose])``: the arguments are the send's vector answer, checked once per part.

    When the receiver is a part (``[?A message]``), the checked arguments are
    remembered in its memory under a key of this template's own, forgotten
    with its answers; any other answer than a vector of the primitive's length
    in bounds goes back to the full check.
    """
    compiled, form = payload
    check = getattr(spec, "_fast", None)
    if compiled is None or check is None:
        return None
    width = len(spec.params)

    def spliced(b: dict[str, Value], ev: Evaluator) -> tuple[float, ...] | None:
        try:
            value = compiled(b, ev)
        except Fallback:
            return None
        if type(value) is not Vector or len(value) != width:
            return None
        return check(value)  # type: ignore[no-any-return]

    receiver = form.receiver
    if type(receiver) is not Var or form.args:
        return spliced
    name = receiver.name
    key = _GroupKey()

    def remembered(b: dict[str, Value], ev: Evaluator) -> tuple[float, ...] | None:
        part = b.get(name)
        if type(part) is Part and part._cache is not FORGOTTEN:
            got: tuple[float, ...] | None = part._cache.get(key)  # type: ignore[assignment]
            if got is not None:
                return got
            args = spliced(b, ev)
            if args is not None and part._cache is not FORGOTTEN:
                part._cache[key] = args
            return args
        return spliced(b, ev)

    return remembered


class _GroupKey:
    """The key a template's checked answers of one receiver are remembered under."""

    __slots__ = ()


def _shift(offsets: list[int], source: int, index: int) -> int:
    """Where an argument is in ``group + (variable,)`` (one receiver, one variable)."""
    if source == 1:
        return offsets[3] - offsets[2]  # the variable comes after the group
    return index


def _width(keys: Sequence[object]) -> int:
    """How many values :func:`_picker` answers for ``keys``."""
    return 2 if len(keys) == 1 else len(keys)


def _picker(keys: list[str]) -> Callable[[dict[Any, Value]], tuple[Value, ...]] | None:
    """An ``itemgetter`` that always answers a tuple (``None`` for no keys)."""
    if not keys:
        return None
    if len(keys) == 1:
        return itemgetter(keys[0], keys[0])  # a pair; ``order`` takes the first
    return itemgetter(*keys)


def _collect_vars(args: tuple[tuple[int, object], ...], names: list[str]) -> None:
    for kind, payload in args:
        if kind in (VAR, SEG):
            name = payload[0]  # type: ignore[index]
            if name not in names:
                names.append(name)
        elif kind == NEST:
            _collect_vars(payload, names)  # type: ignore[arg-type]
        elif kind == SEND:
            _send_vars(payload[0], names)  # type: ignore[index]


def _send_vars(form: Form, names: list[str]) -> None:
    kind = type(form)
    if kind is Var or kind is SegVar:
        if form.name not in names:  # type: ignore[union-attr]
            names.append(form.name)  # type: ignore[union-attr]
    elif kind is List:
        for item in form.items:  # type: ignore[union-attr]
            _send_vars(item, names)
    elif kind is Send:
        _send_vars(form.receiver, names)  # type: ignore[union-attr]
        for item in form.args:  # type: ignore[union-attr]
            _send_vars(item, names)


def _unbound(name: str, prefix: str, span: Span | None, rule: str) -> RuleError:
    return RuleError(
        f"rule {rule}: {prefix}{name} has no value",
        span,
        code="rule/unbound",
        hint=f"bind {prefix}{name} in the pattern, or with setq in the where clause",
    )


MAX_COMMAND = 10_000
"""The most items a command built by splicing segments may have (``rule/command-size``)."""


def _too_long(count: int, name: str, span: Span | None, rule: str) -> RuleError:
    return ExpansionLimitError(
        f"rule {rule}: splicing $?{name} makes a command of {count} items, more than {MAX_COMMAND}",
        span,
        code="rule/command-size",
        hint="a rule that splices a segment twice doubles the command each time; "
        "a command has at most 10000 items (vrteach.rules.templates.MAX_COMMAND)",
    )


def _values(
    args: tuple[tuple[int, object], ...],
    bindings: dict[str, Value],
    evaluator: Evaluator,
    rule: str,
) -> list[Value]:
    out: list[Value] = []
    for kind, payload in args:
        if kind == VAR:
            name, span = cast("tuple[str, Span | None]", payload)
            try:
                out.append(bindings[name])
            except KeyError:
                raise _unbound(name, "?", span, rule) from None
        elif kind == CONST:
            out.append(payload)  # type: ignore[arg-type]
        elif kind == SEG:
            name, span = cast("tuple[str, Span | None]", payload)
            try:
                seg = bindings[name]
            except KeyError:
                raise _unbound(name, "$?", span, rule) from None
            if type(seg) is tuple:
                out.extend(seg)
                if len(out) > MAX_COMMAND:
                    raise _too_long(len(out), name, span, rule)
            else:
                out.append(seg)
        elif kind == SEND:
            form, fast = cast("tuple[Send, FastSend | None]", payload)
            out.append(
                fast(bindings, evaluator) if fast is not None else _eval(form, bindings, evaluator)
            )
        else:
            out.append(tuple(_values(payload, bindings, evaluator, rule)))  # type: ignore[arg-type]
    return out


def _eval(form: Form, bindings: dict[str, Value], evaluator: Evaluator) -> Value:
    return evaluator.eval(form, Environment(bindings))


FastSend = Callable[[dict[str, Value], Evaluator], Value]


def _plan_send(payload: object) -> tuple[object, Send]:
    """A plan entry for a send: its compiled closure and its form (for the fallback)."""
    form = cast("tuple[Send, object]", payload)[0]
    return (compile_expression(form), form)


def _fast_send(form: Send) -> FastSend | None:
    """The send compiled by :mod:`vrteach.rules.fastpath`; ``None`` for shapes it leaves alone.

    Anything unusual (the receiver is not a part, a wrong type) falls back to
    the evaluator, so answers and errors are exactly the evaluator's.
    """
    compiled = compile_expression(form)
    if compiled is None:
        return None

    def send(bindings: dict[str, Value], evaluator: Evaluator) -> Value:
        try:
            return compiled(bindings, evaluator)
        except Fallback:
            return _eval(form, bindings, evaluator)

    return send


def _compile_args(
    items: tuple[Form, ...], rule: str, calls: frozenset[str] = frozenset()
) -> tuple[tuple[int, object], ...]:
    out: list[tuple[int, object]] = []
    for item in items:
        kind = type(item)
        if kind is Var:
            out.append((VAR, (item.name, item.span)))  # type: ignore[union-attr]
        elif kind is SegVar:
            out.append((SEG, (item.name, item.span)))  # type: ignore[union-attr]
        elif kind is Symbol:
            out.append((CONST, item))
        elif kind in (Int, Float, Str, Bool):
            out.append((CONST, item.value))  # type: ignore[union-attr]
        elif kind is Nil:
            out.append((CONST, None))
        elif kind is Send:
            out.append((SEND, (item, _fast_send(item))))  # type: ignore[arg-type]
        elif kind is List and _is_call(item, calls):  # type: ignore[arg-type]
            # A defun's call is evaluated like a send (no fast closure: the evaluator's).
            out.append((SEND, (item, None)))
        elif kind is List:
            out.append((NEST, _compile_args(item.items, rule, calls)))  # type: ignore[union-attr]
    return tuple(out)


def _is_call(form: List, calls: frozenset[str]) -> bool:
    """Whether ``form`` in an ``into`` argument calls one of the ruleset's functions."""
    head = form.items[0] if form.items else None
    return type(head) is Symbol and head.key in calls


def compile_template(form: Form, rule: str, calls: frozenset[str] = frozenset()) -> Template:
    """Compile one child command of an ``into`` clause.

    A list argument whose head is one of ``calls`` (the ruleset's ``defun``
    names) is a call, evaluated when the rule fires; any other list is data.
    """
    if type(form) is not List or not form.items or type(form.items[0]) is not Symbol:
        raise RuleSyntaxError(
            f"rule {rule}: each command in 'into' is a list (head argument…) with a symbol head",
            form.span,
            code="rule/syntax",
            hint="e.g. (into (MP ?X) (GC))",
        )
    return Template(form.items[0], _compile_args(form.items[1:], rule, calls), form)
