"""Compiling rule files: ``defrule``, ``defprimitive`` and ``defclass`` into a :class:`Ruleset`.

A ruleset is built from sources in order (files or texts). Classes are
defined first (a class may come after its children in the text), then
primitives, then rules, whose patterns need the class names to tell class
words (``pole ?A``) from literal words.

``defrule``::

    (defrule NAME ["doc"]
      (pattern (head element…))          ; required, one
      (where expression…)                ; optional: guards and setq
      (into (child …) …)                 ; required (may be empty: (into))
      (mode (fz -20 2) (tz -1 1))        ; optional; (mode) = unguarded; bounds may be
                                         ; expressions: (fz (- ?Lim) ?Lim)
      (effect (hold ?A) …))              ; optional
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar, cast

from vrteach.lang.collector import paused
from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Environment, Evaluator, Limits
from vrteach.lang.forms import Float, Form, Int, List, Send, Str, Symbol, Var
from vrteach.lang.reader import read, read_file
from vrteach.lang.registry import CORE, Registry
from vrteach.lang.span import Span
from vrteach.lang.values import Value
from vrteach.rules.effects import Effect, compile_effect
from vrteach.rules.errors import RuleError, RuleSyntaxError
from vrteach.rules.fastpath import Compiled, compile_expression
from vrteach.rules.functions import Function, compile_defun, function_registry, user_functions
from vrteach.rules.modes import ModeExpr, fold_bound
from vrteach.rules.patterns import Pattern, compile_pattern
from vrteach.rules.primitives import PrimitiveSpec, compile_defprimitive
from vrteach.rules.program import AXES, Mode
from vrteach.rules.templates import Template, compile_template
from vrteach.world.methodcode import compile_method
from vrteach.world.parts import ClassRegistry, DslMethod, PartError

__all__ = ["ClassDef", "Rule", "Ruleset", "Source", "load_ruleset", "read_sources"]

CLAUSES = ("pattern", "where", "into", "mode", "effect", "replaces")

# Top-level forms of other components that may share a file with rules.
_FOREIGN = frozenset({"deflayout", "defautomaton", "defscript"})

_T = TypeVar("_T")

Source = str | Path | tuple[str, str]
"""A rule source: a file path, a text (anything containing '('), or a (name, text) pair."""


@dataclass(slots=True)
class Rule:
    """A compiled ``defrule``: everything a checker or the engine needs, with spans."""

    name: str
    pattern: Pattern
    into: tuple[Template, ...]
    where: tuple[Form, ...] = ()
    mode: Mode | None = None
    has_mode: bool = False
    effects: tuple[Effect, ...] = ()
    doc: str = ""
    index: int = 0
    span: Span | None = None
    form: Form | None = field(default=None, repr=False)
    clause_spans: dict[str, Span | None] = field(default_factory=dict, repr=False)
    fast_where: tuple[Compiled | None, ...] = field(default=(), repr=False)
    """Each where expression compiled to a closure (``None``: the evaluator's alone)."""
    mode_expr: ModeExpr | None = field(default=None, repr=False)
    """A mode clause with expression bounds, evaluated at each firing (``mode`` is then None)."""
    replaces: bool = False
    """Declared ``(replaces)``: it takes the place of the other rule of its name."""

    def __post_init__(self) -> None:
        if len(self.fast_where) != len(self.where):
            self.fast_where = tuple(compile_expression(e) for e in self.where)

    @property
    def head(self) -> str:
        """The lower-case head the rule rewrites."""
        return self.pattern.head

    @property
    def location(self) -> str:
        """``file:line:col`` of the rule text."""
        return self.span.location() if self.span is not None else "<unknown>"

    def sort_key(self) -> tuple[int, int, int, int]:
        """Rule choice order: fewer segments, more literals, deeper classes, then file order."""
        segments, literals, depth = self.pattern.specificity
        return (segments, -literals, -depth, self.index)


@dataclass(frozen=True, slots=True)
class ClassDef:
    """Where a DSL class was defined (for tools): name, parent, span and method spans."""

    name: str
    parent: str
    span: Span | None
    methods: tuple[DslMethod, ...]


@dataclass(frozen=True, slots=True)
class Definition:
    """A slot or method of a class as one form defined it: kind, name and span."""

    kind: str
    name: str
    span: Span | None

    def location(self) -> str:
        """``file:line:col`` of the definition."""
        return self.span.location() if self.span is not None else "<unknown>"


class Ruleset:
    """Compiled rules, primitives and part classes, indexed for the engine.

    ``rules`` is in file order; ``index[head]`` lists a head's rules in choice
    order (see :meth:`Rule.sort_key`).
    """

    def __init__(
        self,
        rules: Sequence[Rule],
        primitives: dict[str, PrimitiveSpec],
        classes: ClassRegistry,
        *,
        sources: Sequence[str] = (),
        class_defs: Sequence[ClassDef] = (),
        replaced: Sequence[tuple[Rule, Rule]] = (),
        extended: Sequence[tuple[str, Definition, Definition]] = (),
        functions: Sequence[Function] = (),
    ) -> None:
        self.rules: tuple[Rule, ...] = tuple(rules)
        self.replaced: tuple[tuple[Rule, Rule], ...] = tuple(replaced)
        """``(replacement, replaced)`` for each rule a ``(replaces)`` rule took the place of."""
        self.extended: tuple[tuple[str, Definition, Definition], ...] = tuple(extended)
        """``(class, new, old)`` for each slot or method an ``extend-class`` redefined."""
        self.functions: tuple[Function, ...] = tuple(functions)
        """The ``defun`` functions, in file order (``classes.functions`` is their registry)."""
        self.primitives = primitives
        self.classes = classes
        self.sources: tuple[str, ...] = tuple(sources)
        self.class_defs: tuple[ClassDef, ...] = tuple(class_defs)
        self.by_name: dict[str, Rule] = {r.name.lower(): r for r in self.rules}
        index: dict[str, list[Rule]] = {}
        for rule in self.rules:
            rule.pattern.compute_specificity(classes)
            index.setdefault(rule.head, []).append(rule)
        self.index: dict[str, tuple[Rule, ...]] = {
            head: tuple(sorted(rs, key=Rule.sort_key)) for head, rs in index.items()
        }
        for rule in self.rules:
            for template in rule.into:
                template.primitive = primitives.get(template.key)

    def rules_for(self, head: str) -> tuple[Rule, ...]:
        """The rules rewriting ``head`` (case-insensitive), in choice order."""
        return self.index.get(head.lower(), ())

    def rule(self, name: str) -> Rule:
        """The rule called ``name``; :class:`RuleError` when absent."""
        found = self.by_name.get(name.lower())
        if found is None:
            close = difflib.get_close_matches(name.lower(), list(self.by_name), n=1)
            raise RuleError(
                f"no rule named '{name}'",
                code="rule/no-rule",
                hint=f"did you mean '{close[0]}'?" if close else None,
            )
        return found

    def heads(self) -> list[str]:
        """Every head a rule rewrites or a primitive names, sorted."""
        return sorted(set(self.index) | set(self.primitives))

    def __len__(self) -> int:
        return len(self.rules)


# --- reading sources ------------------------------------------------------------------


def _read_source(source: Source, number: int) -> tuple[str, list[Form]]:
    if isinstance(source, tuple):
        name, text = source
        return name, read(text, name)
    if isinstance(source, Path) or ("(" not in source and "\n" not in source):
        path = Path(source)
        try:
            return str(path), read_file(path)
        except OSError as exc:
            raise RuleError(
                f"cannot read rule file {str(path)!r}: {exc.strerror or exc}",
                code="rule/file",
            ) from None
    name = f"<rules {number}>"
    return name, read(source, name)


def _syntax(message: str, span: Span | None, hint: str | None = None) -> RuleSyntaxError:
    return RuleSyntaxError(message, span, code="rule/syntax", hint=hint)


@paused()  # the rules form no cycles: see vrteach.lang.collector
def load_ruleset(
    *sources: Source | Iterable[Source],
    classes: Iterable[type] = (),
    registry: ClassRegistry | None = None,
) -> Ruleset:
    """Compile rule files or texts into a :class:`Ruleset`.

    ``sources`` are paths, texts or ``(name, text)`` pairs (lists of them are
    flattened). ``classes`` are Python part classes (see
    :meth:`~vrteach.world.parts.ClassRegistry.register_python`) registered
    after the DSL classes and before the rules are compiled, so their names
    are class words in patterns.
    """
    flat: list[Source] = []
    for s in sources:
        if isinstance(s, (str, Path, tuple)):
            flat.append(s)
        else:
            flat.extend(s)
    names, forms = read_sources(flat)
    return compile_forms(forms, classes=classes, registry=registry, sources=names)


def read_sources(sources: Sequence[Source]) -> tuple[list[str], list[Form]]:
    """The names of rule sources (paths, texts, ``(name, text)``) and their forms, in order."""
    forms: list[Form] = []
    names: list[str] = []
    for number, source in enumerate(sources, start=1):
        name, read_forms = _read_source(source, number)
        names.append(name)
        forms.extend(read_forms)
    return names, forms


@paused()
def compile_forms(
    forms: Sequence[Form],
    *,
    classes: Iterable[type] = (),
    registry: ClassRegistry | None = None,
    sources: Sequence[str] = (),
    skip: Callable[[List, UserError], bool] | None = None,
) -> Ruleset:
    """Compile already-read top-level forms (see :func:`load_ruleset`).

    ``skip(form, error)`` is asked about a ``defrule`` form that fails to
    compile; when it answers true the rule is left out and compiling goes on
    (the checker collects every bad rule in one pass this way).
    """
    class_forms: list[List] = []
    extend_forms: list[List] = []
    defun_forms: list[List] = []
    prim_forms: list[List] = []
    rule_forms: list[List] = []
    for form in forms:
        head = form.head_key if type(form) is List else None
        if head == "defclass":
            class_forms.append(form)  # type: ignore[arg-type]
        elif head == "extend-class":
            extend_forms.append(form)  # type: ignore[arg-type]
        elif head == "defun":
            defun_forms.append(form)  # type: ignore[arg-type]
        elif head == "defprimitive":
            prim_forms.append(form)  # type: ignore[arg-type]
        elif head == "defrule":
            rule_forms.append(form)  # type: ignore[arg-type]
        elif head in _FOREIGN:
            continue
        else:
            raise _syntax(
                "a rule file holds defrule, defprimitive, defclass, extend-class and defun forms",
                form.span,
                hint="is this form meant to be inside a rule?",
            )
    registry = registry.copy() if registry is not None else ClassRegistry()
    functions = [compile_defun(f) for f in defun_forms]
    if functions:
        registry.functions = function_registry(functions, registry.functions)
    class_defs, extended = _define_classes(class_forms, registry, extend_forms, functions)
    for pyclass in classes:
        registry.register_python(pyclass)
    primitives: dict[str, PrimitiveSpec] = {}
    for form in prim_forms:
        spec = compile_defprimitive(form)
        if spec.key in primitives:
            raise RuleError(
                f"primitive {spec.name} is declared twice",
                form.span,
                code="rule/duplicate",
                context=[("its first declaration", primitives[spec.key].span)],
            )
        primitives[spec.key] = spec
    compiled: list[Rule] = []
    for form in rule_forms:
        try:
            # Numbered among the rules kept, as if the skipped ones were not there.
            rule = compile_defrule(form, registry, len(compiled))
            if rule.head in primitives:
                raise _syntax(
                    f"rule {rule.name} rewrites {primitives[rule.head].name}, which is a primitive",
                    rule.pattern.span,
                    hint="primitives are final: rewriting stops at them",
                )
        except UserError as exc:
            if skip is not None and skip(form, exc):
                continue
            raise
        compiled.append(rule)
    rules, replaced = _resolve_replacements(compiled)
    return Ruleset(
        rules,
        primitives,
        registry,
        sources=sources,
        class_defs=class_defs,
        replaced=replaced,
        extended=extended,
        functions=functions,
    )


def _span_key(rule: Rule) -> tuple[str, int]:
    # Where a rule is, not when it was loaded: the replacements listed in the same order
    # whatever the order of the files.
    span = rule.span
    return (span.file, span.start) if span is not None else ("", rule.index)


def _resolve_replacements(rules: list[Rule]) -> tuple[list[Rule], tuple[tuple[Rule, Rule], ...]]:
    """The rules left when each ``(replaces)`` rule takes the place of the rule it names.

    A replacement takes the replaced rule's place in file order, so the
    choice order among the other rules is the one the replaced rule had.
    Answers the rules in file order and the ``(replacement, replaced)``
    pairs. Which rule wins never depends on the order of the files: two
    rules of one name without a ``(replaces)``, two replacements, or a
    replacement of nothing is an error.
    """
    by_name: dict[str, list[Rule]] = {}
    for rule in rules:
        by_name.setdefault(rule.name.lower(), []).append(rule)
    place: dict[int, Rule] = {}  # id of a replaced rule -> its replacement
    dropped: set[int] = set()  # ids of the replacements, moved to the replaced one's place
    pairs: list[tuple[Rule, Rule]] = []
    for group in by_name.values():
        # Reported at the later one loaded, naming the other: the same pair either way.
        new = [r for r in group if r.replaces]
        old = [r for r in group if not r.replaces]
        if len(old) > 1:
            raise RuleError(
                f"rule {old[1].name} is defined twice",
                old[1].span,
                code="rule/duplicate",
                context=[("its other definition", old[0].span)],
                hint=f"give each rule its own name, or add (replaces) to the rule that is "
                f"to take the place of the other one (defrule {old[1].name} (replaces) …)",
            )
        if len(new) > 1:
            raise RuleError(
                f"rule {new[1].name} is replaced twice",
                new[1].span,
                code="rule/duplicate",
                context=[("the other replacement", new[0].span)],
                hint="load only one of the replacements: which one wins must not depend on "
                "the order of the files",
            )
        if new and not old:
            key = new[0].name.lower()
            close = difflib.get_close_matches(key, [n for n in by_name if n != key], n=1)
            raise RuleError(
                f"rule {new[0].name} replaces no rule: no other rule is called {new[0].name}",
                new[0].clause_spans.get("replaces") or new[0].span,
                code="rule/replaces-nothing",
                hint=f"did you mean '{close[0]}'?"
                if close
                else "load the file of the rule it replaces first (e.g. vrteach check --base "
                "FILE loads the shipped rules), or remove (replaces)",
            )
        if new:
            place[id(old[0])] = new[0]
            dropped.add(id(new[0]))
            pairs.append((new[0], old[0]))
    out: list[Rule] = []
    for rule in rules:
        if id(rule) in dropped:
            continue
        winner = place.get(id(rule))
        if winner is not None:
            winner.index = rule.index
            rule = winner
        out.append(rule)
    return out, tuple(sorted(pairs, key=lambda p: _span_key(p[0])))


# --- defrule ---------------------------------------------------------------------------


def compile_defrule(form: List, classes: ClassRegistry, index: int = 0) -> Rule:
    """Compile one ``defrule`` form.

    Every clause is compiled even when an earlier one is wrong: the error
    raised is the first problem, with the rule's other problems in its
    ``related`` list (a bad mode and a bad pattern are both reported).
    """
    items = form.items
    if len(items) < 2 or type(items[1]) is not Symbol:
        raise _syntax(
            "defrule needs a name: (defrule NAME (pattern …) (into …))",
            form.span,
        )
    name = items[1].name
    rest = list(items[2:])
    doc = ""
    if rest and type(rest[0]) is Str:
        doc = cast(Str, rest.pop(0)).value
    problems: list[UserError] = []
    clauses: dict[str, List] = {}
    for clause in rest:
        if type(clause) is not List or not clause.items or type(clause.items[0]) is not Symbol:
            problems.append(
                _syntax(
                    f"rule {name}: expected a clause (pattern …), (where …), (into …), (mode …), "
                    "(effect …) or (replaces)",
                    clause.span,
                )
            )
            continue
        key = clause.items[0].key
        if key not in CLAUSES:
            close = difflib.get_close_matches(key, CLAUSES, n=1)
            problems.append(
                _syntax(
                    f"rule {name}: unknown clause '{clause.items[0].name}'",
                    clause.items[0].span,
                    hint=f"did you mean '{close[0]}'?"
                    if close
                    else "the clauses are pattern, where, into, mode, effect and replaces",
                )
            )
        elif key in clauses:
            problems.append(_syntax(f"rule {name}: more than one '{key}' clause", clause.span))
        else:
            clauses[key] = clause
    replaces = "replaces" in clauses
    if replaces and len(clauses["replaces"].items) != 1:
        problems.append(
            _syntax(
                f"rule {name}: (replaces) takes nothing: the rule replaced has this rule's name",
                clauses["replaces"].span,
            )
        )
    if "pattern" not in clauses:
        problems.append(
            _syntax(f"rule {name} has no pattern clause", form.span, "add (pattern (head …))")
        )
    if "into" not in clauses:
        problems.append(
            _syntax(f"rule {name} has no into clause", form.span, "add (into (command …) …)")
        )
    pattern: Pattern | None = None
    if "pattern" in clauses:
        pattern_clause = clauses["pattern"]
        if len(pattern_clause.items) != 2:
            problems.append(
                _syntax(
                    f"rule {name}: the pattern clause holds exactly one command template",
                    pattern_clause.span,
                    "e.g. (pattern (move_to pole ?A))",
                )
            )
        else:
            pattern = _collect(problems, compile_pattern, pattern_clause.items[1], classes, name)
    into_forms = clauses["into"].items[1:] if "into" in clauses else ()
    calls = frozenset(user_functions(classes.functions))
    into = tuple(_collect(problems, compile_template, f, name, calls) for f in into_forms)
    where = tuple(clauses["where"].items[1:]) if "where" in clauses else ()
    for expr in where:
        _collect(problems, _check_where, expr, name)
    mode: Mode | None = None
    mode_expr: ModeExpr | None = None
    has_mode = "mode" in clauses
    if has_mode:
        compiled_mode = _collect(problems, _compile_mode, clauses["mode"], name, classes.functions)
        if isinstance(compiled_mode, ModeExpr):
            mode_expr = compiled_mode
        else:
            mode = compiled_mode
    effect_forms = clauses["effect"].items[1:] if "effect" in clauses else ()
    effects = tuple(_collect(problems, compile_effect, f, name) for f in effect_forms)
    if problems:
        first = problems[0]
        first.related.extend(problems[1:])
        raise first
    return Rule(
        name,
        cast(Pattern, pattern),
        cast(tuple[Template, ...], into),
        where,
        mode,
        has_mode,
        cast(tuple[Effect, ...], effects),
        doc,
        index,
        form.span,
        form,
        {k: c.span for k, c in clauses.items()},
        mode_expr=mode_expr,
        replaces=replaces,
    )


def _collect(problems: list[UserError], compile: Callable[..., _T], *args: object) -> _T | None:
    """``compile(*args)``, or ``None`` with its error added to ``problems``."""
    try:
        return compile(*args)
    except UserError as exc:
        problems.append(exc)
        problems.extend(exc.related)
        exc.related.clear()
        return None


def _check_where(form: Form, rule: str) -> None:
    """Reject what can never be an expression (a bare segment variable is fine)."""
    if type(form) is List and not form.items:
        raise _syntax(f"rule {rule}: an empty list is not a where expression", form.span)


def _compile_mode(clause: List, rule: str, registry: Registry = CORE) -> Mode | ModeExpr | None:
    """The mode clause: a :class:`Mode` when every bound is a number, else a ModeExpr.

    Bounds that depend on no binding are computed now (:func:`fold_bound`).
    Every malformed range is reported: the first raised, the others ``related``.
    """
    ranges: list[tuple[str, Form, Form, Span | None]] = []
    seen: set[str] = set()
    found: list[UserError] = []
    apart: list[UserError] = []  # ranges of numbers with low > high, said last
    for item in clause.items[1:]:
        ok = type(item) is List and len(item.items) == 3 and type(item.items[0]) is Symbol
        if not ok:
            found.append(
                _syntax(
                    f"rule {rule}: a mode range is (axis low high), e.g. (fz -20 2) or "
                    "(fz (- ?Lim) ?Lim)",
                    item.span,
                    f"the axes are {' '.join(AXES)}",
                )
            )
            continue
        head, low, high = item.items  # type: ignore[union-attr]
        axis = head.key  # type: ignore[union-attr]
        if axis not in AXES:
            found.append(
                _syntax(
                    f"rule {rule}: unknown force-torque axis '{head.name}'",  # type: ignore[union-attr]
                    head.span,
                    f"the axes are {' '.join(AXES)}",
                )
            )
            continue
        if axis in seen:
            found.append(_syntax(f"rule {rule}: axis {axis} appears twice in mode", item.span))
            continue
        seen.add(axis)
        empty = [b for b in (low, high) if type(b) is List and not b.items]
        for bound in empty:
            found.append(_syntax(f"rule {rule}: an empty list is not a mode bound", bound.span))
        if empty:
            continue
        low_f = _collect(found, _fold, low, registry, axis, rule, item.span)
        high_f = _collect(found, _fold, high, registry, axis, rule, item.span)
        if low_f is None or high_f is None:
            continue
        if type(low_f) in (Int, Float) and type(high_f) in (Int, Float):
            low_v, high_v = cast(Float, low_f).value, cast(Float, high_f).value
            if low_v > high_v and low_f is low and high_f is high:
                apart.append(
                    _syntax(f"rule {rule}: mode range for {axis} has low > high", item.span)
                )
            elif low_v > high_v:
                apart.append(
                    RuleError(
                        f"rule {rule}: mode range for {axis} has low {float(low_v)!r} > high "
                        f"{float(high_v)!r}",
                        item.span,
                        code="rule/mode",
                        hint="the first bound is the lower one",
                    )
                )
        ranges.append((axis, low_f, high_f, item.span))
    if all(type(lo) in (Int, Float) and type(hi) in (Int, Float) for _, lo, hi, _ in ranges):
        constant: dict[str, tuple[float, float]] = {}
        for axis, lo, hi, _ in ranges:
            constant[axis] = (float(cast(Int, lo).value), float(cast(Int, hi).value))
        result: Mode | ModeExpr | None = Mode.of(constant, rule=rule) if constant else None
    else:
        result = ModeExpr.of(ranges, rule, clause.span)
    found += apart
    if found:
        found[0].related.extend(found[1:])
        raise found[0]
    return result


def _fold(bound: Form, registry: Registry, axis: str, rule: str, span: Span | None) -> Form:
    """The bound, a number literal at its place when it depends on no binding."""
    if type(bound) in (Int, Float):
        return bound
    value = fold_bound(bound, registry, axis, rule, span)
    return bound if value is None else Float(value, bound.span)


# --- defclass ----------------------------------------------------------------------------

_CLASS_HINT = (
    'write (defclass NAME (PARENT) ["doc"] (slots (name default) …) '
    "(method NAME (param …) body…) …)"
)


def _define_classes(
    forms: list[List],
    registry: ClassRegistry,
    extend_forms: Sequence[List] = (),
    functions: Sequence[Function] = (),
) -> tuple[list[ClassDef], list[tuple[str, Definition, Definition]]]:
    """Define DSL classes, parents before children whatever the text order.

    ``extend-class`` forms add their slots and methods to the class they name
    before it is defined, so its subclasses inherit them too. Answers the
    classes and the slots and methods an extension redefined.
    """
    language = _Language.of(registry.functions, functions)
    pending = [_parse_defclass(f, language) for f in forms]
    extended = _apply_extensions(
        pending, [_parse_extension(f, language) for f in extend_forms], registry
    )
    defs: list[ClassDef] = []
    while pending:
        progress = False
        waiting: list[_ClassForm] = []
        for c in pending:
            if c.parent.lower() in registry:
                registry.define(
                    c.name,
                    c.parent,
                    c.slots,
                    c.methods,
                    span=c.span,
                    doc=c.doc,
                )
                defs.append(ClassDef(c.name, c.parent, c.span, tuple(c.methods)))
                progress = True
            else:
                waiting.append(c)
        if not progress:
            first = waiting[0]
            names = {c.name.lower() for c in waiting}
            what = (
                "the classes form a cycle of parents"
                if first.parent.lower() in names
                else f"its parent class '{first.parent}' is not defined"
            )
            raise PartError(
                f"part class '{first.name}': {what}",
                first.span,
                code="part/no-parent",
                hint="derive from 'part' or 'object', or define the parent class",
            )
        pending = waiting
    return defs, extended


def _apply_extensions(
    classes: list[_ClassForm], extensions: list[_ClassForm], registry: ClassRegistry
) -> list[tuple[str, Definition, Definition]]:
    """Merge each extension into its class form; what they redefined.

    An extension may redefine a slot or method of the class itself (that is
    what it declares); two extensions defining the same one are an error, so
    the order of the files never decides between them.
    """
    by_key = {c.name.lower(): c for c in classes}
    redefined: list[tuple[str, Definition, Definition]] = []
    added: dict[tuple[str, str, str], Definition] = {}
    for ext in sorted(extensions, key=lambda e: (e.span.file, e.span.start) if e.span else ("", 0)):
        target = by_key.get(ext.name.lower())
        if target is None:
            known = registry.get(ext.name)
            close = difflib.get_close_matches(ext.name.lower(), list(by_key), n=1)
            raise PartError(
                f"extend-class {ext.name}: "
                + (
                    f"'{known.name}' is not a defclass class (it is the root or a Python class)"
                    if known is not None
                    else f"no class '{ext.name}' is defined"
                ),
                ext.span,
                code="part/no-class",
                hint=f"did you mean '{close[0]}'?"
                if close
                else "extend a class defined with defclass in one of the loaded files",
            )
        own_methods = {m.name: m for m in target.methods}
        entries: list[tuple[str, str, Span | None]] = [
            ("slot", k, ext.slot_spans.get(k)) for k in ext.slots
        ] + [("method", m.name, m.span) for m in ext.methods]
        for kind, name, span in entries:
            key = (target.name.lower(), kind, name)
            new = Definition(kind, name, span)
            if key in added:
                raise PartError(
                    f"extend-class {ext.name}: {kind} '{name}' is defined by two extensions",
                    span,
                    code=f"part/duplicate-{kind}",
                    context=[("the other extension's", added[key].span)],
                    hint="load only one of them: which one wins must not depend on the order "
                    "of the files",
                )
            added[key] = new
            if kind == "slot" and name in target.slots:
                old_span = target.slot_spans.get(name, target.span)
                redefined.append((target.name, new, Definition(kind, name, old_span)))
            elif kind == "method" and name in own_methods:
                redefined.append((target.name, new, Definition(kind, name, own_methods[name].span)))
        target.slots.update(ext.slots)
        target.slot_spans.update(ext.slot_spans)
        replaced = {m.name for m in ext.methods}
        target.methods = [m for m in target.methods if m.name not in replaced] + ext.methods
    return redefined


@dataclass
class _ClassForm:
    name: str
    parent: str
    slots: dict[str, Value]
    methods: list[DslMethod]
    span: Span | None
    doc: str
    slot_spans: dict[str, Span | None] = field(default_factory=dict)


@dataclass(frozen=True)
class _Language:
    """What slot defaults and method bodies may call: the registry and its ``defun``s."""

    registry: Registry
    functions: dict[str, Function]

    @classmethod
    def of(cls, registry: Registry, functions: Sequence[Function]) -> _Language:
        return cls(registry, {f.key: f for f in functions})


def _parse_extension(form: List, language: _Language) -> _ClassForm:
    """``(extend-class NAME ["doc"] (slots …) (method …) …)``: what it adds (no parent)."""
    items = form.items
    if len(items) < 2 or type(items[1]) is not Symbol:
        raise PartError(
            "malformed extend-class",
            form.span,
            code="rule/syntax",
            hint="write (extend-class NAME (slots (name default) …) (method NAME (param …) body…))",
        )
    name = items[1].name
    rest = list(items[2:])
    if rest and type(rest[0]) is Str:
        rest.pop(0)
    slots, slot_spans, methods = _parse_class_body(f"extend-class {name}", name, rest, language)
    return _ClassForm(name, "", slots, methods, form.span, "", slot_spans)


def _parse_defclass(form: List, language: _Language) -> _ClassForm:
    items = form.items
    if len(items) < 3 or type(items[1]) is not Symbol or type(items[2]) is not List:
        raise PartError("malformed defclass", form.span, code="rule/syntax", hint=_CLASS_HINT)
    name = items[1].name
    parents = items[2].items
    if len(parents) > 1 or any(type(p) is not Symbol for p in parents):
        raise PartError(
            f"defclass {name}: one parent class (single inheritance), e.g. (part)",
            items[2].span,
            code="rule/syntax",
        )
    parent = parents[0].name if parents else "object"  # type: ignore[union-attr]
    rest = list(items[3:])
    doc = ""
    if rest and type(rest[0]) is Str:
        doc = cast(Str, rest.pop(0)).value
    slots, slot_spans, methods = _parse_class_body(f"defclass {name}", name, rest, language)
    return _ClassForm(name, parent, slots, methods, form.span, doc, slot_spans)


def _parse_class_body(
    what: str, name: str, rest: list[Form], language: _Language
) -> tuple[dict[str, Value], dict[str, Span | None], list[DslMethod]]:
    """The slots (with their spans) and methods of a defclass or extend-class.

    A slot default is evaluated once, here, and may call the ruleset's
    functions (pure: the same answer every time), within the same limits.
    """
    slots: dict[str, Value] = {}
    slot_spans: dict[str, Span | None] = {}
    methods: list[DslMethod] = []
    evaluator = Evaluator(Limits(max_steps=10_000), registry=language.registry)
    for clause in rest:
        key = clause.head_key if type(clause) is List else None
        if key == "slots":
            for slot in clause.items[1:]:  # type: ignore[union-attr]
                if type(slot) is not List or not slot.items or type(slot.items[0]) is not Symbol:
                    raise PartError(
                        f"{what}: a slot is (name default)",
                        slot.span,
                        code="rule/syntax",
                    )
                slot_name = slot.items[0].key
                if len(slot.items) > 2:
                    raise PartError(
                        f"{what}: slot '{slot_name}' has one default value",
                        slot.span,
                        code="rule/syntax",
                    )
                default: Value = None
                if len(slot.items) == 2:
                    try:
                        default = evaluator.eval(slot.items[1], Environment())
                    except UserError as exc:
                        exc.with_context(f"the default of slot '{slot_name}' of {name}", slot.span)
                        raise
                slots[slot_name] = default
                slot_spans[slot_name] = slot.span
        elif key == "method":
            methods.append(_parse_method(clause, name, language))  # type: ignore[arg-type]
        else:
            raise PartError(
                f"{what}: expected (slots …) or (method …)",
                clause.span,
                code="rule/syntax",
                hint=_CLASS_HINT,
            )
    return slots, slot_spans, methods


def _parse_method(clause: List, owner: str, language: _Language) -> DslMethod:
    items = clause.items
    if len(items) < 3 or type(items[1]) is not Symbol or type(items[2]) is not List:
        raise PartError(
            f"defclass {owner}: a method is (method NAME (param …) body…)",
            clause.span,
            code="rule/syntax",
        )
    params: list[str] = []
    for p in items[2].items:
        if type(p) is Symbol:
            params.append(p.key)
        elif type(p) is Var:
            params.append(p.name)
        else:
            raise PartError(
                f"defclass {owner}: a method parameter is a symbol or a ?variable",
                p.span,
                code="rule/syntax",
            )
    body = list(items[3:])
    doc = ""
    if len(body) > 1 and type(body[0]) is Str:
        doc = cast(Str, body.pop(0)).value
    if not body:
        raise PartError(
            f"defclass {owner}: method '{items[1].name}' has no body",
            clause.span,
            code="rule/syntax",
        )
    for form in body:
        if type(form) is Send and type(form.receiver) is Symbol and form.receiver.key == "super":
            continue
    return DslMethod(
        items[1].key,
        owner.lower(),
        tuple(params),
        tuple(body),
        clause.span,
        doc,
        code=compile_method(
            items[1].key, owner, params, body, language.registry, language.functions
        ),
    )
