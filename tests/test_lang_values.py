"""Values: printing, conversion to forms, equality, truth, type names."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from lang_strategies import forms

from vrteach.lang.errors import PrintError
from vrteach.lang.forms import Float, Form, Int, List, Nil, Str, Symbol
from vrteach.lang.printer import to_text
from vrteach.lang.reader import read_one
from vrteach.lang.values import (
    Vector,
    describe,
    format_value,
    truthy,
    type_name,
    value_to_form,
    values_equal,
    vector,
)


class Thing:
    """A receiver without a repr of its own."""

    def vrteach_messages(self) -> tuple[str, ...]:
        return ()

    def vrteach_send(self, message: str, args: object, call: object) -> None:
        return None


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (1, "1"),
        (-2.5, "-2.5"),
        (1e-05, "1e-05"),
        (0.1 + 0.2, "0.30000000000000004"),
        ('a"b\n', '"a\\"b\\n"'),
        (True, "true"),
        (False, "false"),
        (None, "nil"),
        (Symbol("PEG"), "PEG"),
        (vector([1, 2.5]), "(vec 1.0 2.5)"),
        (vector([]), "(vec)"),
        ((1, Symbol("a"), ("s", None)), '(1 a ("s" nil))'),
        ((), "()"),
        (Thing(), "#<Thing>"),
        (float("inf"), "inf"),
    ],
)
def test_format_value(value: object, text: str) -> None:
    assert format_value(value) == text  # type: ignore[arg-type]


def test_value_to_form() -> None:
    assert value_to_form(vector([1, 2])) == List((Symbol("vec"), Float(1.0), Float(2.0)))
    assert value_to_form((1, "s", None)) == List((Int(1), Str("s"), Nil()))
    symbol = read_one("red", "t.vrl")
    assert value_to_form(symbol) is symbol  # a symbol keeps its span


@pytest.mark.parametrize(
    ("value", "code"), [(Thing(), "print/receiver"), (float("nan"), "print/not-finite")]
)
def test_value_to_form_refuses(value: object, code: str) -> None:
    with pytest.raises(PrintError) as caught:
        value_to_form(value)  # type: ignore[arg-type]
    assert caught.value.code == code


@settings(max_examples=200, deadline=None)
@given(forms)
def test_format_value_of_a_symbol_or_literal_is_its_text(form: Form) -> None:
    if isinstance(form, (Int, Float, Str, Symbol, Nil)):
        value = None if isinstance(form, Nil) else form if isinstance(form, Symbol) else form.value
        assert format_value(value) == to_text(form)


def test_values_equal() -> None:
    assert values_equal(1, 1.0)
    assert not values_equal(True, 1) and not values_equal(0, False)
    assert values_equal(Symbol("Red"), Symbol("RED"))
    assert not values_equal(Symbol("red"), "red")
    assert values_equal(vector([1, 2]), vector([1.0, 2.0]))
    assert not values_equal(vector([1, 2]), vector([1, 2, 3]))
    assert values_equal((1, (Symbol("a"),)), (1.0, (Symbol("A"),)))
    assert not values_equal((1,), (1, 2))
    thing = Thing()
    assert values_equal(thing, thing) and not values_equal(thing, Thing())
    assert values_equal(None, None) and not values_equal(None, False)


def test_truth() -> None:
    assert [truthy(v) for v in (None, False, 0, "", (), True, Symbol("no"))] == [
        False,
        False,
        True,
        True,
        True,
        True,
        True,
    ]


def test_type_names_and_describe() -> None:
    assert [type_name(v) for v in (True, 1, 1.0, "s", None, Symbol("a"), vector([1]), ())] == [
        "a boolean",
        "an integer",
        "a float",
        "a string",
        "nil",
        "a symbol",
        "a vector",
        "a list",
    ]
    assert type_name(Thing()) == "a Thing object"
    assert type_name(object()) == "a Python object"
    assert describe("x" * 100) == 'a string ("' + "x" * 38 + "…)"
    assert describe(None) == "nil"


def test_vectors_are_immutable_tuples_of_floats() -> None:
    v = vector([1, 2])
    assert type(v) is Vector and isinstance(v, tuple)
    assert [type(x) for x in v] == [float, float] and list(v) == [1.0, 2.0]
    assert vector(np.array([1, 2], dtype=np.int64)) == v
    assert Vector([True, 2]) == v
    with pytest.raises(TypeError):
        v[0] = 3.0  # type: ignore[index]


def test_a_vector_is_never_a_list() -> None:
    v = vector([1.0, 2.0])
    assert v != (1.0, 2.0) and not v == (1.0, 2.0)  # noqa: SIM201
    assert v == vector([1.0, 2.0]) and hash(v) == hash(vector([1, 2]))
    assert format_value((v, (1.0, 2.0))) == "((vec 1.0 2.0) (1.0 2.0))"
    assert not values_equal(v, (1.0, 2.0)) and values_equal(v, vector([1, 2]))
    assert not values_equal(vector([math.nan]), vector([math.nan]))
    with pytest.raises(TypeError, match="add vectors with v\\+"):
        v + v
    with pytest.raises(TypeError, match="add vectors with v\\+"):
        (1.0,) + v  # noqa: RUF005
    with pytest.raises(TypeError, match="scale vectors with v\\*"):
        v * 2
