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
A query picks the position that leaves the fewest candidates.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from heapq import merge
from itertools import chain

from vrteach.rules.patterns import LIT, PART, PART_SAME, SEG, SEG_SAME, VAL, VAR, Element, Pattern
from vrteach.world.parts import ClassRegistry

__all__ = ["CoverIndex", "OverlapIndex"]

# What a position of an indexed pattern accepts: ``None`` any element (a
# variable), else the keys under which a query finds it (maybe none).
Keys = tuple[object, ...] | None
# What a query wants at a position: ``None`` no constraint worth using, else
# (whether indexed variables fit, the keys that fit).
Want = tuple[bool, tuple[object, ...]] | None

_SEGMENTS = (SEG, SEG_SAME)
_PLAIN = (LIT, VAL, VAR, PART)


class _Bucket:
    """Indexed patterns (by their order number) of one shape, position by position."""

    def __init__(self) -> None:
        self.orders: list[int] = []
        self.keyed: dict[tuple[int, object], list[int]] = {}
        self.wild: dict[int, list[int]] = {}
        self.short: dict[int, list[int]] = {}  # by the number of positions indexed

    def add(self, order: int, positions: Sequence[Keys]) -> None:
        self.orders.append(order)
        self.short.setdefault(len(positions), []).append(order)
        for p, keys in enumerate(positions):
            if keys is None:
                self.wild.setdefault(p, []).append(order)
                continue
            for key in keys:
                self.keyed.setdefault((p, key), []).append(order)

    def candidates(self, wants: Sequence[Want]) -> Iterable[int]:
        """The orders that may fit ``wants``, ascending, from the most selective position."""
        best: list[list[int]] | None = None
        best_size = len(self.orders)
        for p, want in enumerate(wants):
            if want is None:
                continue
            wild_ok, keys = want
            lists = [orders for length, orders in self.short.items() if length <= p]
            if wild_ok and p in self.wild:
                lists.append(self.wild[p])
            lists += [self.keyed[(p, key)] for key in keys if (p, key) in self.keyed]
            size = sum(len(orders) for orders in lists)
            if size < best_size:
                best, best_size = lists, size
        if best is None:
            return self.orders
        return sorted(set(chain.from_iterable(best)))


class CoverIndex:
    """Earlier unconditional rules of one head, for the subsumption test."""

    def __init__(self, classes: ClassRegistry) -> None:
        self.classes = classes
        self.buckets: dict[object, _Bucket] = {}

    def add(self, order: int, pattern: Pattern) -> None:
        """Index ``pattern`` as a general pattern (order: its place in the head's rules)."""
        elements = pattern.elements
        positions: list[Keys] = []
        for e in elements:
            if e.op in _SEGMENTS:
                break
            if e.op == LIT:
                positions.append((("lit", e.value),))
            elif e.op in (PART, PART_SAME):
                positions.append((("part", str(e.value)),))
            else:
                positions.append(None)
        shape = ("exact", len(elements)) if len(positions) == len(elements) else "segment"
        self.buckets.setdefault(shape, _Bucket()).add(order, positions)

    def candidates(self, pattern: Pattern) -> Iterable[int]:
        """The orders of indexed patterns that may cover ``pattern``, ascending."""
        elements = pattern.elements
        wants = [self._want(e) for e in elements]
        found = []
        if not any(e.op in _SEGMENTS for e in elements):
            exact = self.buckets.get(("exact", len(elements)))
            if exact is not None:
                found.append(exact.candidates(wants))
        if "segment" in self.buckets:
            found.append(self.buckets["segment"].candidates(wants))
        return found[0] if len(found) == 1 else merge(*found)

    def _want(self, e: Element) -> Want:
        if e.op in _SEGMENTS:
            return (False, ())  # only a general segment covers a specific one
        if e.op == LIT:
            return (True, (("lit", e.value),))
        if e.op in (PART, PART_SAME):
            cls = self.classes.get(str(e.value))
            ancestors = sorted(cls.ancestors) if cls is not None else ()
            return (False, tuple(("part", a) for a in ancestors))
        return (True, ())


class OverlapIndex:
    """Earlier unconditional plain rules of one head, for the overlap test."""

    def __init__(self, classes: ClassRegistry) -> None:
        self.classes = classes
        self.buckets: dict[object, _Bucket] = {}

    def add(self, order: int, pattern: Pattern) -> None:
        """Index ``pattern`` as an earlier rule's (only plain patterns can overlap)."""
        elements = pattern.elements
        if not all(e.op in _PLAIN for e in elements):
            return
        positions: list[Keys] = []
        for e in elements:
            if e.op == LIT:
                positions.append((("lit", e.value),))
            elif e.op == PART:
                cls = self.classes.get(str(e.value))
                if cls is None:
                    positions.append(())
                else:
                    # Found by a class word of this class's ancestors ("part") or of
                    # a descendant, whose ancestors this class is one of ("under").
                    under = tuple(("under", a) for a in sorted(cls.ancestors))
                    positions.append((("part", cls.key), *under))
            else:
                positions.append(None)
        shape = (len(elements), pattern.specificity)
        self.buckets.setdefault(shape, _Bucket()).add(order, positions)

    def candidates(self, pattern: Pattern) -> Iterable[int]:
        """The orders of indexed patterns that may overlap ``pattern``, ascending."""
        elements = pattern.elements
        if not all(e.op in _PLAIN for e in elements):
            return ()
        bucket = self.buckets.get((len(elements), pattern.specificity))
        if bucket is None:
            return ()
        return bucket.candidates([self._want(e) for e in elements])

    def _want(self, e: Element) -> Want:
        if e.op == LIT:
            return (True, (("lit", e.value),))
        if e.op == VAL:
            return (True, ())
        if e.op == PART:
            cls = self.classes.get(str(e.value))
            if cls is None:
                return (False, ())
            ancestors = tuple(("part", a) for a in sorted(cls.ancestors))
            return (False, (*ancestors, ("under", cls.key)))
        return None  # a variable meets any element but a class word
