"""DSL method bodies compiled once into Python functions, through generated source.

:func:`compile_method` turns a method's body into the source of one Python
function (see :func:`vrteach.lang.pysource.compile_function` for what may
appear in it) that does what the evaluator does for the body, with the
evaluator's bookkeeping kept exactly:

* **steps** — the evaluator counts one step per form it evaluates; the
  function adds the same counts in the same order (a local counter, written
  back before each send that runs something), and past
  :attr:`~vrteach.lang.evaluator.Limits.max_steps` it finds the very form the
  evaluator would stop at and raises the evaluator's own error there;
* **depth** — the body's deepest nesting is known, so :class:`Part` runs the
  function only when that stays under ``max_depth`` (else the evaluator runs
  the body and reports the limit); sends run at the depth the evaluator
  would be at;
* **errors** — a builtin that fails, or rejects its arguments, is applied
  again by :meth:`Evaluator.apply <vrteach.lang.evaluator.Evaluator.apply>`
  and a send that is not answered from the part's memory goes through
  :meth:`Evaluator.deliver <vrteach.lang.evaluator.Evaluator.deliver>`; both
  raise the evaluator's errors, and the enclosing forms are added to the
  error's context as the evaluator adds them.

What is compiled: literals, variables and symbols the body binds (``self``,
``super``, parameters, ``let``), builtins of the core language with a fitting
arity, sends, and ``if``, ``let``, ``and``, ``or``, ``not``, ``progn``. A body
with anything else (``setq``, ``cond``, ``while``, a variable it does not
bind, a malformed form) is not compiled: the evaluator runs it, as always.
Inline: the answer a part remembers for a send without arguments (its
memory is always of the world's current state, see ``Part._cache``), and
``+``, ``-``, ``*`` of two floats with a finite result (exactly what the
builtins compute then).

``vrteach check --show-compiled CLASS.METHOD`` prints the source.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from vrteach.lang.errors import InternalError, UserError
from vrteach.lang.evaluator import Call, Environment, Evaluator, _add_context, _normalise
from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, SegVar, Send, Str, Symbol, Var
from vrteach.lang.printer import to_text
from vrteach.lang.pysource import Namespace, SourceWriter, comment, compile_function, literal
from vrteach.lang.registry import CORE, Builtin, Registry
from vrteach.lang.specials import let_bindings
from vrteach.lang.values import Value, Vector
from vrteach.world.parts import FORGOTTEN, SHAPE, Part, PartClass, PyMethod, _Super

__all__ = ["Callee", "MethodCode", "compile_method", "interpreted"]

_EMPTY = Environment()
_MISSING: Any = object()
_PLAIN = frozenset({int, float, str, bool, type(None), Symbol, Vector, tuple, Part})
"""Answer types the evaluator passes on as they are (a ``Vector`` is an immutable tuple)."""
_LITERALS = (Int, Float, Str, Bool)
_NAMES = frozenset(
    {"ev", "s", "cls", "st", "mx", "base", "sup", "steps", "depth", "get", "_cache", "_max_steps"}
    | {"_max_depth"}
    | {"ndim", "dtype", "flags", "writeable"}
)
"""The fixed names generated code writes: parameters, locals and the attributes it reads."""
_SPECIALS = frozenset({"if", "let", "and", "or", "not", "progn"})
_FLOAT2 = {"+": "+", "-": "-", "*": "*"}
"""Builtins whose answer for two floats is the one IEEE operation when it is finite."""

# A step the evaluator counts: the form, whether it checks the limit there (a literal
# argument of a call is counted unchecked), and the enclosing forms, innermost first.
Event = tuple[Form, bool, tuple[Form, ...]]


class Callee(Protocol):
    """A function of the language written in a rule file (a ``defun``), called by compiled code.

    ``enter`` raises the evaluator's error when a call would nest too deep
    (before its arguments are evaluated); ``run`` answers the body's value
    for evaluated arguments, as the evaluator does for the call.
    """

    @property
    def params(self) -> tuple[str, ...]:
        """The parameter names: how many arguments a call takes."""
        ...

    def enter(self, evaluator: Evaluator, form: List) -> None:
        """Refuse the call ``form`` at the evaluator's depth, as the evaluator does."""
        ...

    def run(self, evaluator: Evaluator, args: Sequence[Value]) -> Value:
        """The value of a call with evaluated ``args``."""
        ...


@dataclass(frozen=True, slots=True)
class MethodCode:
    """A method body as a Python function ``fn(evaluator, part, cls, *arguments)``.

    ``reach`` is the deepest nesting of a list or send in the body (0: a top
    form); ``source`` is the generated text. The function does what an
    evaluator whose registry is ``registry`` does (or the core's, when
    ``core``: the body calls no ``defun``).
    """

    source: str
    reach: int
    constants: dict[str, object]
    registry: Registry = CORE
    core: bool = True
    _fn: Callable[..., Value] | None = field(default=None, compare=False, repr=False)

    @property
    def fn(self) -> Callable[..., Value]:
        """The compiled function, compiled when first asked for.

        Checking or loading a large ruleset runs few of its methods or none: its
        Python code objects were most of what compiled methods cost.
        """
        fn = self._fn
        if fn is None:
            namespace = Namespace()
            namespace.values.update(self.constants)
            fn = compile_function(self.source, "method", namespace, _NAMES)
            object.__setattr__(self, "_fn", fn)
        return fn

    def runs_in(self, evaluator: Evaluator) -> bool:
        """Whether ``evaluator``'s language is the one this code was compiled for."""
        registry = evaluator.registry
        return registry is self.registry or (self.core and registry is CORE)

    def legend(self) -> str:
        """The source's constants, one comment line each (for ``--show-compiled``)."""
        lines = [comment(f"{name} = {_describe(value)}") for name, value in self.constants.items()]
        return "\n".join(lines) + "\n"


@contextmanager
def interpreted() -> Iterator[None]:
    """Within the block, every evaluator runs DSL methods itself (the reference), not compiled."""
    before = Evaluator.__dict__["compiled"]
    Evaluator.compiled = False
    try:
        yield
    finally:
        Evaluator.compiled = before


class _NotCompiled(Exception):
    """The body has a form this compiler leaves to the evaluator."""


def compile_method(
    name: str,
    owner: str,
    params: Sequence[str],
    body: Sequence[Form],
    registry: Registry = CORE,
    functions: Mapping[str, Callee] | None = None,
) -> MethodCode | None:
    """The compiled body of method ``name`` of class ``owner``; ``None``: the evaluator runs it.

    ``registry`` is the language the body is meant for: the core, or the core
    extended with a ruleset's ``functions`` (by lower-case name), whose calls
    are compiled too. The code runs only in evaluators of that registry.
    """
    gen = _Generator(registry, functions or {})
    try:
        source = gen.function(name, owner, tuple(params), tuple(body))
    except _NotCompiled:
        return None
    return MethodCode(source, gen.reach, dict(gen.ns.values), registry, not gen.calls)


class _Generator(SourceWriter):
    def __init__(self, registry: Registry, functions: Mapping[str, Callee]) -> None:
        super().__init__(
            (
                ("_part", Part),
                ("_vector", np.ndarray),
                ("_f64", np.dtype(np.float64)),
                ("_plain", _PLAIN),
                ("_missing", _MISSING),
                ("_send", _send),
                ("_sendp", _sendp),
                ("_apply", _apply),
                ("_steps", _steps),
                ("_super", _make_super),
            )
        )
        # A function counts only when it is the one the registry calls by that name.
        self.functions = {
            k: f for k, f in functions.items() if k in registry.specials and k not in CORE.specials
        }
        self.calls = False  # whether the body calls a function
        self.pending: list[Event] = []
        self.reach = 0
        self.uses_super = False

    # --- emission ---------------------------------------------------------------

    def event(self, form: Form, checked: bool, parents: tuple[Form, ...]) -> None:
        self.pending.append((form, checked, parents))

    def flush(self) -> None:
        """Count the pending steps, stopping where the evaluator would (see :func:`_steps`)."""
        if not self.pending:
            return
        events = tuple(self.pending)
        self.pending = []
        count = len(events)
        self.emit(f"st += {count}")
        if any(checked for _, checked, _ in events):
            name = self.ns.constant(events, "e")
            self.emit("if st > mx:")
            self.emit(f"    _steps(ev, st - {count}, {name})")

    def function(
        self, name: str, owner: str, params: tuple[str, ...], body: tuple[Form, ...]
    ) -> str:
        scope: dict[str, str] = {"self": "s", "super": "sup"}
        args = []
        for index, param in enumerate(params):
            local = f"p{index}"
            scope[param] = local
            args.append(local)
        result = "None"
        for form in body:
            result = self.form(form, scope, 0, ())
        self.flush()
        self.emit("ev.steps = st")
        self.emit(f"return {result}")
        head = [
            comment(f"method {name} of class {owner}"),
            f"def method({', '.join(['ev', 's', 'cls', *args])}):",
            "    st = ev.steps",
            "    mx = ev._max_steps",
            "    base = ev.depth",
        ]
        if self.uses_super:
            head.append(f"    sup = _super(s, cls, {self.ns.constant(owner.lower())})")
        return "\n".join([*head, *self.lines]) + "\n"

    # --- forms --------------------------------------------------------------------

    def form(self, form: Form, scope: dict[str, str], level: int, parents: tuple[Form, ...]) -> str:
        """Emit ``form``'s evaluation; the Python expression (a name or constant) of its value."""
        self.event(form, True, parents)
        kind = type(form)
        if kind is Var or kind is SegVar:
            return self.lookup(form.name, scope)  # type: ignore[union-attr]
        if kind in _LITERALS:
            return self.value(form.value)  # type: ignore[union-attr]
        if kind is Nil:
            return "None"
        if kind is Symbol:
            key = form.name.lower()  # type: ignore[union-attr]
            if key in scope:
                return self.lookup(key, scope)
            constant = CORE.constants.get(key)
            if constant is not None:
                return self.value(constant.value)
            return self.ns.constant(form, "sym")
        if kind is List:
            return self.call(form, scope, level, parents)  # type: ignore[arg-type]
        if kind is Send:
            return self.send(form, scope, level, parents)  # type: ignore[arg-type]
        raise _NotCompiled

    def lookup(self, name: str, scope: dict[str, str]) -> str:
        local = scope.get(name)
        if local is None:
            raise _NotCompiled  # unbound: the evaluator reports it
        if local == "sup":
            self.uses_super = True
        return local

    def value(self, value: Value) -> str:
        finite = type(value) is not float or value - value == 0.0
        if (value is None or type(value) in (bool, int, float)) and finite:
            text = literal(value)
        else:
            text = self.ns.constant(value)
        self.known[text] = type(value)
        return text

    def truth(self, expr: str) -> str:
        """The DSL's truth of ``expr`` as a Python test (folded when ``expr`` is a constant)."""
        if expr == "None":
            return "False"
        known = self.known.get(expr)
        if known is None:
            return f"({expr} is not None and {expr} is not False)"
        return expr if known is bool else "True"

    def is_float(self, expr: str) -> str:
        """The test that ``expr`` is a float (``True``/``False`` when known now)."""
        known = self.known.get(expr)
        if known is None:
            return f"type({expr}) is float"
        return "True" if known is float else "False"

    def type_test(self, expr: str, allowed: frozenset[type]) -> str | None:
        """The test that ``expr``'s type is allowed: ``None`` when it always is."""
        known = self.known.get(expr)
        if known is None:
            return f"type({expr}) in {self.ns.constant(allowed, 't')}"
        return None if known in allowed else "False"

    def call(self, form: List, scope: dict[str, str], level: int, parents: tuple[Form, ...]) -> str:
        items = form.items
        self.reach = max(self.reach, level)
        if not items:
            return "()"
        head = items[0]
        if type(head) is not Symbol:
            raise _NotCompiled
        builtin = CORE.builtins.get(head.name)
        special = None
        if builtin is None:
            special = CORE.specials.get(head.name)
            if special is None:
                builtin = CORE.builtins.get(head.name.lower())
                if builtin is None:
                    special = CORE.specials.get(head.name.lower())
        count = len(items) - 1
        inner = (form, *parents)
        if builtin is None and special is None:
            callee = self.functions.get(head.name.lower())
            if callee is None or count != len(callee.params):
                raise _NotCompiled  # the evaluator reports it
            return self.function_call(callee, form, scope, level, inner)
        if special is not None:
            if count < special.min_args or count > special.max_count:
                raise _NotCompiled
            if special.name not in _SPECIALS:
                raise _NotCompiled
            return getattr(self, "special_" + special.name)(form, scope, level, inner)  # type: ignore[no-any-return]
        if builtin is None or count < builtin.min_args or count > builtin.max_count:
            raise _NotCompiled
        args: list[str] = []
        for item in items[1:]:
            if type(item) in _LITERALS:
                self.event(item, False, inner)
                args.append(self.value(item.value))  # type: ignore[union-attr]
            else:
                args.append(self.form(item, scope, level + 1, inner))
        self.flush()
        return self.apply(builtin, args, form, inner)

    def function_call(
        self, callee: Callee, form: List, scope: dict[str, str], level: int, inner: tuple[Form, ...]
    ) -> str:
        """A ``defun``'s call, as the evaluator makes it: the depth test, the arguments (each
        a step of its own), then the body run by the evaluator at the call's depth."""
        if not self.calls:  # only then: the other bodies' constants keep their names
            self.ns.fixed("_fdeep", _fdeep)
            self.ns.fixed("_fcall", _fcall)
        self.calls = True
        self.flush()
        fn = self.ns.constant(callee, "fun")
        where = f"{self.ns.constant(form, 'f')}, {self.ns.constant(inner, 'c')}, base + {level + 1}"
        self.emit(f"if base + {level + 2} >= ev._max_depth:")
        self.emit(f"    ev.steps = st; _fdeep(ev, {fn}, {where})")
        args = [self.form(item, scope, level + 1, inner) for item in form.items[1:]]
        self.flush()
        out = self.temp()
        self.emit(f"ev.steps = st; {out} = _fcall(ev, {fn}, [{', '.join(args)}], {where})")
        self.emit("st = ev.steps")
        return out

    def apply(self, builtin: Builtin, args: list[str], form: List, chain: tuple[Form, ...]) -> str:
        out = self.temp()
        fn = self.ns.constant(builtin.fn, "fn")
        slow = (
            f"{out} = _apply(ev, {self.ns.constant(builtin, 'b')}, [{', '.join(args)}], "
            f"{self.ns.constant(form, 'f')}, {self.ns.constant(chain, 'c')})"
        )
        op = _FLOAT2.get(builtin.name) if len(args) == 2 else None
        if op is None:
            self.generic(builtin, args, out, fn, slow)
            return out
        a, b = args
        test = " and ".join(t for t in (self.is_float(a), self.is_float(b)) if t != "True")
        self.emit(f"if {test or 'True'}:")
        self.emit(f"    {out} = {a} {op} {b}")
        self.emit(f"    if {out} - {out} != 0.0:")  # not finite: the builtin says so
        self.emit(f"        {slow}")
        self.emit("else:")
        self.indent += 1
        self.generic(builtin, args, out, fn, slow)
        self.indent -= 1
        return out

    def generic(self, builtin: Builtin, args: list[str], out: str, fn: str, slow: str) -> None:
        """The builtin called directly after the evaluator's type checks; else the slow way."""
        tests: list[str | None] = []
        if builtin.uniform is not None:
            tests = [self.type_test(a, builtin.uniform) for a in args]
        elif not builtin.unchecked:
            for index, a in enumerate(args):
                declared = builtin.types[index] if index < len(builtin.types) else builtin.rest
                if declared is not None:
                    tests.append(self.type_test(a, declared.types))
        present = [t for t in tests if t is not None]
        if present:
            self.emit(f"if {' and '.join(present)}:")
            self.indent += 1
        self.emit("try:")
        self.emit(f"    {out} = {fn}({', '.join(args)})")
        self.emit("except Exception:")  # applied again by the evaluator, which reports it
        self.emit(f"    {slow}")
        if present:
            self.indent -= 1
            self.emit("else:")
            self.emit(f"    {slow}")

    def send(self, form: Send, scope: dict[str, str], level: int, parents: tuple[Form, ...]) -> str:
        if type(form.message) is not Symbol:
            raise _NotCompiled
        self.reach = max(self.reach, level)
        inner = (form, *parents)
        receiver = self.form(form.receiver, scope, level + 1, inner)
        args = [self.form(arg, scope, level + 1, inner) for arg in form.args]
        self.flush()
        out = self.temp()
        key = self.ns.constant(form.message.name.lower(), "m")
        rest = (
            f"{key}, [{', '.join(args)}], {self.ns.constant(form, 'f')}, "
            f"{self.ns.constant(inner, 'c')}, base + {level + 1}); st = ev.steps"
        )
        to_part = f"ev.steps = st; {out} = _sendp(ev, {receiver}, {rest}"
        slow = f"ev.steps = st; {out} = _send(ev, {receiver}, {rest}"
        if receiver in self.known:  # a constant: no part
            self.emit(slow)
            return out
        if receiver != "s":  # ``self`` is always a part; anything else is asked the slow way
            self.emit(f"if type({receiver}) is _part:")
            self.indent += 1
        if args:
            self.emit(to_part)
        else:
            # A remembered answer is the evaluator's answer when it is plainly a value or a
            # vector as the evaluator passes it on (one-dimensional, float64, read-only).
            self.emit(f"{out} = {receiver}._cache.get({key}, _missing)")
            self.emit(f"if type({out}) not in _plain and (type({out}) is not _vector")
            self.emit(f"        or {out}.ndim != 1 or {out}.dtype is not _f64")
            self.emit(f"        or {out}.flags.writeable):")
            self.emit(f"    {to_part}")
        if receiver != "s":
            self.indent -= 1
            self.emit("else:")
            self.emit(f"    {slow}")
        return out

    # --- special forms ---------------------------------------------------------------

    def branch(
        self, form: Form, scope: dict[str, str], level: int, parents: tuple[Form, ...], out: str
    ) -> None:
        """Emit ``form`` inside a branch, assigning its value to ``out``."""
        self.indent += 1
        value = self.form(form, scope, level, parents)
        self.flush()
        self.emit(f"{out} = {value}")
        self.indent -= 1

    def special_if(
        self, form: List, scope: dict[str, str], level: int, inner: tuple[Form, ...]
    ) -> str:
        items = form.items
        test = self.form(items[1], scope, level + 1, inner)
        self.flush()
        out = self.temp()
        self.emit(f"if {self.truth(test)}:")
        self.branch(items[2], scope, level + 1, inner, out)
        self.emit("else:")
        if len(items) > 3:
            self.branch(items[3], scope, level + 1, inner, out)
        else:
            self.emit(f"    {out} = None")
        return out

    def special_let(
        self, form: List, scope: dict[str, str], level: int, inner: tuple[Form, ...]
    ) -> str:
        pairs = let_bindings(form)
        if pairs is None:
            raise _NotCompiled
        local_scope = dict(scope)
        for name, value_form in pairs:
            value = self.form(value_form, local_scope, level + 1, inner)
            local = self.temp()
            self.emit(f"{local} = {value}")
            local_scope = {**local_scope, name: local}
        result = "None"
        for item in form.items[2:]:
            result = self.form(item, local_scope, level + 1, inner)
        return result

    def special_progn(
        self, form: List, scope: dict[str, str], level: int, inner: tuple[Form, ...]
    ) -> str:
        result = "None"
        for item in form.items[1:]:
            result = self.form(item, scope, level + 1, inner)
        return result

    def special_not(
        self, form: List, scope: dict[str, str], level: int, inner: tuple[Form, ...]
    ) -> str:
        value = self.form(form.items[1], scope, level + 1, inner)
        out = self.temp()
        self.emit(f"{out} = not {self.truth(value)}")
        return out

    def special_and(
        self, form: List, scope: dict[str, str], level: int, inner: tuple[Form, ...]
    ) -> str:
        return self.chain(form, scope, level, inner, stop_when_true=False)

    def special_or(
        self, form: List, scope: dict[str, str], level: int, inner: tuple[Form, ...]
    ) -> str:
        return self.chain(form, scope, level, inner, stop_when_true=True)

    def chain(
        self,
        form: List,
        scope: dict[str, str],
        level: int,
        inner: tuple[Form, ...],
        *,
        stop_when_true: bool,
    ) -> str:
        """``and``/``or``: each item in turn, stopping at the first false (true) value."""
        out = self.temp()
        self.emit(f"{out} = {'False' if stop_when_true else 'True'}")
        opened = 0
        for item in form.items[1:]:
            value = self.form(item, scope, level + 1, inner)
            self.flush()
            self.emit(f"{out} = {value}")
            test = "is None or" if stop_when_true else "is not None and"
            joiner = "is False" if stop_when_true else "is not False"
            self.emit(f"if {out} {test} {out} {joiner}:")
            self.indent += 1
            opened += 1
        self.emit("pass")
        self.indent -= opened
        return out


# --- run-time helpers (the slow ways, shared with the evaluator) ------------------------


def _steps(ev: Evaluator, start: int, events: tuple[Event, ...]) -> None:
    """Raise the evaluator's step-limit error at the first checked step past the limit."""
    limit = ev._max_steps
    for form, checked, parents in events:
        start += 1
        if checked and start > limit:
            ev.steps = start
            exc = ev._too_many_steps(form)
            for outer in parents:
                _add_context(exc, outer)
            raise exc


def _apply(
    ev: Evaluator, builtin: Builtin, args: list[Value], form: List, chain: tuple[Form, ...]
) -> Value:
    """The builtin applied by the evaluator (its checks, its errors, their context)."""
    try:
        return ev.apply(builtin, args, form)
    except UserError as exc:
        for outer in chain:
            _add_context(exc, outer)
        raise


def _fdeep(ev: Evaluator, callee: Callee, form: List, chain: tuple[Form, ...], depth: int) -> None:
    """The evaluator's error for a function's call that nests too deep (``Callee.enter``)."""
    saved = ev.depth
    ev.depth = depth
    try:
        callee.enter(ev, form)
    except UserError as exc:
        for outer in chain:
            _add_context(exc, outer)
        raise
    finally:
        ev.depth = saved


def _fcall(
    ev: Evaluator,
    callee: Callee,
    args: list[Value],
    form: List,
    chain: tuple[Form, ...],
    depth: int,
) -> Value:
    """A function's body run by the evaluator at the depth of its call (``Callee.run``)."""
    return _at_depth(ev, depth, form, chain, callee.run, ev, args)


def _send(
    ev: Evaluator,
    receiver: Value,
    key: str,
    args: list[Value],
    form: Send,
    chain: tuple[Form, ...],
    depth: int,
) -> Value:
    """The send delivered by the evaluator at the depth it would be at."""
    return _at_depth(ev, depth, form, chain, ev.deliver, receiver, key, args, form, _EMPTY)


def _at_depth(
    ev: Evaluator,
    depth: int,
    form: Form,
    chain: tuple[Form, ...],
    run: Callable[..., Value],
    *args: Any,
) -> Value:
    """``run(*args)`` with the evaluator at ``depth``, its errors given the context of the
    enclosing forms, and Python's stack running out reported as the evaluator does."""
    saved = ev.depth
    ev.depth = depth
    try:
        return run(*args)
    except UserError as exc:
        for outer in chain:
            _add_context(exc, outer)
        raise
    except RecursionError:
        error = ev._out_of_stack(form)
        for outer in chain[1:]:
            _add_context(error, outer)
        raise error from None
    finally:
        ev.depth = saved


def _sendp(
    ev: Evaluator,
    part: Part,
    key: str,
    args: list[Value],
    form: Send,
    chain: tuple[Form, ...],
    depth: int,
) -> Value:
    """A send to a part not answered inline: :meth:`Evaluator.deliver` for a part, in short.

    The same checks, answer, memory and normalisation as the evaluator's way
    (``Part.vrteach_send``, ``Part.answer``, ``Part._run_dsl``), with the
    method of a send without arguments called directly.
    """
    if key not in part._messages:
        return _send(ev, part, key, args, form, chain, depth)  # the evaluator reports it
    method = part.cls.methods.get(key)
    try:
        if args or method is None or method.arity:
            saved = ev.depth
            ev.depth = depth
            try:
                result = part.vrteach_send(key, args, Call(ev, _EMPTY, form))
            finally:
                ev.depth = saved
        else:
            result = part._cache.get(key, _MISSING)
            if result is _MISSING:
                result = _answer(ev, part, key, method, form, depth)
    except UserError as exc:
        for outer in chain:
            _add_context(exc, outer)
        raise
    except Exception as exc:  # as Evaluator.deliver reports a failing receiver
        raise InternalError(f"Part failed to answer '{key}': {type(exc).__name__}: {exc}") from exc
    if type(result) in _PLAIN:
        return result
    return _normalise(result, part, key)


def _answer(ev: Evaluator, part: Part, key: str, method: Any, form: Send, depth: int) -> Value:
    """``Part.answer`` and ``Part._run_dsl`` in one, for a method without arguments.

    The answer is remembered unless the world changed meanwhile or a volatile
    method answered on the way; a compiled body runs as ``_run_dsl`` runs it.
    """
    world = part.world
    version = world.version
    if part._cache is FORGOTTEN:
        part._memory()
    reads = part.cls._reads.get(key)
    if reads is None:
        reads = part.cls.reads(key)
    if not reads and not part._global:
        part._reads_more()
    volatile = world.volatile_answers
    if type(method) is PyMethod:
        if method.volatile:
            world.volatile_answers = volatile + 1
            return method.fn(part)  # type: ignore[no-any-return]
        result: Value = method.fn(part)
    else:
        saved = ev.depth
        ev.depth = depth
        try:
            code = method.code
            if (
                code is not None
                and ev.compiled
                and depth + code.reach < ev._max_depth
                and code.runs_in(ev)
            ):
                try:
                    result = code.fn(ev, part, part.cls)
                except UserError as exc:
                    exc.with_context(
                        f"method '{method.name}' of class '{method.owner}'", method.span
                    )
                    raise
            else:
                result = part._run_dsl(method, part.cls, (), Call(ev, _EMPTY, form))
        finally:
            ev.depth = saved
    if version == world.version and volatile == world.volatile_answers:
        part._cache[key] = result
        if reads == SHAPE:  # no move changes it: kept when the part's memory starts afresh
            part._seed[key] = result
    return result


def _describe(value: object) -> str:
    """A constant of generated code, in words."""
    if isinstance(value, Builtin):
        return f"the builtin {value.name}"
    if callable(getattr(value, "run", None)) and isinstance(getattr(value, "name", None), str):
        return f"the function {value.name}"  # type: ignore[attr-defined]
    if type(value) in (List, Send, Symbol, Var, SegVar, Int, Float, Str, Bool, Nil):
        form: Form = value  # type: ignore[assignment]
        where = f" at {form.span.location()}" if form.span is not None else ""
        return f"{_text(form)}{where}"
    if type(value) is tuple and value and type(value[0]) is tuple:
        return f"{len(value)} steps, from {_text(value[0][0])}"
    if type(value) is tuple:
        return "enclosing forms " + " < ".join(_text(f) for f in value[:3])
    if type(value) is str:
        return repr(value)
    if isinstance(value, frozenset):
        return "types " + ", ".join(sorted(t.__name__ for t in value))
    return getattr(value, "__name__", type(value).__name__)


def _text(form: Form) -> str:
    try:
        text = to_text(form)
    except UserError:
        return "(…)"
    return text if len(text) <= 40 else text[:39] + "…"


def _make_super(part: Part, cls: PartClass, owner: str) -> _Super:
    """``super`` as the evaluator binds it: the class that defines the method, from ``cls``."""
    start = cls
    while start.key != owner and start.parent is not None:
        start = start.parent
    return _Super(part, start)
