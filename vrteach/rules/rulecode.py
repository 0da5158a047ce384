"""A leaf rule's firing compiled once into one Python function, through generated source.

A *leaf* rule (its ``into`` holds only primitives) is fired in place by its
parent (see :mod:`vrteach.rules.engine`): its ``where`` clause is computed,
then each primitive's arguments, and anything unusual sends the rule the
long way. The closures of :mod:`vrteach.rules.fastpath` and
:mod:`vrteach.rules.templates` do that one call per expression; this module
writes the same work as the straight-line source of one function
``fire(bindings, evaluator)`` (made safe by :mod:`vrteach.lang.pysource`),
answering what the closures' combination answers:

* the primitive's checked arguments (a tuple of every step's, for a rule
  of several), or ``None`` — a false guard, an error, a value that is no
  float or out of range, anything the closures would leave to the evaluator;
  the engine then fires the rule the long way, which decides and reports;
* the bindings the ``where`` clause sets, written into ``bindings`` as
  ``setq`` writes them (a derivation shows them);
* the same sends in the same order, each one not answered from the part's
  memory counted as one evaluator step, as the closures count it, and asked
  the same way (``Part.answer``: the part remembers it).

Inline: literals, the rule's variables, ``setq``, ``[?P message]`` to a part
bound by the pattern (the remembered answer read from its memory), ``+ - *``
of two floats with a finite result, ``nth`` of a constant index, and the
builtins of the core language after the closures' type checks. Any other
expression is the closure :func:`~vrteach.rules.fastpath.compile_expression`
makes of it, called from the function (one with a ``setq`` inside is not
compiled: the function keeps the variables in locals). A rule with an
expression no closure takes is not compiled.

The rule file reaches the source only as generated names and constants
(variable names, messages, strings and forms are constants under generated
names; numbers are written by :func:`~vrteach.lang.pysource.literal`), and the
text is checked token by token before it is compiled.
``vrteach check --show-compiled RULE`` prints it; the engine's reference is
the closures (:func:`interpreted`), and a hypothesis property checks that both
give the same programs, derivations and errors.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Call, Environment, Evaluator
from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, Send, Str, Symbol, Var
from vrteach.lang.printer import to_text
from vrteach.lang.pysource import SourceWriter, comment, compile_function, literal
from vrteach.lang.registry import CORE, Fail
from vrteach.lang.values import Value, Vector
from vrteach.rules.fastpath import FALLBACK, Fallback, _apply2, _has_setq, compile_expression
from vrteach.rules.templates import CONST, SEND, VAR, Template
from vrteach.world.methodcode import _answer
from vrteach.world.parts import Part

__all__ = ["RuleCode", "compile_leaf_rule", "enabled", "interpreted"]

_EMPTY = Environment()
_MISSING: Any = object()
_PLAIN = frozenset({int, float, str, bool, type(None), Symbol, Vector, tuple, Part})
_LITERALS = (Int, Float, Str, Bool)
_FLOAT2 = {"+": "+", "-": "-", "*": "*"}
_NAMES = frozenset({"b", "ev", "_cache", "get"})
"""The fixed names generated code writes besides temporaries: parameters, attributes."""

_STATE = {"compiled": True}


def enabled() -> bool:
    """Whether engines built now fire leaf rules through compiled code (see :func:`interpreted`)."""
    return _STATE["compiled"]


@contextmanager
def interpreted() -> Iterator[None]:
    """Within the block, engines built fire leaf rules through the closures (the reference)."""
    before = _STATE["compiled"]
    _STATE["compiled"] = False
    try:
        yield
    finally:
        _STATE["compiled"] = before


@dataclass(frozen=True, slots=True)
class RuleCode:
    """A leaf rule's firing as ``fn(bindings, evaluator)``; ``source`` is the generated text."""

    fn: Callable[[dict[str, Value], Evaluator], Any]
    source: str
    constants: dict[str, object]

    def legend(self) -> str:
        """The source's constants, one comment line each (for ``--show-compiled``)."""
        lines = [comment(f"{name} = {_describe(value)}") for name, value in self.constants.items()]
        return "\n".join(lines) + "\n"


class _NotCompiled(Exception):
    """The rule has a shape this compiler leaves to the closures."""


# A plan step as the engine keeps it: (kind, primitive, made or None, (fast args, _, template,
# span)); only primitive steps come here (a leaf rule's).
Step = tuple[int, Any, Any, tuple[Any, Any, Template, Any]]


def compile_leaf_rule(
    name: str, where: tuple[Form, ...], steps: tuple[Step, ...], names: tuple[str, ...]
) -> RuleCode | None:
    """The compiled firing of leaf rule ``name`` whose pattern binds ``names`` to parts.

    ``steps`` are the engine's plan steps (primitives only); ``None`` when the
    rule has a shape this compiler leaves to the closures.
    """
    gen = _Generator()
    try:
        source = gen.function(name, where, steps, names)
    except _NotCompiled:
        return None
    fn = compile_function(source, "fire", gen.ns, _NAMES)
    return RuleCode(fn, source, dict(gen.ns.values))


class _Generator(SourceWriter):
    def __init__(self) -> None:
        super().__init__(
            (
                ("_plain", _PLAIN),
                ("_missing", _MISSING),
                ("_fallback", Fallback),
                ("_errors", (Fallback, UserError)),
                ("_vector", Vector),
                ("_ask", _ask),
                ("_apply", _apply2),
                ("_call", _call),
                ("_nth", _nth),
                ("_len", len),
            )
        )
        self.parts: set[str] = set()  # locals known to hold a part (the pattern's)

    def function(
        self, name: str, where: tuple[Form, ...], steps: tuple[Step, ...], names: tuple[str, ...]
    ) -> str:
        if not steps:
            raise _NotCompiled
        scope: dict[str, str] = {}
        head = [comment(f"rule {name}"), "def fire(b, ev):"]
        for index, var in enumerate(names):
            local = f"p{index}"
            head.append(f"    {local} = b[{self.ns.constant(var, 'n')}]")
            scope[var] = local
            self.parts.add(local)
        self.emit("try:")
        self.indent += 1
        for form in where:
            value = self.form(form, scope)
            self.emit(f"if {self.falsity(value)}:")
            self.emit("    return None")
        results = [self.step(step, scope) for step in steps]
        if len(self.lines) == 1:
            self.emit("pass")
        self.indent -= 1
        self.emit("except _errors:")
        self.emit("    return None")
        if len(results) == 1:
            self.emit(f"return {results[0]}")
        else:
            tests = " or ".join(f"{r} is None" for r in results)
            self.emit(f"if {tests}:")
            self.emit("    return None")
            self.emit(f"return ({', '.join(results)})")
        return "\n".join([*head, *self.lines]) + "\n"

    # --- primitives ------------------------------------------------------------------

    def step(self, step: Step, scope: dict[str, str]) -> str:
        """One primitive's checked arguments into a temporary (``None``: unusual)."""
        _, spec, made, (fast, _, template, _) = step
        if made is not None:
            return self.ns.constant(made[1], "args")
        if fast is None:
            raise _NotCompiled
        out = self.temp()
        plan = template._plan
        params = spec.params
        entries: tuple[tuple[int, Any], ...] = plan if plan is not None else ()
        sends_compile = all(code != SEND or payload[0] is not None for code, payload in entries)
        if 0 < len(entries) == len(params) and sends_compile:
            self.fused(entries, params, scope, out)
            return out
        if len(entries) == 1 and entries[0][0] == SEND and len(params) > 1:
            self.spliced(entries[0][1][1], spec, scope, out)
            return out
        self.emit(f"{out} = {self.ns.constant(fast, 'a')}(b, ev)")  # the closure, as it is
        return out

    def fused(self, plan: Any, params: Any, scope: dict[str, str], out: str) -> None:
        """Every argument computed, then checked: a float within its parameter's range."""
        self.emit("try:")
        self.indent += 1
        values: list[str] = []
        for code, payload in plan:
            if code == CONST:
                if type(payload) is not float:
                    raise _NotCompiled  # fast_args would not have been made
                values.append(self.value(payload))
            elif code == VAR:
                values.append(self.lookup(payload, scope))
            else:
                values.append(self.form(payload[1], scope))
        tests: list[str] = []
        for value, param in zip(values, params, strict=True):
            low, high = self.value(float(param.low)), self.value(float(param.high))
            if self.known.get(value) is not float:
                tests.append(f"type({value}) is float")
            tests.append(f"{low} <= {value} <= {high}")
        self.emit(f"if {' and '.join(tests)}:")
        self.emit(f"    {out} = ({', '.join(values)},)")
        self.emit("else:")
        self.emit(f"    {out} = None")
        self.indent -= 1
        self.emit("except _fallback:")
        self.emit(f"    {out} = None")

    def spliced(self, form: Send, spec: Any, scope: dict[str, str], out: str) -> None:
        """``(MP [?A pose])``: a vector answer of the primitive's width, checked at once."""
        check = self.ns.constant(spec._fast, "check")
        self.emit("try:")
        self.indent += 1
        value = self.form(form, scope)
        self.emit(f"if type({value}) is _vector and _len({value}) == {len(spec.params)}:")
        self.emit(f"    {out} = {check}({value})")
        self.emit("else:")
        self.emit(f"    {out} = None")
        self.indent -= 1
        self.emit("except _fallback:")
        self.emit(f"    {out} = None")

    # --- expressions -----------------------------------------------------------------

    def lookup(self, name: str, scope: dict[str, str]) -> str:
        local = scope.get(name)
        if local is None:
            raise _NotCompiled  # unbound here: the closures fall back, the evaluator reports
        return local

    def value(self, value: Value) -> str:
        finite = type(value) is not float or value - value == 0.0
        if (value is None or type(value) in (bool, int, float)) and finite:
            text = literal(value)
        else:
            text = self.ns.constant(value)
        self.known[text] = type(value)
        return text

    def falsity(self, expr: str) -> str:
        known = self.known.get(expr)
        if expr == "None":
            return "True"
        if known is None:
            return f"{expr} is None or {expr} is False"
        return f"not {expr}" if known is bool else "False"

    def form(self, form: Form, scope: dict[str, str]) -> str:
        """Emit ``form``'s value as the closures compute it; the Python expression holding it."""
        kind = type(form)
        if kind in _LITERALS:
            return self.value(form.value)  # type: ignore[union-attr]
        if kind is Nil:
            return "None"
        if kind is Var:
            return self.lookup(form.name, scope)  # type: ignore[union-attr]
        if kind is Send:
            send: Send = form  # type: ignore[assignment]
            if (
                type(send.receiver) is Var
                and not send.args
                and type(send.message) is Symbol
                and scope.get(send.receiver.name) in self.parts
            ):
                return self.send0(send, scope[send.receiver.name])
        if kind is List:
            items: tuple[Form, ...] = form.items  # type: ignore[union-attr]
            head = items[0] if items else None
            if type(head) is Symbol:
                key = head.name.lower()
                if key == "setq":
                    return self.setq(form, scope)  # type: ignore[arg-type]
                builtin = CORE.builtins.get(key)
                if builtin is not None and key not in CORE.specials:
                    return self.builtin(form, key, builtin, scope)  # type: ignore[arg-type]
        return self.closure(form, scope)

    def closure(self, form: Form, scope: dict[str, str]) -> str:
        """The fastpath closure of ``form``, called: it reads the variables from ``b``."""
        if _has_setq(form):
            raise _NotCompiled
        compiled = compile_expression(form)
        if compiled is None:
            raise _NotCompiled
        out = self.temp()
        self.emit(f"{out} = {self.ns.constant(compiled, 'x')}(b, ev)")
        return out

    def send0(self, form: Send, part: str) -> str:
        """``[?P message]``: the part's remembered answer, else asked as the closure asks."""
        key = self.ns.constant(form.message.name.lower(), "m")  # type: ignore[union-attr]
        out = self.temp()
        self.emit(f"{out} = {part}._cache.get({key}, _missing)")
        self.emit(f"if type({out}) not in _plain:")
        site = self.ns.constant(_Site(form), "s")
        self.emit(f"    {out} = _ask({part}, {key}, {out}, ev, {site})")
        return out

    def setq(self, form: List, scope: dict[str, str]) -> str:
        items = form.items
        if len(items) < 3 or len(items) % 2 == 0:
            raise _NotCompiled
        result = "None"
        for i in range(1, len(items), 2):
            target = items[i]
            if type(target) is not Var:
                raise _NotCompiled
            # Every local is assigned once (a branch's value: once per branch), so the
            # variable can name the value's own expression.
            value = self.form(items[i + 1], scope)
            self.emit(f"b[{self.ns.constant(target.name, 'n')}] = {value}")
            scope[target.name] = value
            result = value
        return result

    def builtin(self, form: List, key: str, builtin: Any, scope: dict[str, str]) -> str:
        items = form.items
        count = len(items) - 1
        if count < builtin.min_args or (builtin.max_args is not None and count > builtin.max_args):
            raise _NotCompiled
        args = [self.form(item, scope) for item in items[1:]]
        accepted = tuple(
            t.types if (t := builtin.arg_type(i)) is not None else None for i in range(count)
        )
        fn = self.ns.constant(builtin.fn, "fn")
        out = self.temp()
        if count == 2 and accepted[0] is not None and accepted[1] is not None:
            x, y = args
            ta, tb = self.ns.constant(accepted[0], "t"), self.ns.constant(accepted[1], "t")
            slow = f"{out} = _apply({fn}, {x}, {y}, {ta}, {tb})"
            second = items[2]
            if key == "nth" and type(second) is Int and second.value >= 0 and int in accepted[1]:
                self.emit(f"{out} = _nth({x}, {y}, {fn}, {ta}, {tb})")
                return out
            op = _FLOAT2.get(key)
            if op is not None:
                tests = [f"type({a}) is float" for a in args if self.known.get(a) is not float]
                self.emit(f"if {' and '.join(tests) or 'True'}:")
                self.emit(f"    {out} = {x} {op} {y}")
                self.emit(f"    if {out} - {out} != 0.0:")  # not finite: the builtin says so
                self.emit(f"        {slow}")
                self.emit("else:")
                self.emit(f"    {slow}")
                return out
            self.emit(slow)
            return out
        types = self.ns.constant(accepted, "t")
        self.emit(f"{out} = _call({fn}, {types}, ({', '.join(args)}{',' if args else ''}))")
        return out


# --- run-time helpers: the closures' slow ways ----------------------------------------------


class _Site:
    """A send of the rule: its form and the evaluator's call record of it, made once."""

    __slots__ = ("call", "form")

    def __init__(self, form: Send) -> None:
        self.form = form
        self.call: Call | None = None

    def __repr__(self) -> str:
        return f"the send {_describe(self.form)}"


def _ask(part: Part, key: str, value: Value, ev: Evaluator, site: _Site) -> Value:
    """A send without arguments not answered plainly from memory, as ``fastpath`` asks it."""
    if value is not _MISSING:
        if type(value) in _PLAIN:
            return value
        raise FALLBACK  # not plainly a value: the evaluator normalises it
    if key not in part._messages:
        raise FALLBACK
    ev.steps += 1  # one evaluator step per send that runs something, as the closures count
    if ev.steps > ev._max_steps:
        raise FALLBACK
    try:
        method = part.cls.methods.get(key)
        if method is None or method.arity:  # a slot or attribute, or an arity error
            call = site.call
            if call is None or call.evaluator is not ev:
                call = site.call = Call(ev, _EMPTY, site.form)
            result = part.answer(key, call)
        else:  # Part.answer for a method, as a compiled method's send asks it
            result = _answer(ev, part, key, method, site.form, ev.depth)
    except UserError:
        raise
    except Exception:  # the evaluator reports a failing receiver as a bug
        raise FALLBACK from None
    if type(result) in _PLAIN:
        return result
    raise FALLBACK


def _nth(x: Value, index: Value, fn: Callable[..., Value], ta: Any, tb: Any) -> Value:
    """``(nth sequence 2)``: the element read in place when the index is in range."""
    kind = type(x)
    if (kind is Vector or kind is tuple) and index < len(x):  # type: ignore[arg-type,operator]
        return x[index]  # type: ignore[index]
    return _apply2(fn, x, index, ta, tb)


def _call(fn: Callable[..., Value], accepted: tuple[Any, ...], values: tuple[Value, ...]) -> Value:
    """A builtin after the closures' type checks; anything else is the evaluator's."""
    for value, allowed in zip(values, accepted, strict=True):
        if allowed is not None and type(value) not in allowed:
            raise FALLBACK
    try:
        return fn(*values)
    except (Fail, OverflowError):
        raise FALLBACK from None


def _describe(value: object) -> str:
    """A constant of generated code, in words."""
    if type(value) in (List, Send, Symbol, Var, Int, Float, Str, Bool, Nil):
        form: Form = value  # type: ignore[assignment]
        where = f" at {form.span.location()}" if form.span is not None else ""
        try:
            text = to_text(form)
        except UserError:
            text = "(…)"
        return (text if len(text) <= 40 else text[:39] + "…") + where
    if type(value) is str:
        return repr(value)
    if type(value) is _Site:
        return repr(value)
    if type(value) is tuple and all(type(v) is float for v in value):
        return "the checked arguments " + ", ".join(repr(v) for v in value)
    if isinstance(value, frozenset):
        return "types " + ", ".join(sorted(t.__name__ for t in value))
    if type(value) is tuple and all(isinstance(v, type) for v in value):
        return "the exceptions " + ", ".join(v.__name__ for v in value)
    if type(value) is tuple:
        return "types per argument"
    return getattr(value, "__qualname__", type(value).__name__)
