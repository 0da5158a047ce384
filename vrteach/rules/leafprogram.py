"""A leaf rule of one primitive compiled into one straight-line program over remembered answers.

A leaf rule's firing on new parts (``(descend_place ?P ?Q)`` for a pair not
seen before) runs its ``where`` clause and its primitive's arguments through
the closures of :mod:`vrteach.rules.fastpath` and
:mod:`vrteach.rules.templates`: a call per expression and per send, each
checking its receiver. When the rule has this common shape —

* ``where``: ``(setq ?V expr …)`` forms, ``expr`` a float literal, a variable
  set before, ``[?P message]`` to one of the rule's parts, or ``(+ a b)``,
  ``(- a b)``, ``(* a b)`` of such expressions;
* ``into``: one primitive whose parameters are all required numbers, one
  argument each: a float literal, a variable set by the where clause, or
  ``[?P message]``

— the whole firing is a list of registers: the answers each part gives
(picked from its memory at once, one group per part), the literals, then one
register per operation; the arguments are picked from the registers. Nothing
is evaluated but IEEE operations on floats, so the answer is the one the
closures (and the evaluator) give.

An answer not remembered yet is asked for here, in the order the program
first reads it, when every message of the part's group is quiet for its
class (:meth:`vrteach.world.parts.PartClass.quiet`: asking it has no effect
but the answer, which is then remembered): asking it before the closures
would is then unobservable. Anything unusual — a message not known to be
quiet, an error while asking, an answer that is not a float, a result that
is not finite or out of the primitive's range — answers ``None``, and the
engine takes the closures, which compute, remember and report exactly as
always (a quiet answer already asked is read from memory; one that failed is
asked again, with the evaluator's step count as it was).
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from typing import Any, TypeAlias

from vrteach.lang.evaluator import Call, Environment, Evaluator
from vrteach.lang.forms import Float, Form, List, Send, Symbol, Var
from vrteach.lang.values import Value
from vrteach.rules.primitives import PrimitiveSpec
from vrteach.rules.templates import CONST, SEND, VAR, Template
from vrteach.world.parts import Part, PartClass

__all__ = ["Binder", "LeafProgram", "compile_leaf"]


Binder = Callable[[Part, Any, tuple[float, ...]], dict[str, Value]]
"""``binder(x, y, arguments)``: the bindings of a program's firing, made when asked for."""

Answer: TypeAlias = tuple[tuple[float, ...], dict[str, Value] | Binder] | None

LeafProgram = Callable[[Part, Any, Evaluator], Answer]
"""``program(x, y, evaluator)``: the arguments of the firing on parts ``x`` and ``y`` (a
:class:`Part` each; ``y`` anything for a rule of one part) and its bindings — a dict, or
(when they follow from the parts and arguments) the program's :data:`Binder`, the same
for every firing — or ``None``. Answers not remembered are asked with ``evaluator``."""

_EMPTY = Environment()

_OPS: dict[str, Callable[[float, float], float]] = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
}
"""The builtins whose answer for two floats is the one IEEE operation (as in fastpath)."""


class _GroupKey:
    """The key one part's group of answers is remembered under (one per program and part)."""

    __slots__ = ()


class _Registers:
    """What a program is compiled into: register sources and operations, in order."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.names = names
        self.messages: list[list[str]] = [[] for _ in names]  # per part, in first use order
        self.sends: list[list[Send]] = [[] for _ in names]  # the first send of each message
        self.constants: list[float] = []
        self.ops: list[tuple[Callable[[float, float], float], Any, Any]] = []
        self.variables: dict[str, Any] = {}  # a setq variable's latest register
        self.assigned: list[tuple[str, Any]] = []  # in order, for the bindings

    def argument(self, code: int, payload: object) -> Any:
        """The register of a template argument (see :mod:`vrteach.rules.templates`)."""
        if code == CONST:
            return self.constant(payload) if type(payload) is float else None
        if code == VAR:
            return self.variables.get(payload[0])  # type: ignore[index]
        if code == SEND:
            return self.operand(payload[0])  # type: ignore[index]
        return None

    def constant(self, value: float) -> Any:
        """The register of a float literal."""
        self.constants.append(value)
        return ("c", len(self.constants) - 1)

    def operand(self, form: Form) -> Any:
        """The register of ``form``'s value, as ``(source, index)``; ``None``: not this shape."""
        kind = type(form)
        if kind is Float:
            return self.constant(form.value)  # type: ignore[union-attr,arg-type]
        if kind is Var:
            return self.variables.get(form.name)  # type: ignore[union-attr]
        if kind is Send:
            send: Send = form  # type: ignore[assignment]
            if (
                type(send.receiver) is not Var
                or send.args
                or type(send.message) is not Symbol
                or send.receiver.name not in self.names
            ):
                return None
            part = self.names.index(send.receiver.name)
            key = send.message.name.lower()
            messages = self.messages[part]
            if key not in messages:
                messages.append(key)
                self.sends[part].append(send)
            return ("p", part, messages.index(key))
        if kind is List:
            items = form.items  # type: ignore[union-attr]
            if len(items) != 3 or type(items[0]) is not Symbol:
                return None
            op = _OPS.get(items[0].name.lower())
            left, right = self.operand(items[1]), self.operand(items[2])
            if op is None or left is None or right is None:
                return None
            self.ops.append((op, left, right))
            return ("r", len(self.ops) - 1)
        return None


def compile_leaf(
    where: tuple[Form, ...], template: Template, names: tuple[str, ...]
) -> LeafProgram | None:
    """The program of a leaf rule with this ``where`` and one primitive ``template``.

    ``names`` are the rule's part variables, one or two, in pattern order.
    ``None`` when the rule is not of the shape the module describes.
    """
    spec = template.primitive
    if spec is None or not 1 <= len(names) <= 2 or not _numbers_only(spec, template):
        return None
    registers = _Registers(names)
    for form in where:
        if not _setq(form, registers):
            return None
    arguments: list[Any] = []
    for code, payload in template.args:
        register = registers.argument(code, payload)
        if register is None:
            return None
        arguments.append(register)
    return _assemble(registers, arguments, spec)


def _numbers_only(spec: PrimitiveSpec, template: Template) -> bool:
    params = spec.params
    return (
        bool(params)
        and all(p.kind == "number" and not p.optional for p in params)
        and len(template.args) == len(params)
    )


def _setq(form: Form, registers: _Registers) -> bool:
    """Compile ``(setq ?V expr …)`` into ``registers``; ``False``: another kind of form."""
    if type(form) is not List:
        return False
    items = form.items
    if (
        len(items) < 3
        or len(items) % 2 == 0
        or type(items[0]) is not Symbol
        or items[0].name.lower() != "setq"
    ):
        return False
    for target, expr in zip(items[1::2], items[2::2], strict=True):
        if type(target) is not Var or target.name in registers.names:
            return False
        register = registers.operand(expr)
        if register is None:
            return False
        registers.variables[target.name] = register
        registers.assigned.append((target.name, register))
    return True


def _assemble(registers: _Registers, arguments: list[Any], spec: PrimitiveSpec) -> LeafProgram:
    """The program: registers are [part 0's answers, part 1's, literals, operation results]."""
    widths = [len(m) for m in registers.messages]
    base = {"p0": 0, "p1": widths[0], "c": sum(widths)}
    first_op = sum(widths) + len(registers.constants)

    def place(register: Any) -> int:
        if register[0] == "p":
            return base[f"p{register[1]}"] + register[2]  # type: ignore[no-any-return]
        if register[0] == "c":
            return base["c"] + register[1]  # type: ignore[no-any-return]
        return first_op + register[1]  # type: ignore[no-any-return]

    ops = tuple((op, place(a), place(b)) for op, a, b in registers.ops)
    order = tuple(place(r) for r in arguments)
    params = spec.params
    lows = [float(p.low) for p in params]  # type: ignore[arg-type]
    highs = [float(p.high) for p in params]  # type: ignore[arg-type]
    # A literal argument is checked here; a part's answer when its group is picked (its
    # bounds: those of every argument it is); an operation's result at every run.
    bounds: dict[int, tuple[float, float]] = {}
    for position, index in enumerate(order):
        low, high = bounds.get(index, (lows[position], highs[position]))
        bounds[index] = (max(low, lows[position]), min(high, highs[position]))
    constants = tuple(registers.constants)
    for index, value in enumerate(constants, start=base["c"]):
        low, high = bounds.get(index, (value, value))
        if not low <= value <= high:
            return _never
    group_bounds = [
        tuple(
            bounds.get(base[f"p{part}"] + i, (-float("inf"), float("inf")))
            for i in range(widths[part])
        )
        for part in range(len(widths))
    ]
    checked_ops = tuple(
        (index, *bounds.get(index, (-float("inf"), float("inf"))))
        for index in range(first_op, first_op + len(ops))
    )
    pickers = [_picker(m) for m in registers.messages]
    needed = [frozenset(m) for m in registers.messages]
    asked = [
        tuple(zip(m, s, strict=True))
        for m, s in zip(registers.messages, registers.sends, strict=True)
    ]
    quiet: list[dict[PartClass, bool]] = [{} for _ in registers.messages]
    keys = [_GroupKey() for _ in registers.messages]
    pick = operator.itemgetter(*order) if len(order) > 1 else None
    only = order[0]
    assigned = tuple((name, place(r)) for name, r in registers.assigned)
    names = registers.names

    def group(part: Part, which: int, ev: Evaluator) -> tuple[float, ...] | None:
        """The part's answers this program reads, checked, remembered with its answers."""
        cache = part._memory()
        got: tuple[float, ...] | None = cache.get(keys[which])  # type: ignore[assignment]
        if got is not None:
            return got
        if not cache.keys() >= needed[which]:
            if not ask(part, which, ev):
                return None
            cache = part._cache
        values = pickers[which](cache)
        for value, (low, high) in zip(values, group_bounds[which], strict=True):
            if type(value) is not float or not low <= value <= high:
                return None
        cache[keys[which]] = values
        return values  # type: ignore[return-value]

    def ask(part: Part, which: int, ev: Evaluator) -> bool:
        """Ask for the group's answers not remembered; ``False``: leave it to the closures."""
        cls = part.cls
        alone = quiet[which].get(cls)
        if alone is None:
            alone = quiet[which][cls] = all(cls.quiet(key) for key, _ in asked[which])
        if not alone:
            return False
        steps = ev.steps
        cache = part._cache
        try:
            for key, send in asked[which]:
                if key not in cache:
                    call = calls.get(id(send))
                    if call is None or call.evaluator is not ev:
                        call = calls[id(send)] = Call(ev, _EMPTY, send)
                    part.answer(key, call)
        except Exception:  # reported, in the rule's own order, by the closures
            ev.steps = steps
            return False
        return part._cache.keys() >= needed[which]

    calls: dict[int, Call] = {}  # per send (the rule keeps it), for the last evaluator
    binder = _binder(names, assigned, order)

    def run(regs: list[float], x: Part, y: Any) -> Answer:
        for op, a, b in ops:
            regs.append(op(regs[a], regs[b]))
        for index, low, high in checked_ops:
            value = regs[index]
            # Finite (inf - inf and nan are nan) and in range of every argument it is.
            if value - value != 0.0 or not low <= value <= high:
                return None
        args = pick(regs) if pick is not None else (regs[only],)
        if binder is not None:
            return args, binder
        # The parts first (y only for a rule of two), then the variables set.
        bindings: dict[str, Value] = dict(zip(names, (x, y), strict=False))
        for name, index in assigned:
            bindings[name] = regs[index]
        return args, bindings

    if len(ops) == 1 and binder is not None and pick is not None:
        # The commonest where clause, (setq ?Z (+ [?Q top] [?P offset])), without loops.
        ((op, a, b),) = ops
        ((_, low, high),) = checked_ops

        def run(regs: list[float], x: Part, y: Any) -> Answer:
            value = op(regs[a], regs[b])
            if value - value != 0.0 or not low <= value <= high:
                return None
            regs.append(value)
            return pick(regs), binder

    if len(names) == 1:
        key0 = keys[0]

        def program1(x: Part, y: Any, ev: Evaluator) -> Answer:
            got: tuple[float, ...] | None = x._cache.get(key0)  # type: ignore[assignment]
            if got is None:
                got = group(x, 0, ev)
                if got is None:
                    return None
            return run([*got, *constants], x, y)

        return program1
    key0, key1 = keys

    def program2(x: Part, y: Any, ev: Evaluator) -> Answer:
        first: tuple[float, ...] | None = x._cache.get(key0)  # type: ignore[assignment]
        if first is None:
            first = group(x, 0, ev)
            if first is None:
                return None
        second: tuple[float, ...] | None = y._cache.get(key1)
        if second is None:
            second = group(y, 1, ev)
            if second is None:
                return None
        return run([*first, *second, *constants], x, y)

    return program2


def _binder(
    names: tuple[str, ...], assigned: tuple[tuple[str, int], ...], order: tuple[int, ...]
) -> Binder | None:
    """The firing's bindings made from its parts and arguments, when every value set is one.

    ``None`` when a variable's last value is no argument (the program then
    makes the bindings at each firing). The bindings are the parts' names,
    then each variable set, in the order first set, with its last value.
    """
    last: dict[str, int] = {}
    for name, index in assigned:
        last[name] = index
    if any(index not in order for index in last.values()):
        return None
    places = tuple((name, order.index(index)) for name, index in last.items())

    def binder(x: Part, y: Any, args: tuple[float, ...]) -> dict[str, Value]:
        # The parts first (y only for a rule of two), then the variables set.
        bindings: dict[str, Value] = dict(zip(names, (x, y), strict=False))
        for name, place in places:
            bindings[name] = args[place]
        return bindings

    return binder


def _never(x: Part, y: Any, ev: Evaluator) -> None:
    """The program of a rule whose literal argument is out of range: always the long way."""
    return None


def _picker(messages: list[str]) -> Callable[[dict[Any, Value]], tuple[Value, ...]]:
    """An ``itemgetter`` that always answers a tuple (of no, one or several answers)."""
    if not messages:
        return lambda cache: ()
    if len(messages) == 1:
        key = messages[0]
        return lambda cache: (cache[key],)
    return operator.itemgetter(*messages)
