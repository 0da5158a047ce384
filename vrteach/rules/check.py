"""``vrteach check``: what is wrong with a ruleset, found before anything runs.

The check reads and compiles rule files the way the engine does
(:func:`~vrteach.rules.compiler.compile_forms`) and then inspects the
compiled rules, templates, patterns and part classes. Every
:class:`~vrteach.rules.check_report.Finding` has a span and a stable code:

==============================  ========  ==========================================
code                            severity  finding
==============================  ========  ==========================================
``read/…``                      error     the file cannot be read (the reader's code)
``rule/…``, ``part/…``          error     a form cannot be compiled (the compiler's
                                          code); the form is left out and the rest
                                          is still checked
``check/unexpandable-head``     error     an ``into`` command whose head no rule
                                          rewrites and no primitive declares
``check/no-matching-rule``      error     an ``into`` command that no pattern of its
                                          head can match (wrong arity, literal words)
``check/primitive-args``        error     a primitive with constant arguments that
                                          break its declaration (count, type, range)
``check/unbound-variable``      error     a variable used in ``where``/``into``/
                                          ``effect`` (or a method) that nothing binds
``check/unknown-function``      error     ``(f …)`` in an expression where ``f`` is
                                          no special form, builtin or ``defun``
``check/function-arity``        error     a ``defun`` function, builtin or special
                                          form called with the wrong number of
                                          arguments
``check/constant-error``        error     what fails whenever it runs: a call on
                                          constants (evaluated here), an argument
                                          of a type its builtin refuses, a send to
                                          a value that answers nothing, a mode
                                          bound that is no number
``check/unknown-message``       error     ``[?A msg]`` where no class ``?A`` can be
                                          (the pattern's class and its subclasses),
                                          or ``self``/``super`` can be, answers ``msg``
``check/partial-message``       warning   ``[?A msg]`` answered by some of those
                                          classes only
``check/message-arity``         error     ``[?A msg arg…]`` with a number of arguments
                                          that no answering method takes
``check/not-a-class-word``      warning   ``pol ?A`` where ``pol`` is no class but is
                                          close to one: it matches the word ``pol``
``check/shadowed-rule``         warning   a rule that can never be chosen: a rule
                                          tried before it, with no guard, matches
                                          every command it matches
``check/overlapping-rules``     warning   two equally specific rules (no guard on the
                                          first) that both match some command: file
                                          order alone decides between them
``check/cycle``                 error     a cycle of heads that rewrites forever
                                          once entered (no guard, no segment)
``check/recursion``             warning   a cycle of heads that a guard or a
                                          shrinking segment may end
``check/replaced-rule``         info      a rule that declares ``(replaces)`` took the
                                          place of the other rule of its name: both
                                          spans, and why it won
``check/extended-class``        info      an ``extend-class`` replaced a slot or method
                                          the class defined itself: both spans
==============================  ========  ==========================================

Layout attributes (``(bore 22)`` in a ``deflayout``) answer messages too, but
only for parts whose layout gives them; the check knows classes, not layouts,
so declare such a message as a slot with a default to make it known.

Two assumptions keep the warnings quiet where they would be wrong:
a ``where`` clause made only of ``setq`` assignments is taken to succeed
(the values are positions and such, never ``nil``); and subsumption of
patterns (:mod:`vrteach.rules.check_subsume`) is proven element by element,
so a reported shadowed rule really is shadowed.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from vrteach.lang.collector import paused
from vrteach.lang.errors import ReadError, UserError
from vrteach.lang.evaluator import Environment, Evaluator, Limits, describe_form_value
from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, SegVar, Send, Str, Symbol, Var
from vrteach.lang.reader import read, read_file
from vrteach.lang.registry import CORE, Builtin, Special, arity_text
from vrteach.lang.span import Span
from vrteach.lang.values import Value, describe, is_receiver, values_equal
from vrteach.resources import shipped_rulesets
from vrteach.rules import shipped_sources
from vrteach.rules import templates as tpl
from vrteach.rules.check_pairs import CoverIndex, OverlapIndex
from vrteach.rules.check_report import Finding, Report, Severity
from vrteach.rules.check_subsume import subsumes
from vrteach.rules.compiler import Rule, Ruleset, Source, compile_forms, read_sources
from vrteach.rules.functions import user_functions
from vrteach.rules.patterns import (
    LIT,
    PART,
    PART_SAME,
    SAME,
    SEG,
    SEG_SAME,
    SUB,
    VAL,
    VAR,
    Element,
    Pattern,
)
from vrteach.rules.primitives import ArgProblem
from vrteach.rules.selection import RuleChoice
from vrteach.world.layout import (
    Layout,
    LayoutError,
    is_layout_form,
    layout_from_form,
    load_layout,
)
from vrteach.world.parts import ClassRegistry, PartClass

__all__ = [
    "CheckInput",
    "check_files",
    "check_ruleset",
    "check_sources",
    "compile_collecting",
    "compile_counting",
    "could_match",
    "layout_attributes",
    "load_ruleset_counting",
]

ERROR = Severity.ERROR
WARNING = Severity.WARNING
INFO = Severity.INFO


@dataclass(frozen=True, slots=True)
class CheckInput:
    """One source to check: a name and its text (``text=None``: read the file ``name``)."""

    name: str
    text: str | None = None
    report: bool = True
    """Whether findings located in this source are reported (context sources: no)."""


# --- entry points --------------------------------------------------------------------


def check_files(
    paths: Sequence[str | Path],
    *,
    base: bool = False,
    worlds: Sequence[str | Path] = (),
    rules: Sequence[str | Path] = (),
    with_files: Sequence[str | Path] = (),
    bare: bool = False,
) -> Report:
    """Check rule files together as one ruleset (no files at all: the shipped rulesets).

    The files loaded are those the matching ``vrteach expand`` loads (see
    :mod:`vrteach.rules.selection`): ``rules`` take the place of
    ``assembly.vrl``, ``with_files`` come on top of all the shipped files,
    ``bare`` leaves the shipped files out. ``paths`` come last. ``base``
    loads the shipped files first when none of those is given (the same as
    ``with_files=paths``). The shipped files' definitions count, their own
    findings are not reported; shipped files are named by file name alone,
    so reports read the same everywhere. ``worlds`` are layout files whose
    parts' attributes answer messages too.
    """
    inputs: list[CheckInput] = []
    choice = RuleChoice.of(rules, with_files, bare=bare)
    if not paths and not choice.files():
        inputs += [CheckInput(p.name, p.read_text(encoding="utf-8")) for p in shipped_rulesets()]
    elif base or choice.files() or bare:
        shipped = choice.shipped(paths)
        inputs += [CheckInput(n, t, report=False) for n, t in shipped_sources(shipped)]
    inputs += [CheckInput(str(p)) for p in (*choice.files(), *paths)]
    layouts: list[Layout] = []
    findings: list[Finding] = []
    for world in worlds:
        try:
            layouts.append(load_layout(world))
        except UserError as exc:
            findings.append(Finding.from_error(exc))
    report = check_sources(inputs, layouts)
    if "assembly.vrl" in {i.name for i in inputs if not i.report}:
        report = Report.of([_duplicate_hint(f) for f in report.findings], report.files)
    if not findings:
        return report
    return Report.of(findings + list(report.findings), report.files)


def _duplicate_hint(finding: Finding) -> Finding:
    """A rule of the same name as a shipped task rule: say how to check a whole replacement."""
    if finding.code != "rule/duplicate" or not any(
        s is not None and s.file == "assembly.vrl" for _, s in finding.context
    ):
        return finding
    note = (
        "a file meant to take the place of all of assembly.vrl is checked as expand loads "
        "it: vrteach check --rules FILE"
    )
    return dataclasses.replace(finding, hint=f"{finding.hint}; {note}" if finding.hint else note)


@paused()  # the forms, rules and findings form no cycles: see vrteach.lang.collector
def check_sources(
    inputs: Sequence[CheckInput | tuple[str, str]], layouts: Sequence[Layout] = ()
) -> Report:
    """Check sources given as :class:`CheckInput` or ``(name, text)`` pairs, in load order.

    A message that a part's layout attribute answers (``(bore 22)``) is no
    unknown message when a part of that class in ``layouts``, or in a
    ``deflayout`` among the sources, has the attribute.
    """
    items = [CheckInput(*i) if isinstance(i, tuple) else i for i in inputs]
    findings: list[Finding] = []
    forms: list[Form] = []
    for item in items:
        try:
            if item.text is None:
                forms += read_file(item.name)
            else:
                forms += read(item.text, item.name)
        except ReadError as exc:
            findings.append(Finding.from_error(exc))
    every = list(layouts)
    for form in forms:
        if is_layout_form(form):
            try:
                every.append(layout_from_form(form))
            except LayoutError as exc:
                findings.append(Finding.from_error(exc))
    ruleset, compile_findings = compile_collecting(forms, [i.name for i in items])
    findings += compile_findings
    if ruleset is not None:
        findings += check_ruleset(ruleset, layout_attributes(every, ruleset.classes))
    shown = {i.name for i in items if i.report}
    kept = [f for f in findings if _concerns(f, shown)]
    return Report.of(kept, [i.name for i in items if i.report])


def _concerns(finding: Finding, shown: set[str]) -> bool:
    """Report a finding located in a reported file, or one whose context reaches one."""
    spans = [finding.span, *(s for _, s in finding.context)]
    files = {s.file for s in spans if s is not None}
    return not files or bool(files & shown)


def compile_collecting(
    forms: Sequence[Form], sources: Sequence[str] = ()
) -> tuple[Ruleset | None, list[Finding]]:
    """Compile ``forms``, leaving out each form the compiler rejects; the ruleset and why.

    The compiler stops at its first error; the checker reports it, drops
    the top-level form it is in and compiles again, so one bad rule does not
    hide the problems of the others. ``None`` when an error is in no form.
    """
    remaining = list(forms)
    findings: list[Finding] = []
    skipped: set[int] = set()

    def skip(form: List, exc: UserError) -> bool:
        # A rule whose error lies inside it is left out in the same pass: what
        # compiling again without it would do, without compiling all again
        # (which made a file with many bad rules quadratic).
        if not _inside(form, exc.span):
            return False
        findings.append(Finding.from_error(exc))
        findings.extend(Finding.from_error(r) for r in exc.related)
        skipped.add(id(form))
        return True

    while True:
        try:
            return compile_forms(remaining, sources=sources, skip=skip), findings
        except UserError as exc:
            findings.append(Finding.from_error(exc))
            findings += [Finding.from_error(r) for r in exc.related]  # the same rule's others
            culprit = _enclosing(remaining, exc.span)
            if culprit is None:
                return None, findings
            remaining = [f for f in remaining if f is not culprit and id(f) not in skipped]
            skipped.clear()


def _inside(form: Form, span: Span | None) -> bool:
    """Whether ``span`` lies in the top-level ``form`` (the one :func:`_enclosing` finds)."""
    s = form.span
    return (
        span is not None
        and s is not None
        and s.source is span.source
        and s.start <= span.start < s.end
    )


def load_ruleset_counting(*sources: Source) -> Ruleset:
    """:func:`~vrteach.rules.load_ruleset`, whose error also says how many more there are.

    The compiler stops at its first error; for a command line that is one
    fix-and-rerun per mistake. When the files hold more compile errors, the
    first one's hint says how many and that ``vrteach check`` lists them all.
    """
    names, forms = read_sources(sources)
    return compile_counting(forms, names)


def compile_counting(forms: Sequence[Form], names: Sequence[str]) -> Ruleset:
    """:func:`load_ruleset_counting` of forms already read (``names``: their sources)."""
    try:
        return compile_forms(forms, sources=names)
    except UserError as exc:
        _, findings = compile_collecting(forms, names)
        more = sum(1 for f in findings if f.severity is ERROR) - 1 - len(exc.related)
        if more > 0:
            note = (
                f"{more} more compile error{'s' if more != 1 else ''} in these files; "
                "vrteach check lists every problem"
            )
            exc.hint = f"{exc.hint}; {note}" if exc.hint else note
        raise


def _enclosing(forms: Sequence[Form], span: Span | None) -> Form | None:
    if span is None:
        return None
    for form in forms:
        s = form.span
        if s is not None and s.source is span.source and s.start <= span.start < s.end:
            return form
    return None


def check_ruleset(
    ruleset: Ruleset, attributes: Mapping[str, frozenset[str]] | None = None
) -> list[Finding]:
    """Every semantic finding about a compiled ruleset, in no particular order.

    ``attributes`` maps a class key to the layout attributes some part of that
    class has (see :func:`layout_attributes`): messages those answer are known.
    """
    attrs = attributes if attributes is not None else {}
    facts = _ClassFacts(ruleset.classes, attrs)
    findings: list[Finding] = []
    findings += _heads(ruleset)
    for rule in ruleset.rules:
        findings += _rule_variables(rule, ruleset.classes, attrs, facts)
    for cdef in ruleset.class_defs:
        findings += _method_variables(cdef.name, cdef.methods, ruleset.classes, attrs, facts)
    for fn in ruleset.functions:
        context = ((f"function {fn.name}", fn.span),)
        walker = _Walker(ruleset.classes, {}, context, fn.params, attrs, facts)
        for form in fn.body:
            walker.walk(form, [set(fn.params)])
        findings += walker.findings
    findings += _class_words(ruleset)
    findings += _replacements(ruleset)
    findings += _shadowed(ruleset)
    findings += _cycles(ruleset)
    return findings


def layout_attributes(
    layouts: Iterable[Layout], classes: ClassRegistry
) -> dict[str, frozenset[str]]:
    """Per class key, the attribute names of the layouts' parts of that class.

    A part's class is the class named by its kind, or ``part`` when there is
    none (as :meth:`World.from_layout` decides).
    """
    found: dict[str, set[str]] = {}
    for layout in layouts:
        for spec in layout.parts:
            cls = classes.get(spec.kind) or classes.get("part") or classes.get("object")
            if cls is not None and spec.attrs:
                found.setdefault(cls.key, set()).update(k for k, _ in spec.attrs)
    return {k: frozenset(v) for k, v in found.items()}


# --- heads -----------------------------------------------------------------------------


def _rule_context(rule: Rule) -> tuple[tuple[str, Span | None], ...]:
    return ((f"rule {rule.name}", rule.span),)


_Groups = dict[frozenset[str], list[Rule]]


class _RuleIndex:
    """The rules of each head grouped by what :func:`_fits` refuses at once, for
    :func:`_heads`: the class a pattern's first element names (a part of an unrelated
    class never fits it) and the literal words of the pattern (each must stand in a
    command that holds only words and parts). Without it a ruleset of many families, each
    with its own rules for the same verbs, tried every family's rules for every command:
    quadratic in the families. The candidates are a superset of the rules that may match,
    so the findings are the same.
    """

    def __init__(self, rs: Ruleset) -> None:
        self._rs = rs
        self._heads: dict[str, tuple[_Groups, dict[str, _Groups], _Groups]] = {}
        below: dict[str, set[str]] = {}
        for name in rs.classes.names():
            for a in rs.classes[name].ancestors:
                below.setdefault(a, set()).add(name)
        self._below = below

    def candidates(self, template: tpl.Template, parts: Mapping[str, str]) -> list[Rule]:
        """The rules of the template's head that :func:`could_match` may accept."""
        rules = self._rs.rules_for(template.key)
        if len(rules) < 8:
            return list(rules)
        generic, by_class, unknown = self._head(template.key, rules)
        words: frozenset[str] | None = frozenset()
        for kind, payload in template.args:
            if kind == tpl.CONST:
                if isinstance(payload, Symbol) and words is not None:
                    words = words | {payload.key}
            elif kind == tpl.VAR and payload[0] in parts:  # type: ignore[index]
                continue  # a part: never a literal word
            elif kind != tpl.NEST:
                words = None  # a value unknown now may be any word
        first = self._first_classes(template.args[0] if template.args else None, parts)
        groups: list[_Groups] = [generic]
        if first is None:
            groups += [unknown, *by_class.values()]
        else:
            related, unknown_too = first
            if unknown_too:
                groups.append(unknown)
            groups += [by_class[c] for c in sorted(related) if c in by_class]
        out: list[Rule] = []
        for group in groups:
            for lits, members in group.items():
                if words is None or lits <= words:
                    out.extend(members)
        return out

    def _first_classes(
        self, arg: tuple[int, object] | None, parts: Mapping[str, str]
    ) -> tuple[set[str], bool] | None:
        """The classes a pattern's first part element may name to fit ``arg`` (the
        command's first argument), and whether a class unknown to the ruleset may; ``None``
        when any may (as :func:`_fits` decides)."""
        if arg is None:
            return None
        kind, payload = arg
        if kind == tpl.VAR:  # a part of a known class fits a part of a related one
            held = parts.get(payload[0])  # type: ignore[index]
            cls = None if held is None else self._rs.classes.get(held)
            if cls is None:
                return None
            return set(cls.ancestors) | self._below.get(cls.key, set()), True
        if kind == tpl.CONST and isinstance(payload, Symbol):  # a kind word: its class or above
            cls = self._rs.classes.get(payload.key)
            return None if cls is None else (set(cls.ancestors), False)
        return None

    def _head(
        self, head: str, rules: Sequence[Rule]
    ) -> tuple[_Groups, dict[str, _Groups], _Groups]:
        known = self._heads.get(head)
        if known is None:
            generic: _Groups = {}
            by_class: dict[str, _Groups] = {}
            unknown: _Groups = {}
            for r in rules:
                els = r.pattern.elements
                lits = frozenset(str(e.value) for e in els if e.op == LIT)
                if els and els[0].op == PART:
                    c = str(els[0].value)
                    group = (
                        unknown if self._rs.classes.get(c) is None else by_class.setdefault(c, {})
                    )
                else:
                    group = generic
                group.setdefault(lits, []).append(r)
            known = self._heads[head] = (generic, by_class, unknown)
        return known


def _heads(rs: Ruleset) -> Iterator[Finding]:
    known = rs.heads()
    index = _RuleIndex(rs)
    for rule in rs.rules:
        parts: dict[str, str] | None = None
        for t in rule.into:
            if t.primitive is not None:
                yield from _primitive_args(rule, t)
                continue
            rules = rs.rules_for(t.key)
            if parts is None:
                parts = _part_variables(rule)
            if not rules:
                close = difflib.get_close_matches(t.key, known, n=1)
                hint = (
                    f"did you mean '{close[0]}'?"
                    if close
                    else "define a rule whose pattern starts with it, or declare it with "
                    "defprimitive (check together with the file that does)"
                )
                yield Finding(
                    "check/unexpandable-head",
                    ERROR,
                    f"nothing expands '{t.head.name}': no rule rewrites it and no primitive "
                    "declares it",
                    t.head.span,
                    hint,
                    _rule_context(rule),
                )
                continue
            if not any(
                could_match(r.pattern, t, rs.classes, parts) for r in index.candidates(t, parts)
            ):
                shown = "; ".join(_pattern_text(r) for r in rules[:3])
                more = f" (and {len(rules) - 3} more)" if len(rules) > 3 else ""
                yield Finding(
                    "check/no-matching-rule",
                    ERROR,
                    f"no rule for '{t.head.name}' can match this command",
                    t.span,
                    f"the patterns are {shown}{more}",
                    _rule_context(rule),
                )


def _pattern_text(rule: Rule) -> str:
    span = rule.pattern.span
    text = span.text() if span is not None else rule.pattern.head
    return f"{' '.join(text.split())} in rule {rule.name}"


def _primitive_args(rule: Rule, t: tpl.Template) -> Iterator[Finding]:
    """Check a primitive whose arguments are all constants against its declaration."""
    if t.primitive is None:
        return
    values = _constant_values(t.args)
    try:
        if values is None:
            t.primitive.check_first(_first_values(t.args))
        else:
            t.primitive.build(values)
    except ArgProblem as problem:
        yield Finding(
            "check/primitive-args",
            ERROR,
            problem.message,
            t.span,
            f"{t.primitive.name} takes "
            + (", ".join(p.describe() for p in t.primitive.params) or "no arguments"),
            _rule_context(rule),
        )


def _constant_values(args: tuple[tuple[int, object], ...]) -> list[Value] | None:
    """A primitive's argument values when the template fixes them (nested lists of
    constants spliced in, as the engine does: ``(SP (+ 1 2))`` gives SP three values);
    ``None`` when a variable, a send or a segment leaves them open."""
    out: list[Value] = []
    for kind, payload in args:
        if kind == tpl.CONST:
            out.append(payload)  # type: ignore[arg-type]
        elif kind == tpl.NEST:
            nested = _nested_constant(payload)  # type: ignore[arg-type]
            if nested is None:
                return None
            out.extend(nested)
        else:
            return None
    return out


def _first_values(args: tuple[tuple[int, object], ...]) -> list[Value]:
    """The argument values a primitive's template fixes before the first open one."""
    out: list[Value] = []
    for kind, payload in args:
        if kind == tpl.CONST:
            out.append(payload)  # type: ignore[arg-type]
        elif kind == tpl.NEST and (nested := _nested_constant(payload)) is not None:  # type: ignore[arg-type]
            out.extend(nested)
        else:
            break
    return out


def _nested_constant(args: tuple[tuple[int, object], ...]) -> tuple[Value, ...] | None:
    out: list[Value] = []
    for kind, payload in args:
        if kind == tpl.CONST:
            out.append(payload)  # type: ignore[arg-type]
        elif kind == tpl.NEST:
            nested = _nested_constant(payload)  # type: ignore[arg-type]
            if nested is None:
                return None
            out.append(nested)
        else:
            return None
    return tuple(out)


def could_match(
    pattern: Pattern,
    template: tpl.Template,
    classes: ClassRegistry,
    parts: Mapping[str, str] | None = None,
) -> bool:
    """Whether some instance of ``template`` may match ``pattern`` (``False`` only when it cannot).

    Values unknown before the rule fires (variables, sends, spliced
    segments) may be anything; literal words, numbers and nested lists must
    fit, and the number of elements must too. ``parts`` maps the variables
    known to hold a part (of that class or a subclass) to the class's key:
    such a value is one element, and no word, number or list.
    """
    if pattern.head != template.key:
        return False
    return _fits(pattern.elements, 0, template.args, 0, classes, parts or {})


def _part_variables(rule: Rule) -> dict[str, str]:
    """The rule's variables that hold a part when its ``into`` is instantiated: bound by a
    class word of the pattern and not assigned again in ``where``."""
    found = _part_classes(rule.pattern.elements)
    if found:
        stack: list[Form] = list(rule.where)
        while stack:
            form = stack.pop()
            if type(form) is List:
                if form.head_key == "setq":
                    for target in form.items[1::2]:
                        if type(target) in (Var, Symbol):
                            found.pop(target.name if type(target) is Var else target.key, None)  # type: ignore[union-attr]
                stack.extend(form.items)
            elif type(form) is Send:
                stack.extend((form.receiver, *form.args))
    return found


def _may_be_word(arg: tuple[int, object], parts: Mapping[str, str]) -> bool:
    """Whether a template argument may be a symbol (the colour of ``kind colour``)."""
    kind, payload = arg
    if kind == tpl.CONST:
        return isinstance(payload, Symbol)
    if kind == tpl.VAR:
        return payload[0] not in parts  # type: ignore[index]
    return kind != tpl.NEST


def _fits(
    els: tuple[Element, ...],
    i: int,
    args: tuple[tuple[int, object], ...],
    j: int,
    classes: ClassRegistry,
    parts: Mapping[str, str],
) -> bool:
    # A search over (element, argument) positions, each visited once: without
    # recursion over the elements, and linear, not exponential, in the segments.
    todo = [(i, j)]
    seen = {(i, j)}
    count = len(args)

    def reach(state: tuple[int, int]) -> None:
        if state not in seen and state[1] <= count:
            seen.add(state)
            todo.append(state)

    while todo:
        i, j = todo.pop()
        if j < count and args[j][0] == tpl.SEG:
            return True  # a spliced segment may be any number of anything
        if i == len(els):
            if j == count:
                return True
            continue
        e = els[i]
        if e.op in (SEG, SEG_SAME):
            for k in range(j, count + 1):
                reach((i + 1, k))
            continue
        if j == count:
            continue
        kind, payload = args[j]
        if e.op in (PART, PART_SAME):
            # A part reference is a part object (one value) or kind colour (two symbols).
            if kind == tpl.NEST or (kind == tpl.CONST and not isinstance(payload, Symbol)):
                continue
            if kind == tpl.CONST and isinstance(payload, Symbol):
                cls = classes.get(payload.key)
                if cls is not None and not cls.is_a(str(e.value)):
                    continue
            held = parts.get(payload[0]) if kind == tpl.VAR else None  # type: ignore[index]
            if held is not None:
                # A part of class ``held`` or below: of the pattern's class when one of the
                # two classes is the other's.
                have, want = classes.get(held), classes.get(str(e.value))
                if have is None or want is None or have.is_a(want.key) or want.is_a(have.key):
                    reach((i + 1, j + 1))
                continue
            reach((i + 1, j + 1))
            if j + 1 < count and _may_be_word(args[j + 1], parts):
                reach((i + 1, j + 2))
            continue
        if _fits_one(e, kind, payload, classes, parts):
            reach((i + 1, j + 1))
    return False


def _fits_one(
    e: Element, kind: int, payload: object, classes: ClassRegistry, parts: Mapping[str, str]
) -> bool:
    if e.op in (VAR, SAME):
        return True
    if kind == tpl.VAR:
        return e.op not in (LIT, VAL, SUB) or payload[0] not in parts  # type: ignore[index]
    if kind == tpl.SEND:
        return True
    if e.op == LIT:
        return kind == tpl.CONST and isinstance(payload, Symbol) and payload.key == e.value
    if e.op == VAL:
        if kind != tpl.CONST or isinstance(payload, Symbol):
            return False
        return values_equal(payload, e.value)  # type: ignore[arg-type]
    if e.op == SUB:
        if kind != tpl.NEST or not isinstance(e.value, Pattern):
            return False
        return _fits(e.value.elements, 0, payload, 0, classes, parts)  # type: ignore[arg-type]
    return True


# --- variables, functions and messages ------------------------------------------------


def _part_classes(elements: Iterable[Element]) -> dict[str, str]:
    """Pattern variables bound to parts, with the class word that binds them."""
    out: dict[str, str] = {}
    for e in elements:
        if e.op == PART and e.var is not None:
            out[e.var] = str(e.value)
        elif e.op == SUB and isinstance(e.value, Pattern):
            out.update(_part_classes(e.value.elements))
    return out


class _ClassFacts:
    """What the walkers of one check ask of the classes again and again, each found once.

    In a large ruleset a rule's ``part ?B`` stands for every class, and each
    send to ``?B`` would scan them all; here a class's subclasses, and which
    of a receiver's classes answer a message with which argument counts, are
    computed once per class and message.
    """

    def __init__(self, classes: ClassRegistry, attributes: Mapping[str, frozenset[str]]) -> None:
        self.classes = classes
        self.attributes = attributes
        self._subclasses: dict[str, list[PartClass]] = {}
        self._children: dict[str, list[PartClass]] | None = None
        self._order: dict[str, int] = {}
        # Keyed by the id of a candidates list this cache made (and keeps alive).
        self._answering: dict[tuple[int, str], tuple[list[PartClass], list[PartClass]]] = {}
        self._arities: dict[tuple[int, str], tuple[list[PartClass], set[int] | None]] = {}

    def subclasses(self, name: str) -> list[PartClass]:
        """:meth:`ClassRegistry.subclasses` (the same list), without scanning every class."""
        key = name.lower()
        found = self._subclasses.get(key)
        if found is not None:
            return found
        if self._children is None:
            self._children = {}
            for number, cls in enumerate(self.classes.classes.values()):
                self._order[cls.key] = number
                if cls.parent is not None:
                    self._children.setdefault(cls.parent.key, []).append(cls)
        found = []
        top = self.classes.classes.get(key)
        todo = [top] if top is not None else []
        while todo:
            cls = todo.pop()
            found.append(cls)
            todo.extend(self._children.get(cls.key, ()))
        found.sort(key=lambda c: self._order[c.key])
        self._subclasses[key] = found
        return found

    def answering(self, candidates: list[PartClass], key: str) -> list[PartClass]:
        """The candidates that answer message ``key`` (a method, a slot or an attribute)."""
        memo = self._answering.get((id(candidates), key))
        if memo is not None and memo[0] is candidates:
            return memo[1]
        attrs = self.attributes
        answering = [
            c for c in candidates if key in c.messages or key in attrs.get(c.key, frozenset())
        ]
        self._answering[(id(candidates), key)] = (candidates, answering)
        return answering

    def arities(self, answering: list[PartClass], key: str) -> set[int] | None:
        """The argument counts the answering classes take for ``key``; ``None``: any."""
        memo = self._arities.get((id(answering), key))
        if memo is not None and memo[0] is answering:
            return memo[1]
        found: set[int] = set()
        arities: set[int] | None = found
        for cls in answering:
            method = cls.methods.get(key)
            if method is None:
                found.add(0)  # a slot
            elif method.arity is None:
                arities = None  # takes any number
                break
            else:
                found.add(method.arity)
        self._arities[(id(answering), key)] = (answering, arities)
        return arities


class _Walker:
    """Walks expressions with the scopes the evaluator would have, collecting findings."""

    def __init__(
        self,
        classes: ClassRegistry,
        receivers: dict[str, list[PartClass]],
        context: tuple[tuple[str, Span | None], ...],
        hint_names: Sequence[str],
        attributes: Mapping[str, frozenset[str]],
        facts: _ClassFacts | None = None,
    ) -> None:
        self.facts = facts if facts is not None else _ClassFacts(classes, attributes)
        self.classes = classes
        self.receivers = receivers
        self.attributes = attributes
        self.context = context
        self.hint_names = list(hint_names)
        self.findings: list[Finding] = []
        self.reported: set[str] = set()
        self.functions = set(classes.functions.names())
        self.defuns = user_functions(classes.functions)
        self._covered: set[int] = set()  # ids of calls evaluated with an enclosing one
        self.constants = {k: c.value for k, c in classes.functions.constants.items()}
        self.scopes: list[set[str]] = []  # the scopes of the form being walked

    def free(self, symbol: Symbol) -> bool:
        """Whether ``symbol`` names no variable here: its value is a constant or itself."""
        key = symbol.key
        return not any(key in scope for scope in self.scopes)

    def constant_value(self, form: Form) -> tuple[bool, Value]:
        """``(True, value)`` when ``form``'s value is known now (a literal, a symbol naming no
        variable, a constant call that answers); else ``(False, None)``."""
        kind = type(form)
        if kind in (Int, Float, Str, Bool):
            return True, form.value  # type: ignore[union-attr]
        if kind is Nil:
            return True, None
        if kind is Symbol:
            if not self.free(form):  # type: ignore[arg-type]
                return False, None
            return True, self.constants.get(form.key, form)  # type: ignore[union-attr,arg-type]
        if kind is List and _constant_expression(form, self.defuns, self.free):
            try:
                value = Evaluator(Limits(max_steps=10_000), registry=self.classes.functions).eval(
                    form, Environment()
                )
            except UserError:
                return False, None  # reported where the call is walked
            return True, value
        return False, None

    def always_fails(self, message: str, span: Span | None, hint: str | None = None) -> None:
        """Report what must fail whenever it is evaluated."""
        self.findings.append(
            Finding(
                "check/constant-error",
                ERROR,
                f"this always fails: {message}",
                span,
                hint,
                self.context,
            )
        )

    def use(self, form: Var | SegVar, scopes: list[set[str]]) -> None:
        name = form.name
        if any(name in s for s in scopes) or name in self.reported:
            return
        self.reported.add(name)
        prefix = "$?" if type(form) is SegVar else "?"
        known = sorted({n for s in scopes for n in s} | set(self.hint_names))
        close = [n for n in known if n.lower() == name.lower()] or difflib.get_close_matches(
            name, known, n=1
        )
        hint = (
            f"did you mean {prefix}{close[0]}? (variables are case-sensitive)"
            if close
            else f"bind {prefix}{name} in the pattern, or with setq in the where clause"
        )
        self.findings.append(
            Finding(
                "check/unbound-variable",
                ERROR,
                f"{prefix}{name} is used but never bound",
                form.span,
                hint,
                self.context,
            )
        )

    def walk(self, form: Form, scopes: list[set[str]]) -> None:
        self.scopes = scopes
        if isinstance(form, (Var, SegVar)):
            self.use(form, scopes)
        elif isinstance(form, Send):
            self.send(form, scopes)
        elif isinstance(form, List):
            self.call(form, scopes)

    def walk_data(self, form: Form, scopes: list[set[str]], *, calls: bool = False) -> None:
        """Walk a command template: its lists are data, only sends are evaluated (and,
        with ``calls``, a list headed by a ``defun`` at any depth: ``into`` calls it)."""
        if isinstance(form, List):
            if calls and form.items and _is_defun_call(form, self):
                self.walk(form, scopes)
                return
            for item in form.items:
                self.walk_data(item, scopes, calls=calls)
        else:
            self.walk(form, scopes)

    def call(self, form: List, scopes: list[set[str]]) -> None:
        self.scopes = scopes
        items = form.items
        if not items:
            return
        head = items[0]
        key = head.key if isinstance(head, Symbol) else None
        if key == "setq":
            for k in range(1, len(items), 2):
                if k + 1 < len(items):
                    self.walk(items[k + 1], scopes)
                self.bind(items[k], scopes, assign=True)
            return
        if key == "let" and len(items) >= 2 and type(items[1]) is List:
            scope: set[str] = set()
            inner = [*scopes, scope]
            for binding in items[1].items:
                if type(binding) is List and len(binding.items) == 2:
                    self.walk(binding.items[1], inner)
                    self.bind(binding.items[0], inner, assign=False)
            for body in items[2:]:
                self.walk(body, inner)
            return
        if key == "cond":
            for clause in items[1:]:
                if type(clause) is List:
                    for x in clause.items:
                        self.walk(x, scopes)
                else:
                    self.walk(clause, scopes)
            return
        if isinstance(head, Symbol) and not self.shape(form, head.key):
            pass  # the call has the wrong number of arguments: said once, not evaluated
        elif isinstance(head, Symbol) and head.key not in self.functions:
            key = head.key
            close = difflib.get_close_matches(key, sorted(self.functions), n=1)
            self.findings.append(
                Finding(
                    "check/unknown-function",
                    ERROR,
                    f"'{head.name}' is not a special form, builtin or function",
                    head.span,
                    f"did you mean '{close[0]}'?" if close else "see docs/language.md",
                    self.context,
                )
            )
        elif isinstance(head, Symbol) and (
            head.key in CORE.builtins
            or (head.key in self.defuns and self.defun_arity(form, self.defuns[head.key]))
        ):
            self.constant_call(form)
        for item in items if key is None else items[1:]:
            self.walk(item, scopes)

    def shape(self, form: List, key: str) -> bool:
        """A call of a core builtin or special form: its argument count, and the types of
        its arguments known now (``False``: the count is wrong, said here)."""
        builtin = CORE.builtins.get(key)
        known: Builtin | Special | None = builtin or CORE.specials.get(key)
        if known is None:
            return True
        count = len(form.items) - 1
        if count < known.min_args or count > known.max_count:
            if id(form) in self._covered or _constant_expression(form, self.defuns, self.free):
                return True  # evaluated as a whole (constant_call): its failure is said there
            self.findings.append(
                Finding(
                    "check/function-arity",
                    ERROR,
                    f"'{known.name}' takes {arity_text(known.min_args, known.max_args)}, "
                    f"got {count}",
                    form.span,
                    f"write {known.syntax}",
                    self.context,
                )
            )
            return False
        if builtin is None or builtin.unchecked:
            return True
        for index, arg in enumerate(form.items[1:]):
            declared = builtin.types[index] if index < len(builtin.types) else builtin.rest
            if declared is None or isinstance(arg, List):  # a constant call: evaluated below
                continue
            ok, value = self.constant_value(arg)
            if ok and type(value) not in declared.types:
                self._covered.add(id(form))  # said here: not evaluated again
                self.always_fails(
                    f"'{builtin.name}': argument {index + 1} must be {declared.name}, "
                    f"not {describe(value)}",
                    arg.span,
                    f"write {builtin.syntax}",
                )
                break
        return True

    def defun_arity(self, form: List, fn: Special) -> bool:
        """A call of a ``defun`` function with the wrong number of arguments (``False``)."""
        count = len(form.items) - 1
        if count != fn.min_args:
            self.findings.append(
                Finding(
                    "check/function-arity",
                    ERROR,
                    f"function {fn.name} takes {fn.min_args} argument"
                    f"{'s' if fn.min_args != 1 else ''}, not {count}",
                    form.span,
                    f"write {fn.syntax}",
                    self.context,
                )
            )
            return False
        return True

    def constant_call(self, form: List) -> None:
        """A builtin or ``defun`` call whose arguments are all known (literals, or such
        calls) is evaluated here, so that what must fail at run time (an arity, a type, a
        domain: ``(sqrt 1 2)``, ``(+ 1 "a")``, ``(nth (list 1 2) 5)``) is reported now.
        A function is pure: on constants it answers, or fails, the same every time."""
        if id(form) in self._covered or not _constant_expression(form, self.defuns, self.free):
            return
        # The calls inside are evaluated with this one: their failure is reported once.
        stack: list[Form] = [form]
        while stack:
            sub = stack.pop()
            if type(sub) is List:
                self._covered.add(id(sub))
                stack.extend(sub.items)
        try:
            Evaluator(Limits(max_steps=10_000), registry=self.classes.functions).eval(
                form, Environment()
            )
        except UserError as exc:
            if exc.code in ("eval/too-many-steps", "eval/too-deep", "eval/overflow"):
                return
            context = self.context
            span = exc.span
            if not _inside(form, span):  # in a function's body: shown there, reported here
                context = (("the function body that fails", span), *context)
                span = form.span
            self.findings.append(
                Finding(
                    "check/constant-error",
                    ERROR,
                    f"this always fails: {exc.message}",
                    span,
                    exc.hint,
                    context,
                )
            )

    def bind(self, target: Form, scopes: list[set[str]], *, assign: bool) -> None:
        if type(target) is Var:
            name = target.name
        elif type(target) is Symbol:
            name = target.key
        else:
            return
        if assign:
            # setq assigns in the nearest scope that binds the name, else the current one.
            for scope in reversed(scopes):
                if name in scope:
                    return
        scopes[-1].add(name)
        self.receivers.pop(name, None)  # rebound: no longer known to be a part of a class

    def send(self, form: Send, scopes: list[set[str]]) -> None:
        self.walk(form.receiver, scopes)
        for arg in form.args:
            self.walk(arg, scopes)
        message = form.message
        if type(message) is not Symbol:
            self.walk(message, scopes)
            self.always_fails(
                f"the message of a send must be a symbol, not {describe_form_value(message)}",
                message.span,
                "write [receiver message argument…], e.g. [?A position-get]",
            )
            return
        receiver = form.receiver
        self.scopes = scopes
        ok, value = self.constant_value(receiver)
        if ok and not is_receiver(value):
            self.always_fails(
                f"{describe(value)} does not understand '{message.name}': it answers no messages",
                receiver.span,
                "only parts and other objects answer messages; is the receiver the variable "
                "you meant?",
            )
            return
        if type(receiver) is Var:
            who = f"?{receiver.name}"
            candidates = self.receivers.get(receiver.name)
        elif type(receiver) is Symbol and receiver.key in ("self", "super"):
            who = receiver.key
            candidates = self.receivers.get(who)
        else:
            return
        if not candidates:
            return
        key = message.key
        attrs = self.attributes
        answering = self.facts.answering(candidates, key)
        if not answering:
            names = ", ".join(c.name for c in candidates)
            known = sorted(
                set().union(*(c.messages | attrs.get(c.key, frozenset()) for c in candidates))
            )
            close = difflib.get_close_matches(key, known, n=1)
            hint = (
                f"did you mean '{close[0]}'?"
                if close
                else f"define the method (or a slot) in class {candidates[0].name}; if a "
                "layout attribute answers it, name the layout with --world"
            )
            self.findings.append(
                Finding(
                    "check/unknown-message",
                    ERROR,
                    (
                        f"{who} is a {names}, which does not answer '{message.name}'"
                        if len(candidates) == 1
                        else f"{who} is a {candidates[0].name} or a subclass ({names}); none "
                        f"of them answers '{message.name}'"
                    ),
                    message.span,
                    hint,
                    self.context,
                )
            )
        elif len(answering) < len(candidates):
            missing = ", ".join(c.name for c in candidates if c not in answering)
            self.findings.append(
                Finding(
                    "check/partial-message",
                    WARNING,
                    f"'{message.name}' is answered by "
                    f"{', '.join(c.name for c in answering)} but not by {missing}, "
                    f"which {who} can also be",
                    message.span,
                    f"define '{key}' in class {candidates[0].name}, or narrow the pattern's "
                    "class word",
                    self.context,
                )
            )
        if answering:
            self.arity(form, key, answering)

    def arity(self, form: Send, key: str, answering: list[PartClass]) -> None:
        """Report a send whose argument count fits no answering class's method."""
        arities = self.facts.arities(answering, key)
        if arities is None:
            return
        given = len(form.args)
        if given in arities:
            return
        want = " or ".join(str(a) for a in sorted(arities))
        self.findings.append(
            Finding(
                "check/message-arity",
                ERROR,
                f"'{key}' takes {want} argument{'s' if want != '1' else ''}, this send gives "
                f"{given}",
                form.span,
                f"see its definition in class {answering[0].name}",
                self.context,
            )
        )


def _constant_expression(
    form: Form, defuns: Mapping[str, Special], free: Callable[[Symbol], bool]
) -> bool:
    """Whether ``form`` is a literal, a symbol that is ``free`` (no variable: its value is a
    constant or itself), or a call on such of a core builtin (not ``error``) or of a
    ``defun`` with the number of arguments it takes."""
    kind = type(form)
    if kind in (Int, Float, Str, Bool, Nil):
        return True
    if kind is Symbol:
        return free(form)  # type: ignore[arg-type]
    if kind is not List:
        return False
    items = form.items  # type: ignore[union-attr]
    if not items or type(items[0]) is not Symbol:
        return False
    key = items[0].key
    fn = defuns.get(key)
    if fn is not None:
        if len(items) - 1 != fn.min_args:
            return False
    elif key not in CORE.builtins or key == "error":
        return False
    return all(_constant_expression(item, defuns, free) for item in items[1:])


def _rule_variables(
    rule: Rule,
    classes: ClassRegistry,
    attributes: Mapping[str, frozenset[str]],
    facts: _ClassFacts | None = None,
) -> list[Finding]:
    facts = facts if facts is not None else _ClassFacts(classes, attributes)
    receivers = {
        var: facts.subclasses(cls) for var, cls in _part_classes(rule.pattern.elements).items()
    }
    top = set(rule.pattern.variables)
    walker = _Walker(
        classes, receivers, _rule_context(rule), rule.pattern.variables, attributes, facts
    )
    scopes = [top]
    for expr in rule.where:
        walker.walk(expr, scopes)
    for t in rule.into:
        for item in t.form.items[1:]:
            walker.walk_data(item, scopes, calls=True)
    if rule.mode_expr is not None:
        for bounds in rule.mode_expr.ranges:
            for bound in (bounds.low, bounds.high):
                walker.walk(bound, scopes)
                walker.scopes = scopes
                ok, value = walker.constant_value(bound)
                if ok and (type(value) not in (int, float) or not math.isfinite(value)):  # type: ignore[arg-type]
                    walker.always_fails(
                        f"a bound of the {bounds.axis} mode range is {describe(value)}, "
                        "not a finite number",
                        bound.span,
                        "a mode bound is a finite number of N (forces) or N·m (torques)",
                    )
    for effect in rule.effects:
        walker.walk_data(effect.form, scopes)
    return walker.findings


def _is_defun_call(form: List, walker: _Walker) -> bool:
    head = form.items[0]
    return isinstance(head, Symbol) and head.key in walker.defuns


def _method_variables(
    class_name: str,
    methods: Sequence[object],
    classes: ClassRegistry,
    attributes: Mapping[str, frozenset[str]],
    facts: _ClassFacts | None = None,
) -> list[Finding]:
    facts = facts if facts is not None else _ClassFacts(classes, attributes)
    findings: list[Finding] = []
    cls = classes.get(class_name)
    if cls is None:
        return findings
    for method in methods:
        params = tuple(getattr(method, "params", ()))
        body = tuple(getattr(method, "body", ()))
        span = getattr(method, "span", None)
        receivers: dict[str, list[PartClass]] = {"self": facts.subclasses(cls.name)}
        if cls.parent is not None:
            receivers["super"] = [cls.parent]
        context = ((f"method {getattr(method, 'name', '?')} of class {cls.name}", span),)
        walker = _Walker(classes, receivers, context, params, attributes, facts)
        scopes = [{"self", "super", *params}]
        for form in body:
            walker.walk(form, scopes)
        findings += walker.findings
    return findings


# --- replacements ------------------------------------------------------------------------


def _replacements(rs: Ruleset) -> Iterator[Finding]:
    """Which rule of a name wins, and why (a rule that declared ``(replaces)``)."""
    for new, old in rs.replaced:
        yield Finding(
            "check/replaced-rule",
            INFO,
            f"rule {new.name} here replaces the rule {old.name} at {old.location}: "
            "it declares (replaces), whatever the order of the files",
            new.clause_spans.get("replaces") or new.span,
            context=(("the replaced rule", old.span), *_rule_context(new)),
        )
    for cls, added, was in rs.extended:
        yield Finding(
            "check/extended-class",
            INFO,
            f"extend-class {cls} here replaces its {added.kind} {added.name} defined at "
            f"{was.location()}",
            added.span,
            context=(("the replaced definition", was.span),),
        )


# --- class words -------------------------------------------------------------------------


def _class_words(rs: Ruleset) -> Iterator[Finding]:
    """A literal word before a variable that looks like a misspelt class word (``pol ?A``)."""
    names = [c.key for c in rs.classes.classes.values()]
    close: dict[str, list[str]] = {}  # per word: a large ruleset repeats its few words
    for rule in rs.rules:
        yield from _literal_before_var(rule, rule.pattern.elements, names, close)


def _literal_before_var(
    rule: Rule, elements: Sequence[Element], names: list[str], memo: dict[str, list[str]]
) -> Iterator[Finding]:
    for e in elements:
        if e.op == SUB and isinstance(e.value, Pattern):
            yield from _literal_before_var(rule, e.value.elements, names, memo)
    for e, nxt in itertools.pairwise(elements):
        if e.op != LIT or nxt.op not in (VAR, SAME):
            continue
        word = str(e.value)
        close = memo.get(word)
        if close is None:
            close = memo[word] = difflib.get_close_matches(word, names, n=1, cutoff=0.75)
        if close:
            yield Finding(
                "check/not-a-class-word",
                WARNING,
                f"'{e.value}' is not a part class, so it matches only the word {e.value} and "
                f"?{nxt.var} binds the next word, not a part",
                e.span,
                f"did you mean the class '{close[0]}'?",
                _rule_context(rule),
            )


# --- shadowed rules ----------------------------------------------------------------------


def _unconditional(rule: Rule) -> bool:
    """No guard can make the rule fail to apply (assignments are assumed to succeed)."""
    return all(type(e) is List and e.head_key == "setq" for e in rule.where)


def _shadowed(rs: Ruleset, tests: list[int] | None = None) -> Iterator[Finding]:
    """Shadowed and overlapping rules; ``tests`` (one number) counts the pairs tested.

    Only the earlier unconditional rules that :mod:`vrteach.rules.check_pairs`
    finds able to pass are tested, in order: the same findings as testing
    every earlier rule, in time near-linear in a head's rules.
    """
    for head in sorted(rs.index):
        rules = rs.index[head]
        covers = CoverIndex(rs.classes)
        overlaps = OverlapIndex(rs.classes)
        for k, later in enumerate(rules):
            for j in covers.candidates(later.pattern):
                earlier = rules[j]
                if tests is not None:
                    tests[0] += 1
                if subsumes(earlier.pattern, later.pattern, rs.classes):
                    yield Finding(
                        "check/shadowed-rule",
                        WARNING,
                        f"rule {later.name} can never be chosen: rule {earlier.name} is tried "
                        "first and matches every command it matches",
                        later.pattern.span,
                        "make this pattern more specific, give the other rule a where guard, "
                        "or delete one of them (rules are tried most specific first, then in "
                        "file order)",
                        (
                            (f"rule {later.name}", later.span),
                            (f"rule {earlier.name}, which shadows it", earlier.pattern.span),
                        ),
                    )
                    break
            else:
                found = [rules[j] for j in overlaps.candidates(later.pattern)]
                if tests is not None:
                    tests[0] += len(found)
                yield from _overlaps(found, later, rs.classes)
            if _unconditional(later):
                covers.add(k, later.pattern)
                overlaps.add(k, later.pattern)


def _overlaps(
    earlier_rules: Sequence[Rule], later: Rule, classes: ClassRegistry
) -> Iterator[Finding]:
    """Rules of equal specificity that both match some command: file order alone decides."""
    for earlier in earlier_rules:
        if (
            earlier.pattern.specificity == later.pattern.specificity
            and _unconditional(earlier)
            and not subsumes(later.pattern, earlier.pattern, classes)
            and _may_overlap(earlier.pattern.elements, later.pattern.elements, classes)
        ):
            yield Finding(
                "check/overlapping-rules",
                WARNING,
                f"rules {earlier.name} and {later.name} are equally specific and can both match "
                f"the same command; {earlier.name} wins because it comes first",
                later.pattern.span,
                "if that is the intent, make it visible: give one of them a more specific "
                "pattern or a where guard",
                (
                    (f"rule {later.name}", later.span),
                    (
                        f"rule {earlier.name}, chosen for the commands both match",
                        earlier.pattern.span,
                    ),
                ),
            )
            return


def _may_overlap(a: Sequence[Element], b: Sequence[Element], classes: ClassRegistry) -> bool:
    """Whether two simple patterns can match one command (``False`` whenever unsure).

    Only patterns without segments, sub-lists and repeated variables are
    compared, element by element, and only when their part references stand
    at the same places (a reference may be one word or two).
    """
    plain = (LIT, VAL, VAR, PART)
    if len(a) != len(b) or not all(e.op in plain for e in (*a, *b)):
        return False
    for x, y in zip(a, b, strict=True):
        if (x.op == PART) != (y.op == PART):
            return False
        if x.op == PART:
            cx, cy = classes.get(str(x.value)), classes.get(str(y.value))
            if cx is None or cy is None or not (cx.is_a(cy.key) or cy.is_a(cx.key)):
                return False
        elif x.op != VAR and y.op != VAR and not _same_literal(x, y):
            return False
    return True


def _same_literal(x: Element, y: Element) -> bool:
    if x.op != y.op:
        return False
    if x.op == LIT:
        return x.value == y.value
    return values_equal(x.value, y.value)  # type: ignore[arg-type]


# --- cycles --------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Edge:
    rule: Rule
    template: tpl.Template
    target: str


def _edges(rs: Ruleset) -> dict[str, list[_Edge]]:
    graph: dict[str, list[_Edge]] = {}
    for rule in rs.rules:
        out = graph.setdefault(rule.head, [])
        for t in rule.into:
            if t.primitive is None and t.key in rs.index:
                out.append(_Edge(rule, t, t.key))
    return graph


def _components(graph: dict[str, list[_Edge]]) -> list[list[str]]:
    """Strongly connected components (Tarjan), iteratively, in a deterministic order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work: list[tuple[str, int]] = [(root, 0)]
        while work:
            node, pos = work.pop()
            if pos == 0:
                index[node] = low[node] = counter
                counter += 1
                stack.append(node)
                on_stack.add(node)
            edges = graph.get(node, [])
            if pos < len(edges):
                work.append((node, pos + 1))
                nxt = edges[pos].target
                if nxt not in index:
                    work.append((nxt, 0))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            if low[node] == index[node]:
                comp: list[str] = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    comp.append(top)
                    if top == node:
                        break
                out.append(comp)
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
    return out


def _cycle_path(start: str, members: set[str], graph: dict[str, list[_Edge]]) -> list[_Edge]:
    """The shortest cycle through ``start`` inside its component (edges in rule order)."""
    previous: dict[str, _Edge] = {}
    frontier = [start]
    seen = {start}
    while frontier:
        nxt: list[str] = []
        for node in frontier:
            for edge in graph.get(node, []):
                if edge.target not in members:
                    continue
                if edge.target == start:
                    path = [edge]
                    while node != start:
                        back = previous[node]
                        path.append(back)
                        node = back.rule.head
                    return path[::-1]
                if edge.target not in seen:
                    seen.add(edge.target)
                    previous[edge.target] = edge
                    nxt.append(edge.target)
        frontier = nxt
    return []


def _fixed(elements: Iterable[Element]) -> int:
    """How many elements a pattern has besides its segments."""
    return sum(1 for e in elements if e.op not in (SEG, SEG_SAME))


def _forever(edge: _Edge, following: Rule, rs: Ruleset) -> bool:
    """Whether this step of a cycle always happens: nothing can stop it or choose another way.

    It may stop when the rule has a guard, when it recurses on a shorter
    segment (fewer fixed elements in the command it produces than in its
    pattern), when the next rule may not match the command, or when a rule
    tried before the next one may match it instead (a base case).
    """
    rule, template = edge.rule, edge.template
    if not _unconditional(rule):
        return False
    elements = rule.pattern.elements
    if any(e.op in (SEG, SEG_SAME) for e in elements):
        fixed_args = sum(1 for kind, _ in template.args if kind != tpl.SEG)
        if fixed_args < _fixed(elements):
            return False
    if not could_match(following.pattern, template, rs.classes):
        return False
    rivals = rs.rules_for(following.head)
    earlier = rivals[: rivals.index(following)]
    return not any(could_match(r.pattern, template, rs.classes) for r in earlier)


def _cycles(rs: Ruleset) -> Iterator[Finding]:
    graph = _edges(rs)
    first_rule = {head: min(r.index for r in rules) for head, rules in rs.index.items()}
    for comp in _components(graph):
        members = set(comp)
        start = min(comp, key=lambda h: first_rule.get(h, 0))
        if len(comp) == 1 and not any(e.target == start for e in graph.get(start, [])):
            continue
        path = _cycle_path(start, members, graph)
        if not path:
            continue
        heads = [path[0].rule.head, *(e.target for e in path)]
        certain = all(
            _forever(edge, path[(k + 1) % len(path)].rule, rs) for k, edge in enumerate(path)
        )
        arrow = " → ".join(heads)
        context = tuple(
            (f"rule {e.rule.name} ({e.rule.head} → {e.target})", e.template.span) for e in path
        )
        if certain:
            yield Finding(
                "check/cycle",
                ERROR,
                f"rewriting cycle: {arrow}; a command that enters it never reaches primitives",
                path[0].template.span,
                "break the cycle: rewrite one of these commands into primitives, or guard the "
                "recursion with a where clause",
                context,
            )
        else:
            yield Finding(
                "check/recursion",
                WARNING,
                f"recursive rules: {arrow}; expansion ends only if a guard or a shrinking "
                "segment stops it",
                path[0].template.span,
                "make sure a base rule matches before the recursion runs away (the engine "
                "reports a cycle at run time if it does)",
                context,
            )
