"""``mode`` ranges given by expressions, evaluated when the rule fires.

``(mode (fz (- ?Lim) ?Lim))``: a bound that is not a number literal is an
expression over the rule's bindings (after ``where``), evaluated by the
DSL's evaluator each time the rule fires. A bound that depends on no
binding (``(- 5)``, ``(* 2 (clamp 9 0 5))``: literals and calls of builtins
and functions on them) is computed once when the rule is compiled
(:func:`fold_bound`), so its mistakes are found then; a mode whose bounds
are all constant is compiled into a :class:`~vrteach.rules.program.Mode`
and costs nothing at firing; only rules with an expression pay for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Environment, Evaluator, Limits
from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, Str, Symbol
from vrteach.lang.registry import Registry
from vrteach.lang.span import Span
from vrteach.lang.values import Value, describe
from vrteach.rules.errors import RuleError
from vrteach.rules.fastpath import Compiled, Fallback, compile_expression
from vrteach.rules.functions import user_functions
from vrteach.rules.program import Mode

__all__ = ["MODE_KEY", "ModeExpr", "ModeRange", "fold_bound"]

MODE_KEY = "(mode)"
"""Where a firing keeps its evaluated mode in its bindings (no variable has this name)."""


_FOLD_LIMITS = Limits(max_steps=10_000)
"""What computing a constant bound may take; past it the bound is left to the firing."""

_LIMIT_CODES = ("eval/too-many-steps", "eval/too-deep")


def fold_bound(
    form: Form, registry: Registry, axis: str, rule: str, span: Span | None = None
) -> float | None:
    """The value of a bound that depends on no binding, computed now (``None``: it does).

    Raises the evaluator's error (at its span, the range at ``span`` as context) when the
    bound always fails, and a ``rule/mode`` :class:`RuleError` when it comes
    out no finite number: what firing the rule would raise, found before.
    """
    if not _constant(form, registry):
        return None
    try:
        value = Evaluator(_FOLD_LIMITS, registry=registry).eval(form, Environment())
    except UserError as exc:
        if exc.code in _LIMIT_CODES:
            return None  # too much work to compute now: at firing, with the rule's limits
        exc.with_context(f"the {axis} mode range of rule {rule}", span or form.span)
        raise
    return _number(value, form, axis, rule)


def _constant(form: Form, registry: Registry) -> bool:
    """A literal, or a call of a builtin (not ``error``) or a function on constants.

    Symbols are not: a ``setq`` in ``where`` may bind one, even ``pi``."""
    kind = type(form)
    if kind in (Int, Float, Str, Bool, Nil):
        return True
    if kind is not List or not form.items:  # type: ignore[union-attr]
        return False
    head, *args = form.items  # type: ignore[union-attr]
    if type(head) is not Symbol or head.key == "error":
        return False
    if head.key not in registry.builtins and head.key not in user_functions(registry):
        return False
    return all(_constant(arg, registry) for arg in args)


def _number(value: Value, form: Form, axis: str, rule: str) -> float:
    if type(value) not in (int, float) or not math.isfinite(value):  # type: ignore[arg-type]
        raise RuleError(
            f"rule {rule}: a bound of the {axis} mode range is {describe(value)}, "
            "not a finite number",
            form.span,
            code="rule/mode",
            hint="a mode bound is a finite number of N (forces) or N·m (torques)",
        )
    return float(value)  # type: ignore[arg-type]


@dataclass(frozen=True, slots=True)
class ModeRange:
    """One ``(axis low high)`` of a mode clause whose bounds may be expressions."""

    axis: str
    low: Form
    high: Form
    span: Span | None
    fast_low: Compiled | None
    fast_high: Compiled | None


@dataclass(frozen=True, slots=True)
class ModeExpr:
    """A mode clause with at least one expression bound: a :class:`Mode` per firing."""

    ranges: tuple[ModeRange, ...]
    rule: str
    span: Span | None

    @classmethod
    def of(
        cls, ranges: list[tuple[str, Form, Form, Span | None]], rule: str, span: Span | None
    ) -> ModeExpr:
        """Compile the bounds' expressions once."""
        return cls(
            tuple(
                ModeRange(a, lo, hi, s, compile_expression(lo), compile_expression(hi))
                for a, lo, hi, s in ranges
            ),
            rule,
            span,
        )

    def evaluate(self, bindings: dict[str, Value], evaluator: Evaluator) -> Mode:
        """The ranges for these bindings; a :class:`RuleError` at the bound that is wrong."""
        ranges: dict[str, tuple[float, float]] = {}
        for r in self.ranges:
            low = self._bound(r.low, r.fast_low, r.axis, bindings, evaluator)
            high = self._bound(r.high, r.fast_high, r.axis, bindings, evaluator)
            if low > high:
                raise RuleError(
                    f"rule {self.rule}: mode range for {r.axis} has low {low!r} > high {high!r}",
                    r.span,
                    code="rule/mode",
                    hint="the first bound is the lower one",
                )
            ranges[r.axis] = (low, high)
        return Mode.of(ranges, rule=self.rule)

    def _bound(
        self,
        form: Form,
        fast: Compiled | None,
        axis: str,
        bindings: dict[str, Value],
        evaluator: Evaluator,
    ) -> float:
        try:
            if fast is not None:
                try:
                    value = fast(bindings, evaluator)
                except Fallback:
                    value = evaluator.eval(form, Environment(bindings))
            else:
                value = evaluator.eval(form, Environment(bindings))
        except UserError as exc:
            if exc.span is None:
                exc.span = form.span
            raise
        return _number(value, form, axis, self.rule)
