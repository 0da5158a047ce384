"""The printer: round-trips through the reader, pretty layout, JSON, unprintable forms."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from lang_strategies import forms

from vrteach.lang.errors import PrintError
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
    lst,
    sym,
)
from vrteach.lang.printer import pretty, to_json, to_text, to_texts
from vrteach.lang.reader import read, read_one


@settings(max_examples=400, deadline=None)
@given(forms)
def test_to_text_round_trips(form: Form) -> None:
    assert read(to_text(form)) == [form]


@settings(max_examples=300, deadline=None)
@given(forms)
def test_pretty_round_trips_at_any_width(form: Form) -> None:
    for width in (20, 80):
        assert read(pretty(form, width)) == [form]


@settings(max_examples=200, deadline=None)
@given(forms)
def test_to_text_is_one_line(form: Form) -> None:
    assert "\n" not in to_text(form)


def test_atoms() -> None:
    text = to_text(
        lst(
            sym("MP"),
            Var("X"),
            SegVar("rest"),
            Int(-3),
            Float(0.5),
            Float(1e-05),
            Float(1e16),
            Str('a"\\\n\t\r'),
            Bool(True),
            Bool(False),
            Nil(),
        )
    )
    assert text == '(MP ?X $?rest -3 0.5 1e-05 1e+16 "a\\"\\\\\\n\\t\\r" true false nil)'


def test_send() -> None:
    assert to_text(Send(Var("A"), sym("position-get"), (Int(1),))) == "[?A position-get 1]"


def test_pretty_hangs_arguments_under_a_short_head() -> None:
    form = read_one(
        "(defrule put_ring_to_pole (pattern (put ring ?A to pole ?B)) "
        "(into (move_along_down ?B) (GO) (move_along_up ?B)))"
    )
    assert pretty(form, 40) == (
        "(defrule put_ring_to_pole\n"
        "  (pattern (put ring ?A to pole ?B))\n"
        "  (into (move_along_down ?B)\n"
        "        (GO)\n"
        "        (move_along_up ?B)))"
    )


def test_pretty_keeps_short_forms_on_one_line() -> None:
    assert pretty(read_one("(a (b c) [d e])")) == "(a (b c) [d e])"


def test_pretty_with_a_long_head_puts_items_under_it() -> None:
    form = lst(lst(sym("a" * 30)), *(sym("b" * 10) for _ in range(3)))
    assert pretty(form, 30) == "((" + "a" * 30 + ")\n " + "\n ".join(["b" * 10] * 3) + ")"


def test_to_texts() -> None:
    assert to_texts([sym("a"), lst(sym("b"))], pretty_width=None) == "a\n(b)\n"


@pytest.mark.parametrize(
    ("form", "code"),
    [
        (Float(float("inf")), "print/not-finite"),
        (Float(float("nan")), "print/not-finite"),
        (Symbol("12"), "print/symbol"),
        (Symbol("true"), "print/symbol"),
        (Symbol("a b"), "print/symbol"),
        (Symbol(""), "print/symbol"),
        (Var("1"), "print/var"),
        (SegVar("a b"), "print/var"),
    ],
)
def test_unprintable_forms(form: Form, code: str) -> None:
    with pytest.raises(PrintError) as caught:
        to_text(form)
    assert caught.value.code == code


def test_unprintable_symbol_message() -> None:
    with pytest.raises(PrintError) as caught:
        to_text(Symbol("-5"))
    assert str(caught.value) == "symbol '-5' has no readable text"


def test_to_json_with_spans() -> None:
    form = read_one('(a [?x m 1] "s")', "t.vrl")
    data = to_json(form)
    assert data["type"] == "list"
    assert data["span"] == {
        "file": "t.vrl",
        "line": 1,
        "column": 1,
        "end_line": 1,
        "end_column": 17,
    }
    items = data["items"]
    assert isinstance(items, list)
    assert items[0] == {
        "type": "symbol",
        "span": {"file": "t.vrl", "line": 1, "column": 2, "end_line": 1, "end_column": 3},
        "name": "a",
    }
    send = items[1]
    assert send["type"] == "send"
    assert send["receiver"]["type"] == "variable" and send["receiver"]["name"] == "x"
    assert send["message"]["name"] == "m"
    assert send["args"][0]["value"] == 1 and send["args"][0]["type"] == "integer"
    assert items[2]["type"] == "string" and items[2]["value"] == "s"


def test_to_json_of_forms_built_in_code() -> None:
    assert to_json(List((SegVar("r"), Nil(), Bool(False), Float(1.5)))) == {
        "type": "list",
        "span": None,
        "items": [
            {"type": "segment-variable", "span": None, "name": "r"},
            {"type": "nil", "span": None},
            {"type": "boolean", "span": None, "value": False},
            {"type": "float", "span": None, "value": 1.5},
        ],
    }
