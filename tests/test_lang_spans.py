"""Spans kept compactly in forms: exactly the spans they were given, and where the text is."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Iterator

from hypothesis import given, settings
from hypothesis import strategies as st
from lang_strategies import texts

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
from vrteach.lang.reader import read, read_source, read_source_lark
from vrteach.lang.span import Source, Span


def _walk(forms: list[Form]) -> Iterator[Form]:
    stack = list(reversed(forms))
    while stack:
        form = stack.pop()
        yield form
        if isinstance(form, List):
            stack.extend(reversed(form.items))
        elif isinstance(form, Send):
            stack.extend(reversed((form.receiver, form.message, *form.args)))


def _located(form: Form) -> tuple[str, Span | None, object]:
    span = form.span
    return (type(form).__name__, span, span.source if span is not None else None)


SOURCE = Source("<held>", "x" * 64)
KINDS = ["symbol", "var", "segvar", "int", "float", "str", "bool", "nil", "list", "send"]
OFFSETS = st.one_of(st.integers(-5, 70), st.integers(-(2**70), 2**70))


@settings(max_examples=300, deadline=None)
@given(
    st.one_of(st.none(), st.just(SOURCE)),
    OFFSETS,
    OFFSETS,
    st.sampled_from(
        ["symbol", "var", "segvar", "int", "float", "str", "bool", "nil", "list", "send"]
    ),
)
def test_a_form_gives_back_exactly_the_span_it_was_made_with(
    source: Source | None, start: int, end: int, kind: str
) -> None:
    span = Span(source, start, end)
    a = Symbol("a")
    made: Form = {
        "symbol": lambda: Symbol("a", span),
        "var": lambda: Var("a", span),
        "segvar": lambda: SegVar("a", span),
        "int": lambda: Int(1, span),
        "float": lambda: Float(1.5, span),
        "str": lambda: Str("s", span),
        "bool": lambda: Bool(True, span),
        "nil": lambda: Nil(span),
        "list": lambda: List((a,), span),
        "send": lambda: Send(a, a, (), span),
    }[kind]()
    assert made.span == span
    assert made.span is not None and made.span.source is source
    assert type(made.span) is Span
    # Spans take no part in equality or hashing.
    bare = Symbol("a") if kind == "symbol" else None
    if bare is not None:
        assert made == bare and hash(made) == hash(bare)


def test_forms_built_in_code_have_no_span() -> None:
    assert [f.span for f in (Symbol("a"), List(()), Send(Int(1), Symbol("m")), Nil())] == [None] * 4


@settings(max_examples=200, deadline=None)
@given(texts())
def test_the_scanners_spans_are_the_reference_readers(text: str) -> None:
    # The reference builds every form through the public constructors, from Span objects.
    source = Source("<t>", text)
    fast = [_located(f) for f in _walk(read_source(source))]
    assert fast == [_located(f) for f in _walk(read_source_lark(source))]


@settings(max_examples=200, deadline=None)
@given(texts())
def test_every_forms_span_covers_its_own_text(text: str) -> None:
    source = Source("<t>", text)
    for form in _walk(read_source(source)):
        span = form.span
        assert span is not None and span.source is source
        assert read(span.text()) == [form]
        assert (span.line, span.column) == source.position(span.start)


def test_a_long_text_keeps_its_offsets() -> None:
    text = "\n" * 100_000 + "  (a [b c] ?d)"
    (form,) = read(text, "<far>")
    assert isinstance(form, List)
    assert [(f.span.start, f.span.end) for f in _walk([form]) if f.span is not None] == [
        (100_002, 100_014),
        (100_003, 100_004),
        (100_005, 100_010),
        (100_006, 100_007),
        (100_008, 100_009),
        (100_011, 100_013),
    ]
    assert form.span is not None and form.span.location() == "<far>:100001:3"


@settings(max_examples=100, deadline=None)
@given(texts())
def test_pickled_and_copied_forms_keep_their_spans(text: str) -> None:
    forms = read(text, "<t>")
    for again in (pickle.loads(pickle.dumps(forms)), copy.deepcopy(forms), copy.copy(forms)):
        assert again == forms
        spans = [(f.span.source.text, f.span.start, f.span.end) for f in _walk(again) if f.span]
        assert spans == [(text, f.span.start, f.span.end) for f in _walk(forms) if f.span]
        assert [type(f) for f in _walk(again)] == [type(f) for f in _walk(forms)]
        assert [f.words for f in _walk(again) if isinstance(f, List)] == [
            f.words for f in _walk(forms) if isinstance(f, List)
        ]
