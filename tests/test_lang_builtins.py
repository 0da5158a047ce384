"""Every special form and builtin, with exact results; the table covers the registry."""

from __future__ import annotations

import math
import re
import struct

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from vrteach.lang.errors import EvalError
from vrteach.lang.evaluator import Environment, Evaluator, format_value
from vrteach.lang.reader import read
from vrteach.lang.registry import core
from vrteach.lang.values import Vector, vector


def run(text: str) -> str:
    """The printed value of the forms of ``text`` (evaluated in order)."""
    env = Environment({"v": vector([1.0, 2.0, 3.0]), "n": 5, "name": "ring"})
    return format_value(Evaluator().eval_body(read(text, "<test>"), env))


# (expression, printed value); the first word after "(" names what is tested.
CASES: list[tuple[str, str]] = [
    # special forms
    ("(setq ?x 2)", "2"),
    ("(setq ?x 2 ?y (+ ?x 1)) (list ?x ?y)", "(2 3)"),
    ("(setq b 4) (+ b 1)", "5"),
    ("(let ((?a 1) (b (+ ?a 1))) (list ?a b))", "(1 2)"),
    ("(let ((?a 1)) (setq ?a 5) ?a)", "5"),
    ("(let ((?n 1)) ?n) ?n", "5"),
    ("(let ((?a 1)) (setq ?n 7)) ?n", "7"),
    ("(let () 3)", "3"),
    ("(if true 1 2)", "1"),
    ("(if false 1 2)", "2"),
    ("(if nil 1)", "nil"),
    ("(if 0 yes no)", "yes"),
    ('(if "" yes no)', "yes"),
    ("(if (list) yes no)", "yes"),
    ("(cond ((> 1 2) a) ((< 1 2) b) (else c))", "b"),
    ("(cond ((> 1 2) a))", "nil"),
    ("(cond (7))", "7"),
    ("(cond (false 1) (else 2 3))", "3"),
    ("(and)", "true"),
    ("(and 1 2)", "2"),
    ('(and 1 nil (error "not reached"))', "nil"),
    ("(or)", "false"),
    ('(or false 3 (error "not reached"))', "3"),
    ("(or false nil)", "nil"),
    ("(not nil)", "true"),
    ("(not 0)", "false"),
    ("(progn)", "nil"),
    ("(progn 1 2 3)", "3"),
    ("(setq ?i 0 ?s 0) (while (< ?i 5) (setq ?s (+ ?s ?i) ?i (+ ?i 1))) ?s", "10"),
    ("(while false 1)", "nil"),
    # arithmetic
    ("(+)", "0"),
    ("(+ 1 2 3)", "6"),
    ("(+ 1 2.5)", "3.5"),
    ("(+ 0.1 0.2)", "0.30000000000000004"),
    # added left to right, one IEEE operation at a time (not sum(): no 0 start, no compensation)
    ("(+ -0.0 -0.0)", "-0.0"),
    ("(+ -0.0)", "-0.0"),
    ("(+ 0.1 0.2 0.3)", "0.6000000000000001"),
    ("(+ 1e16 1.0 -1e16)", "0.0"),
    ("(- 5)", "-5"),
    ("(- 10 1 2)", "7"),
    ("(- 1.5 1)", "0.5"),
    ("(*)", "1"),
    ("(* 2 3 4)", "24"),
    ("(* 2 0.5)", "1.0"),
    ("(/ 6 3)", "2.0"),
    ("(/ 7 2)", "3.5"),
    ("(/ 4)", "0.25"),
    ("(/ 1 2 4)", "0.125"),
    ("(mod 7 3)", "1"),
    ("(mod -1 3)", "2"),
    ("(mod 7.5 2)", "1.5"),
    ("(abs -3)", "3"),
    ("(abs -2.5)", "2.5"),
    ("(min 3 1 2)", "1"),
    ("(min 1 1.0)", "1"),
    ("(max 3 1.5 2)", "3"),
    ("(round 2.5)", "3"),
    ("(round -2.5)", "-3"),
    ("(round 2.4)", "2"),
    ("(round 7)", "7"),
    ("(round 2.675 2)", "2.68"),
    ("(round 1.25 1)", "1.3"),
    ("(round 3 2)", "3.0"),
    ("(floor 2.7)", "2"),
    ("(floor -2.5)", "-3"),
    ("(floor 4)", "4"),
    ("(ceil 2.1)", "3"),
    ("(ceil -2.5)", "-2"),
    ("(sqrt 16)", "4.0"),
    ("(sqrt 2)", "1.4142135623730951"),
    # trigonometry
    ("(sin 30)", "0.5"),
    ("(sin 90)", "1.0"),
    ("(sin -90)", "-1.0"),
    ("(sin 180)", "0.0"),
    ("(sin 45)", "0.7071067811865475"),
    ("(cos 0)", "1.0"),
    ("(cos 60)", "0.5"),
    ("(cos 90)", "0.0"),
    ("(cos 450)", "0.0"),
    ("(tan 45)", "1.0"),
    ("(tan 0)", "0.0"),
    ("(tan 30)", "0.5773502691896257"),
    ("(sinr 0)", "0.0"),
    ("(sinr (/ pi 2))", "1.0"),
    ("(cosr 0)", "1.0"),
    ("(cosr pi)", "-1.0"),
    ("(tanr 0)", "0.0"),
    ("(asin 1)", "90.0"),
    ("(asin 0.5)", "30.0"),
    ("(asin -0.5)", "-30.0"),
    ("(asin 0.2)", "11.536959032815489"),
    ("(acos 0.5)", "60.0"),
    ("(acos -0.5)", "120.0"),
    ("(acos 0.2)", "78.46304096718453"),
    ("(atan -1)", "-45.0"),
    ("(atan 2)", "63.43494882292201"),
    ("(acos 0)", "90.0"),
    ("(acos -1)", "180.0"),
    ("(atan 1)", "45.0"),
    ("(atan 1 -1)", "135.0"),
    ("(atan2 -1 0)", "-90.0"),
    ("(atan2 0 -1)", "180.0"),
    # comparison
    ("(= 1 1.0)", "true"),
    ("(= 1 1 2)", "false"),
    ("(= RED red)", "true"),
    ('(= "a" "A")', "false"),
    ('(= "a" a)', "false"),
    ("(= true 1)", "false"),
    ("(= nil nil)", "true"),
    ("(= nil false)", "false"),
    ("(= (vec 1 2) (vec 1.0 2.0))", "true"),
    ("(= (vec 1 2) (vec 1 2 3))", "false"),
    ("(= (list 1 a) (list 1.0 A))", "true"),
    ("(/= 1 2)", "true"),
    ("(/= a A)", "false"),
    ("(< 1 2 3)", "true"),
    ("(< 1 3 2)", "false"),
    ("(<= 1 1 2)", "true"),
    ("(> 3 2.5)", "true"),
    ("(> 2 2)", "false"),
    ("(>= 2 2 1)", "true"),
    ("(>= 1 2)", "false"),
    # vectors
    ("(vec 1 2 3)", "(vec 1.0 2.0 3.0)"),
    ("(vec)", "(vec)"),
    ("(vec ?v 90 0)", "(vec 1.0 2.0 3.0 90.0 0.0)"),
    ("(v+ ?v (vec 1 1 1))", "(vec 2.0 3.0 4.0)"),
    ("(v+ ?v)", "(vec 1.0 2.0 3.0)"),
    ("(v- ?v (vec 1 1 1) (vec 0 1 0))", "(vec 0.0 0.0 2.0)"),
    ("(v- ?v)", "(vec -1.0 -2.0 -3.0)"),
    ("(v* ?v 2)", "(vec 2.0 4.0 6.0)"),
    ("(v* 0.5 ?v)", "(vec 0.5 1.0 1.5)"),
    ("(v* ?v ?v)", "(vec 1.0 4.0 9.0)"),
    ("(dot ?v (vec 1 0 1))", "4.0"),
    ("(cross (vec 1 0 0) (vec 0 1 0))", "(vec 0.0 0.0 1.0)"),
    ("(norm (vec 3 4))", "5.0"),
    # sequences
    ("(nth ?v 0)", "1.0"),
    ("(nth ?v 2)", "3.0"),
    ("(nth (list a b) 1)", "b"),
    ("(len ?v)", "3"),
    ("(len (list))", "0"),
    ('(len "ring")', "4"),
    ("(list)", "()"),
    ('(list 1 a "s" nil true (vec 1))', '(1 a "s" nil true (vec 1.0))'),
    # constants
    ("pi", "3.141592653589793"),
    ("(let ((pi 3)) pi)", "3"),
]


@pytest.mark.parametrize(("text", "expected"), CASES, ids=[c[0] for c in CASES])
def test_case(text: str, expected: str) -> None:
    assert run(text) == expected


def _tested_names() -> set[str]:
    names: set[str] = set()
    for text, _ in CASES:
        names.update(m.lower() for m in re.findall(r"\(([^\s()]+)", text))
        names.update(w for w in re.findall(r"[a-z]+", text) if w == "pi")
    return names


def test_every_special_form_builtin_and_constant_has_a_case() -> None:
    missing = sorted(set(core().names()) - _tested_names())
    assert missing == []


ERRORS: list[tuple[str, str, str]] = [
    ('(error "too far:" 3 (vec 1 2))', "eval/user", "<test>:1:1: too far: 3 (vec 1.0 2.0)"),
    ('(error "x")', "eval/user", "<test>:1:1: x"),
    ("(/ 1 0)", "eval/division-by-zero", "<test>:1:6: '/': division by zero"),
    ("(/ 0)", "eval/division-by-zero", "<test>:1:4: '/': division by zero"),
    ("(/ 1 2 0.0)", "eval/division-by-zero", "<test>:1:8: '/': division by zero"),
    ("(mod 1 0)", "eval/division-by-zero", "<test>:1:8: 'mod': division by zero"),
    ("(sqrt -1)", "eval/domain", "<test>:1:7: 'sqrt': square root of a negative number"),
    ("(asin 2)", "eval/domain", "<test>:1:7: 'asin': asin is defined from -1 to 1"),
    ("(acos -1.5)", "eval/domain", "<test>:1:7: 'acos': acos is defined from -1 to 1"),
    ("(tan 90)", "eval/domain", "<test>:1:6: 'tan': tangent of 90 + k·180 degrees is infinite"),
    ("(tan -270)", "eval/domain", "<test>:1:6: 'tan': tangent of 90 + k·180 degrees is infinite"),
    ("(round 1.5 16)", "eval/domain", "<test>:1:12: 'round': decimals must be from 0 to 15"),
    (
        "(* 1e308 1e308)",
        "eval/overflow",
        "<test>:1:1: '*': the result is not a finite number (inf)",
    ),
    (
        "(+ 1e308 1e308)",
        "eval/overflow",
        "<test>:1:1: '+': the result is not a finite number (inf)",
    ),
    (
        "(* 4294967296 4294967296 4)",
        "eval/overflow",
        "<test>:1:1: '*': integer result is out of range (beyond ±2**63)",
    ),
    (
        "(+ 100000000000000000000000000000 1)",
        "eval/overflow",
        "<test>:1:1: '+': integer result is out of range (beyond ±2**63)",
    ),
    (
        "(sin 1" + "0" * 400 + ")",
        "eval/overflow",
        "<test>:1:6: 'sin': integer is too large for a float",
    ),
    (
        "(round 1e300)",
        "eval/overflow",
        "<test>:1:1: 'round': integer result is out of range (beyond ±2**63)",
    ),
    (
        "(v* (vec 1e308) 1e308)",
        "eval/overflow",
        "<test>:1:1: 'v*': the result has a non-finite element",
    ),
    (
        "(v+ (vec 1 2) (vec 1 2 3))",
        "eval/length",
        "<test>:1:15: 'v+': vectors of different lengths (2 and 3)",
    ),
    (
        "(dot (vec 1) (vec 1 2))",
        "eval/length",
        "<test>:1:14: 'dot': vectors of different lengths (1 and 2)",
    ),
    (
        "(cross (vec 1 2) (vec 1 2 3))",
        "eval/length",
        "<test>:1:8: 'cross': cross needs 3-vectors, this one has 2 elements",
    ),
    ("(v* 2 3)", "eval/type", "<test>:1:1: 'v*': one argument must be a vector"),
    (
        "(nth ?v 3)",
        "eval/index",
        "<test>:1:9: 'nth': index 3 is out of range for 3 elements (from 0 to 2)",
    ),
    (
        "(nth ?v -1)",
        "eval/index",
        "<test>:1:9: 'nth': index -1 is out of range for 3 elements (from 0 to 2)",
    ),
    (
        "(nth (list) 0)",
        "eval/index",
        "<test>:1:13: 'nth': index 0 is out of range: the sequence is empty",
    ),
    (
        '(+ 1 "a")',
        "eval/type",
        "<test>:1:6: '+': argument 2 must be a number, not a string (\"a\")",
    ),
    (
        "(+ 1 true)",
        "eval/type",
        "<test>:1:6: '+': argument 2 must be a number, not a boolean (true)",
    ),
    ("(< 1 red)", "eval/type", "<test>:1:6: '<': argument 2 must be a number, not a symbol (red)"),
    (
        "(nth ?v 1.0)",
        "eval/type",
        "<test>:1:9: 'nth': argument 2 must be an integer, not a float (1.0)",
    ),
    (
        "(len 3)",
        "eval/type",
        "<test>:1:6: 'len': argument 1 must be a vector, a list or a string, not an integer (3)",
    ),
    (
        "(v+ (vec 1) (list 1))",
        "eval/type",
        "<test>:1:13: 'v+': argument 2 must be a vector, not a list ((1))",
    ),
    (
        "(error 3)",
        "eval/type",
        "<test>:1:8: 'error': argument 1 must be a string, not an integer (3)",
    ),
    ("(sqrt 1 2)", "eval/arity", "<test>:1:1: 'sqrt' takes 1 argument, got 2"),
    ("(nth ?v)", "eval/arity", "<test>:1:1: 'nth' takes 2 arguments, got 1"),
    ("(-)", "eval/arity", "<test>:1:1: '-' takes at least 1 argument, got 0"),
    ("(round 1 2 3)", "eval/arity", "<test>:1:1: 'round' takes 1 or 2 arguments, got 3"),
    ("(= 1)", "eval/arity", "<test>:1:1: '=' takes at least 2 arguments, got 1"),
    ("(if 1)", "eval/arity", "<test>:1:1: 'if' takes 2 or 3 arguments, got 1"),
    ("(not 1 2)", "eval/arity", "<test>:1:1: 'not' takes 1 argument, got 2"),
    ("(cond)", "eval/arity", "<test>:1:1: 'cond' takes at least 1 argument, got 0"),
    ("(while)", "eval/arity", "<test>:1:1: 'while' takes at least 1 argument, got 0"),
    ("(setq ?x 1 ?y)", "eval/malformed", "<test>:1:12: 'setq': ?y has no value to assign"),
    (
        "(setq 1 2)",
        "eval/malformed",
        "<test>:1:7: 'setq' cannot bind this: a target is a variable ?x or a symbol",
    ),
    (
        "(setq $?x 2)",
        "eval/malformed",
        "<test>:1:7: 'setq' cannot bind a segment variable: a target is a variable ?x or a symbol",
    ),
    ("(let ?x 1)", "eval/malformed", "<test>:1:6: 'let' needs a list of bindings first"),
    ("(let (?a 1) 2)", "eval/malformed", "<test>:1:7: a 'let' binding is (?name value)"),
    ("(let ((?a)) 2)", "eval/malformed", "<test>:1:7: a 'let' binding is (?name value)"),
    ("(cond (1) 2)", "eval/malformed", "<test>:1:11: a 'cond' clause is a list (test body…)"),
    ("(cond ())", "eval/malformed", "<test>:1:7: a 'cond' clause is a list (test body…)"),
]


@pytest.mark.parametrize(("text", "code", "message"), ERRORS, ids=[e[0][:40] for e in ERRORS])
def test_error(text: str, code: str, message: str) -> None:
    with pytest.raises(EvalError) as caught:
        run(text)
    assert caught.value.code == code
    assert str(caught.value) == message


def test_builtin_results_are_vectors_of_floats() -> None:
    env = Environment()
    value = Evaluator().eval_body(read("(v+ (vec 1 2) (vec 3 4))"), env)
    assert type(value) is Vector and value == Vector([4.0, 6.0])
    assert [type(x) for x in value] == [float, float]  # type: ignore[union-attr]


def test_vectors_given_to_builtins_are_not_changed() -> None:
    v = vector([1.0, 2.0])
    env = Environment({"v": v})
    Evaluator().eval_body(read("(v+ ?v ?v) (v- ?v ?v) (v* ?v 3)"), env)
    assert list(v) == [1.0, 2.0]


# --- arithmetic on floats: the fast paths give the general rule's answers ----------

_NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e308, -1e308, 5e-324]),
    st.integers(-(2**64), 2**64),
)


def _model(op: str, x: float, y: float) -> tuple[str, object]:
    """``(op x y)`` by the documented rules: one operation, finite or an error."""
    if op == "/":
        if y == 0:
            return ("error", "eval/division-by-zero")
        r: float = float(x) / float(y)
    else:
        r = {"+": x + y, "-": x - y, "*": x * y}[op]
    if type(r) is float and not math.isfinite(r):
        return ("error", "eval/overflow")
    if type(r) is int and not -(2**63) <= r <= 2**63:
        return ("error", "eval/overflow")
    return (type(r).__name__, struct.pack("<d", r) if type(r) is float else r)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(["+", "-", "*", "/"]), _NUMBERS, _NUMBERS)
@example("+", -0.0, -0.0)
@example("-", -0.0, 0.0)
@example("*", -0.0, 5.0)
@example("/", 1.0, -0.0)
@example("*", 1e200, 1e200)
@example("+", math.inf, -math.inf)
@example("*", 2**63 + 1, 0.0)  # an argument beyond the integer range, a finite product
def test_two_number_arithmetic_is_one_operation_or_an_error(op: str, x: float, y: float) -> None:
    expected = _model(op, x, y)
    env = Environment({"x": x, "y": y})
    try:
        value = Evaluator().eval_body(read(f"({op} ?x ?y)"), env)
    except EvalError as exc:
        got: tuple[str, object] = ("error", exc.code)
    else:
        got = (type(value).__name__, struct.pack("<d", value) if type(value) is float else value)
    assert got == expected
