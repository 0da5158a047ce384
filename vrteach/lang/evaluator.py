"""The expression evaluator: ``where`` clauses, method bodies, ``vrteach eval``.

Evaluation rules, by form:

* numbers, strings, ``true``/``false``/``nil`` evaluate to themselves;
* ``?x`` (and ``$?x``) evaluate to the binding named ``x`` (case-sensitive);
  unbound is an ``eval/unbound`` error;
* a bare symbol evaluates to the binding named by its key (lower-cased name)
  when there is one (``self``, method parameters), else to a constant
  (``pi``), else to itself: ``red`` is the symbol ``red``;
* ``(head arg…)``: ``head`` must be a symbol naming a special form (which
  gets its argument forms) or a builtin (which gets their values);
  ``()`` is the empty list;
* ``[obj message arg…]`` evaluates ``obj`` and the arguments and asks the
  :class:`~vrteach.lang.values.Receiver` to answer ``message`` (a symbol).

There is no other way from an expression to Python: no attributes, no
imports, no files. Every evaluation step counts against
:attr:`Limits.max_steps` and every nested list or send against
:attr:`Limits.max_depth`.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from vrteach.lang.errors import EvalError, InternalError, LimitError, UserError
from vrteach.lang.forms import (
    Bool,
    Float,
    Form,
    Int,
    List,
    Nil,
    SegVar,
    Send,
    Str,
    Symbol,
    Var,
)
from vrteach.lang.printer import to_text
from vrteach.lang.registry import CORE, Builtin, Fail, Registry, arity_text
from vrteach.lang.span import Span
from vrteach.lang.values import (
    Receiver,
    Value,
    Vector,
    describe,
    format_value,
    is_receiver,
    truthy,
    value_to_form,
    vector,
)

__all__ = [
    "Call",
    "Environment",
    "Evaluator",
    "Fallback",
    "Limits",
    "Receiver",
    "Value",
    "describe_form_value",
    "evaluate",
    "evaluate_text",
    "format_value",
    "truthy",
    "value_to_form",
]

# Enclosing forms recorded on an error, innermost first; deeper ones are dropped.
_MAX_CONTEXT = 8
_VALUE_TYPES = frozenset({int, float, str, bool, type(None), Symbol, Vector, tuple})


@dataclass(frozen=True)
class Limits:
    """Bounds on one evaluator: nesting depth and evaluation steps (until ``reset``)."""

    max_depth: int = 200
    max_steps: int = 100_000

    def __post_init__(self) -> None:
        for name in ("max_depth", "max_steps"):
            value = getattr(self, name)
            if type(value) is not int or value < 1:
                raise EvalError(
                    f"Limits.{name} must be a positive integer, not {value!r}",
                    code="eval/bad-limit",
                )
        if self.max_depth > MAX_EVAL_DEPTH:
            raise EvalError(
                f"Limits.max_depth may be at most {MAX_EVAL_DEPTH}, not {self.max_depth}",
                code="eval/bad-limit",
                hint="deeper evaluation would run out of Python's own stack first",
            )


MAX_EVAL_DEPTH = 400
"""The largest :attr:`Limits.max_depth` allowed (Python's stack gives out beyond it)."""


class Environment:
    """A lexical scope: bindings by name and the enclosing scope.

    Variables are bound without their ``?`` (``?X`` is ``"X"``); bare symbols
    are looked up by their lower-case key.
    """

    __slots__ = ("parent", "vars")

    def __init__(
        self, bindings: Mapping[str, Value] | None = None, parent: Environment | None = None
    ) -> None:
        self.vars: dict[str, Value] = dict(bindings) if bindings else {}
        self.parent = parent

    def lookup(self, name: str) -> Value:
        """The value bound to ``name`` in this or an enclosing scope (``eval/unbound`` if none)."""
        env: Environment | None = self
        while env is not None:
            scope = env.vars
            if name in scope:
                return scope[name]
            env = env.parent
        raise EvalError(f"unbound variable ?{name}", code="eval/unbound")

    def has(self, name: str) -> bool:
        """Whether ``name`` is bound here or in an enclosing scope."""
        env: Environment | None = self
        while env is not None:
            if name in env.vars:
                return True
            env = env.parent
        return False

    def define(self, name: str, value: Value) -> None:
        """Bind ``name`` in this scope (shadowing any outer binding)."""
        self.vars[name] = value

    def assign(self, name: str, value: Value) -> None:
        """``setq``: rebind ``name`` in the nearest scope that has it, else bind it here."""
        env: Environment | None = self
        while env is not None:
            if name in env.vars:
                env.vars[name] = value
                return
            env = env.parent
        self.vars[name] = value

    def child(self, bindings: Mapping[str, Value] | None = None) -> Environment:
        """A new scope inside this one."""
        return Environment(bindings, self)

    def names(self) -> list[str]:
        """Every visible name, sorted."""
        seen: set[str] = set()
        env: Environment | None = self
        while env is not None:
            seen.update(env.vars)
            env = env.parent
        return sorted(seen)


class Fallback(Exception):
    """A compiled closure cannot answer: evaluate the form with the evaluator instead.

    Closures compiled from forms (``where`` clauses, argument templates, method
    bodies — see :mod:`vrteach.rules.fastpath`) answer the usual cases only;
    for anything else they raise this, and the caller evaluates the same form
    with :class:`Evaluator`, which answers or reports exactly as always.
    """


class Call:
    """What a receiver gets with a send: the evaluator, the environment and the form."""

    __slots__ = ("env", "evaluator", "form")

    def __init__(self, evaluator: Evaluator, env: Environment, form: Send) -> None:
        self.evaluator = evaluator
        self.env = env
        self.form = form

    @property
    def span(self) -> Span | None:
        """The span of the send, for the receiver's own errors."""
        return self.form.span


def _describe_form(form: Form) -> str:
    try:
        text = to_text(form)
    except UserError:
        text = "(…)" if isinstance(form, List) else "[…]"
    return text if len(text) <= 48 else text[:47] + "…"


class Evaluator:
    """Evaluates forms under :class:`Limits`; one per rule engine, REPL or command.

    ``steps`` counts every form evaluated since construction or :meth:`reset`.
    ``registry`` defaults to the core language; pass ``CORE.extended()`` with
    more builtins to offer a host's own functions.
    """

    compiled = True
    """Whether DSL methods may run as compiled code (``False``: here, the reference).

    Set on one evaluator, or on the class for all (``vrteach.world.methodcode.interpreted``).
    """

    def __init__(self, limits: Limits = Limits(), *, registry: Registry | None = None) -> None:
        self.limits = limits
        self.registry = registry if registry is not None else CORE
        self.steps = 0
        self.depth = 0
        self._max_steps = limits.max_steps
        self._max_depth = limits.max_depth
        self._specials = self.registry.specials
        self._builtins = self.registry.builtins
        self._constants = {k: c.value for k, c in self.registry.constants.items()}

    def reset(self) -> None:
        """Start counting steps (and depth) from zero again; call it between evaluations."""
        self.steps = 0
        self.depth = 0

    def eval_body(self, forms: Sequence[Form], env: Environment) -> Value:
        """Evaluate ``forms`` in order and return the last value (``nil`` for none)."""
        result: Value = None
        for form in forms:
            result = self.eval(form, env)
        return result

    def eval(self, form: Form, env: Environment) -> Value:
        """The value of ``form`` in ``env``."""
        # The hot path of the rule engine's guards: one type dispatch, atoms
        # of a call's arguments inline, no allocation besides the argument list.
        steps = self.steps + 1
        self.steps = steps
        if steps > self._max_steps:
            raise self._too_many_steps(form)
        kind = type(form)
        if kind is Var or kind is SegVar:
            name = form.name  # type: ignore[union-attr]
            scope: Environment | None = env
            while scope is not None:
                found = scope.vars
                if name in found:
                    return found[name]
                scope = scope.parent
            raise self._unbound(form, env)  # type: ignore[arg-type]
        if kind is List:
            if self.depth >= self._max_depth:
                raise self._too_deep(form)
            self.depth += 1
            try:
                items = form.items  # type: ignore[union-attr]
                if not items:
                    return ()
                head = items[0]
                if type(head) is not Symbol:
                    raise self._not_callable(head)
                name = head.name
                builtin = self._builtins.get(name)
                if builtin is None:
                    special = self._specials.get(name)
                    if special is None:
                        key = name.lower()
                        builtin = self._builtins.get(key)
                        if builtin is None:
                            special = self._specials.get(key)
                            if special is None:
                                raise self._unknown_function(head)
                    if special is not None:
                        count = len(items) - 1
                        if count < special.min_args or count > special.max_count:
                            raise self._arity(
                                special.name,
                                special.min_args,
                                special.max_args,
                                count,
                                form,  # type: ignore[arg-type]
                                special.syntax,
                            )
                        return special.fn(self, form, env)  # type: ignore[arg-type]
                args: list[Value] = []
                append = args.append
                for item in items[1:]:
                    sub = type(item)
                    if sub is Int or sub is Float or sub is Str or sub is Bool:
                        self.steps += 1
                        append(item.value)  # type: ignore[union-attr]
                    else:
                        append(self.eval(item, env))
                return self.apply(builtin, args, form)  # type: ignore[arg-type]
            except UserError as exc:
                _add_context(exc, form)
                raise
            except RecursionError:
                raise self._out_of_stack(form) from None
            finally:
                self.depth -= 1
        if kind is Int or kind is Float or kind is Str or kind is Bool:
            return form.value  # type: ignore[union-attr]
        if kind is Symbol:
            key = form.name.lower()  # type: ignore[union-attr]
            scope = env
            while scope is not None:
                found = scope.vars
                if key in found:
                    return found[key]
                scope = scope.parent
            return self._constants.get(key, form)  # type: ignore[arg-type]  # form is a Symbol
        if kind is Nil:
            return None
        if kind is Send:
            if self.depth >= self._max_depth:
                raise self._too_deep(form)
            self.depth += 1
            try:
                return self._eval_send(form, env)  # type: ignore[arg-type]
            except UserError as exc:
                _add_context(exc, form)
                raise
            except RecursionError:
                raise self._out_of_stack(form) from None
            finally:
                self.depth -= 1
        raise InternalError(f"cannot evaluate {form!r}: not a form")

    def apply(self, builtin: Builtin, args: list[Value], form: List) -> Value:
        """Call ``builtin`` with evaluated ``args`` after checking its declared shape."""
        count = len(args)
        if count < builtin.min_args or count > builtin.max_count:
            raise self._arity(
                builtin.name, builtin.min_args, builtin.max_args, count, form, builtin.syntax
            )
        uniform = builtin.uniform
        if uniform is not None:
            for value in args:
                if type(value) not in uniform:
                    self._check_types(builtin, args, form)
        elif not builtin.unchecked:
            self._check_types(builtin, args, form)
        try:
            return builtin.fn(*args)
        except Fail as fail:
            span = _arg_span(form, fail.arg) if fail.arg is not None else form.span
            message = fail.message if fail.bare else f"'{builtin.name}': {fail.message}"
            raise EvalError(message, span, code=fail.code, hint=fail.hint) from None
        except OverflowError:
            raise EvalError(
                f"'{builtin.name}': a number is too large", form.span, code="eval/overflow"
            ) from None
        except (ArithmeticError, ValueError):
            # Only a non-finite float a receiver answered gets here (math.sin(inf),
            # Decimal('inf').quantize): literals and the arithmetic never make one.
            raise EvalError(
                f"'{builtin.name}': an argument is not a finite number",
                form.span,
                code="eval/domain",
            ) from None

    @staticmethod
    def _check_types(builtin: Builtin, args: list[Value], form: List) -> None:
        types = builtin.types
        fixed = len(types)
        rest = builtin.rest
        for index, value in enumerate(args):
            declared = types[index] if index < fixed else rest
            if declared is not None and type(value) not in declared.types:
                raise EvalError(
                    f"'{builtin.name}': argument {index + 1} must be {declared.name}, "
                    f"not {describe(value)}",
                    _arg_span(form, index),
                    code="eval/type",
                    hint=f"write {builtin.syntax}",
                )

    def _eval_send(self, form: Send, env: Environment) -> Value:
        receiver = self.eval(form.receiver, env)
        message = form.message
        if type(message) is not Symbol:
            raise EvalError(
                f"the message of a send must be a symbol, not {describe_form_value(message)}",
                message.span,
                code="eval/malformed",
                hint="write [receiver message argument…], e.g. [?A position-get]",
            )
        key = message.name.lower()
        args = [self.eval(arg, env) for arg in form.args]
        return self.deliver(receiver, key, args, form, env)

    def deliver(
        self, receiver: Value, key: str, args: list[Value], form: Send, env: Environment
    ) -> Value:
        """Ask ``receiver`` for ``key`` with evaluated ``args``: the send ``form`` after its parts.

        What :meth:`eval` does for a send once its receiver and arguments are
        evaluated (and its message is a symbol): the receiver's checks, its
        answer, the answer normalised. Compiled method bodies
        (:mod:`vrteach.world.methodcode`) send through it, so that they answer
        and fail exactly as the evaluator does.
        """
        message: Symbol = form.message  # type: ignore[assignment]  # checked by the caller
        if not is_receiver(receiver):
            raise EvalError(
                f"{describe(receiver)} does not understand '{message.name}': "
                "it answers no messages",
                form.receiver.span,
                code="eval/unknown-message",
                hint="only parts and other objects answer messages; is the receiver the "
                "variable you meant?",
            )
        target: Receiver = receiver  # type: ignore[assignment]
        understood = target.vrteach_messages()
        if key not in understood:
            known = ", ".join(sorted(understood)) or "nothing"
            raise EvalError(
                f"{describe(receiver)} does not understand '{message.name}'",
                message.span,
                code="eval/unknown-message",
                hint=f"it understands: {known}",
            )
        try:
            result = target.vrteach_send(key, args, Call(self, env, form))
        except UserError:
            raise
        except Exception as exc:
            raise InternalError(
                f"{type(receiver).__name__} failed to answer '{key}': {type(exc).__name__}: {exc}"
            ) from exc
        kind = type(result)
        if kind in _VALUE_TYPES:
            return result
        if is_receiver(result):
            return result
        return _normalise(result, receiver, key)

    # --- errors --------------------------------------------------------------

    @staticmethod
    def _not_callable(head: Form) -> EvalError:
        return EvalError(
            f"cannot call {describe_form_value(head)}: the head of a list to evaluate "
            "must name a function",
            head.span,
            code="eval/not-callable",
            hint="to build a list value write (list …)",
        )

    def _too_many_steps(self, form: Form) -> LimitError:
        return LimitError(
            f"evaluation took more than {self._max_steps} steps (Limits.max_steps)",
            form.span,
            code="eval/too-many-steps",
            hint="a loop that never ends stops here; if the work is meant to be this long, "
            "raise the limit (Limits(max_steps=…), vrteach eval --max-steps N)",
        )

    def _too_deep(self, form: Form) -> LimitError:
        return LimitError(
            f"evaluation nested deeper than {self._max_depth} levels (Limits.max_depth)",
            form.span,
            code="eval/too-deep",
            hint="endless recursion through message sends stops here; if the nesting is "
            "meant to be this deep, raise the limit (Limits(max_depth=…), "
            "vrteach eval --max-depth N)",
        )

    def _out_of_stack(self, form: Form) -> LimitError:
        # Python's stack ran out before Limits.max_depth: the caller was deep already,
        # or sends nest several Python calls per level. Say the depth really reached.
        return LimitError(
            f"evaluation nested {self.depth} levels deep and ran out of Python's stack "
            f"before Limits.max_depth ({self._max_depth})",
            form.span,
            code="eval/too-deep",
            hint="endless recursion through message sends stops here; lower the nesting "
            "(or Limits.max_depth, so that it stops with this error sooner)",
        )

    def _unbound(self, form: Var | SegVar, env: Environment) -> EvalError:
        prefix = "$?" if type(form) is SegVar else "?"
        close = difflib.get_close_matches(form.name, env.names(), n=1)
        hint = (
            f"did you mean ?{close[0]}?"
            if close
            else f"bind {prefix}{form.name} in the rule's pattern, or with setq or let before "
            "this use"
        )
        return EvalError(
            f"unbound variable {prefix}{form.name}", form.span, code="eval/unbound", hint=hint
        )

    def _unknown_function(self, head: Symbol) -> EvalError:
        close = difflib.get_close_matches(head.key, self.registry.names(), n=1)
        hint = (
            f"did you mean '{close[0]}'?"
            if close
            else "the head of an evaluated list names a special form or a builtin "
            "(see docs/language.md); to build a list value write (list …)"
        )
        return EvalError(
            f"unknown function '{head.name}'", head.span, code="eval/unknown-function", hint=hint
        )

    @staticmethod
    def _arity(
        name: str, low: int, high: int | None, count: int, form: List, syntax: str
    ) -> EvalError:
        return EvalError(
            f"'{name}' takes {arity_text(low, high)}, got {count}",
            form.span,
            code="eval/arity",
            hint=f"write {syntax}",
        )


def _add_context(exc: UserError, form: Form) -> None:
    """Record an enclosing form on an error, innermost first, at most ``_MAX_CONTEXT``."""
    context = exc.context
    if not context and exc.span == form.span:
        return  # the error is at this very form already
    if len(context) < _MAX_CONTEXT:
        exc.with_context(_describe_form(form), form.span)
    elif len(context) == _MAX_CONTEXT:
        exc.with_context("… (more enclosing forms)", None)


def _arg_span(form: List, index: int) -> Span | None:
    items = form.items
    return items[index + 1].span if index + 1 < len(items) else form.span


def describe_form_value(form: Form) -> str:
    """A form named the way errors name values: ``an integer (1)``."""
    kind = {
        Int: "an integer",
        Float: "a float",
        Str: "a string",
        Bool: "a boolean",
        Nil: "nil",
        Symbol: "a symbol",
        Var: "a variable",
        SegVar: "a segment variable",
        List: "a list",
        Send: "a send",
    }[type(form)]
    return kind if kind == "nil" else f"{kind} ({_describe_form(form)})"


def _normalise(result: object, receiver: object, key: str) -> Value:
    """Accept numpy scalars and vectors from receivers; anything else is a bug there."""
    if isinstance(result, np.ndarray) and result.ndim == 1:
        try:
            return vector(result)
        except (TypeError, ValueError):
            pass
    elif isinstance(result, np.bool_):
        return bool(result)
    elif isinstance(result, np.integer):
        return int(result)
    elif isinstance(result, np.floating):
        return float(result)
    elif isinstance(result, list):
        return tuple(_normalise(item, receiver, key) for item in result)
    elif type(result) in _VALUE_TYPES or is_receiver(result):
        return result  # type: ignore[return-value]
    raise InternalError(
        f"{type(receiver).__name__} answered '{key}' with a Python "
        f"{type(result).__name__}, which is not a DSL value"
    )


def evaluate(form: Form, env: Environment | None = None, *, limits: Limits | None = None) -> Value:
    """Evaluate one form with a fresh :class:`Evaluator` (and a fresh environment by default)."""
    evaluator = Evaluator(limits if limits is not None else Limits())
    return evaluator.eval(form, env if env is not None else Environment())


def evaluate_text(
    text: str,
    name: str = "<string>",
    *,
    limits: Limits | None = None,
    env: Environment | None = None,
) -> Value:
    """Read ``text`` and evaluate its forms in order; the last value (``nil`` for none)."""
    from vrteach.lang.reader import read

    evaluator = Evaluator(limits if limits is not None else Limits())
    return evaluator.eval_body(read(text, name), env if env is not None else Environment())
