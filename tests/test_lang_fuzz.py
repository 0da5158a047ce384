"""Fuzzing the reader: it returns forms or raises ReadError, and the fast scanner
agrees with lark's LALR parser on forms, spans and errors."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lang_strategies import near_miss_texts, texts

from vrteach.lang.errors import ReadError
from vrteach.lang.forms import Form, List, Send
from vrteach.lang.reader import MAX_NESTING, read_source, read_source_lark
from vrteach.lang.span import Source

_SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _spans(form: Form) -> object:
    """The form's span offsets, nested like the form."""
    here = (type(form).__name__, form.span.start, form.span.end) if form.span else None
    if isinstance(form, List):
        return (here, [_spans(item) for item in form.items])
    if isinstance(form, Send):
        parts = [form.receiver, form.message, *form.args]
        return (here, [_spans(item) for item in parts])
    return here


def _outcome(reader: object, text: str) -> object:
    """What a reader makes of ``text``: forms with spans, or the error's code and place."""
    try:
        forms = reader(Source("fuzz", text))  # type: ignore[operator]
    except ReadError as error:
        span = (error.span.start, error.span.end) if error.span is not None else None
        return ("error", error.code, span, error.message)
    return ("forms", forms, [_spans(f) for f in forms])


def _check(text: str) -> None:
    fast = _outcome(read_source, text)
    lark = _outcome(read_source_lark, text)
    assert fast == lark
    # The catch-all means the diagnosis missed a kind of mistake.
    assert fast[1] != "read/syntax"


@_SETTINGS
@given(texts())
def test_generated_texts_read_the_same_both_ways(text: str) -> None:
    outcome = _outcome(read_source, text)
    assert outcome[0] == "forms"
    _check(text)


@_SETTINGS
@given(near_miss_texts())
def test_near_miss_texts(text: str) -> None:
    _check(text)


@_SETTINGS
@given(st.text(alphabet=st.sampled_from('()[] ?$"\\;\n.-+1aZ#e_'), max_size=30))
def test_texts_of_the_syntax_characters(text: str) -> None:
    _check(text)


@_SETTINGS
@given(
    st.sampled_from(
        ["", "(", "[a", ":", ":?=", "a:", "?", "$?", "\xa0", '"', "\\", "(..1)?", "-..5 ?"]
    )
)
def test_single_tokens(text: str) -> None:
    _check(text)


@_SETTINGS
@given(st.text(max_size=40))
def test_random_text(text: str) -> None:
    _check(text)


@_SETTINGS
@given(st.binary(max_size=60))
def test_random_bytes(data: bytes) -> None:
    _check(data.decode("utf-8", errors="replace"))
    _check(data.decode("latin-1"))


def test_nesting_reads_to_the_limit_and_no_deeper() -> None:
    depth = MAX_NESTING
    (form,) = read_source(Source("deep", "(" * depth + ")" * depth))
    for _ in range(depth - 1):
        assert isinstance(form, List)
        form = form.items[0]
    assert form == List(())
    for reader in (read_source, read_source_lark):
        with pytest.raises(ReadError) as caught:
            reader(Source("deep", "(" * 50_000 + ")" * 50_000))
        assert caught.value.code == "read/too-deep"
        assert caught.value.span is not None
        assert (caught.value.span.start, caught.value.span.end) == (depth, depth + 1)
        assert "opens level 101" in caught.value.message


@pytest.mark.parametrize(
    "text",
    ["[1.(1797879049355254e+293 ?A] ", "(1.(1e400)", "1.(1e400", "(a 1e400))", "(a " + "9" * 5000],
)
def test_a_number_out_of_range_before_a_bracket_error_is_reported_first(text: str) -> None:
    # Found by hypothesis: the fast scanner reported the bracket, lark the number.
    _check(text)
    with pytest.raises(ReadError) as info:
        read_source(Source("fuzz", text))
    assert info.value.code == "read/number-range"
