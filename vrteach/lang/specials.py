"""The special forms: ``setq``, ``let``, ``if``, ``cond``, ``and``, ``or``, ``not``,
``progn``, ``while``.

Each receives its argument forms unevaluated and checks their shape itself,
reporting a malformed piece as ``eval/malformed`` at that piece's span; the
arity was checked by the evaluator from the registration.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vrteach.lang.errors import EvalError, UserError
from vrteach.lang.forms import Form, List, SegVar, Symbol, Var
from vrteach.lang.printer import to_text
from vrteach.lang.registry import CORE
from vrteach.lang.values import Value, truthy

if TYPE_CHECKING:
    from vrteach.lang.evaluator import Environment, Evaluator


def _binding_name(form: Form, special: str, syntax: str) -> str:
    """The environment name a ``setq``/``let`` target binds: ``?X`` → ``X``, ``b`` → ``b``."""
    if type(form) is Var:
        return form.name
    if type(form) is Symbol:
        return form.key
    what = "a segment variable" if type(form) is SegVar else "this"
    raise EvalError(
        f"'{special}' cannot bind {what}: a target is a variable ?x or a symbol",
        form.span,
        code="eval/malformed",
        hint=f"write {syntax}",
    )


def let_bindings(form: List) -> list[tuple[str, Form]] | None:
    """A ``let``'s bindings as (name, value form) pairs, or ``None`` when they are malformed.

    For the compilers of ``let``: a malformed ``let`` is left to the evaluator, which says
    what is wrong with it.
    """
    items = form.items
    if len(items) < 2 or type(items[1]) is not List:
        return None
    pairs: list[tuple[str, Form]] = []
    for binding in items[1].items:
        if type(binding) is not List or len(binding.items) != 2:
            return None
        target, value = binding.items
        if type(target) is Var:
            pairs.append((target.name, value))
        elif type(target) is Symbol:
            pairs.append((target.key, value))
        else:
            return None
    return pairs


_SETQ = "(setq ?x value [?y value …])"


@CORE.special(
    "setq",
    min_args=2,
    max_args=None,
    syntax=_SETQ,
    doc="Assign each value to its variable in order (the nearest scope that binds it, else "
    "the current one); the last value.",
)
def _setq(ev: Evaluator, form: List, env: Environment) -> Value:
    items = form.items
    if len(items) % 2 == 0:
        raise EvalError(
            f"'setq': {_show(items[-1])} has no value to assign",
            items[-1].span,
            code="eval/malformed",
            hint=f"write {_SETQ}",
        )
    result: Value = None
    for i in range(1, len(items), 2):
        name = _binding_name(items[i], "setq", _SETQ)
        result = ev.eval(items[i + 1], env)
        env.assign(name, result)
    return result


_LET = "(let ((?x value) …) body…)"


@CORE.special(
    "let",
    min_args=2,
    max_args=None,
    syntax=_LET,
    doc="Bind the variables in a new scope, each value seeing the ones before it (like "
    "let*), then evaluate the body; the last value.",
)
def _let(ev: Evaluator, form: List, env: Environment) -> Value:
    bindings = form.items[1]
    if type(bindings) is not List:
        raise EvalError(
            "'let' needs a list of bindings first",
            bindings.span,
            code="eval/malformed",
            hint=f"write {_LET}",
        )
    scope = env.child()
    for binding in bindings.items:
        if type(binding) is not List or len(binding.items) != 2:
            raise EvalError(
                "a 'let' binding is (?name value)",
                binding.span,
                code="eval/malformed",
                hint=f"write {_LET}",
            )
        target, value = binding.items
        name = _binding_name(target, "let", _LET)
        scope.vars[name] = ev.eval(value, scope)
    return ev.eval_body(form.items[2:], scope)


@CORE.special(
    "if",
    min_args=2,
    max_args=3,
    syntax="(if test then [else])",
    doc="`then` when `test` is true, else `else` (nil without one). Only false and nil are false.",
)
def _if(ev: Evaluator, form: List, env: Environment) -> Value:
    items = form.items
    if truthy(ev.eval(items[1], env)):
        return ev.eval(items[2], env)
    return ev.eval(items[3], env) if len(items) > 3 else None


_COND = "(cond (test body…) … (else body…))"


@CORE.special(
    "cond",
    min_args=1,
    max_args=None,
    syntax=_COND,
    doc="The body of the first clause whose test is true (a clause without a body gives its "
    "test's value); nil when none is. A symbol such as `else` is always true.",
)
def _cond(ev: Evaluator, form: List, env: Environment) -> Value:
    for clause in form.items[1:]:
        if type(clause) is not List or not clause.items:
            raise EvalError(
                "a 'cond' clause is a list (test body…)",
                clause.span,
                code="eval/malformed",
                hint=f"write {_COND}",
            )
    for clause in form.items[1:]:
        items = clause.items  # type: ignore[union-attr]
        test = ev.eval(items[0], env)
        if truthy(test):
            return ev.eval_body(items[1:], env) if len(items) > 1 else test
    return None


@CORE.special(
    "and",
    min_args=0,
    max_args=None,
    syntax="(and test…)",
    doc="The first false (or nil) value, evaluating no further; else the last value; "
    "`(and)` is true.",
)
def _and(ev: Evaluator, form: List, env: Environment) -> Value:
    result: Value = True
    for item in form.items[1:]:
        result = ev.eval(item, env)
        if not truthy(result):
            return result
    return result


@CORE.special(
    "or",
    min_args=0,
    max_args=None,
    syntax="(or test…)",
    doc="The first true value, evaluating no further; else the last value; `(or)` is false.",
)
def _or(ev: Evaluator, form: List, env: Environment) -> Value:
    result: Value = False
    for item in form.items[1:]:
        result = ev.eval(item, env)
        if truthy(result):
            return result
    return result


@CORE.special(
    "not",
    min_args=1,
    max_args=1,
    syntax="(not test)",
    doc="true when `test` is false or nil, else false.",
)
def _not(ev: Evaluator, form: List, env: Environment) -> Value:
    return not truthy(ev.eval(form.items[1], env))


@CORE.special(
    "progn",
    min_args=0,
    max_args=None,
    syntax="(progn body…)",
    doc="Evaluate in order; the last value (nil for none).",
)
def _progn(ev: Evaluator, form: List, env: Environment) -> Value:
    return ev.eval_body(form.items[1:], env)


@CORE.special(
    "while",
    min_args=1,
    max_args=None,
    syntax="(while test body…)",
    doc="Evaluate the body again and again while `test` is true; nil. Bounded, like all "
    "evaluation, by the step limit.",
)
def _while(ev: Evaluator, form: List, env: Environment) -> Value:
    items = form.items
    test, body = items[1], items[2:]
    while truthy(ev.eval(test, env)):
        ev.eval_body(body, env)
    return None


def _show(form: Form) -> str:
    try:
        return to_text(form)
    except UserError:  # a form built in code may have no text
        return "this"
