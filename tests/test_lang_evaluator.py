"""The evaluator: environments, evaluation rules, sends, errors, limits and safety."""

from __future__ import annotations

import re
import sys
from collections.abc import Sequence

import numpy as np
import pytest

from vrteach.lang.errors import EvalError, InternalError, LimitError, PrintError, UserError
from vrteach.lang.evaluator import (
    Call,
    Environment,
    Evaluator,
    Limits,
    Value,
    evaluate,
    evaluate_text,
    format_value,
)
from vrteach.lang.forms import Form, Int, List, Symbol, Var
from vrteach.lang.printer import to_text
from vrteach.lang.reader import read, read_one
from vrteach.lang.registry import CORE, NUMBER, Fail, reference
from vrteach.lang.values import (
    Receiver,
    Vector,
    is_receiver,
    value_to_form,
    values_equal,
    vector,
)


class Pole:
    """A test receiver: a red pole with a position and a recursive method."""

    def __init__(self) -> None:
        self.position = vector([100.0, 50.0, 30.0])
        self.calls: list[Call] = []

    def __repr__(self) -> str:
        return "pole red"

    def vrteach_messages(self) -> Sequence[str]:
        return ("position-get", "height", "count-down", "fan", "broken", "odd", "numpy", "raise")

    def vrteach_send(self, message: str, args: Sequence[Value], call: Call) -> Value:
        self.calls.append(call)
        if message == "position-get":
            return self.position
        if message == "height":
            return 30 if not args else args[0]
        if message == "count-down":
            # A method written in the DSL: recursion through sends.
            body = read_one("(if (> ?n 0) [self count-down (- ?n 1)] done)", "pole.vrl")
            return call.evaluator.eval(body, Environment({"self": self, "n": args[0]}))
        if message == "fan":
            body = read_one("(if (> ?n 0) (+ [self fan (- ?n 1)] [self fan (- ?n 1)]) 1)")
            return call.evaluator.eval(body, Environment({"self": self, "n": args[0]}))
        if message == "broken":
            raise KeyError("oops")
        if message == "odd":
            return {"a": 1}  # type: ignore[return-value]
        if message == "numpy":
            return [np.float64(1.5), np.int64(2), np.bool_(True), np.array([1, 2])]  # type: ignore[return-value]
        if message == "raise":
            raise EvalError("the pole refuses", call.span, code="world/refused")
        raise AssertionError(message)


@pytest.fixture
def pole() -> Pole:
    return Pole()


def ev(text: str, env: Environment | None = None, limits: Limits | None = None) -> Value:
    return evaluate_text(text, "<test>", env=env, limits=limits)


# --- environments --------------------------------------------------------------


def test_environment_lookup_define_assign_child() -> None:
    outer = Environment({"a": 1})
    inner = outer.child({"b": 2})
    assert inner.lookup("a") == 1 and inner.lookup("b") == 2
    assert inner.has("a") and not outer.has("b")
    inner.assign("a", 10)  # the nearest scope that binds it
    assert outer.lookup("a") == 10 and "a" not in inner.vars
    inner.assign("c", 3)  # unbound: the current scope
    assert inner.lookup("c") == 3 and not outer.has("c")
    inner.define("a", 5)  # shadows
    assert inner.lookup("a") == 5 and outer.lookup("a") == 10
    assert inner.names() == ["a", "b", "c"]


def test_environment_lookup_of_unbound_name() -> None:
    with pytest.raises(EvalError) as caught:
        Environment().lookup("X")
    assert caught.value.code == "eval/unbound"
    assert str(caught.value) == "unbound variable ?X"


def test_environment_copies_its_bindings() -> None:
    bindings = {"a": 1}
    env = Environment(bindings)
    env.define("b", 2)
    assert bindings == {"a": 1}


# --- evaluation rules --------------------------------------------------------------


def test_literals_evaluate_to_themselves() -> None:
    assert [ev(t) for t in ["1", "-2.5", '"s"', "true", "false", "nil"]] == [
        1,
        -2.5,
        "s",
        True,
        False,
        None,
    ]


def test_variables_are_bound_without_question_mark_and_case_sensitively() -> None:
    env = Environment({"A": 1, "a": 2})
    assert ev("?A", env) == 1 and ev("?a", env) == 2
    assert ev("$?A", env) == 1  # a segment variable names the same binding


def test_bare_symbols_evaluate_to_a_binding_under_their_key_or_to_themselves() -> None:
    env = Environment({"self": 7})
    assert ev("SELF", env) == 7
    value = ev("Red", env)
    assert value == Symbol("Red") and isinstance(value, Symbol)
    assert ev("pi") == pytest.approx(3.141592653589793)


def test_symbol_value_keeps_its_span() -> None:
    value = ev("green")
    assert isinstance(value, Symbol) and value.span is not None
    assert value.span.location() == "<test>:1:1"


def test_empty_list_is_the_empty_list() -> None:
    assert ev("()") == ()


def test_setq_and_let_bind_variable_and_symbol_names_alike() -> None:
    env = Environment()
    ev("(setq ?X 1 y 2)", env)
    assert env.vars == {"X": 1, "y": 2}
    assert ev("(+ ?y Y)", env) == 4


def test_heads_match_case_insensitively() -> None:
    assert ev("(SETQ ?x (V+ (VEC 1) (Vec 2)))") is not None
    assert format_value(ev("(IF TRUE (Nth (List 1 2) 1) 0)")) == "2"


def test_evaluate_convenience_and_steps() -> None:
    assert evaluate(List((Symbol("+"), Int(1), Int(2)))) == 3
    evaluator = Evaluator()
    env = Environment({"x": 2})
    evaluator.eval(read_one("(* ?x (+ 1 2))"), env)
    assert evaluator.steps == 5
    evaluator.eval_body(read("1 2"), env)
    assert evaluator.steps == 7
    evaluator.reset()
    assert evaluator.steps == 0 and evaluator.depth == 0


def test_eval_body_of_nothing_is_nil() -> None:
    assert Evaluator().eval_body([], Environment()) is None


# --- sends ---------------------------------------------------------------------


def test_send_to_a_receiver(pole: Pole) -> None:
    env = Environment({"A": pole})
    assert is_receiver(pole) and isinstance(pole, Receiver)
    value = ev("(setq ?X [?A position-get]) (> (nth ?X 2) 10.5)", env)
    assert value is True
    assert format_value(env.lookup("X")) == "(vec 100.0 50.0 30.0)"
    assert ev("[?A HEIGHT (+ 1 2)]", env) == 3  # messages match by key
    call = pole.calls[-1]
    assert call.evaluator is not None and call.env is env
    assert call.span is not None and call.span.text() == "[?A HEIGHT (+ 1 2)]"


def test_recursion_through_sends(pole: Pole) -> None:
    env = Environment({"A": pole})
    assert ev("[?A count-down 20]", env) == Symbol("done")


def test_receiver_values_are_normalised(pole: Pole) -> None:
    value = ev("[?A numpy]", Environment({"A": pole}))
    assert isinstance(value, tuple)
    assert [type(v) for v in value] == [float, int, bool, Vector]
    assert format_value(value) == "(1.5 2 true (vec 1.0 2.0))"


def test_receivers_errors_pass_through(pole: Pole) -> None:
    with pytest.raises(EvalError) as caught:
        ev("(+ 1 [?A raise])", Environment({"A": pole}))
    assert caught.value.code == "world/refused"
    assert caught.value.render() == (
        "<test>:1:6: the pole refuses\n"
        "    (+ 1 [?A raise])\n"
        "         ^~~~~~~~~~\n"
        "  in (+ 1 [?A raise]) at <test>:1:1"
    )


def test_a_receiver_bug_is_an_internal_error(pole: Pole) -> None:
    env = Environment({"A": pole})
    with pytest.raises(InternalError) as crashed:
        ev("[?A broken]", env)
    assert str(crashed.value) == (
        "internal error (this is a bug in vrteach, please report it): "
        "Pole failed to answer 'broken': KeyError: 'oops'"
    )
    with pytest.raises(InternalError) as odd:
        ev("[?A odd]", env)
    assert "Pole answered 'odd' with a Python dict, which is not a DSL value" in str(odd.value)


def test_unknown_message_lists_what_the_receiver_understands(pole: Pole) -> None:
    with pytest.raises(EvalError) as caught:
        ev("(setq ?X [?A grasp])", Environment({"A": pole}))
    error = caught.value
    assert error.code == "eval/unknown-message"
    assert error.render() == (
        "<test>:1:14: a Pole object (#<pole red>) does not understand 'grasp'\n"
        "    (setq ?X [?A grasp])\n"
        "                 ^~~~~\n"
        "  in [?A grasp] at <test>:1:10\n"
        "  in (setq ?X [?A grasp]) at <test>:1:1\n"
        "hint: it understands: broken, count-down, fan, height, numpy, odd, position-get, raise"
    )


def test_send_to_a_non_receiver() -> None:
    with pytest.raises(EvalError) as caught:
        ev("[3 position-get]")
    assert caught.value.code == "eval/unknown-message"
    assert str(caught.value) == (
        "<test>:1:2: an integer (3) does not understand 'position-get': it answers no messages"
    )


def test_message_must_be_a_symbol(pole: Pole) -> None:
    with pytest.raises(EvalError) as caught:
        ev('[?A "position-get"]', Environment({"A": pole}))
    assert caught.value.code == "eval/malformed"
    assert str(caught.value) == (
        '<test>:1:5: the message of a send must be a symbol, not a string ("position-get")'
    )


# --- errors --------------------------------------------------------------------


def test_unbound_variable() -> None:
    with pytest.raises(EvalError) as caught:
        ev("(+ 1 ?Y)")
    assert caught.value.render() == (
        "<test>:1:6: unbound variable ?Y\n"
        "    (+ 1 ?Y)\n"
        "         ^~\n"
        "  in (+ 1 ?Y) at <test>:1:1\n"
        "hint: bind ?Y in the rule's pattern, or with setq or let before this use"
    )


def test_unbound_variable_suggests_a_close_name() -> None:
    with pytest.raises(EvalError) as caught:
        ev("?positon", Environment({"position": 1}))
    assert caught.value.hint == "did you mean ?position?"


def test_unknown_function_suggests_a_close_name() -> None:
    with pytest.raises(EvalError) as caught:
        ev("(sqr 4)")
    assert caught.value.code == "eval/unknown-function"
    assert str(caught.value) == "<test>:1:2: unknown function 'sqr'"
    assert caught.value.hint == "did you mean 'sqrt'?"
    with pytest.raises(EvalError) as far:
        ev("(move_to pole)")
    assert far.value.hint is not None and "names a special form or a builtin" in far.value.hint


def test_head_must_be_a_symbol() -> None:
    with pytest.raises(EvalError) as caught:
        ev("(1 2)")
    assert caught.value.code == "eval/not-callable"
    assert str(caught.value) == (
        "<test>:1:2: cannot call an integer (1): the head of a list to evaluate must name a "
        "function"
    )


def test_type_error_inside_nested_forms_carries_the_chain() -> None:
    with pytest.raises(EvalError) as caught:
        ev('(if (> 1 0)\n    (+ 1 (* 2 "x")))')
    error = caught.value
    assert error.code == "eval/type"
    assert error.render() == (
        "<test>:2:15: '*': argument 2 must be a number, not a string (\"x\")\n"
        '        (+ 1 (* 2 "x")))\n'
        "                  ^~~\n"
        '  in (* 2 "x") at <test>:2:10\n'
        '  in (+ 1 (* 2 "x")) at <test>:2:5\n'
        '  in (if (> 1 0) (+ 1 (* 2 "x"))) at <test>:1:1\n'
        "hint: write (* number…)"
    )
    assert [d for d, _ in error.context] == [
        '(* 2 "x")',
        '(+ 1 (* 2 "x"))',
        '(if (> 1 0) (+ 1 (* 2 "x")))',
    ]


def test_error_context_is_bounded() -> None:
    text = "(+ " * 20 + "?nope" + ")" * 20
    with pytest.raises(EvalError) as caught:
        ev(text)
    context = caught.value.context
    assert len(context) == 9
    assert context[-1] == ("… (more enclosing forms)", None)


def test_segment_variable_unbound_message() -> None:
    with pytest.raises(EvalError) as caught:
        ev("$?rest")
    assert str(caught.value) == "<test>:1:1: unbound variable $?rest"


# --- limits ----------------------------------------------------------------------


def test_step_limit_stops_a_loop() -> None:
    with pytest.raises(LimitError) as caught:
        ev("(while true 1)", limits=Limits(max_steps=1000))
    error = caught.value
    assert error.code == "eval/too-many-steps"
    assert error.message == "evaluation took more than 1000 steps (Limits.max_steps)"
    assert error.hint == (
        "a loop that never ends stops here; if the work is meant to be this long, raise the "
        "limit (Limits(max_steps=…), vrteach eval --max-steps N)"
    )


def test_step_limit_counts_across_calls_until_reset() -> None:
    evaluator = Evaluator(Limits(max_steps=9))  # 3 steps per (+ 1 2)
    form = read_one("(+ 1 2)")
    for _ in range(3):
        evaluator.eval(form, Environment())
    with pytest.raises(LimitError):
        evaluator.eval(form, Environment())
    evaluator.reset()
    assert evaluator.eval(form, Environment()) == 3


def test_step_limit_stops_exponential_sends(pole: Pole) -> None:
    with pytest.raises(LimitError) as caught:
        ev("[?A fan 40]", Environment({"A": pole}))
    assert caught.value.code == "eval/too-many-steps"


def test_depth_limit_stops_endless_recursion(pole: Pole) -> None:
    with pytest.raises(LimitError) as caught:
        ev("[?A count-down 100000]", Environment({"A": pole}))
    error = caught.value
    assert error.code == "eval/too-deep"
    assert error.message == "evaluation nested deeper than 200 levels (Limits.max_depth)"
    assert str(error).startswith("pole.vrl:1:")


def test_depth_limit_on_deeply_nested_text() -> None:
    text = "(+ 1 " * 90 + "0" + ")" * 90
    with pytest.raises(LimitError) as caught:
        ev(text, limits=Limits(max_depth=50))
    assert caught.value.code == "eval/too-deep"
    assert caught.value.message == "evaluation nested deeper than 50 levels (Limits.max_depth)"
    assert ev(text) == 90


def _built(depth: int) -> Form:
    """``(+ 1 (+ 1 … 0))`` built in code, deeper than the reader accepts."""
    form: Form = Int(0)
    for _ in range(depth):
        form = List((Symbol("+"), Int(1), form))
    return form


def test_a_depth_limit_beyond_pythons_stack_is_refused() -> None:
    with pytest.raises(EvalError) as caught:
        Limits(max_depth=10**6)
    assert caught.value.code == "eval/bad-limit"
    assert str(caught.value) == "Limits.max_depth may be at most 400, not 1000000"


def test_running_out_of_pythons_stack_is_a_limit_error_with_the_depth_reached() -> None:
    def deep(frames: int) -> LimitError:
        if frames:
            return deep(frames - 1)
        with pytest.raises(LimitError) as caught:
            Evaluator(Limits(max_depth=400)).eval(_built(5000), Environment())
        return caught.value

    error = deep(sys.getrecursionlimit() - 300)  # a caller deep in its own stack already
    assert error.code == "eval/too-deep"
    assert re.fullmatch(
        r"evaluation nested \d+ levels deep and ran out of Python's stack before "
        r"Limits.max_depth \(400\)",
        error.message,
    )


def test_limits_must_be_positive() -> None:
    with pytest.raises(EvalError) as caught:
        Limits(max_steps=0)
    assert caught.value.code == "eval/bad-limit"
    assert str(caught.value) == "Limits.max_steps must be a positive integer, not 0"


# --- safety: no route to Python ---------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "[x __class__]",
        "[self __dict__]",
        '["s" __class__]',
        "[(list) __len__]",
        "[(vec 1) tolist]",
        "[pi real]",
        "[nil __init__]",
    ],
)
def test_dunder_and_attribute_sends_are_refused(text: str) -> None:
    with pytest.raises(EvalError) as caught:
        ev(text, Environment({"self": object()}))
    assert caught.value.code == "eval/unknown-message"


def test_a_receiver_answers_only_its_own_messages(pole: Pole) -> None:
    env = Environment({"A": pole})
    for name in ("__class__", "vrteach_send", "vrteach_messages", "calls", "position"):
        with pytest.raises(EvalError) as caught:
            ev(f"[?A {name}]", env)
        assert caught.value.code == "eval/unknown-message"


@pytest.mark.parametrize(
    "text",
    [
        '(eval "1")',
        '(exec "1")',
        '(import "os")',
        '(open "/etc/passwd")',
        "(getattr x y)",
        "(__import__ os)",
        "(apply + 1)",
        "(lambda (x) x)",
    ],
)
def test_no_python_functions(text: str) -> None:
    with pytest.raises(EvalError) as caught:
        ev(text)
    assert caught.value.code == "eval/unknown-function"


def test_python_objects_in_the_environment_are_inert() -> None:
    env = Environment({"f": print, "o": object()})
    with pytest.raises(EvalError) as caught:
        ev("[?f __call__ 1]", env)
    assert caught.value.code == "eval/unknown-message"
    with pytest.raises(EvalError):
        ev("(+ ?o 1)", env)
    assert ev("(= ?o ?o)", env) is True


def test_huge_numbers_overflow_instead_of_growing(pole: Pole) -> None:
    with pytest.raises(EvalError) as caught:
        ev("(setq ?x 2) (while true (setq ?x (* ?x ?x)))", limits=Limits(max_steps=10**6))
    assert caught.value.code == "eval/overflow"


# --- registry ----------------------------------------------------------------------


def test_an_extended_registry_adds_functions_without_touching_the_core() -> None:
    registry = CORE.extended()

    @registry.builtin("twice", args=(NUMBER,), syntax="(twice number)", doc="Doubles.")
    def _twice(x: int | float) -> Value:
        if x < 0:
            raise Fail("no negatives", code="test/negative", arg=0)
        return 2 * x

    evaluator = Evaluator(registry=registry)
    assert evaluator.eval(read_one("(twice 4)"), Environment()) == 8
    with pytest.raises(EvalError) as caught:
        evaluator.eval(read_one("(twice -1)", "<t>"), Environment())
    assert str(caught.value) == "<t>:1:8: 'twice': no negatives"
    assert "twice" not in CORE.builtins
    with pytest.raises(EvalError):
        Evaluator().eval(read_one("(twice 4)"), Environment())


def test_registering_a_name_twice_is_a_bug() -> None:
    registry = CORE.extended()
    with pytest.raises(InternalError):
        registry.constant("pi", 3, "again")
    with pytest.raises(InternalError):
        registry.constant("Tau", 6.28, "not lower-case")


def test_reference_lists_every_entry() -> None:
    entries = reference()
    names = [e.name for e in entries]
    assert names[:9] == ["setq", "let", "if", "cond", "and", "or", "not", "progn", "while"]
    assert len(names) == len(set(names)) == len(CORE.names())
    by_name = {e.name: e for e in entries}
    assert by_name["round"].arity == "1 or 2 arguments"
    assert by_name["+"].arity == "any number of arguments"
    assert by_name["pi"].kind == "constant" and by_name["pi"].arity == "3.141592653589793"
    assert all(e.doc.endswith(".") for e in entries)


def test_user_errors_are_user_errors() -> None:
    assert issubclass(LimitError, EvalError) and issubclass(EvalError, UserError)


def test_var_forms_built_in_code_evaluate() -> None:
    assert evaluate(Var("x"), Environment({"x": 3})) == 3


# --- resource bounds of values ------------------------------------------------------


def test_a_vector_spliced_into_itself_stops_growing() -> None:
    with pytest.raises(EvalError) as caught:
        ev("(setq ?v (vec 1)) (while true (setq ?v (vec ?v ?v)))")
    assert caught.value.code == "eval/overflow"
    assert caught.value.message == "'vec': a vector of more than 10000 elements"


SHARED = "(setq ?l 1 ?i 0) (while (< ?i 60) (setq ?l (list ?l ?l) ?i (+ ?i 1))) ?l"


def test_a_list_that_shares_its_parts_prints_in_bounded_time() -> None:
    value = ev(SHARED)
    text = format_value(value)
    assert len(text) == 100_001 and text.startswith("((((((") and text.endswith("…")
    assert format_value(value, 10) == "(((((((((("[:10] + "…"


def test_lists_that_share_their_parts_compare_in_bounded_time() -> None:
    env = Environment({"a": ev(SHARED), "b": ev(SHARED)})
    assert ev("(= ?a ?b)", env) is True
    assert ev("(= ?a (list ?b 1))", env) is False


def test_a_huge_value_has_no_form() -> None:
    with pytest.raises(PrintError) as caught:
        value_to_form(ev(SHARED), limit=1000)
    assert caught.value.code == "print/too-large"
    assert str(caught.value) == "the value has more than 1000 parts to write"


def test_deeply_nested_list_values_print_compare_and_convert() -> None:
    text = "(setq ?l nil ?i 0) (while (< ?i 20000) (setq ?l (list ?l) ?i (+ ?i 1))) ?l"
    limits = Limits(max_steps=10**6)
    deep, again = ev(text, limits=limits), ev(text, limits=limits)
    assert format_value(deep) == "(" * 20000 + "nil" + ")" * 20000
    assert values_equal(deep, again)
    assert to_text(value_to_form(deep)) == format_value(deep)
