"""``effect`` clauses: how a rule changes the world when it fires.

::

    (effect (hold ?A))                    ; ?A is now in the gripper
    (effect (release))                    ; the gripper is empty
    (effect (rest ?A on ?B))              ; ?A rests on ?B at [?B rest-position ?A]
    (effect (rest ?A on ?B ?C))           ; … on both (mean x, y; highest z)
    (effect (rest ?A on ?T at ?P))        ; … at robot-frame point ?P (a vector x y z)
    (effect (insert ?A into ?B))          ; ?A stands in ?B at [?B insert-position ?A]
    (effect (insert ?A into ?B at ?P))

Effects are applied after the rule's whole expansion (all its children) has
succeeded, in the order written, so the primitives a rule produces are
computed from the world as it was before the rule's own command.
"""

from __future__ import annotations

from dataclasses import dataclass

from vrteach.lang.errors import UserError
from vrteach.lang.forms import Form, List, Symbol, Var
from vrteach.lang.span import Span
from vrteach.lang.values import Value, describe
from vrteach.rules.errors import RuleError, RuleSyntaxError
from vrteach.world.parts import Part
from vrteach.world.state import World

__all__ = ["Effect", "compile_effect"]

VERBS = ("hold", "release", "rest", "insert")

_HINT = (
    "effects are (hold ?A), (release), (rest ?A on ?B … [at ?P]) and (insert ?A into ?B [at ?P])"
)


@dataclass(frozen=True, slots=True)
class Effect:
    """One compiled effect: the verb and the variables it reads."""

    verb: str
    part: str | None
    targets: tuple[str, ...]
    at: str | None
    span: Span | None
    form: Form

    @property
    def variables(self) -> tuple[str, ...]:
        """Every variable the effect reads."""
        names = [self.part] if self.part else []
        names.extend(self.targets)
        if self.at:
            names.append(self.at)
        return tuple(names)

    def apply(self, world: World, bindings: dict[str, Value], rule: str) -> None:
        """Change ``world`` with the values in ``bindings``."""
        try:
            if self.verb == "release":
                world.release()
                return
            part = self._part(self.part, bindings, rule)  # type: ignore[arg-type]
            if self.verb == "hold":
                world.hold(part)
                return
            targets = [self._part(t, bindings, rule) for t in self.targets]
            at = self._value(self.at, bindings, rule) if self.at else None
            if self.verb == "rest":
                world.rest(part, targets, at)
            else:
                world.insert(part, targets[0], at)
        except UserError as exc:
            if exc.span is None:
                exc.span = self.span
            raise

    def _value(self, name: str, bindings: dict[str, Value], rule: str) -> Value:
        if name not in bindings:
            raise RuleError(
                f"rule {rule}: effect variable ?{name} has no value",
                self.span,
                code="rule/unbound",
            )
        return bindings[name]

    def _part(self, name: str, bindings: dict[str, Value], rule: str) -> Part:
        value = self._value(name, bindings, rule)
        if type(value) is not Part:
            raise RuleError(
                f"rule {rule}: effect {self.verb} needs a part for ?{name}, not {describe(value)}",
                self.span,
                code="rule/effect",
                hint="bind it with a class word in the pattern, e.g. (pick_up part ?A)",
            )
        return value


def _syntax(message: str, span: Span | None) -> RuleSyntaxError:
    return RuleSyntaxError(message, span, code="rule/syntax", hint=_HINT)


def compile_effect(form: Form, rule: str) -> Effect:
    """Compile one effect form."""
    if type(form) is not List or not form.items or type(form.items[0]) is not Symbol:
        raise _syntax(f"rule {rule}: an effect is a list such as (hold ?A)", form.span)
    items = form.items
    verb = items[0].name.lower()  # type: ignore[union-attr]
    args = items[1:]
    if verb not in VERBS:
        raise _syntax(f"rule {rule}: unknown effect '{items[0].name}'", items[0].span)  # type: ignore[union-attr]

    def var(f: Form) -> str:
        if type(f) is not Var:
            raise _syntax(f"rule {rule}: effect {verb} expects a variable here", f.span)
        return f.name

    def word(f: Form, w: str) -> None:
        if type(f) is not Symbol or f.key != w:
            raise _syntax(f"rule {rule}: effect {verb} expects '{w}' here", f.span)

    if verb == "release":
        if args:
            raise _syntax(f"rule {rule}: (release) takes no arguments", form.span)
        return Effect(verb, None, (), None, form.span, form)
    if verb == "hold":
        if len(args) != 1:
            raise _syntax(f"rule {rule}: write (hold ?A)", form.span)
        return Effect(verb, var(args[0]), (), None, form.span, form)
    link = "on" if verb == "rest" else "into"
    if len(args) < 3:
        raise _syntax(f"rule {rule}: write ({verb} ?A {link} ?B …)", form.span)
    part = var(args[0])
    word(args[1], link)
    rest = list(args[2:])
    at: str | None = None
    if len(rest) >= 2 and type(rest[-2]) is Symbol and rest[-2].key == "at":
        at = var(rest[-1])
        rest = rest[:-2]
    targets = tuple(var(f) for f in rest)
    if not targets or (verb == "insert" and len(targets) != 1):
        raise _syntax(f"rule {rule}: write ({verb} ?A {link} ?B [at ?P])", form.span)
    return Effect(verb, part, targets, at, form.span, form)
