"""Errors of the rule engine: compiling rule files and expanding commands.

Every error carries the span of the rule text (or command) it is about and a
stable ``code``:

=========================  ==================================================
code                       meaning
=========================  ==================================================
``rule/syntax``            a ``defrule``/``defprimitive``/``defclass`` form is malformed
``rule/duplicate``         two rules (or primitives) with the same name
``rule/no-match``          no rule rewrites a command, and it is not a primitive
``rule/unbound``           a variable used in ``into``/``effect`` has no value
``rule/where``             a ``where`` expression failed to evaluate
``rule/primitive-arity``   a primitive produced with too few or too many arguments
``rule/primitive-type``    a primitive argument of the wrong type
``rule/primitive-range``   a primitive argument outside its declared range
``rule/cycle``             rewriting came back to a command it was already expanding
``rule/depth``             the expansion nested deeper than the depth limit
``rule/steps``             one command needed more rule firings than the step limit
``rule/output``            one command produced more primitives than the output limit
``rule/command-size``      splicing segments made a command longer than MAX_COMMAND items
``rule/bad-limit``         an ExpansionLimits value out of its range
``rule/effect``            an ``effect`` cannot be applied to the world
``rule/mode``              a ``mode`` bound expression is no finite number, or low > high
=========================  ==================================================
"""

from __future__ import annotations

from typing import Any

from vrteach.lang.errors import LimitError, UserError


class RuleError(UserError):
    """A rule file that cannot be compiled, or a command that cannot be expanded."""


class RuleSyntaxError(RuleError):
    """A ``defrule``, ``defprimitive`` or ``defclass`` form that is malformed."""


class NoRuleError(RuleError):
    """No rule rewrites a command (``rule/no-match``).

    ``candidates`` lists ``(rule name, why it did not apply)`` in choice order.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.candidates: list[tuple[str, str]] = []


class PrimitiveError(RuleError):
    """A primitive produced with wrong arguments (arity, type or range)."""


class ExpansionLimitError(RuleError, LimitError):
    """A bound on depth, steps or output size was reached, or a cycle was found."""
