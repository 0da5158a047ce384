"""Which earlier rules of a head may shadow or overlap a rule: the checker's pair index.

``vrteach check`` compares each rule with the rules tried before it (same
head, no guard): does one of them subsume it (:mod:`check_subsume`), or are
they equally specific and may both match (``check/overlapping-rules``)?
Compared pairwise, a head with one rule per part class — ``pick_up`` in a
large ruleset — costs the square of its rules. These indexes give, for a
rule, the earlier rules that can pass the test at all, so only those are
tested: a *superset* of the rules the test accepts, in rule order, so the
first one accepted (the one a finding names) is the same as without them.

A pattern is indexed by what its elements demand position by position. For
subsumption, a general element before the general pattern's first segment
covers exactly the specific element at the same position, so a literal
there needs the same literal and a class word needs a class word of that
class or a subclass; elements after a segment are not indexed (the segment
may shift them). For overlap, only plain patterns of equal length and
specificity are compared (:func:`vrteach.rules.check._may_overlap`), so every
position is indexed: a literal needs the same literal or a variable, a
class word a class word of a related class (an ancestor or a descendant).
A query looks up the combinations of keys it accepts at the positions where
it accepts few (a literal and a variable; a class word's ancestors), so a
head with one rule per class costs each rule a handful of look-ups.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from itertools import chain, product

from vrteach.rules.patterns import LIT, PART, PART_SAME, SEG, SEG_SAME, VAL, VAR, Element, Pattern
from vrteach.world.parts import ClassRegistry

__all__ = ["CoverIndex", "OverlapIndex"]

Key = object | None
"""What an indexed pattern has at a position: a literal, a class word, or ``None`` (a variable)."""

Choices = tuple[Key, ...] | None
"""The keys a query accepts at a position; ``None``: any (the position is not used)."""

_SEGMENTS = (SEG, SEG_SAME)
_PLAIN = (LIT, VAL, VAR, PART)
_MOST_CHOICES = 64
_MOST_LOOKUPS = 256


class _Bucket:
    """Indexed patterns (their order numbers) of one shape, each with a key per position.

    A query looks its candidates up in a *view*: the patterns keyed by their
    keys at a subset of the positions (those where the query accepts few
    keys), enumerating the accepted combinations. A view is built when first
    asked for and kept up to date as patterns are added.
    """

    def __init__(self) -> None:
        self.entries: list[tuple[int, tuple[Key, ...]]] = []
        self.views: dict[tuple[int, ...], dict[tuple[Key, ...], list[int]]] = {}

    def add(self, order: int, keys: tuple[Key, ...]) -> None:
        self.entries.append((order, keys))
        for positions, view in self.views.items():
            view.setdefault(tuple(keys[p] for p in positions), []).append(order)

    def candidates(self, choices: Sequence[Choices]) -> Iterable[int]:
        """The orders whose keys the query accepts at its most selective positions, ascending."""
        usable = sorted(
            (len(c), p) for p, c in enumerate(choices) if c is not None and len(c) <= _MOST_CHOICES
        )
        positions: list[int] = []
        lookups = 1
        for size, p in usable:
            if size == 0:
                return ()
            if lookups * size > _MOST_LOOKUPS:
                break
            lookups *= size
            positions.append(p)
        if not positions:
            return [order for order, _ in self.entries]
        positions.sort()
        view = self._view(tuple(positions))
        found: set[int] = set()
        for combination in product(*(choices[p] or () for p in positions)):
            found.update(view.get(combination, ()))
        return sorted(found)

    def _view(self, positions: tuple[int, ...]) -> dict[tuple[Key, ...], list[int]]:
        view = self.views.get(positions)
        if view is None:
            view = {}
            for order, keys in self.entries:
                view.setdefault(tuple(keys[p] for p in positions), []).append(order)
            self.views[positions] = view
        return view


class CoverIndex:
    """Earlier unconditional rules of one head, for the subsumption test."""

    def __init__(self, classes: ClassRegistry) -> None:
        self.classes = classes
        self.buckets: dict[tuple[str, int], _Bucket] = {}

    def add(self, order: int, pattern: Pattern) -> None:
        """Index ``pattern`` as a general pattern (order: its place in the head's rules)."""
        elements = pattern.elements
        keys: list[Key] = []
        for e in elements:
            if e.op in _SEGMENTS:
                break
            if e.op == LIT:
                keys.append(("lit", e.value))
            elif e.op in (PART, PART_SAME):
                keys.append(("part", str(e.value)))
            else:
                keys.append(None)
        shape = "exact" if len(keys) == len(elements) else "segment"
        self.buckets.setdefault((shape, len(keys)), _Bucket()).add(order, tuple(keys))

    def candidates(self, pattern: Pattern) -> Iterable[int]:
        """The orders of indexed patterns that may cover ``pattern``, ascending."""
        elements = pattern.elements
        choices = [self._choices(e) for e in elements]
        plain = not any(e.op in _SEGMENTS for e in elements)
        found = []
        for (shape, length), bucket in self.buckets.items():
            # A general pattern's elements before its first segment cover the
            # specific pattern's first elements one each; without a segment, all.
            if (shape == "exact" and plain and length == len(elements)) or (
                shape == "segment" and length <= len(elements)
            ):
                found.append(bucket.candidates(choices[:length]))
        return sorted(set(chain.from_iterable(found)))

    def _choices(self, e: Element) -> Choices:
        if e.op in _SEGMENTS:
            return ()  # only a general segment covers a specific one
        if e.op == LIT:
            return (("lit", e.value), None)
        if e.op in (PART, PART_SAME):
            cls = self.classes.get(str(e.value))
            ancestors = sorted(cls.ancestors) if cls is not None else ()
            return tuple(("part", a) for a in ancestors)
        return (None,)  # a variable, a number, a sub-list: covered by a variable only


class OverlapIndex:
    """Earlier unconditional plain rules of one head, for the overlap test."""

    def __init__(self, classes: ClassRegistry) -> None:
        self.classes = classes
        self.buckets: dict[object, _Bucket] = {}
        self._below: dict[str, list[str]] | None = None
        self._related: dict[str, Choices] = {}

    def add(self, order: int, pattern: Pattern) -> None:
        """Index ``pattern`` as an earlier rule's (only plain patterns can overlap)."""
        elements = pattern.elements
        if not all(e.op in _PLAIN for e in elements):
            return
        keys: list[Key] = []
        for e in elements:
            if e.op == LIT:
                keys.append(("lit", e.value))
            elif e.op == PART:
                cls = self.classes.get(str(e.value))
                keys.append(("part", cls.key if cls is not None else None))
            else:
                keys.append(None)
        shape = (len(elements), pattern.specificity)
        self.buckets.setdefault(shape, _Bucket()).add(order, tuple(keys))

    def candidates(self, pattern: Pattern) -> Iterable[int]:
        """The orders of indexed patterns that may overlap ``pattern``, ascending."""
        elements = pattern.elements
        if not all(e.op in _PLAIN for e in elements):
            return ()
        bucket = self.buckets.get((len(elements), pattern.specificity))
        if bucket is None:
            return ()
        return bucket.candidates([self._choices(e) for e in elements])

    def _choices(self, e: Element) -> Choices:
        if e.op == LIT:
            return (("lit", e.value), None)
        if e.op == VAL:
            return (None,)
        if e.op == PART:
            cls = self.classes.get(str(e.value))
            if cls is None:
                return ()
            if cls.key not in self._related:
                # A class word meets a class word of an ancestor or a descendant.
                related = sorted(cls.ancestors | set(self._descendants(cls.key)))
                self._related[cls.key] = (
                    tuple(("part", c) for c in related) if len(related) <= _MOST_CHOICES else None
                )
            return self._related[cls.key]
        return None  # a variable meets any element but a class word

    def _descendants(self, key: str) -> list[str]:
        if self._below is None:
            children: dict[str, list[str]] = {}
            for cls in self.classes.classes.values():
                if cls.parent is not None:
                    children.setdefault(cls.parent.key, []).append(cls.key)
            self._below = children
        out: list[str] = []
        todo = list(self._below.get(key, ()))
        while todo and len(out) <= _MOST_CHOICES:
            below = todo.pop()
            out.append(below)
            todo.extend(self._below.get(below, ()))
        return out
