"""Patterns: compiled once into a flat tuple of match operations.

A pattern is a command template ``(head element…)``. Each element compiles
to one operation:

==================  ==========================================================
element             matches
==================  ==========================================================
``on``              a symbol with the same key (case-insensitive)
``12``, ``"s"``     an equal number (``1`` = ``1.0``), string, boolean or nil
``?X``              any one element; a second ``?X`` must equal the first
``$?X``             zero or more elements (shortest first), bound as a list
``pole ?A``         a part of class ``pole`` or a subclass: a part object, or
                    a kind-then-colour reference ``pole red`` (two words), or a
                    one-word part (``TABLE``); ``?A`` is bound to the part object
``(…)``             a list element, matched by the sub-pattern
==================  ==========================================================

A word is a *class word* when a part class of that name exists when the
ruleset is compiled and the next element is a ``?`` variable.

Matching a command ``items`` (a tuple whose first item is the head symbol)
returns a ``dict`` of bindings or ``None``; the fast path (no segment, no
sub-list) is a single loop with no allocation besides the bindings.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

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
from vrteach.lang.values import Value, bounded_text, format_value, values_equal
from vrteach.rules.errors import RuleSyntaxError
from vrteach.world.parts import ClassRegistry, Part, PartClass

if TYPE_CHECKING:
    from vrteach.lang.span import Span
    from vrteach.world.state import World

__all__ = ["Pattern", "bind_items", "compile_pattern", "item_text", "items_text"]

LIT, VAL, VAR, SAME, PART, PART_SAME, SEG, SEG_SAME, SUB = range(9)

Op = tuple[int, object, object]


@dataclass(frozen=True, slots=True)
class Element:
    """One compiled element, kept for tools (the checker) and explanations."""

    op: int
    value: object  # key (LIT), value (VAL), class key (PART), sub-pattern (SUB)
    var: str | None
    span: Span | None


class Pattern:
    """A compiled pattern: head key, operations, arity bounds and specificity."""

    __slots__ = (
        "elements",
        "form",
        "has_class_slots",
        "head",
        "matcher",
        "max_len",
        "min_len",
        "ops",
        "simple",
        "specificity",
        "variables",
        "word_matcher",
    )

    @property
    def span(self) -> Span | None:
        """The pattern's span in its rule (made from the form when asked, not kept)."""
        return self.form.span

    def __init__(self, head: str, elements: tuple[Element, ...], form: Form) -> None:
        self.head = head
        self.form = form
        self.elements = elements
        self.ops: tuple[Op, ...] = tuple((e.op, e.value, e.var) for e in elements)
        self.simple = all(e.op not in (SEG, SEG_SAME, SUB) for e in elements)
        lo = hi = 1
        unbounded = False
        for e in elements:
            if e.op in (SEG, SEG_SAME):
                unbounded = True
            elif e.op in (PART, PART_SAME):
                lo += 1
                hi += 2
            else:
                lo += 1
                hi += 1
        self.min_len = lo
        self.max_len = 1 << 30 if unbounded else hi
        self.has_class_slots = any(e.op in (PART, PART_SAME) for e in elements)
        seen: list[str] = []
        for e in elements:
            if e.var is not None and e.var not in seen:
                seen.append(e.var)
            if e.op == SUB:
                for v in e.value.variables:  # type: ignore[attr-defined]
                    if v not in seen:
                        seen.append(v)
        self.variables: tuple[str, ...] = tuple(seen)
        self.specificity: tuple[int, int, int] = (0, 0, 0)
        self.matcher, self.word_matcher = self._make_matchers()

    def _make_matchers(self) -> tuple[Matcher, Matcher]:
        """The engine's matchers: like :meth:`match`, for commands whose length is in bounds.

        The second is for commands of words only (symbols, as a typed command
        is): it reads each part's two words at their place without checking
        what they are.
        """
        if not self.simple:
            segments = _segments_matcher(self.ops)
            if segments is not None:
                return segments, segments
            return self.match, self.match
        names = tuple(str(var) for op, _, var in self.ops if op == VAR)
        if len(names) == len(self.ops):  # only distinct ?X: the length check is the match
            bind = bind_items(names)
            return bind, bind
        general: Matcher = self._match_simple
        if all(op in (VAR, PART) for op, _, _ in self.ops) and len(self.ops) <= 2:
            general = _objects_matcher(self.ops, self._match_simple)
        words = _words_matcher(self.ops, general)
        return general, words if words is not None else general

    def class_fit(self, kinds: tuple[PartClass, ...]) -> tuple[str, ...] | bool | None:
        """Whether this matches a command of parts (objects) of classes ``kinds``, statically.

        The pattern's variables, one per item and bound to it with no test, when
        it always matches (class words and variables only, every class word an
        ancestor of its part's class); ``False`` when it never does; ``None``
        when only the matcher can tell.
        """
        if len(self.ops) != len(kinds):
            return None
        names: list[str] = []
        for (op, value, var), cls in zip(self.ops, kinds, strict=True):
            if op == PART:
                if value not in cls.ancestors:
                    return False
            elif op != VAR:
                return None
            names.append(str(var))
        return tuple(names) if len(set(names)) == len(names) else None

    def compute_specificity(self, classes: ClassRegistry) -> tuple[int, int, int]:
        """``(segments, literals, class depth)`` — see docs/rules.md, "Rule choice"."""
        segments = literals = depth = 0
        for e in self.elements:
            if e.op in (SEG, SEG_SAME):
                segments += 1
            elif e.op in (LIT, VAL):
                literals += 1
            elif e.op in (PART, PART_SAME):
                cls = classes.get(str(e.value))
                depth += cls.depth if cls is not None else 0
            elif e.op == SUB:
                s, lit, d = e.value.compute_specificity(classes)  # type: ignore[attr-defined]
                segments += s
                literals += lit
                depth += d
        self.specificity = (segments, literals, depth)
        return self.specificity

    # --- matching ----------------------------------------------------------------

    def match(self, items: tuple[Value, ...], world: World) -> dict[str, Value] | None:
        """The bindings when ``items`` (head first) match, else ``None``."""
        if self.simple:
            return self._match_simple(items, world)
        bindings: dict[str, Value] = {}
        if _match_general(self.ops, 0, items, 1, bindings, world):
            return bindings
        return None

    def _match_simple(self, items: tuple[Value, ...], world: World) -> dict[str, Value] | None:
        bindings: dict[str, Value] = {}
        n = len(items)
        i = 1
        for op, value, var in self.ops:
            if i >= n:
                return None
            x = items[i]
            if op == VAR:
                bindings[var] = x  # type: ignore[index]
                i += 1
            elif op == LIT:
                if type(x) is not Symbol or x.name.lower() != value:
                    return None
                i += 1
            elif op in (PART, PART_SAME):
                # _part_at, written out: this is the matcher of every task-level command.
                kind = type(x)
                part: Part | None
                if kind is Part:
                    part = x  # type: ignore[assignment]
                    i += 1
                elif kind is Symbol:
                    part = None
                    if i + 1 < n:
                        y = items[i + 1]
                        if type(y) is Symbol:
                            # As written first: the words of a child command are its parent's.
                            part = world.lookup_words(x.name, y.name)  # type: ignore[union-attr]
                    if part is not None:
                        i += 2
                    else:
                        part = world.lookup_single(x.name.lower())  # type: ignore[union-attr]
                        i += 1
                else:
                    return None
                if part is None or value not in part.cls.ancestors:
                    return None
                if op == PART:
                    bindings[var] = part  # type: ignore[index]
                elif bindings[var] is not part:  # type: ignore[index]
                    return None
            elif op == SAME:
                if not values_equal(bindings[var], x):  # type: ignore[index]
                    return None
                i += 1
            else:  # VAL
                if not values_equal(value, x):  # type: ignore[arg-type]
                    return None
                i += 1
        return bindings if i == n else None

    # --- explaining a failure -----------------------------------------------------

    def explain(self, items: tuple[Value, ...], world: World) -> tuple[str, int]:
        """Why ``items`` do not match: a reason and how many elements did match."""
        if not self.simple:
            if len(items) < self.min_len:
                return (
                    f"the pattern needs at least {self.min_len - 1} element"
                    f"{'s' if self.min_len != 2 else ''} after the head, "
                    f"the command has {len(items) - 1}",
                    0,
                )
            return ("the elements do not fit the pattern's segments and sub-lists", 0)
        n = len(items)
        i = 1
        bindings: dict[str, Value] = {}
        matched = 0
        for op, value, var in self.ops:
            if i >= n:
                return (
                    f"the command ends where the pattern wants {_want(op, value, var)}",
                    matched,
                )
            x = items[i]
            if op == VAR:
                bindings[var] = x  # type: ignore[index]
                i += 1
            elif op == LIT:
                if type(x) is not Symbol or x.name.lower() != value:
                    return (f"{item_text(x)} where the pattern has '{value}'", matched)
                i += 1
            elif op in (PART, PART_SAME):
                part, j = _part_at(items, i, n, world)
                if part is None:
                    return (_no_part(items, i, n, value), matched)  # type: ignore[arg-type]
                if value not in part.cls.ancestors:
                    return (
                        f"{part.name} is a {part.cls.name}, the pattern wants a {value}",
                        matched,
                    )
                if op == PART_SAME and bindings.get(var) is not part:  # type: ignore[call-overload]
                    return (f"{part.name} is not the same part as ?{var}", matched)
                bindings[var] = part  # type: ignore[index]
                i = j
            elif op == SAME:
                if not values_equal(bindings[var], x):  # type: ignore[index]
                    return (f"{item_text(x)} differs from ?{var}", matched)
                i += 1
            elif not values_equal(value, x):  # type: ignore[arg-type]
                return (f"{item_text(x)} where the pattern has {format_value(value)}", matched)  # type: ignore[arg-type]
            else:
                i += 1
            matched += 1
        if i < n:
            extra = " ".join(item_text(x) for x in items[i:])
            return (f"the command has more elements than the pattern: {extra}", matched)
        return ("", matched)


Matcher = Callable[[tuple[Value, ...], "World"], "dict[str, Value] | None"]


def bind_items(names: Sequence[str]) -> Matcher:
    """The matcher of a pattern known to match: ``names`` bound to the items after the head."""
    if len(names) == 1:
        (name,) = names
        return lambda items, world: {name: items[1]}
    if len(names) == 2:
        first, second = names
        return lambda items, world: {first: items[1], second: items[2]}
    keys = tuple(names)
    return lambda items, world: dict(zip(keys, items[1:], strict=False))


def _objects_matcher(ops: tuple[Op, ...], general: Matcher) -> Matcher:
    """For one or two ``?X`` / ``class ?X`` elements: a shortcut when parts come as objects.

    Rules' children name parts by the objects their parents bound, so the
    command is as long as the pattern and each class slot holds a
    :class:`Part`; anything else (names, one-word parts, a mismatch) goes to
    the general matcher, which decides.
    """
    if len(ops) == 1:
        op, cls, var = ops[0]
        name = str(var)
        if op == VAR:
            return general

        def one(items: tuple[Value, ...], world: World) -> dict[str, Value] | None:
            n = len(items)
            if n == 2:
                x = items[1]
                if type(x) is Part and cls in x.cls.ancestors:
                    return {name: x}
            elif n == 3:
                # Two words passed on by a parent's segment ((approach $?P)): a part as written.
                a = items[1]
                b = items[2]
                if type(a) is Symbol and type(b) is Symbol:
                    part = world._by_words.get((a.name, b.name))
                    if part is not None:
                        return {name: part} if cls in part.cls.ancestors else None
            return general(items, world)

        return one
    (op0, cls0, var0), (op1, cls1, var1) = ops
    name0, name1 = str(var0), str(var1)
    want0 = cls0 if op0 == PART else None
    want1 = cls1 if op1 == PART else None

    words = want0 is not None and want1 is not None

    def two(items: tuple[Value, ...], world: World) -> dict[str, Value] | None:
        n = len(items)
        if n == 3:
            x = items[1]
            y = items[2]
            if (want0 is None or (type(x) is Part and want0 in x.cls.ancestors)) and (
                want1 is None or (type(y) is Part and want1 in y.cls.ancestors)
            ):
                return {name0: x, name1: y}
        elif n == 5 and words:
            # Two parts as two words each, passed on by a parent's segments.
            _, a, b, c, d = items
            if type(a) is Symbol and type(b) is Symbol and type(c) is Symbol and type(d) is Symbol:
                by_words = world._by_words
                first = by_words.get((a.name, b.name))
                second = by_words.get((c.name, d.name))
                if first is not None and second is not None:
                    if want0 not in first.cls.ancestors or want1 not in second.cls.ancestors:
                        return None
                    return {name0: first, name1: second}
        return general(items, world)

    return two


def _segments_matcher(ops: tuple[Op, ...]) -> Matcher | None:
    """For segments separated by literal words, ``(put $?P on $?Q)``: one scan, no search.

    Shortest first, the general matcher binds each segment up to the first place
    after it where its literal words stand (with room left for the words still
    to come), since a later place could only leave less room for the rest: that
    place is found here by a scan. The bindings are made in the general
    matcher's order (the last segment first). Other shapes get ``None``.
    """
    if not ops or ops[0][0] != SEG or ops[-1][0] != SEG:
        return None
    names: list[str] = []
    groups: list[tuple[str, ...]] = []
    words: list[str] = []
    for op, value, var in ops:
        if op == SEG:
            if names:
                if not words:
                    return None  # two segments in a row
                groups.append(tuple(words))
                words = []
            names.append(str(var))
        elif op == LIT:
            words.append(str(value))
        else:
            return None
    if len(set(names)) != len(names):
        return None
    if len(names) == 1:
        (only,) = names
        return lambda items, world: {only: items[1:]}
    # Per group: its words, and how many items it and the groups after it take.
    plan = tuple((group, sum(len(g) for g in groups[k:])) for k, group in enumerate(groups))
    last = names[-1]
    before = tuple(reversed(names[:-1]))

    def segments(items: tuple[Value, ...], world: World) -> dict[str, Value] | None:
        n = len(items)
        i = 1
        cuts: list[tuple[int, int]] = []
        for group, need in plan:
            word = group[0]
            j = i
            end = n - need
            while j <= end:
                x = items[j]
                if (
                    type(x) is Symbol
                    and (x.name == word or x.name.lower() == word)
                    and _words_at(items, j, group)
                ):
                    break
                j += 1
            else:
                return None
            cuts.append((i, j))
            i = j + len(group)
        bindings: dict[str, Value] = {last: items[i:]}
        for name, (start, stop) in zip(before, reversed(cuts), strict=True):
            bindings[name] = items[start:stop]
        return bindings

    return segments


def _words_at(items: tuple[Value, ...], j: int, group: tuple[str, ...]) -> bool:
    """Whether the literal words ``group`` (keys) stand at ``items[j:]`` (the first is known)."""
    for k in range(1, len(group)):
        x = items[j + k]
        if type(x) is not Symbol or x.name.lower() != group[k]:
            return False
    return True


def _words_matcher(ops: tuple[Op, ...], general: Matcher) -> Matcher | None:
    """For commands of words only, every part named kind-then-colour: each element at a fixed place.

    ``(put part ?P on part ?Q)`` reads ``(put ring red on pole green)`` as
    words 1–2, 3 and 4–5, which is what the general matcher finds whenever
    those two-word names are parts (it tries two words first and never goes
    back). The command's items are all :class:`Symbol` (the caller knows:
    :attr:`vrteach.lang.forms.List.words`). Anything else — a one-word part,
    another length — goes to ``general``; a literal or class that does not
    fit is a plain no-match, as it is there.
    """
    if not any(op == PART for op, _, _ in ops) or not all(
        op in (VAR, LIT, PART) for op, _, _ in ops
    ):
        return None
    names = [var for op, _, var in ops if op != LIT]
    if len(set(names)) != len(names):
        return None
    plan: list[tuple[int, int, object, str]] = []
    position = 1
    for op, value, var in ops:
        plan.append((op, position, value, str(var)))
        position += 2 if op == PART else 1
    length = position
    if len(plan) == 1:
        _, _, cls, name = plan[0]

        def one_part(items: tuple[Value, ...], world: World) -> dict[str, Value] | None:
            if len(items) == 3:
                words = (items[1].name, items[2].name)  # type: ignore[union-attr]
                part = world._by_words.get(words)
                if part is None:
                    part = world.lookup_words(*words)
                if part is not None:
                    return {name: part} if cls in part.cls.ancestors else None
            return general(items, world)

        return one_part
    if [op for op, _, _, _ in plan] == [PART, LIT, PART]:
        # (put part ?P on part ?Q): two parts and the word between them.
        (_, _, cls0, name0), (_, _, word, _), (_, _, cls1, name1) = plan

        def two_parts(items: tuple[Value, ...], world: World) -> dict[str, Value] | None:
            if len(items) == 6:
                _, a, b, w, c, d = items
                by_words = world._by_words
                one = (a.name, b.name)  # type: ignore[union-attr]
                two = (c.name, d.name)  # type: ignore[union-attr]
                first = by_words.get(one)
                if first is None:
                    first = world.lookup_words(*one)
                second = by_words.get(two)
                if second is None:
                    second = world.lookup_words(*two)
                if first is not None and second is not None:
                    if w.name != word and w.name.lower() != word:  # type: ignore[union-attr]
                        return None
                    if cls0 not in first.cls.ancestors or cls1 not in second.cls.ancestors:
                        return None
                    return {name0: first, name1: second}
            return general(items, world)

        return two_parts
    steps = tuple(plan)

    def fixed(items: tuple[Value, ...], world: World) -> dict[str, Value] | None:
        if len(items) != length:
            return general(items, world)
        bindings: dict[str, Value] = {}
        for op, i, value, name in steps:
            x: Symbol = items[i]  # type: ignore[assignment]
            if op == PART:
                part = world.lookup_words(x.name, items[i + 1].name)  # type: ignore[union-attr]
                if part is None:
                    return general(items, world)
                if value not in part.cls.ancestors:
                    return None
                bindings[name] = part
            elif op == LIT:
                if x.name != value and x.name.lower() != value:
                    return None
            else:
                bindings[name] = x
        return bindings

    return fixed


def _want(op: int, value: object, var: object) -> str:
    if op == LIT:
        return f"'{value}'"
    if op in (PART, PART_SAME):
        return f"a {value}"
    if op in (VAR, SAME):
        return f"?{var}"
    return format_value(value)  # type: ignore[arg-type]


def _no_part(items: tuple[Value, ...], i: int, n: int, cls: str) -> str:
    x = items[i]
    if type(x) is Symbol and i + 1 < n and type(items[i + 1]) is Symbol:
        name = f"{x.name} {items[i + 1].name}".lower()  # type: ignore[union-attr]
        return f"no part '{name}' in the world (the pattern wants a {cls})"
    return f"{item_text(x)} does not name a part (the pattern wants a {cls})"


def _part_at(items: tuple[Value, ...], i: int, n: int, world: World) -> tuple[Part | None, int]:
    """The part referred to at ``items[i]`` and the index after the reference."""
    x = items[i]
    kind = type(x)
    if kind is Part:
        return x, i + 1  # type: ignore[return-value]
    if kind is Symbol:
        key = x.name.lower()  # type: ignore[union-attr]
        if i + 1 < n:
            y = items[i + 1]
            if type(y) is Symbol:
                found = world.lookup(key, y.name.lower())
                if found is not None:
                    return found, i + 2
        return world.lookup_single(key), i + 1
    return None, i + 1


_BOUNDS: dict[int, tuple[tuple[Op, ...], list[tuple[int, int, bool]]]] = {}


def _rest_bounds(ops: tuple[Op, ...]) -> list[tuple[int, int, bool]]:
    """Per op ``k``: how many items ``ops[k + 1:]`` take at least and at most (-1: any),
    and whether a later op reads the variable of ``ops[k]`` (then it is bound before)."""
    known = _BOUNDS.get(id(ops))
    if known is not None and known[0] is ops:
        return known[1]
    out: list[tuple[int, int, bool]] = []
    low = high = 0
    for k in range(len(ops) - 1, -1, -1):
        var = ops[k][2]
        reused = var is not None and any(later[2] == var for later in ops[k + 1 :])
        out.append((low, high, reused))
        op = ops[k][0]
        if op in (SEG, SEG_SAME):
            high = -1
        else:
            low += 1
            if high >= 0:
                high += 2 if op in (PART, PART_SAME) else 1
    out.reverse()
    _BOUNDS[id(ops)] = (ops, out)
    return out


def _match_general(
    ops: tuple[Op, ...],
    k: int,
    items: tuple[Value, ...],
    i: int,
    bindings: dict[str, Value],
    world: World,
) -> bool:
    """Backtracking match of ``ops[k:]`` against ``items[i:]`` (segments shortest first)."""
    n = len(items)
    while k < len(ops):
        op, value, var = ops[k]
        if op in (SEG, SEG_SAME):
            if op == SEG_SAME:
                seg = bindings[var]  # type: ignore[index]
                m = len(seg)  # type: ignore[arg-type]
                if i + m > n or not values_equal(tuple(items[i : i + m]), seg):
                    return False
                i += m
                k += 1
                continue
            # Only lengths the rest can take are tried (a rest without segments spans a
            # known range of items), so a trailing segment costs one trial, not n.
            low, high, reused = _rest_bounds(ops)[k]
            first = i if high < 0 else max(i, n - high)
            last = n - low
            for j in range(first, last + 1):
                trial = dict(bindings)
                if reused:
                    trial[var] = tuple(items[i:j])  # type: ignore[index]
                if _match_general(ops, k + 1, items, j, trial, world):
                    if not reused:
                        trial[var] = tuple(items[i:j])  # type: ignore[index]
                    bindings.clear()
                    bindings.update(trial)
                    return True
            return False
        if i >= n:
            return False
        x = items[i]
        if op == VAR:
            bindings[var] = x  # type: ignore[index]
            i += 1
        elif op == LIT:
            if type(x) is not Symbol or x.name.lower() != value:
                return False
            i += 1
        elif op in (PART, PART_SAME):
            part, i = _part_at(items, i, n, world)
            if part is None or value not in part.cls.ancestors:
                return False
            if op == PART:
                bindings[var] = part  # type: ignore[index]
            elif bindings[var] is not part:  # type: ignore[index]
                return False
        elif op == SAME:
            if not values_equal(bindings[var], x):  # type: ignore[index]
                return False
            i += 1
        elif op == SUB:
            if type(x) is not tuple:
                return False
            sub: Pattern = value  # type: ignore[assignment]
            if not _match_general(sub.ops, 0, (None, *x), 1, bindings, world):
                return False
            i += 1
        else:
            if not values_equal(value, x):  # type: ignore[arg-type]
                return False
            i += 1
        k += 1
    return i == n


# --- compiling --------------------------------------------------------------------


def compile_pattern(form: Form, classes: ClassRegistry, rule: str) -> Pattern:
    """Compile a pattern form ``(head element…)``; class words are looked up in ``classes``."""
    if type(form) is not List or not form.items or type(form.items[0]) is not Symbol:
        raise RuleSyntaxError(
            f"rule {rule}: a pattern is a command template (head element…) whose head is a symbol",
            form.span,
            code="rule/syntax",
            hint="e.g. (pattern (move_to pole ?A))",
        )
    head = form.items[0].name.lower()
    seen: set[str] = set()
    return Pattern(head, _elements(form.items[1:], classes, rule, seen), form)


def _elements(
    items: tuple[Form, ...], classes: ClassRegistry, rule: str, seen: set[str]
) -> tuple[Element, ...]:
    out: list[Element] = []
    k = 0
    while k < len(items):
        item = items[k]
        kind = type(item)
        if kind is Symbol:
            nxt = items[k + 1] if k + 1 < len(items) else None
            key = item.name.lower()  # type: ignore[union-attr]
            if type(nxt) is Var and key in classes:
                name = nxt.name
                op = PART_SAME if name in seen else PART
                seen.add(name)
                span = item.span.to(nxt.span) if item.span and nxt.span else item.span
                out.append(Element(op, key, name, span))
                k += 2
                continue
            out.append(Element(LIT, key, None, item.span))
        elif kind is Var:
            name = item.name  # type: ignore[union-attr]
            out.append(Element(SAME if name in seen else VAR, None, name, item.span))
            seen.add(name)
        elif kind is SegVar:
            name = item.name  # type: ignore[union-attr]
            out.append(Element(SEG_SAME if name in seen else SEG, None, name, item.span))
            seen.add(name)
        elif kind in (Int, Float, Str, Bool):
            out.append(Element(VAL, item.value, None, item.span))  # type: ignore[union-attr]
        elif kind is Nil:
            out.append(Element(VAL, None, None, item.span))
        elif kind is List:
            sub = Pattern("", _elements(item.items, classes, rule, seen), item)  # type: ignore[union-attr]
            out.append(Element(SUB, sub, None, item.span))
        elif kind is Send:
            raise RuleSyntaxError(
                f"rule {rule}: a pattern cannot contain a message send",
                item.span,
                code="rule/syntax",
                hint="compute values in the where clause instead",
            )
        k += 1
    return tuple(out)


TEXT_LIMIT = 2_000
"""Characters :func:`item_text` writes before it cuts the text short with ``…``."""


def _element_text(value: Value) -> str:
    if type(value) is Part:
        return value.name
    if type(value) is Symbol:
        return value.name
    return format_value(value, TEXT_LIMIT)


def item_text(value: Value, limit: int = TEXT_LIMIT) -> str:
    """A command element as text: a part as ``pole red``, a symbol as written.

    Walked without recursion and cut short with ``…`` after ``limit`` characters, so a
    huge or deeply nested value (parts shared by ``(list ?l ?l)``) prints in bounded time.
    """
    return bounded_text(value, limit, _element_text)  # type: ignore[arg-type]


def items_text(items: tuple[Value, ...], limit: int = TEXT_LIMIT) -> str:
    """A whole command as text: ``(move_to pole red)`` (cut short as :func:`item_text`)."""
    return item_text(items, limit)
