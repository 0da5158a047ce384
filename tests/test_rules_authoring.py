"""What rule authors reach for: mode ranges from expressions, every problem of a rule at once."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.lang.errors import UserError
from vrteach.rules import BASE_RULESETS, Engine, load_ruleset, shipped_sources
from vrteach.rules.check import check_sources
from vrteach.rules.program import Mode
from vrteach.world.layout import read_layouts
from vrteach.world.state import World

PRESS = """\
(defrule press
  (pattern (press part ?A ?Lim))
  (where (setq ?P [?A approach-pose]))
  (into (MP ?P) (GO))
  (mode (fz (- ?Lim) ?Lim) (tz -1 1)))
(defrule press_twice
  (pattern (press_twice part ?A ?Lim))
  (into (press ?A ?Lim) (GC))
  (mode (fx ?Lim (* 2 ?Lim))))
"""
CELL = "(deflayout cell (part peg green (position 100 250 0) (size 20 20 60)))"


def _setup(text: str = PRESS) -> tuple[Engine, World]:
    rules = load_ruleset(*shipped_sources(BASE_RULESETS), ("press.vrl", text))
    return Engine(rules), World.from_layout(read_layouts(CELL)[0], rules)


def _error(command: str, text: str = PRESS) -> UserError:
    engine, world = _setup(text)
    with pytest.raises(UserError) as info:
        engine.expand([command], world)
    return info.value


def test_a_mode_from_expressions_is_evaluated_with_each_firings_bindings() -> None:
    engine, world = _setup()
    expansion = engine.expand(["(press peg green 7)", "(press_twice peg green 3)"], world)
    assert expansion.program.to_text().splitlines()[1:] == [
        "MP 100.0,250.0,98.0,-90.0,21.8  @mode fz=-7.0..7.0 tz=-1.0..1.0",
        "GO  @mode fz=-7.0..7.0 tz=-1.0..1.0",
        "MP 100.0,250.0,98.0,-90.0,21.8  @mode fz=-3.0..3.0 tz=-1.0..1.0",
        "GO  @mode fz=-3.0..3.0 tz=-1.0..1.0",
        "GC  @mode fx=3.0..6.0",
    ]
    # The evaluated mode is not a binding of the derivation.
    assert list(expansion.derivations[0].bindings) == ["A", "Lim", "P"]
    assert [p.mode.rule for p in expansion.program.primitives if p.mode] == ["press"] * 4 + [
        "press_twice"
    ]


def test_a_mode_of_numbers_is_compiled_once() -> None:
    engine, _ = _setup(PRESS + "(defrule c (pattern (c)) (into (GO)) (mode (fz -1 1.5)))")
    rule = engine.ruleset.rule("c")
    assert rule.mode_expr is None and rule.mode == Mode.of({"fz": (-1.0, 1.5)}, rule="c")
    assert engine.ruleset.rule("press").mode_expr is not None


def test_a_bound_of_the_wrong_type_is_an_error_at_the_expression() -> None:
    exc = _error("(press peg green x)")
    assert exc.code == "eval/type"
    assert exc.render() == (
        "press.vrl:5:16: '-': argument 1 must be a number, not a symbol (x)\n"
        "      (mode (fz (- ?Lim) ?Lim) (tz -1 1)))\n"
        "                   ^~~~\n"
        "  in (- ?Lim) at press.vrl:5:13\n"
        "  in the mode clause of rule press at press.vrl:5:3\n"
        "  in matching (press peg green x) at <command>:1:1\n"
        "hint: write (- number number…)"
    )


def test_a_bound_that_is_no_number_names_the_axis_and_the_value() -> None:
    exc = _error('(press_twice peg green "s")')
    assert exc.code == "rule/mode"
    assert str(exc) == (
        'press.vrl:9:13: rule press_twice: a bound of the fx mode range is a string ("s"), '
        "not a finite number"
    )
    assert [d for d, _ in exc.context] == [
        "the mode clause of rule press_twice",
        'matching (press_twice peg green "s")',
    ]


def test_low_above_high_at_firing_is_an_error_at_the_range() -> None:
    exc = _error("(press_twice peg green -3)")
    assert exc.code == "rule/mode"
    assert str(exc) == "press.vrl:9:9: rule press_twice: mode range for fx has low -3.0 > high -6.0"
    assert [d for d, _ in exc.context] == [
        "the mode clause of rule press_twice",
        "matching (press_twice peg green -3)",
    ]


def test_an_error_in_a_childs_mode_names_the_parent_expansion() -> None:
    exc = _error("(press_twice peg green 0.5)", PRESS.replace("(tz -1 1)", "(tz 1 (- ?Lim))"))
    assert exc.code == "rule/mode"
    assert [d for d, _ in exc.context] == [
        "the mode clause of rule press",
        "matching (press peg green 0.5)",
        "expanding (press_twice peg green 0.5) by rule press_twice",
    ]


def test_every_problem_of_a_rule_is_reported() -> None:
    text = "(defrule r (pattern (p ?A)) (into (x ?A)) (mode (fz 1)) (effect (zap ?A)))"
    with pytest.raises(UserError) as info:
        load_ruleset(("r.vrl", text))
    exc = info.value
    assert str(exc) == (
        "r.vrl:1:49: rule r: a mode range is (axis low high), e.g. (fz -20 2) or (fz (- ?Lim) ?Lim)"
    )
    assert [str(r) for r in exc.related] == ["r.vrl:1:66: rule r: unknown effect 'zap'"]
    assert exc.render().count("\nr.vrl:1:") == 1 and "unknown effect 'zap'" in exc.render()
    assert [r["message"] for r in exc.to_json()["related"]] == ["rule r: unknown effect 'zap'"]  # type: ignore[index]
    report = check_sources([("r.vrl", text)])
    assert [(f.code, f.location()) for f in report.findings] == [
        ("rule/syntax", "r.vrl:1:49"),
        ("rule/syntax", "r.vrl:1:66"),
    ]


def test_structural_problems_are_collected_too() -> None:
    text = "(defrule r (patern (p)) (into (x)) (into (y)) (mode (qq 1 2)))"
    with pytest.raises(UserError) as info:
        load_ruleset(("r.vrl", text))
    assert [str(e) for e in (info.value, *info.value.related)] == [
        "r.vrl:1:13: rule r: unknown clause 'patern'",
        "r.vrl:1:36: rule r: more than one 'into' clause",
        "r.vrl:1:1: rule r has no pattern clause",
        "r.vrl:1:54: rule r: unknown force-torque axis 'qq'",
    ]


def test_check_walks_mode_expressions() -> None:
    text = "(defrule s (pattern (q ?B)) (into (GO)) (mode (fz (foo ?B) ?C)))"
    report = check_sources([*shipped_sources(BASE_RULESETS[1:]), ("s.vrl", text)])
    assert [(f.code, f.location()) for f in report.findings] == [
        ("check/unknown-function", "s.vrl:1:52"),
        ("check/unbound-variable", "s.vrl:1:60"),
    ]


@settings(max_examples=40, deadline=None)
@given(
    st.floats(min_value=0, max_value=1e6, allow_nan=False),
    st.integers(min_value=-1000, max_value=1000),
)
def test_expression_bounds_equal_the_numbers_they_compute(lim: float, shift: int) -> None:
    text = "(defrule m (pattern (m ?L ?S)) (into (GO)) (mode (fz (- ?S ?L) (+ ?S ?L))))"
    engine, world = _setup(text)
    program = engine.expand([f"(m {lim!r} {shift})"], world).program
    assert program.primitives[0].mode == Mode.of({"fz": (shift - lim, shift + lim)})
