"""Pattern subsumption: does every command one pattern matches also match another?

The checker uses it to find rules that can never be chosen: a rule is
shadowed when a rule tried before it (same head, no ``where`` guard)
matches everything it matches.

The test is *sound but incomplete*: :func:`subsumes` answers ``True`` only
when it can show the inclusion element by element, so a ``True`` is never a
false alarm; some real inclusions (e.g. two variables covering a
kind-then-colour reference) are not found. The specific pattern's elements
are treated as opaque tokens:

==================  =================================================
specific element    general elements that cover it
==================  =================================================
``on`` / ``12``     the same literal, ``?X``, or a segment
``?Y``, ``(…)``     ``?X`` or a segment (a ``(…)`` also by a covering
                    sub-pattern)
``pole ?A``         ``part ?B`` for ``part`` = ``pole`` or an ancestor,
                    or a segment (a reference is one *or two* words, so
                    ``?X`` alone does not cover it)
``$?Y``             only a segment
==================  =================================================

Repeated variables are respected: a general ``?X … ?X`` covers only when
the specific pattern has the same token in both places.
"""

from __future__ import annotations

from vrteach.lang.values import values_equal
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
from vrteach.world.parts import ClassRegistry

__all__ = ["subsumes"]

# A token names what one specific element stands for, so that repeated general
# variables can be checked for consistency: ("lit", key), ("val", value),
# ("var", name), ("part", name, class), ("seg", name), ("sub", id).
Token = tuple[object, ...]


def _token(e: Element) -> Token:
    if e.op == LIT:
        return ("lit", e.value)
    if e.op == VAL:
        return ("val", e.value)
    if e.op in (VAR, SAME):
        return ("var", e.var)
    if e.op in (PART, PART_SAME):
        return ("part", e.var)
    if e.op in (SEG, SEG_SAME):
        return ("seg", e.var)
    return ("sub", id(e.value))


def _same_token(a: Token, b: Token) -> bool:
    if a[0] != b[0]:
        return False
    if a[0] == "val":
        return values_equal(a[1], b[1])  # type: ignore[arg-type]
    return a[1] == b[1]


def subsumes(general: Pattern, specific: Pattern, classes: ClassRegistry) -> bool:
    """Whether every command ``specific`` matches is matched by ``general`` (same head)."""
    if general.head != specific.head:
        return False
    return _cover(general.elements, 0, specific.elements, 0, {}, classes)


def _cover(
    gen: tuple[Element, ...],
    i: int,
    spec: tuple[Element, ...],
    j: int,
    bound: dict[str, object],
    classes: ClassRegistry,
) -> bool:
    """Backtracking: ``gen[i:]`` covers ``spec[j:]`` given the general variables bound so far."""
    if i == len(gen):
        return j == len(spec)
    g = gen[i]
    if g.op == SEG:
        # A fresh segment absorbs any run of specific elements, whatever they are.
        for k in range(j, len(spec) + 1):
            trial = dict(bound)
            trial[str(g.var)] = tuple(_token(e) for e in spec[j:k])
            if _cover(gen, i + 1, spec, k, trial, classes):
                bound.clear()
                bound.update(trial)
                return True
        return False
    if g.op == SEG_SAME:
        run = bound.get(str(g.var))
        if not isinstance(run, tuple):
            return False
        k = j + len(run)
        if k > len(spec):
            return False
        tokens = [_token(e) for e in spec[j:k]]
        if not all(_same_token(a, b) for a, b in zip(tokens, run, strict=True)):
            return False
        return _cover(gen, i + 1, spec, k, bound, classes)
    if j == len(spec):
        return False
    s = spec[j]
    if s.op in (SEG, SEG_SAME):
        return False  # only a general segment covers a specific segment
    if not _covers_one(g, s, bound, classes):
        return False
    return _cover(gen, i + 1, spec, j + 1, bound, classes)


def _covers_one(g: Element, s: Element, bound: dict[str, object], classes: ClassRegistry) -> bool:
    """Whether one general element covers one (non-segment) specific element."""
    token = _token(s)
    if g.op == LIT:
        return s.op == LIT and s.value == g.value
    if g.op == VAL:
        return s.op == VAL and values_equal(g.value, s.value)  # type: ignore[arg-type]
    if g.op == VAR:
        if s.op in (PART, PART_SAME):
            return False  # a reference may be two words; ?X takes one
        bound[str(g.var)] = token
        return True
    if g.op == SAME:
        first = bound.get(str(g.var))
        return (
            isinstance(first, tuple) and s.op not in (PART, PART_SAME) and _same_token(first, token)
        )
    if g.op in (PART, PART_SAME):
        if s.op not in (PART, PART_SAME):
            return False
        cls = classes.get(str(s.value))
        if cls is None or not cls.is_a(str(g.value)):
            return False
        if g.op == PART:
            bound[str(g.var)] = token
            return True
        first = bound.get(str(g.var))
        return isinstance(first, tuple) and _same_token(first, token)
    if g.op == SUB:
        if s.op != SUB:
            return False
        gsub: Pattern = g.value  # type: ignore[assignment]
        ssub: Pattern = s.value  # type: ignore[assignment]
        return _cover(gsub.elements, 0, ssub.elements, 0, bound, classes)
    return False
