"""``defun``: helper functions written in rule files.

::

    (defun clamp (x low high) "x, kept within low..high."
      (min high (max low x)))

A function is pure and bounded like a method: its body sees only its
parameters (and the constants), evaluates with the caller's evaluator —
the same step and depth limits, so recursion ends in ``eval/too-deep``
naming the function — and can reach nothing but the builtins, other
functions and message sends. Functions are called like builtins, from
``where`` clauses, method bodies, ``into`` arguments and ``mode`` bounds.

Each function is registered as a special form of an extended copy of the
core :class:`~vrteach.lang.registry.Registry`, which the ruleset's part
classes carry (:attr:`~vrteach.world.parts.ClassRegistry.functions`) for
every evaluator that runs their methods.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

from vrteach.lang.errors import LimitError
from vrteach.lang.evaluator import Environment, Evaluator
from vrteach.lang.forms import Form, List, Str, Symbol, Var
from vrteach.lang.registry import CORE, Registry, Special, SpecialFn
from vrteach.lang.span import Span
from vrteach.lang.values import Value
from vrteach.rules.errors import RuleError, RuleSyntaxError

__all__ = ["Function", "compile_defun", "function_registry", "user_functions"]

_HINT = 'write (defun NAME (param …) ["doc"] body…), e.g. (defun half (x) (/ x 2))'


@dataclass(frozen=True, slots=True)
class Function:
    """A compiled ``defun``: name, parameter names (without ``?``), body, span, doc."""

    name: str
    params: tuple[str, ...]
    body: tuple[Form, ...]
    span: Span | None
    doc: str = ""

    @property
    def key(self) -> str:
        """The lower-case name calls are looked up by."""
        return self.name.lower()

    @property
    def syntax(self) -> str:
        """``(name param …)``, as arity errors show it."""
        return "(" + " ".join([self.name, *self.params]) + ")"

    def enter(self, evaluator: Evaluator, form: List) -> None:
        """Refuse the call ``form`` when its body would nest too deep (before its arguments)."""
        # The call's own list is one level already: a nested argument or body form would
        # be the next, so say here that it is this function that went too deep.
        if evaluator.depth + 1 >= evaluator.limits.max_depth:
            raise LimitError(
                f"function {self.name}: evaluation nested deeper than "
                f"{evaluator.limits.max_depth} levels (Limits.max_depth)",
                form.span,
                code="eval/too-deep",
                hint=f"a recursive function needs a case that answers without calling itself; "
                f"does {self.name} reach it? (deeper is allowed with Limits(max_depth=…))",
            )

    def run(self, evaluator: Evaluator, args: Sequence[Value]) -> Value:
        """The body's value for evaluated ``args``, in a scope of the parameters alone."""
        # A fresh scope: a function sees nothing of its caller.
        return evaluator.eval_body(
            self.body, Environment(dict(zip(self.params, args, strict=True)))
        )


def compile_defun(form: List) -> Function:
    """Compile one ``(defun NAME (param …) ["doc"] body…)`` form."""
    items = form.items
    if len(items) < 3 or type(items[1]) is not Symbol or type(items[2]) is not List:
        raise RuleSyntaxError("malformed defun", form.span, code="rule/syntax", hint=_HINT)
    name = items[1]
    key = name.key
    if key in CORE.specials or key in CORE.builtins or key in CORE.constants:
        raise RuleError(
            f"defun {name.name}: '{key}' is a special form, builtin or constant of the language",
            name.span,
            code="rule/duplicate",
            hint="give the function a name of its own",
        )
    params: list[str] = []
    for p in items[2].items:
        if type(p) is Symbol:
            param = p.key
        elif type(p) is Var:
            param = p.name
        else:
            raise RuleSyntaxError(
                f"defun {name.name}: a parameter is a symbol or a ?variable",
                p.span,
                code="rule/syntax",
                hint=_HINT,
            )
        if param in params:
            raise RuleSyntaxError(
                f"defun {name.name}: parameter '{param}' appears twice",
                p.span,
                code="rule/syntax",
            )
        params.append(param)
    body = list(items[3:])
    doc = ""
    if len(body) > 1 and type(body[0]) is Str:
        doc = cast(Str, body.pop(0)).value
    if not body:
        raise RuleSyntaxError(
            f"defun {name.name} has no body", form.span, code="rule/syntax", hint=_HINT
        )
    return Function(name.name, tuple(params), tuple(body), form.span, doc)


def function_registry(functions: Sequence[Function], base: Registry = CORE) -> Registry:
    """``base`` extended with ``functions``; :class:`RuleError` for a name defined twice."""
    registry = base.extended()
    seen: dict[str, Function] = {}
    for fn in functions:
        if fn.key in seen:
            raise RuleError(
                f"function {fn.name} is defined twice",
                fn.span,
                code="rule/duplicate",
                context=[("its other definition", seen[fn.key].span)],
                hint="give each function its own name",
            )
        seen[fn.key] = fn
        n = len(fn.params)
        registry.specials[fn.key] = Special(fn.name, _caller(fn), n, n, fn.syntax, fn.doc)
    return registry


def user_functions(registry: Registry) -> dict[str, Special]:
    """The specials of ``registry`` that are no special forms of the core: the defuns."""
    return {k: s for k, s in registry.specials.items() if k not in CORE.specials}


def _caller(fn: Function) -> SpecialFn:
    def call(evaluator: Evaluator, form: List, env: Environment) -> Value:
        fn.enter(evaluator, form)
        return fn.run(evaluator, [evaluator.eval(arg, env) for arg in form.items[1:]])

    return call
