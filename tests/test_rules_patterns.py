"""The engine's pattern matchers agree with the general backtracking match, segments and all."""

from __future__ import annotations

from functools import cache

from hypothesis import given, settings
from hypothesis import strategies as st
from rules_cases import rules, world

from vrteach.lang.forms import List, SegVar, Symbol, Var
from vrteach.lang.values import Value
from vrteach.rules.patterns import Pattern, _match_general, compile_pattern
from vrteach.world.state import World

SEPARATORS = ["on", "into", "and", "at"]
WORDS = ["peg", "PEG", "green", "Green", "red", "pole", "ring", "blue", "table", "nowhere"]


def _pattern(elements: list[object]) -> Pattern:
    return compile_pattern(List((Symbol("cmd"), *elements)), rules().classes, "test")  # type: ignore[arg-type]


@cache
def _world() -> World:
    """One world for every example: matching only reads it (and remembers spellings)."""
    return world()


def _cmd(text: str) -> tuple[Value, ...]:
    return tuple(Symbol(word) for word in text.split())


def _general(pattern: Pattern, items: tuple[Value, ...]) -> list[tuple[str, Value]] | None:
    bindings: dict[str, Value] = {}
    if _match_general(pattern.ops, 0, items, 1, bindings, _world()):
        return list(bindings.items())
    return None


def _agree(pattern: Pattern, items: tuple[Value, ...]) -> list[tuple[str, Value]] | None:
    """Every matcher's bindings (their order too) are the general match's."""
    w = _world()
    expected = _general(pattern, items)
    assert pattern.match(items, w) == (dict(expected) if expected is not None else None)
    if pattern.min_len <= len(items) <= pattern.max_len:
        for matcher in (pattern.matcher, pattern.word_matcher):
            if matcher is pattern.word_matcher and not all(type(x) is Symbol for x in items):
                continue
            got = matcher(items, w)
            assert (list(got.items()) if got is not None else None) == expected
    return expected


def test_segments_split_at_the_first_separator_that_leaves_room() -> None:
    put = _pattern([SegVar("P"), Symbol("on"), SegVar("Q")])
    words = _cmd("cmd ring red ON pole on green")
    assert _agree(put, words) == [("Q", words[4:]), ("P", words[1:3])]
    assert _agree(put, _cmd("cmd ring red")) is None
    assert _agree(put, _cmd("cmd on")) == [("Q", ()), ("P", ())]
    three = _pattern(
        [SegVar("A"), Symbol("on"), Symbol("top"), SegVar("B"), Symbol("at"), SegVar("C")]
    )
    words = _cmd("cmd a on b on top c at on top at d")
    assert _agree(three, words) == [
        ("C", words[8:]),
        ("B", words[6:7]),
        ("A", words[1:4]),
    ]
    assert _agree(three, _cmd("cmd on top at")) is not None
    assert _agree(three, _cmd("cmd at on top")) is None


@st.composite
def _elements(draw: st.DrawFn) -> list[object]:
    names = iter("ABCDEFGH")
    out: list[object] = []
    for _ in range(draw(st.integers(0, 6))):
        kind = draw(st.integers(0, 5))
        if kind <= 1:
            out.append(SegVar(next(names)))
        elif kind == 2:
            out.append(Symbol(draw(st.sampled_from(SEPARATORS))))
        elif kind == 3:
            out += [Symbol(draw(st.sampled_from(["part", "pole", "ring"]))), Var(next(names))]
        elif kind == 4:
            out.append(Var(next(names)))
        elif out and draw(st.booleans()):
            out.append(draw(st.sampled_from(out)))  # a variable again, or a word
        else:
            out.append(Symbol(draw(st.sampled_from(SEPARATORS))))
    return out


@st.composite
def _separated(draw: st.DrawFn) -> list[object]:
    """Segments with separator words between them: the shape the scan takes."""
    out: list[object] = [SegVar("A")]
    for name in "BCD"[: draw(st.integers(0, 3))]:
        out += [
            Symbol(w) for w in draw(st.lists(st.sampled_from(SEPARATORS), min_size=1, max_size=2))
        ]
        out.append(SegVar(name))
    return out


@settings(max_examples=400, deadline=None)
@given(st.one_of(_separated(), _elements()), st.data())
def test_every_matcher_agrees_with_the_general_match(
    elements: list[object], data: st.DataObject
) -> None:
    pattern = _pattern(elements)
    parts = _world().parts
    token = st.one_of(
        st.sampled_from(SEPARATORS + [s.upper() for s in SEPARATORS] + WORDS).map(Symbol),
        st.sampled_from(parts),
        st.just(2.5),
    )
    tail = data.draw(st.lists(token, max_size=9))
    _agree(pattern, (Symbol("cmd"), *tail))
