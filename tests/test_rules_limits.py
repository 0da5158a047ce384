"""Every input of issue 19 that once gave a traceback or ran unbounded ends in a positioned
error within its limit: check, depth, number literals, steps through sends, command size,
printers, the REPL and the command line."""

from __future__ import annotations

import io
import json
import sys
from collections.abc import Callable, Sequence

import pytest

from vrteach.cli.lang_commands import value_to_json
from vrteach.cli.main import main
from vrteach.lang.errors import EvalError, LimitError, PrintError, ReadError, UserError
from vrteach.lang.evaluator import Call, Environment, Evaluator, Limits
from vrteach.lang.printer import pretty, to_json
from vrteach.lang.reader import MAX_NESTING, read
from vrteach.lang.values import Value
from vrteach.repl import Repl
from vrteach.rules import (
    BASE_RULESETS,
    Engine,
    ExpansionLimitError,
    ExpansionLimits,
    RuleError,
    load_ruleset,
    shipped_sources,
)
from vrteach.rules.check import check_sources
from vrteach.rules.templates import MAX_COMMAND
from vrteach.world.layout import read_layouts
from vrteach.world.state import World

BASE = shipped_sources(BASE_RULESETS)


def _layout_rules(text: str) -> tuple[Engine, World]:
    classes = (
        "(defclass thing (part) (method f (n) (if (<= n 0) 1 "
        "(+ [self f (- n 1)] [self f (- n 1)]))))"
    )
    rs = load_ruleset(*BASE, ("classes.vrl", classes), ("u.vrl", text))
    layout = read_layouts("(deflayout t (part thing green (position 10 200 0) (size 20 20 60)))")[0]
    return Engine(rs), World.from_layout(layout, rs)


def _expand(text: str, command: str, limits: ExpansionLimits | None = None) -> None:
    engine, world = _layout_rules(text)
    if limits is not None:
        engine = Engine(engine.ruleset, limits)
    engine.expand(read(command, "<command>"), world)


def _nest(depth: int, head: str = "+", leaf: str = "1") -> str:
    return f"({head} " * depth + leaf + ")" * depth


def _on_a_deep_stack(frames: int, fn: Callable[[], object]) -> object:
    """``fn()`` called with ``frames`` Python frames of a caller's own below it."""
    if frames:
        return _on_a_deep_stack(frames - 1, fn)
    return fn()


# --- check ---------------------------------------------------------------------------


def test_check_of_a_part_pattern_longer_than_the_command_is_a_finding_not_an_index_error() -> None:
    text = (
        "(defclass part (object)) (defrule a (pattern (f part ?A x)) (into))\n"
        "(defrule b (pattern (g part ?A)) (into (f ?A)))"
    )
    report = check_sources([("min.vrl", text)])
    (finding,) = report.findings
    assert finding.code == "check/no-matching-rule"
    assert finding.span is not None and (finding.span.line, finding.span.column) == (2, 40)


# --- depth ---------------------------------------------------------------------------

D = MAX_NESTING
DEEP_INPUTS = {
    "where": (
        f"(defrule r (pattern (zz ?A)) (into (GO)) (where (setq ?X {_nest(D - 4)})))",
        "(zz 1)",
    ),
    "into": (
        f"(defrule r (pattern (zz ?A)) (into (h {_nest(D - 3, 'x', 'y')})))"
        "(defrule h (pattern (h ?X)) (into (GO)))",
        "(zz 1)",
    ),
    "pattern": (
        f"(defrule r (pattern (zz {_nest(D - 3, 'x', 'y')})) (into (GO)))",
        f"(zz {_nest(D - 3, 'x', 'y')})",
    ),
    "command": ("(defrule r (pattern (zz $?X)) (into (GO)))", f"(zz {_nest(D - 1, 'x', 'y')})"),
    "method": (f"(defclass deep (part) (method f () {_nest(D - 3)}))", "(GO)"),
}


@pytest.mark.parametrize("where", sorted(DEEP_INPUTS))
def test_the_deepest_readable_input_checks_and_expands_on_a_deep_stack(where: str) -> None:
    text, command = DEEP_INPUTS[where]
    frames = sys.getrecursionlimit() - 600  # a caller 400 frames deep already

    def both() -> None:
        report = check_sources([*BASE, ("u.vrl", text)])
        assert all(f.code != "internal" for f in report.findings)
        _expand(text, command)

    _on_a_deep_stack(frames, both)


def test_the_deepest_readable_form_prints_compares_and_evaluates() -> None:
    text = _nest(D, "+ 1", "0")
    (form,) = read(text)
    assert (form == read(text)[0]) is True
    assert json.loads(json.dumps(to_json(form)))["type"] == "list"
    assert read(pretty(form, 20)) == [form]
    assert Evaluator().eval(form, Environment()) == D


@pytest.mark.parametrize("stage", ["read", "check", "repl"])
def test_one_level_more_is_a_read_error_with_its_depth(stage: str) -> None:
    text = _nest(D + 1, "a", "b")
    if stage == "read":
        with pytest.raises(ReadError) as caught:
            read(text, "deep.vrl")
        message = caught.value.render()
    elif stage == "check":
        (finding,) = check_sources([("deep.vrl", text)]).findings
        assert finding.code == "read/too-deep"
        message = finding.message
    else:
        err = io.StringIO()
        repl = Repl(_FakeSession(), stdout=io.StringIO(), stderr=err)
        repl.push(_nest(400, "a", "b"))
        message = err.getvalue()
        assert "internal error" not in message
    assert f"this bracket opens level {D + 1}" in message


class _FakeSession:
    def enter(self, forms: Sequence[object]) -> str:
        return "entered"


def test_an_expansion_depth_limit_beyond_pythons_stack_is_refused() -> None:
    with pytest.raises(RuleError) as caught:
        ExpansionLimits(max_depth=494)
    assert caught.value.code == "rule/bad-limit"
    assert str(caught.value) == "ExpansionLimits.max_depth may be at most 100, not 494"


def test_recursive_rule_at_the_largest_depth_limit_stops_at_it() -> None:
    with pytest.raises(ExpansionLimitError) as caught:
        _expand(
            "(defrule r (pattern (zz ?N)) (into (zz (+ ?N 1))))",
            "(zz 0)",
            ExpansionLimits(max_depth=100, max_steps=100_000),
        )
    assert caught.value.code == "rule/depth"
    assert "deeper than 100 levels" in caught.value.message


# --- numbers ------------------------------------------------------------------------


@pytest.mark.parametrize("literal", ["9" * 4301, "-" + "1" * 5000, "1e400", "-1e400", "1.5e309"])
def test_number_literals_out_of_range_are_read_errors_at_their_span(literal: str) -> None:
    text = f"(MP {literal})"
    with pytest.raises(ReadError) as caught:
        read(text, "n.vrl")
    assert caught.value.code == "read/number-range"
    assert caught.value.span is not None
    assert (caught.value.span.start, caught.value.span.end) == (4, 4 + len(literal))
    (finding,) = check_sources([("n.vrl", f"(defrule r (pattern (zz)) (into {text}))")]).findings
    assert finding.code == "read/number-range"
    with pytest.raises(ReadError):
        _expand("(defrule r (pattern (zz ?X)) (into (GO)))", f"(zz {literal})")


def test_the_longest_integer_literal_still_reads() -> None:
    (form,) = read("9" * 4300)
    assert form.value == int("9" * 4300)  # type: ignore[union-attr]


class _Infinite:
    """A receiver answering a non-finite float, as only a host's own object can."""

    def vrteach_messages(self) -> Sequence[str]:
        return ["big"]

    def vrteach_send(self, message: str, args: Sequence[Value], call: Call) -> Value:
        return float("inf")


@pytest.mark.parametrize("fn", ["sin", "cos", "sinr", "cosr", "tanr", "round", "floor", "tan"])
def test_builtins_given_a_non_finite_number_raise_eval_errors(fn: str) -> None:
    (form,) = read(f"({fn} [?o big])", "inf.vrl")
    with pytest.raises(EvalError) as caught:
        Evaluator().eval(form, Environment({"o": _Infinite()}))  # type: ignore[dict-item]
    assert caught.value.code in ("eval/domain", "eval/overflow")
    assert caught.value.span is not None and caught.value.span.start == 0


# --- steps and sizes -------------------------------------------------------------------


def test_recursion_through_sends_cannot_escape_the_step_limit() -> None:
    limits = ExpansionLimits(eval=Limits(max_steps=5_000))
    with pytest.raises(LimitError) as caught:
        _expand(
            "(defrule r (pattern (zz part ?A)) (into (GO)) (where [?A f 40]))",
            "(zz thing green)",
            limits,
        )
    assert caught.value.code == "eval/too-many-steps"
    assert "more than 5000 steps" in caught.value.message


def test_a_command_that_doubles_hits_the_command_size_limit() -> None:
    with pytest.raises(ExpansionLimitError) as caught:
        _expand("(defrule r (pattern (w $?X)) (into (w $?X $?X)))", "(w a)")
    assert caught.value.code == "rule/command-size"
    assert f"more than {MAX_COMMAND}" in caught.value.message
    assert caught.value.span is not None and caught.value.span.text() == "$?X"


@pytest.mark.parametrize(
    ("pattern", "bound"),
    [
        ("(w $?X b)", ("X", 9_000)),
        ("(w a $?X)", ("X", 9_000)),
        ("(w $?X a $?Y b)", ("Y", 8_999)),
    ],
)
def test_segments_bind_as_before_on_long_commands(pattern: str, bound: tuple[str, int]) -> None:
    engine, world = _layout_rules(f"(defrule r (pattern {pattern}) (into (GO)))")
    expansion = engine.expand(read("(w " + "a " * 9_000 + "b)"), world)
    (derivation,) = expansion.derivations
    name, length = bound
    assert len(derivation.bindings[name]) == length  # type: ignore[arg-type]


def test_json_of_a_shared_list_is_bounded() -> None:
    value: Value = (1, 2)
    for _ in range(25):
        value = (value, value)
    with pytest.raises(PrintError) as caught:
        value_to_json(value)
    assert caught.value.code == "print/too-large"
    deep: Value = 1
    for _ in range(5000):
        deep = (deep,)
    with pytest.raises(PrintError):
        value_to_json(deep)
    assert value_to_json((1, (2.5, "x"), None)) == [1, [2.5, "x"], None]


def test_explain_of_bindings_to_a_large_shared_list_is_bounded() -> None:
    engine, world = _layout_rules(
        "(defrule r (pattern (zz ?A)) (into (GO)) (where (setq ?L (let ((?l (list 1 2)) "
        "(?i 0)) (while (< ?i 25) (setq ?l (list ?l ?l) ?i (+ ?i 1))) ?l))))"
    )
    expansion = engine.expand(read("(zz 1)"), world)
    text = expansion.explain()
    assert len(text) < 10_000 and "…" in text
    assert len(json.dumps(expansion.to_json())) < 50_000


# --- command line -----------------------------------------------------------------------


def test_eval_takes_a_negative_float_without_dashes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "-1.5e3"]) == 0
    assert capsys.readouterr().out == "-1500.0\n"


def test_errors_in_long_lines_show_an_excerpt_around_the_span() -> None:
    text = "(a " + "b " * 5000 + "1e400)"
    with pytest.raises(UserError) as caught:
        read(text, "long.vrl")
    excerpt = caught.value.render().splitlines()[1]
    assert excerpt.startswith("    …") and excerpt.endswith("1e400)")
    assert len(excerpt) < 260


# --- what authors reach for ---------------------------------------------------------------


def test_check_sees_a_primitive_given_a_constant_list_splices_too_many_values() -> None:
    text = "(defrule r (pattern (zz)) (into (SP (+ 1 2))))"
    (finding,) = check_sources([*BASE, ("sp.vrl", text)]).findings
    assert finding.code == "check/primitive-args"
    assert finding.message == "SP takes 1 to 2 arguments (SP speed,[accel]), got 3"
    assert finding.span is not None and finding.span.text() == "(SP (+ 1 2))"
    assert (
        check_sources([*BASE, ("sp.vrl", "(defrule r (pattern (zz)) (into (SP (5))))")]).findings
        == ()
    )


def test_json_derivations_give_bindings_as_json_values() -> None:
    engine, world = _layout_rules(
        "(defrule r (pattern (zz part ?A ?N $?R)) (into (GO)) (where (setq ?V (vec 1 2))))"
    )
    expansion = engine.expand(read("(zz thing green 2.5 a (1 b))"), world)
    (tree,) = expansion.to_json()["derivations"]
    assert tree["values"] == {
        "A": {"part": "thing green"},
        "N": 2.5,
        "R": [{"symbol": "a"}, [1, {"symbol": "b"}]],
        "V": {"vector": [1.0, 2.0]},
    }
    assert tree["bindings"]["N"] == "2.5"


def test_check_evaluates_constant_builtin_calls_and_reports_what_always_fails() -> None:
    text = (
        "(defrule r (pattern (zz ?A)) (into (GO)) (where (setq ?X (+ 1 (sqrt 1 2))) "
        '(setq ?Y (/ 1 0)) (setq ?Z (+ 1 "a")) (if false (error "x") (+ 1 2)) (+ ?A 1)))'
    )
    findings = check_sources([*BASE, ("c.vrl", text)]).findings
    assert [(f.code, f.message, f.span.text()) for f in findings if f.span] == [
        ("check/constant-error", "this always fails: 'sqrt' takes 1 argument, got 2", "(sqrt 1 2)"),
        ("check/constant-error", "this always fails: '/': division by zero", "0"),
        (
            "check/constant-error",
            "this always fails: '+': argument 2 must be a number, not a string (\"a\")",
            '"a"',
        ),
    ]
