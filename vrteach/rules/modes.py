"""``mode`` ranges given by expressions, evaluated when the rule fires.

``(mode (fz (- ?Lim) ?Lim))``: a bound that is not a number literal is an
expression over the rule's bindings (after ``where``), evaluated by the
DSL's evaluator each time the rule fires. A mode whose bounds are all
literals is compiled once into a :class:`~vrteach.rules.program.Mode` and
costs nothing at firing; only rules with an expression pay for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Environment, Evaluator
from vrteach.lang.forms import Form
from vrteach.lang.span import Span
from vrteach.lang.values import Value, describe
from vrteach.rules.errors import RuleError
from vrteach.rules.fastpath import Compiled, Fallback, compile_expression
from vrteach.rules.program import Mode

__all__ = ["MODE_KEY", "ModeExpr", "ModeRange"]

MODE_KEY = "(mode)"
"""Where a firing keeps its evaluated mode in its bindings (no variable has this name)."""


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
        if type(value) not in (int, float) or not math.isfinite(value):  # type: ignore[arg-type]
            raise RuleError(
                f"rule {self.rule}: a bound of the {axis} mode range is {describe(value)}, "
                "not a finite number",
                form.span,
                code="rule/mode",
                hint="a mode bound is a finite number of N (forces) or N·m (torques)",
            )
        return float(value)  # type: ignore[arg-type]
