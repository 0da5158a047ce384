"""The rewriting engine: task-level commands to RV-M1 primitives over a world.

:meth:`Engine.expand` interprets commands in order. Each command is
rewritten depth-first, left to right: the first rule (in choice order, see
:meth:`~vrteach.rules.compiler.Rule.sort_key`) whose pattern matches and
whose ``where`` expressions are all true replaces it by its ``into``
commands; a command whose head is a declared primitive becomes a
:class:`~vrteach.rules.program.Primitive`. A rule's ``effect`` changes the
world after its children are expanded, so command *i* sees the world left
by commands *0…i-1*.

Bounds (:class:`ExpansionLimits`, per task-level command): nesting depth,
rule firings and primitives produced. A command that comes back to itself is
reported as a cycle with its path instead of hitting the depth bound.
"""

from __future__ import annotations

import difflib
import weakref
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from itertools import islice
from operator import itemgetter
from typing import Any

from vrteach.lang.collector import paused
from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Environment, Evaluator, Limits
from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, Str, Symbol
from vrteach.lang.printer import to_text
from vrteach.lang.reader import read
from vrteach.lang.span import Span
from vrteach.lang.values import Value
from vrteach.rules import rulecode
from vrteach.rules.compiler import Rule, Ruleset
from vrteach.rules.derivation import Derivation
from vrteach.rules.errors import ExpansionLimitError, NoRuleError, PrimitiveError, RuleError
from vrteach.rules.fastpath import Fallback, compile_where
from vrteach.rules.leafprogram import LeafProgram, compile_leaf
from vrteach.rules.modes import MODE_KEY, ModeExpr
from vrteach.rules.patterns import PART, VAR, bind_items, items_text
from vrteach.rules.primitives import ArgProblem, PrimitiveSpec, rounded
from vrteach.rules.program import Arg, Mode, Primitive, Program
from vrteach.rules.rulecode import RuleCode, compile_leaf_rule
from vrteach.rules.templates import Template
from vrteach.world.parts import Part
from vrteach.world.state import World

__all__ = ["Engine", "Expansion", "ExpansionLimits", "command_items"]

Command = Form | str | tuple[Value, ...]


@dataclass(frozen=True)
class ExpansionLimits:
    """Bounds per task-level command, and the evaluator's limits for ``where`` clauses."""

    max_depth: int = 64
    max_steps: int = 10_000
    max_output: int = 10_000
    eval: Limits = field(default_factory=Limits)

    def __post_init__(self) -> None:
        for name in ("max_depth", "max_steps", "max_output"):
            value = getattr(self, name)
            if type(value) is not int or value < 1:
                raise RuleError(
                    f"ExpansionLimits.{name} must be a positive integer, not {value!r}",
                    code="rule/bad-limit",
                )
        if self.max_depth > MAX_EXPANSION_DEPTH:
            raise RuleError(
                f"ExpansionLimits.max_depth may be at most {MAX_EXPANSION_DEPTH}, "
                f"not {self.max_depth}",
                code="rule/bad-limit",
                hint="a deeper expansion would run out of Python's own stack first "
                "(each level is a few Python calls, and where clauses nest below it)",
            )


MAX_EXPANSION_DEPTH = 100
"""The largest :attr:`ExpansionLimits.max_depth` allowed."""


# Internal records, materialised lazily (an object per firing costs more than the firing).
# The program is a list of primitives as rules made them (see Made). A node is a list
# [items, rule, bindings, source, parent, start, sub-node…]: ``start`` is where its
# primitives begin in the program, and each step of the rule's ``into`` adds one child,
# a sub-node or the next made primitive; only sub-nodes are kept in the node (one list
# per firing, as small as it can be). A step is a sub-node exactly when the next sub-node
# starts where the step's primitive would be: a made primitive takes its place before
# any later sub-node starts. What a primitive does not hold itself is its node's: the
# mode it inherits (the rule's own replaces it), the task-level command's number (the
# root's place), and for a leaf rule's firing of one primitive — a made holding its
# parts, remembered in the first part's memory and shared by every firing of the leaf on
# those parts until the world changes — the child command's head and source (the parent
# rule's step). A primitive without variables has one made per rule.
ITEMS, RULE, BINDINGS, SOURCE, PARENT, START, SUBS = range(7)
_TOP = (Symbol("<top>"),)
Node = list[Any]
# A rule as a command's candidate: (matcher, where closure, where clause, firing).
Candidate = tuple[Any, Any, Any, Any]
# A leaf rule fired in place: (first variable, second variable, closure, rule, its mode
# (_INHERIT: none of its own), (primitive, span) per step, the one step's primitive and
# span (or None), number of steps, its ClassTable: the key in a part's memory, its
# LeafProgram's firing (see Engine._program_firing) or None).
LeafEntry = tuple[Any, ...]
ClassEntry = tuple[tuple[Candidate, ...], "LeafEntry | None"]


class ClassTable(dict[Any, ClassEntry]):
    """A child head's candidates by the classes of its parts (one class, or a pair).

    Hashable by identity: it also keys, in a part's memory, what the head's
    leaf rule computed for that part (see :meth:`Engine._fire_leaf`), so that
    a remembered firing needs no class look-up at all.
    """

    __slots__ = ()
    # object's own (C) hash: a Python-level __hash__ would run at every memory look-up.
    __hash__ = object.__hash__  # type: ignore[assignment]

    def __eq__(self, other: object) -> bool:
        return self is other


_MISSING: Any = object()
# A primitive as a rule made it, a tuple: (primitive, checked arguments, rule (None: the
# command itself), primitive's span, its command line, the rule's mode (_INHERIT: none of
# its own)), and for a leaf rule's firing (…, first part, second part or _MISSING, bindings).
Made = tuple[Any, ...]
F_SPEC, F_ARGS, F_RULE, F_SPAN, F_LINE, F_MODE, F_X, F_Y, F_BINDINGS = range(9)
_LINE = itemgetter(F_LINE)
_INHERIT: Any = object()
"""A rule without a mode clause: its primitives take the mode of the rule above."""


class Expansion:
    """The result of :meth:`Engine.expand`: the program, one derivation per command, the world.

    ``program`` and ``derivations`` are built on first use; :meth:`lines`
    formats the commands directly (the fast way to get the program text).
    """

    def __init__(
        self, made: list[Made], roots: list[Node], world: World, firings: int, first: int = 1
    ) -> None:
        self._made = made
        self._roots = roots
        self._first = first
        self.world = world
        self.firings = firings
        self._program: Program | None = None
        self._derivations: list[Derivation] | None = None

    @property
    def program(self) -> Program:
        """The primitives in order (floats rounded to each primitive's resolution)."""
        if self._program is None:
            primitives: list[Primitive] = []
            for number, root in enumerate(self._roots, start=self._first):
                _primitives(root, None, number, self._made, primitives)
            self._program = Program(tuple(primitives))
        return self._program

    @property
    def derivations(self) -> list[Derivation]:
        """One derivation tree per task-level command."""
        if self._derivations is None:
            prims = iter(self.program.primitives)
            self._derivations = [_derivation(n, None, self._made, prims)[0] for n in self._roots]
        return self._derivations

    def lines(self) -> list[str]:
        """The command text of every primitive (``MP 1.0,2.0,3.0,-90.0,0.0``), without modes."""
        # Each made primitive's line is formatted when it is made, once for every entry
        # (and later expansion) sharing it: it depends on nothing else.
        return list(map(_LINE, self._made))

    def __len__(self) -> int:
        return len(self._made)

    def explain(self) -> str:
        """Every derivation tree as text."""
        return "".join(d.to_text() for d in self.derivations)

    def to_json(self) -> dict[str, Any]:
        """Program, derivations and final world as JSON-ready mappings."""
        return {
            "format": "vrteach-expansion/1",
            "program": self.program.to_json(),
            "derivations": [d.to_json() for d in self.derivations],
            "world": self.world.to_json(),
            "firings": self.firings,
        }


# Plan steps: (kind, a, table, (b, c, template, span)), by kind:
#   PRIM   a = primitive, table = its Made when its arguments are constant (checked once,
#          the line formatted once), b = fused argument closure
#   ONE    a = the variable of a (head ?X) child, b = head, c = head key
#   TWO    a = the two variables of a (head ?X ?Y) child, b = head, c = head key
#   ANY    c = head key (the template instantiates the child)
# A ONE or TWO step's ``table`` (a ClassTable) is the child head's candidates by the
# classes of its part arguments, one table per head and number of parts, shared by every
# step with that head and filled on first use. What a firing reads of a step when all
# goes as usual comes first; the rest is in one tuple (fewer names to unpack each step).
ONE, TWO, PRIM, ANY, MODE = range(5)
# MODE (first, for a rule whose mode has expression bounds) a = its ModeExpr: evaluated
# into the node's bindings (MODE_KEY); it makes no child.

Step = tuple[int, Any, Any, tuple[Any, Any, Template, "Span | None"]]


def _plan(rule: Rule, classes: dict[tuple[str, int], ClassTable]) -> tuple[Step, ...]:
    """The steps of a rule's firing: its mode's, if evaluated, then one per ``into`` command."""
    steps = tuple(_step(t, classes, rule) for t in rule.into)
    if rule.mode_expr is None:
        return steps
    mode: Any = (None, None, None, rule.mode_expr.span)
    return ((MODE, rule.mode_expr, None, mode), *steps)


def _step(template: Template, classes: dict[tuple[str, int], ClassTable], rule: Rule) -> Step:
    """One child of a rule as the engine runs it.

    A primitive command without variables has the same checked arguments at
    every firing, so they are checked (and its line formatted) once here (a
    problem is left for the firing to report).
    """
    spec = template.primitive
    span = template.span
    if spec is None:
        key = template.key
        if template.constant is None and template.single is not None:
            table = classes.setdefault((key, 1), ClassTable())
            return (ONE, template.single, table, (template.head, key, template, span))
        if template.constant is None and template.pair is not None:
            table = classes.setdefault((key, 2), ClassTable())
            return (TWO, template.pair, table, (template.head, key, template, span))
        return (ANY, None, None, (None, key, template, span))
    made: Made | None = None
    if template.constant is not None:
        try:
            args: tuple[Arg, ...] = spec.check(list(template.constant[1:]))
        except ArgProblem:
            pass
        else:
            made = (spec, args, rule, span, spec.line(args), _INHERIT)
    return (PRIM, spec, made, (template.fast_args(), None, template, span))


def _primitives(
    node: Node, mode: Mode | None, number: int, made: list[Made], out: list[Primitive]
) -> int:
    """Add the primitives below ``node`` to ``out``; where they end in the program.

    ``mode`` is the one ``node`` inherits. Per step of its rule: a sub-node when the
    next one starts here, else the next made primitive (see Node).
    """
    rule: Rule | None = node[RULE]
    if rule is not None and rule.has_mode:
        mode = rule.mode if rule.mode_expr is None else node[BINDINGS][MODE_KEY]
    subs = islice(node, SUBS, None)
    sub: Node | None = next(subs, None)
    position: int = node[START]
    for _ in range(len(rule.into) if rule is not None else 1):
        if sub is not None and sub[START] == position:
            position = _primitives(sub, mode, number, made, out)
            sub = next(subs, None)
        else:
            out.append(_materialise(made[position], mode, number))
            position += 1
    return position


def _materialise(made: Made, mode: Mode | None, number: int) -> Primitive:
    spec, args, rule, span = made[:4]
    if made[F_MODE] is not _INHERIT:  # the rule's own mode, else the one it inherits
        mode = made[F_MODE]
    origin = f"{number}:{rule.name if rule is not None else spec.name}"
    return Primitive(spec.name, rounded(spec.resolution, args), mode, origin, span)


def _derivation(
    node: Node, parent: Derivation | None, made: list[Made], prims: Iterator[Primitive]
) -> tuple[Derivation, int]:
    """The derivation of ``node`` and where its primitives end (the walk of _primitives)."""
    rule: Rule | None = node[RULE]
    bindings = node[BINDINGS]
    if rule is not None and rule.mode_expr is not None:
        bindings = {k: v for k, v in bindings.items() if k != MODE_KEY}
    out = Derivation(node[ITEMS], rule, bindings, parent, node[SOURCE])
    children = out.children
    subs = islice(node, SUBS, None)
    sub: Node | None = next(subs, None)
    position: int = node[START]
    for step in range(len(rule.into) if rule is not None else 1):
        if sub is not None and sub[START] == position:
            child, position = _derivation(sub, out, made, prims)
            children.append(child)
            sub = next(subs, None)
            continue
        one = made[position]
        position += 1
        if len(one) > F_BINDINGS:  # a leaf rule's firing: the head and source are the step's
            template = rule.into[step]  # type: ignore[union-attr]
            x, y = one[F_X], one[F_Y]
            items = (template.head, x) if y is _MISSING else (template.head, x, y)
            # The bindings are shared by the firings that share the made: each gets a copy
            # (or, from a leaf program, the bindings its binder makes of the parts and args).
            bound = one[F_BINDINGS]
            bindings = dict(bound) if type(bound) is dict else bound(x, y, one[F_ARGS])
            leaf = Derivation(items, one[F_RULE], bindings, out, template.span)
            leaf.children.append(next(prims))
            children.append(leaf)
        else:
            children.append(next(prims))
    return out, position


def command_items(
    command: Command, name: str = "<command>"
) -> tuple[tuple[Value, ...], Span | None]:
    """A command (form, text or items) as items, head first, and its span."""
    if type(command) is List and command.items and type(command.items[0]) is Symbol:
        return _form_items(command), command.span  # the usual case, checked first
    if isinstance(command, tuple):
        return command, None
    if isinstance(command, str):
        forms = read(command, name)
        if len(forms) != 1:
            raise RuleError(f"expected one command, got {len(forms)}", code="rule/bad-command")
        command = forms[0]
    if type(command) is not List or not command.items or type(command.items[0]) is not Symbol:
        raise RuleError(
            "a command is a list whose head is a symbol, e.g. (pick_up peg green)",
            command.span,
            code="rule/bad-command",
        )
    return _form_items(command), command.span


def _form_items(form: List) -> tuple[Value, ...]:
    items = form.items
    if form.words:  # only words (the usual command): items are values
        return items  # type: ignore[return-value]
    out: list[Value] = []
    for item in form.items:
        kind = type(item)
        if kind is Symbol or kind is Str:
            out.append(item if kind is Symbol else item.value)  # type: ignore[union-attr,arg-type]
        elif kind is Int or kind is Float or kind is Bool:
            out.append(item.value)  # type: ignore[union-attr]
        elif kind is Nil:
            out.append(None)
        elif kind is List:
            out.append(_form_items(item))  # type: ignore[arg-type]
        else:
            raise RuleError(
                f"a command holds symbols, numbers, strings and lists, not {to_text(item)}",
                item.span,
                code="rule/bad-command",
                hint="variables and sends belong in rules, not in commands",
            )
    return tuple(out)


class Engine:
    """Expands task-level commands with a :class:`Ruleset`; reusable, not thread-safe."""

    @paused()  # the tables built here form no cycles (a large ruleset's: see collector)
    def __init__(self, ruleset: Ruleset, limits: ExpansionLimits | None = None) -> None:
        self.ruleset = ruleset
        self.limits = limits if limits is not None else ExpansionLimits()
        self.evaluator = Evaluator(self.limits.eval, registry=ruleset.classes.functions)
        # Per head, in choice order: (min length, max length, matcher, the where clause as
        # one closure, the where clause, firing, matcher of words only), firing being (rule,
        # steps, has mode, mode, name, effects, number of steps): everything a firing reads,
        # looked up once here.
        classes: dict[tuple[str, int], ClassTable] = {}
        self._index: dict[str, tuple[tuple[Any, ...], ...]] = {
            head: tuple(
                (
                    r.pattern.min_len,
                    r.pattern.max_len,
                    r.pattern.matcher,
                    compile_where(r.where) if r.where else None,
                    tuple(zip(r.where, r.fast_where, strict=True)),
                    (
                        r,
                        _plan(r, classes),
                        r.has_mode,
                        r.mode,
                        r.name,
                        r.effects,
                        len(r.into),
                    ),
                    r.pattern.word_matcher,
                )
                for r in rules
            )
            for head, rules in ruleset.index.items()
        }
        # The candidates a command can match, found once per shape: by head and length,
        # and (for children naming parts by object) by the classes of those parts.
        self._by_length: dict[tuple[str, int], tuple[Candidate, ...]] = {}
        # The same, by a command's head as written (no lower-casing per command); and for
        # commands of words only, with the matchers that read words without checking them.
        self._by_head: dict[tuple[str, int], tuple[str, tuple[Candidate, ...]]] = {}
        self._by_words: dict[tuple[str, int], tuple[str, tuple[Candidate, ...]]] = {}
        self._by_class = classes
        self._programs: dict[int, LeafProgram | None] = {}
        # Leaf rules' firings as generated code (rulecode), per rule and variable names.
        self._compile_rules = rulecode.enabled()
        # Shared by the engines of one ruleset (which keeps the rules the keys name), and made
        # here, so that compiling is part of building an engine, not of its first expansion.
        self._codes: dict[tuple[int, tuple[str, ...]], RuleCode | None] = _CODES.setdefault(
            ruleset, {}
        )
        if self._compile_rules:
            for entries in self._index.values():
                for _, _, _, where_fast, where, firing, _ in entries:
                    self._precompile(firing[0], firing[1], where_fast, where, firing[5])
        self._matched: dict[int, Any] = {}  # by rule: its in-place firing for children matched
        self._matchable: dict[int, bool] = {}  # by candidates (kept in _by_length): any code?
        self._primitives = ruleset.primitives
        self._max_depth = self.limits.max_depth
        self._max_steps = self.limits.max_steps
        self._max_output = self.limits.max_output
        self._world: World | None = None
        self._out: list[Made] = []
        self._limit_out = 0

    # --- public --------------------------------------------------------------------

    def expand(
        self, commands: Iterable[Command], world: World, *, in_place: bool = False
    ) -> Expansion:
        """Expand ``commands`` in order over a copy of ``world`` (``in_place``: ``world``)."""
        return self._run(commands, world if in_place else world.copy(), 1)

    def expand_one(self, command: Command, world: World, number: int = 1) -> Expansion:
        """Expand one command, changing ``world`` in place."""
        return self._run((command,), world, number)

    def _run(self, commands: Iterable[Command], world: World, first: int) -> Expansion:
        evaluator = self.evaluator
        # A run inside another (a Python method expanding with this engine) leaves the
        # outer run's state as it found it.
        outer = (self._world, self._out, self._limit_out, evaluator.steps, evaluator.depth)
        try:
            return self._run_commands(commands, world, first)
        finally:
            self._world, self._out, self._limit_out, evaluator.steps, evaluator.depth = outer

    def _run_commands(self, commands: Iterable[Command], world: World, first: int) -> Expansion:
        self._world = world
        out: list[Made] = []
        self._out = out
        firings = 0
        by_head = self._by_head
        by_words = self._by_words
        evaluator = self.evaluator
        max_output = self._max_output
        # The parent of every top node: they are its sub-nodes for the time of the run, and
        # keep it as their parent (a node without a rule, where walks up the tree end). One
        # per run, so that a run inside another (a Python method expanding) keeps its own.
        holder: Node = [_TOP, None, {}, None, None, 0]
        # The records live until the expansion is dropped; letting the cyclic
        # collector walk them again and again would cost more than the rewriting.
        with paused():
            try:
                for command in commands:
                    if type(command) is List and command.words:
                        items: tuple[Value, ...] = command.items  # type: ignore[assignment]
                        span = command.span  # the usual command: only words, its items are values
                        table = by_words
                    else:
                        items, span = command_items(command)
                        table = by_words if all(type(x) is Symbol for x in items) else by_head
                    self._limit_out = len(out) + max_output
                    evaluator.steps = evaluator.depth = 0  # Evaluator.reset, per command
                    found = table.get((items[0].name, len(items)))  # type: ignore[union-attr]
                    if found is None:
                        found = self._head_candidates(items[0].name, len(items), table)  # type: ignore[union-attr]
                    firings += self._expand(items, found[1], found[0], 0, None, holder, span, 0)
                roots = holder[SUBS:]
            except RecursionError:
                raise self._out_of_stack(holder) from None
            finally:
                del holder[SUBS:]  # no cycle of roots and holder for the collector to find
        return Expansion(out, roots, world, firings, first)

    def _head_candidates(
        self, name: str, n: int, table: dict[tuple[str, int], tuple[str, tuple[Candidate, ...]]]
    ) -> tuple[str, tuple[Candidate, ...]]:
        """A command head as written, lower-cased, and its candidates for ``n`` items.

        ``table`` is :attr:`_by_words` (the command is words only) or :attr:`_by_head`.
        """
        key = name.lower()
        if table is self._by_words:
            cands = self._length_candidates(key, n, words=True)
        else:
            cands = self._by_length.get((key, n)) or self._length_candidates(key, n)
        found = table[(name, n)] = (key, cands)
        return found

    # --- candidates ------------------------------------------------------------------

    def _length_candidates(self, key: str, n: int, words: bool = False) -> tuple[Candidate, ...]:
        """The rules of ``key`` whose patterns admit ``n`` items, in choice order.

        ``words``: with the matchers for commands of words only (not kept by length).
        """
        found = tuple(
            (word_match if words else match, where_fast, where, firing)
            for low, high, match, where_fast, where, firing, word_match in self._index.get(key, ())
            if low <= n <= high
        )
        if not words:
            self._by_length[(key, n)] = found
        return found

    def _class_candidates(self, key: str, kinds: tuple[Any, ...], table: ClassTable) -> ClassEntry:
        """The rules of ``key`` that can match a command of parts of these classes.

        A pattern of class words and variables only (``(descend_place part ?P
        part ?Q)``) matches such a command exactly when every class word is an
        ancestor of its part's class: decided here once, so the firing binds
        without matching. Other patterns keep their matcher.

        The entry is ``(candidates, leaf)``; ``leaf`` is set when the first
        candidate binds without matching and produces only primitives: the
        parent then fires it in place (see :func:`_leaf`).
        """
        n = len(kinds) + 1
        found: list[Candidate] = []
        first_names: tuple[str, ...] | None = None
        for (low, high, match, where_fast, where, firing, _), rule in zip(
            self._index.get(key, ()), self.ruleset.index.get(key, ()), strict=True
        ):
            if not low <= n <= high:
                continue
            names = rule.pattern.class_fit(kinds)
            if names is False:
                continue
            if not found:
                first_names = names if type(names) is tuple else None
            found.append(
                (bind_items(names) if type(names) is tuple else match, where_fast, where, firing)
            )
        leaf: LeafEntry | None = None
        if found and first_names is not None and len(first_names) <= 2:
            _, where_fast, where, firing = found[0]
            rule, plan, has_mode, mode, _, effects, _ = firing
            fire = _leaf(where_fast, where, plan) if not effects else None
            compiled_fire = False
            if fire is not None and self._compile_rules:
                code = self._rule_code(rule, plan, first_names)
                if code is not None:
                    fire, compiled_fire = code.fn, True
            if fire is not None:
                steps = tuple((spec, rest[3]) for _, spec, _, rest in plan)
                names = (*first_names, "")[:2]
                one = steps[0] if len(steps) == 1 else (None, None)
                own_mode = mode if has_mode else _INHERIT
                # Compiled, the firing is faster than the leaf program's (measured).
                program = (
                    self._program(rule, first_names)
                    if len(steps) == 1 and not compiled_fire
                    else None
                )
                firing_program = (
                    self._program_firing(
                        program, spec, rule, one[1], own_mode, table, len(first_names) == 2
                    )
                    if program is not None and (spec := one[0]) is not None
                    else None
                )
                leaf = (
                    names[0], names[1], fire, rule, own_mode, steps, *one, len(steps), table,
                    firing_program,
                )  # fmt: skip
        entry: ClassEntry = (tuple(found), leaf)
        table[kinds[0] if len(kinds) == 1 else kinds] = entry
        return entry

    def _precompile(
        self, rule: Rule, plan: tuple[Step, ...], where_fast: Any, where: Any, effects: Any
    ) -> None:
        """Compile a leaf rule's firing for the names the engine will ask it by."""
        if effects or _leaf(where_fast, where, plan) is None:
            return
        ops = rule.pattern.ops
        names = tuple(str(var) for op, _, var in ops if op in (PART, VAR))
        if len(names) == len(ops) and len(set(names)) == len(names) and len(names) <= 2:
            self._rule_code(rule, plan, names)  # fired in place by a parent (class_fit's names)
        self._rule_code(rule, plan, tuple(str(var) for op, _, var in ops if op == PART))

    def _rule_code(
        self, rule: Rule, plan: tuple[Step, ...], names: tuple[str, ...]
    ) -> RuleCode | None:
        """A leaf rule's firing compiled to Python source, once per rule and pattern names."""
        key = (id(rule), names)  # the ruleset, which the engine keeps, keeps the rule
        if key not in self._codes:
            self._codes[key] = compile_leaf_rule(rule.name, rule.where, plan, names)
        return self._codes[key]

    def _program(self, rule: Rule, names: tuple[str, ...]) -> LeafProgram | None:
        """The leaf program of a rule of one primitive, compiled once per rule."""
        # By identity: the ruleset, which the engine keeps, keeps the rule.
        if id(rule) not in self._programs:
            self._programs[id(rule)] = compile_leaf(rule.where, rule.into[0], names)
        return self._programs[id(rule)]

    def _program_firing(
        self,
        program: LeafProgram,
        spec: PrimitiveSpec,
        rule: Rule,
        span: Span | None,
        mode: Mode | None,
        key: ClassTable,
        two: bool,
    ) -> Callable[[Part, Any], Made | None]:
        """A leaf program's firing on parts ``x`` (and ``y``), made and remembered (see _fire_leaf).

        ``None`` when the program answers ``None``: the caller fires the rule the
        long way. The program reads remembered answers and asks only quiet
        ones: nothing it does changes the world or asks a volatile method, so
        its firing is remembered in ``x``'s memory, which is of this state.
        """
        evaluator = self.evaluator
        line = spec.liner(len(spec.params))

        def fire(x: Part, y: Any) -> Made | None:
            got = program(x, y, evaluator)
            if got is None:
                return None
            values, bound = got
            fired: Made = (spec, values, rule, span, line(values), mode, x, y, bound)
            memory: dict[object, Any] = x._cache
            if two:
                by_second = memory.get(key)
                if by_second is None:
                    by_second = memory[key] = {}
                by_second[y] = fired
                y._readers.append((x, memory, key))  # forgotten with y's answers
            else:
                memory[key] = fired
            return fired

        return fire

    # --- the rewriting loop --------------------------------------------------------

    def _expand(
        self,
        items: tuple[Value, ...],
        cands: tuple[Candidate, ...],
        key: str,
        depth: int,
        mode: Mode | None,
        parent: Node,
        source: Span | None,
        steps: int,
    ) -> int:
        """Rewrite ``items`` into a child of ``parent``; ``steps``: the command's firings so far.

        Answers the firings after this one's. The count is passed along, not kept
        on the engine, because a leaf firing adds one and that is most of them.
        """
        world = self._world
        for match, where_fast, where, firing in cands:
            bindings: dict[str, Value] | None = match(items, world)
            if bindings is None:
                continue
            if where_fast is not None:
                try:
                    value = where_fast(bindings, self.evaluator)
                except Fallback:
                    # Expression by expression, with the evaluator where needed.
                    if self._where(firing[0], where, bindings, items, parent, source) is None:
                        continue
                except UserError as exc:
                    raise self._where_error(exc, firing[0], items, parent, source) from None
                else:
                    if value is None or value is False:
                        continue
            elif where and self._where(firing[0], where, bindings, items, parent, source) is None:
                continue
            break
        else:
            spec = self._primitives.get(key)
            if spec is not None:
                if depth == 0:  # a task-level command that is a primitive: its own root
                    parent.append([items, None, {}, source, parent, len(self._out)])
                self._primitive(spec, items[1:], None, items, parent, source)
                return steps
            raise self._no_match(items, parent, source)
        chosen, plan, has_mode, rule_mode, name, effects, width = firing
        steps += 1
        max_steps = self._max_steps
        if steps > max_steps:
            raise self._limit("steps", items, parent, source)
        if depth >= self._max_depth:
            raise self._too_deep(items, chosen, parent, source)
        if has_mode:
            mode = rule_mode
        out = self._out
        start = len(out)
        node: Node = [items, chosen, bindings, source, parent, start]
        parent.append(node)
        limit = self._limit_out
        too_deep = depth + 1 >= self._max_depth  # a child here would be one too deep
        # Until anything else than a leaf firing of one primitive or a primitive comes (one
        # firing and one made primitive at most each), no bound can be reached before the
        # plan ends (``width``: the plan's length).
        safe = not too_deep and steps + width <= max_steps and start + width <= limit
        template: Template | None = None
        child: tuple[Value, ...]
        x: Any  # the step's part (checked to be one)
        y: Any  # its second part, or _MISSING
        evaluator = self.evaluator
        try:
            # The kinds in the order they are commonest: children of one part, of two, primitives.
            for kind, a, table, rest in plan:
                if kind == ONE:
                    # What the head's leaf rule computed for x, if remembered (see _fire_leaf;
                    # a part's memory holds only answers of the world's state: FORGOTTEN).
                    # Only the engine writes a ClassTable key, into a part's memory: a hit
                    # is a part. Anything else (unbound, not a part) is decided below.
                    try:
                        x = bindings[a]
                        fired: Any = x._cache.get(table)
                    except (KeyError, AttributeError):
                        x = fired = None
                elif kind == TWO:
                    try:
                        x = bindings[a[0]]
                        y = bindings[a[1]]
                    except KeyError:
                        x = y = None
                    if type(x) is not Part or type(y) is not Part:
                        safe = False
                        _, c, template, span = rest
                        child = template.instantiate(bindings, evaluator, name)
                        steps = self._expand_any(child, c, depth, mode, node, span, steps)
                        continue
                    fired = x._cache.get(table)
                    if fired is not None:
                        fired = fired.get(y)
                elif kind == PRIM:
                    made = table
                    if made is None:
                        fast, _, template, span = rest
                        if fast is None or (args := fast(bindings, evaluator)) is None:
                            args = a.check(template.primitive_values(bindings, evaluator, name))
                        made = (a, args, chosen, span, a.line(args), _INHERIT)
                    if not safe and len(out) >= limit:
                        raise self._limit("output", items, node, rest[3])
                    out.append(made)
                    continue
                else:
                    if kind == MODE:
                        # Kept with the bindings, where the node's walk finds it.
                        bindings[MODE_KEY] = self._mode(a, bindings, items, parent, source)  # type: ignore[assignment]
                        continue
                    safe = False
                    _, c, template, span = rest
                    child = template.instantiate(bindings, evaluator, name)
                    steps = self._expand_any(child, c, depth, mode, node, span, steps)
                    continue
                if fired is None:
                    if kind == ONE:
                        if type(x) is not Part:  # unbound or not a part: the template says why
                            safe = False
                            _, c, template, span = rest
                            child = template.instantiate(bindings, evaluator, name)
                            steps = self._expand_any(child, c, depth, mode, node, span, steps)
                            continue
                        y = _MISSING
                    head, c, template, span = rest
                    entry = table.get(x.cls if y is _MISSING else (x.cls, y.cls))
                    if entry is None:  # the first of these classes
                        kinds = (x.cls,) if y is _MISSING else (x.cls, y.cls)
                        entry = self._class_candidates(c, kinds, table)
                    leaf = entry[1]
                    if leaf is not None and steps < max_steps and not too_deep:
                        if leaf[8] != 1:
                            safe = False
                            if self._fire_many(leaf, head, x, y, node, span):
                                steps += 1
                                continue
                        else:
                            # Its program, if it has one, else (or if unusual) the closures.
                            program = leaf[10]
                            if program is not None:
                                fired = program(x, y)
                            if fired is None:
                                fired = self._fire_leaf(leaf, x, y)
                    if fired is None or (not safe and len(out) >= limit):
                        # Not a leaf, or not as usual, or a bound is near: the long way.
                        safe = False
                        child = (head, x) if y is _MISSING else (head, x, y)
                        steps = self._expand(child, entry[0], c, depth + 1, mode, node, span, steps)
                        continue
                elif not safe and (steps >= max_steps or len(out) >= limit or too_deep):
                    if kind == ONE:
                        y = _MISSING
                    head, c, template, span = rest
                    steps = self._expand_child(table, c, head, x, y, depth, mode, node, span, steps)
                    continue
                # A leaf rule's firing of one primitive (only primitives come of it), fired
                # here in place: its made primitive holds its parts (see Node).
                steps += 1
                out.append(fired)
        except ArgProblem as problem:
            spec = template.primitive  # type: ignore[union-attr]
            raise self._bad_primitive(problem, spec, chosen, node, template.span) from None  # type: ignore[arg-type,union-attr]
        except ExpansionLimitError:
            raise
        except UserError as exc:
            if exc.context or template is None or exc.code.startswith("rule/no-match"):
                raise
            raise self._in_rule(exc, node, template) from None
        if effects:
            for effect in effects:
                try:
                    effect.apply(world, bindings, name)
                except UserError as exc:
                    raise self._chain(exc, node) from None
        return steps

    def _fire_leaf(self, leaf: LeafEntry, x: Part, y: Any) -> Made | None:
        """Compute a leaf rule's firing of one primitive on parts ``x`` (and ``y``).

        ``None`` for anything unusual (the caller fires the rule the long way).
        The firing is remembered in ``x``'s memory, keyed by the child head's
        :class:`ClassTable` (and by ``y``), unless the world changed or a
        volatile method answered while it was computed: the where clause and
        the arguments are queries of the parts, as the sends they are made of,
        and the head and the parts' classes decide the rule.
        """
        names0, names1, fire, rule, mode, _, spec, span, _, key, _ = leaf
        local = {names0: x} if y is _MISSING else {names0: x, names1: y}
        world = x.world
        version = world.version
        volatile = world.volatile_answers
        values = fire(local, self.evaluator)
        if values is None:
            return None
        fired: Made = (spec, values, rule, span, spec.line(values), mode, x, y, local)
        if world.version != version or world.volatile_answers != volatile:
            return fired
        memory: dict[object, Any] = x._memory()
        if y is _MISSING:
            memory[key] = fired
        else:
            by_second = memory.get(key)
            if by_second is None:
                by_second = memory[key] = {}
            by_second[y] = fired
            y._readers.append((x, memory, key))  # forgotten with y's answers
        return fired

    def _fire_many(
        self, leaf: LeafEntry, head: Symbol, x: Part, y: Any, parent: Node, source: Span | None
    ) -> bool:
        """Fire a leaf rule of several primitives in place; ``False``: fire it the long way."""
        names0, names1, fire, rule, _, steps, _, _, width, _, _ = leaf
        out = self._out
        if len(out) + width > self._limit_out:
            return False
        local: dict[str, Value] = {names0: x} if y is _MISSING else {names0: x, names1: y}
        values = fire(local, self.evaluator)
        if values is None:
            return False
        child = (head, x) if y is _MISSING else (head, x, y)
        parent.append([child, rule, local, source, parent, len(out)])
        for (spec, span), args in zip(steps, values, strict=True):
            out.append((spec, args, rule, span, spec.line(args), _INHERIT))
        return True

    def _expand_child(
        self, table: ClassTable, key: str, head: Symbol, x: Part, y: Any, depth: int,
        mode: Mode | None, parent: Node, source: Span | None, steps: int,
    ) -> int:  # fmt: skip
        """Expand the child ``(head x [y])`` the long way, by its parts' classes."""
        entry = self._class_entry(table, key, x, y)
        child = (head, x) if y is _MISSING else (head, x, y)
        return self._expand(child, entry[0], key, depth + 1, mode, parent, source, steps)

    def _class_entry(self, table: ClassTable, key: str, x: Part, y: Any) -> ClassEntry:
        """The entry of ``table`` for the classes of ``x`` (and ``y``), found on first use."""
        entry = table.get(x.cls if y is _MISSING else (x.cls, y.cls))
        if entry is None:
            kinds = (x.cls,) if y is _MISSING else (x.cls, y.cls)
            entry = self._class_candidates(key, kinds, table)
        return entry

    def _expand_any(
        self,
        items: tuple[Value, ...],
        key: str,
        depth: int,
        mode: Mode | None,
        parent: Node,
        source: Span | None,
        steps: int,
    ) -> int:
        """Expand a child command whose candidates depend on its length only."""
        found = self._by_length.get((key, len(items)))
        if found is None:
            found = self._length_candidates(key, len(items))
        if steps + 1 < self._max_steps and depth + 2 < self._max_depth:
            fired = self._fire_matched(items, found, parent, source)
            if fired:
                return steps + 1
        return self._expand(items, found, key, depth + 1, mode, parent, source, steps)

    def _fire_matched(
        self, items: tuple[Value, ...], cands: tuple[Candidate, ...], parent: Node, source: Any
    ) -> bool:
        """Fire the leaf rule ``items`` match in place, as a parent fires one; else ``False``.

        A child made by instantiating a template (``(approach $?P)``) is matched as
        usual; when the rule matched is a leaf rule (see :func:`_leaf`), its firing
        is its compiled code (or its closures, interpreted), recorded as the long way
        records it (a node of its own, the command as matched). Anything else, or
        anything unusual, is left to the long way, which matches again and decides
        and reports as always (the same in both modes, so steps count alike).
        """
        some = self._matchable.get(id(cands))
        if some is None:  # whether any candidate is a leaf rule (else: no match twice)
            some = self._matchable[id(cands)] = any(
                self._matched_fire(f[0], f[1], f[5]) is not None for _, _, _, f in cands
            )
        if not some:
            return False
        world = self._world
        for match, _, _, firing in cands:
            bindings: dict[str, Value] | None = match(items, world)
            if bindings is None:
                continue
            rule, plan = firing[0], firing[1]
            fire = self._matched_fire(rule, plan, firing[5])
            if fire is None:
                return False
            out = self._out
            if len(out) + len(plan) > self._limit_out:
                return False
            values = fire(bindings, self.evaluator)
            if values is None:
                return False
            parent.append([items, rule, bindings, source, parent, len(out)])
            for (_, spec, _, rest), args in zip(
                plan, (values,) if len(plan) == 1 else values, strict=True
            ):
                out.append((spec, args, rule, rest[3], spec.line(args), _INHERIT))
            return True
        return False

    def _matched_fire(self, rule: Rule, plan: tuple[Step, ...], effects: Any) -> Any:
        """The in-place firing of a leaf rule for a matched child (``None``: not a leaf rule)."""
        known = self._matched.get(id(rule), _MISSING)
        if known is not _MISSING:
            return known
        fire = None
        if not effects:
            where = tuple(zip(rule.where, rule.fast_where, strict=True))
            fire = _leaf(compile_where(rule.where) if rule.where else None, where, plan)
        if fire is not None and self._compile_rules:
            # The code's parts are the pattern's part variables (bound to parts by matching).
            names = tuple(str(var) for op, _, var in rule.pattern.ops if op == PART)
            code = self._rule_code(rule, plan, names)
            if code is not None:
                fire = code.fn
        self._matched[id(rule)] = fire
        return fire

    def _bad_primitive(
        self,
        problem: ArgProblem,
        spec: PrimitiveSpec,
        rule: Rule | None,
        node: Node,
        span: Span | None,
    ) -> PrimitiveError:
        who = f"rule {rule.name}" if rule is not None else "the command"
        error = PrimitiveError(
            f"{who} produced an invalid {spec.name}: {problem.message}",
            span,
            code=problem.code,
            hint=f"{spec.name} takes "
            + (", ".join(p.describe() for p in spec.params) or "no arguments"),
        )
        self._chain(error, node)
        return error

    def _primitive(
        self,
        spec: PrimitiveSpec,
        values: Sequence[Value],
        rule: Rule | None,
        command: tuple[Value, ...],
        node: Node,
        span: Span | None,
    ) -> None:
        """Add the made primitive of a command that is itself a primitive to the program."""
        try:
            args = spec.check(values)
        except ArgProblem as problem:
            raise self._bad_primitive(problem, spec, rule, node, span) from None
        out = self._out
        if len(out) >= self._limit_out:
            raise self._limit("output", command, node, span)
        out.append((spec, args, rule, span, spec.line(args), _INHERIT))

    def _where(
        self,
        rule: Rule,
        where: tuple[tuple[Form, Any], ...],
        bindings: dict[str, Value],
        items: tuple[Value, ...],
        parent: Node,
        source: Span | None,
    ) -> dict[str, Value] | None:
        # The match made a fresh dict: the where clause may add to it.
        evaluator = self.evaluator
        try:
            for expr, fast in where:
                if fast is not None:
                    try:
                        value = fast(bindings, evaluator)
                    except Fallback:
                        value = self._evaluate(expr, bindings)
                else:
                    value = self._evaluate(expr, bindings)
                if value is None or value is False:
                    return None
        except UserError as exc:
            raise self._where_error(exc, rule, items, parent, source) from None
        return bindings

    def _mode(
        self,
        mode: ModeExpr,
        bindings: dict[str, Value],
        items: tuple[Value, ...],
        parent: Node,
        source: Span | None,
    ) -> Mode:
        """A firing's mode from its bindings; an error in context of the rule and command."""
        try:
            return mode.evaluate(bindings, self.evaluator)
        except ExpansionLimitError:
            raise
        except UserError as exc:
            exc.with_context(f"the mode clause of rule {mode.rule}", mode.span)
            exc.with_context(f"matching {items_text(items)}", source)
            raise self._chain(exc, parent) from None

    def _where_error(
        self,
        exc: UserError,
        rule: Rule,
        items: tuple[Value, ...],
        parent: Node,
        source: Span | None,
    ) -> UserError:
        exc.with_context(f"the where clause of rule {rule.name}", rule.clause_spans.get("where"))
        exc.with_context(f"matching {items_text(items)}", source)
        return self._chain(exc, parent)

    def _evaluate(self, expr: Form, bindings: dict[str, Value]) -> Value:
        env = Environment(bindings)
        value = self.evaluator.eval(expr, env)
        bindings.update(env.vars)
        return value

    # --- errors ----------------------------------------------------------------------

    def _chain(self, exc: UserError, node: Node | None) -> UserError:
        """Add the enclosing expansions (innermost first) to an error's context."""
        while node is not None and node[RULE] is not None:
            exc.with_context(
                f"expanding {items_text(node[ITEMS])} by rule {node[RULE].name}", node[SOURCE]
            )
            node = node[PARENT]
        return exc

    def _in_rule(self, exc: UserError, node: Node, template: Template) -> UserError:
        if exc.span is None:
            exc.span = template.span
        return self._chain(exc, node)

    def _no_match(self, items: tuple[Value, ...], parent: Node, source: Span | None) -> NoRuleError:
        text = items_text(items)
        head = items[0]
        key = head.name.lower() if type(head) is Symbol else ""
        candidates = self.ruleset.index.get(key, ())
        reasons: list[tuple[Rule, str, int]] = []
        for rule in candidates:
            reason, matched = rule.pattern.explain(items, self._world)  # type: ignore[arg-type]
            if not reason:
                reason = self._where_reason(rule, items)
                matched = len(items)
            reasons.append((rule, reason, matched))
        context: list[tuple[str, Span | None]] = [
            (f"candidate rule {r.name}: {why}", r.span) for r, why, _ in reasons
        ]
        if reasons:
            # Most elements matched, then the length that fits best, then choice order.
            best = min(
                reasons, key=lambda t: (-t[2], _length_gap(t[0], len(items)), reasons.index(t))
            )
            hint = f"the closest rule is {best[0].name} ({best[0].location}): {best[1]}"
        else:
            close = difflib.get_close_matches(key, self.ruleset.heads(), n=1)
            hint = (
                f"did you mean '{close[0]}'?"
                if close
                else f"no rule rewrites '{key}' and no primitive is called that"
            )
        error = NoRuleError(
            f"no rule matches {text}", source, code="rule/no-match", hint=hint, context=context
        )
        error.candidates = [(r.name, why) for r, why, _ in reasons]
        self._chain(error, parent)
        return error

    def _where_reason(self, rule: Rule, items: tuple[Value, ...]) -> str:
        bindings = rule.pattern.match(items, self._world)  # type: ignore[arg-type]
        if bindings is None:
            return "the pattern does not match"
        env = Environment(bindings)
        for number, expr in enumerate(rule.where, start=1):
            try:
                value = self.evaluator.eval(expr, env)
            except UserError as exc:
                return f"its where expression {number} fails: {exc.message}"
            if value is None or value is False:
                return f"its where expression {number} {_short(expr)} is false"
        return "it matches"

    def _limit(
        self, what: str, items: tuple[Value, ...], node: Node, span: Span | None
    ) -> ExpansionLimitError:
        if what == "steps":
            message = (
                f"expanding one command took more than {self._max_steps} rule firings "
                "(ExpansionLimits.max_steps)"
            )
        else:
            message = (
                f"one command produced more than {self._max_output} primitives "
                "(ExpansionLimits.max_output)"
            )
        top = node  # the task-level command's node: the last with a rule on the way up
        while top[PARENT] is not None and top[PARENT][RULE] is not None:
            top = top[PARENT]
        error = ExpansionLimitError(
            message,
            (top[SOURCE] if top[RULE] is not None else None) or span,
            code=f"rule/{what}",
            hint="rules that keep producing commands stop here; if the work is meant to be "
            "this large, raise the limit",
        )
        self._chain(error, node)
        return error

    def _out_of_stack(self, holder: Node) -> ExpansionLimitError:
        """Python's stack ran out (a caller deep already): the depth reached, at its command."""
        depth = 0
        node = holder
        while len(node) > SUBS and type(node[-1]) is list:
            node = node[-1]
            depth += 1
        return ExpansionLimitError(
            f"expansion nested {depth} levels deep and ran out of Python's stack before "
            f"ExpansionLimits.max_depth ({self._max_depth})",
            node[SOURCE] if node is not holder else None,
            code="rule/depth",
            hint="lower ExpansionLimits.max_depth (or the nesting of where clauses), so that "
            "the expansion stops with a limit error sooner",
        )

    def _too_deep(
        self, items: tuple[Value, ...], rule: Rule, parent: Node, source: Span | None
    ) -> ExpansionLimitError:
        path: list[Node] = []
        node: Node | None = parent
        while node is not None and node[RULE] is not None:
            path.append(node)
            node = node[PARENT]
        path.reverse()
        texts = [items_text(n[ITEMS]) for n in path]
        current = items_text(items)
        if current in texts:
            start = len(texts) - 1 - texts[::-1].index(current)
            loop = path[start:]
            heads = [_head(n[ITEMS]) for n in loop] + [_head(items)]
            return ExpansionLimitError(
                f"rewriting cycle: {' → '.join(heads)}",
                loop[0][SOURCE] if loop[0][SOURCE] is not None else source,
                code="rule/cycle",
                hint=f"{current} is rewritten back into itself; "
                "change one of these rules so that the cycle ends",
                context=[
                    (f"{items_text(n[ITEMS])} by rule {n[RULE].name}", n[RULE].span) for n in loop
                ],
            )
        names = [n[RULE].name for n in path[-6:]] + [rule.name]
        return ExpansionLimitError(
            f"expansion nested deeper than {self._max_depth} levels (ExpansionLimits.max_depth)",
            source,
            code="rule/depth",
            hint=f"the last rules were {' → '.join(names)}; if this nesting is meant, "
            "raise the limit",
        )


_CODES: weakref.WeakKeyDictionary[Ruleset, dict[tuple[int, tuple[str, ...]], RuleCode | None]] = (
    weakref.WeakKeyDictionary()
)
"""Compiled leaf rules per ruleset, by rule and the names its parts are bound to."""


def leaf_code(rule: Rule, ruleset: Ruleset) -> RuleCode | None:
    """The compiled firing of ``rule`` as the engine fires it in place, or ``None`` (not a leaf).

    For ``vrteach check --show-compiled RULE``: a rule the engine fires in place
    (see :func:`_leaf`) whose pattern is class words and variables.
    """
    names = tuple(str(var) for op, _, var in rule.pattern.ops if op in (PART, VAR))
    distinct = len(set(names)) == len(names) == len(rule.pattern.ops)
    if rule.effects or not distinct or not 1 <= len(names) <= 2:
        return None
    plan = _plan(rule, {})
    where_fast = compile_where(rule.where) if rule.where else None
    if _leaf(where_fast, tuple(zip(rule.where, rule.fast_where, strict=True)), plan) is None:
        return None
    return compile_leaf_rule(rule.name, rule.where, plan, names)


def _length_gap(rule: Rule, n: int) -> int:
    # Commands name parts with two words, so a pattern's longest form is its usual one.
    low, high = rule.pattern.min_len, rule.pattern.max_len
    return low - n if n < low else abs(high - n) if high < 1 << 30 else 0


def _head(items: tuple[Value, ...]) -> str:
    head = items[0]
    return head.name if type(head) is Symbol else str(head)


def _short(form: Form) -> str:
    try:
        text = to_text(form)
    except UserError:
        return "(…)"
    return text if len(text) <= 40 else text[:39] + "…"


def _leaf(where_fast: Any, where: tuple[Any, ...], plan: tuple[Step, ...]) -> Any:
    """One closure computing a leaf rule's primitive arguments, or ``None`` if it has none.

    A leaf rule produces only primitives whose arguments have a fast closure
    (or are constant), and its where clause, if any, is one compiled
    expression. The closure answers the arguments (of the one step, or a
    tuple of every step's), or ``None`` for anything unusual — a false guard,
    a fallback, an error, a value out of range — and the engine then fires
    the rule the long way, which decides and reports exactly as always (the
    expressions are pure, so computing them again is harmless).
    """
    if where and where_fast is None:
        return None
    getters: list[Any] = []
    for kind, _, made, (fast, _, _, _) in plan:
        if kind != PRIM or (made is None and fast is None):
            return None
        getters.append(fast if made is None else (lambda b, ev, args=made[F_ARGS]: args))
    if not getters:
        return None
    if len(getters) == 1:
        (only,) = getters
        if where_fast is None:

            def leaf1(b: dict[str, Value], ev: Evaluator) -> Any:
                try:
                    return only(b, ev)
                except UserError:
                    return None

            return leaf1

        def guarded1(b: dict[str, Value], ev: Evaluator) -> Any:
            try:
                value = where_fast(b, ev)
                if value is None or value is False:
                    return None
                return only(b, ev)
            except (Fallback, UserError):
                return None

        return guarded1
    every = tuple(getters)

    def leaf(b: dict[str, Value], ev: Evaluator) -> tuple[Any, ...] | None:
        try:
            if where_fast is not None:
                value = where_fast(b, ev)
                if value is None or value is False:
                    return None
            out = tuple(g(b, ev) for g in every)
        except (Fallback, UserError):
            return None
        return None if None in out else out

    return leaf
