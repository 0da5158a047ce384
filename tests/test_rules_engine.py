"""The rewriting engine: rule choice, splicing, derivations, modes, effects, limits and errors."""

from __future__ import annotations

import json
from typing import ClassVar

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from rules_cases import expand, world

from vrteach.lang.errors import UserError
from vrteach.lang.forms import Float, List, Symbol
from vrteach.lang.reader import read
from vrteach.lang.values import Value
from vrteach.resources import ruleset_path
from vrteach.rules import (
    Engine,
    ExpansionLimitError,
    ExpansionLimits,
    NoRuleError,
    PrimitiveError,
    RuleError,
    load_ruleset,
)
from vrteach.rules.program import Mode
from vrteach.world.layout import read_layouts
from vrteach.world.parts import Part, message
from vrteach.world.state import World, WorldError

PRIMS = ("movemaster.vrl", ruleset_path("movemaster.vrl").read_text())
CLASSES = (
    "classes.vrl",
    "(defclass part (object)) (defclass peg (part)) (defclass pole (part)) (defclass ring (part))",
)
LAYOUT = read_layouts(
    "(deflayout t (part peg green (position 10 200 0) (size 20 20 60))"
    " (part pole red (position -20 300 0) (size 20 20 120))"
    " (part ring blue (position 0 250 0) (size 50 50 10)))"
)[0]


def make(text: str, name: str = "test.vrl") -> tuple[Engine, World]:
    rs = load_ruleset(CLASSES, PRIMS, (name, text))
    return Engine(rs), World.from_layout(LAYOUT, rs)


def run(text: str, *commands: str) -> list[str]:
    engine, w = make(text)
    return [p.to_line() for p in engine.expand(commands, w).program]


def error(text: str, *commands: str, limits: ExpansionLimits | None = None) -> UserError:
    rs = load_ruleset(CLASSES, PRIMS, ("test.vrl", text))
    engine = Engine(rs, limits)
    with pytest.raises(UserError) as info:
        engine.expand([read(c, "<cmd>")[0] for c in commands], World.from_layout(LAYOUT, rs))
    return info.value


# --- matching, choice and splicing ---------------------------------------------------


def test_class_word_binds_the_part_object_and_splices_a_vector() -> None:
    rules = "(defrule m (pattern (move_to pole ?A)) (where (setq ?X [?A position])) (into (DW ?X)))"
    assert run(rules, "(move_to pole red)") == ["DW -20.0,300.0,0.0"]


def test_class_word_matches_subclasses_but_not_other_classes() -> None:
    rules = "(defrule m (pattern (visit part ?A)) (into (DW [?A position])))"
    assert run(rules, "(visit peg green)", "(visit POLE RED)") == [
        "DW 10.0,200.0,0.0",
        "DW -20.0,300.0,0.0",
    ]
    err = error("(defrule m (pattern (visit pole ?A)) (into (GO)))", "(visit peg green)")
    assert err.context[0][0] == "candidate rule m: peg green is a peg, the pattern wants a pole"


def test_most_specific_rule_first_then_file_order() -> None:
    rules = """
    (defrule any (pattern (visit part ?A)) (into (TI 1)))
    (defrule pole (pattern (visit pole ?A)) (into (TI 2)))
    (defrule seg (pattern (visit $?rest)) (into (TI 3)))
    (defrule lit (pattern (visit pole red)) (into (TI 4)))
    (defrule any2 (pattern (visit part ?A)) (into (TI 5)))
    """
    assert run(rules, "(visit pole red)", "(visit peg green)", "(visit 1 2 3)") == [
        "TI 4",
        "TI 1",
        "TI 3",
    ]
    engine, _ = make(rules)
    assert [r.name for r in engine.ruleset.rules_for("visit")] == [
        "lit",
        "pole",
        "any",
        "any2",
        "seg",
    ]


def test_where_guard_false_falls_through_to_the_next_rule() -> None:
    rules = """
    (defrule big (pattern (wait ?n)) (where (> ?n 100)) (into (TI 255)))
    (defrule small (pattern (wait ?n)) (into (TI ?n)))
    """
    assert run(rules, "(wait 500)", "(wait 7)") == ["TI 255", "TI 7"]


def test_segment_variables_match_and_splice() -> None:
    rules = """
    (defrule seq (pattern (seq ?first $?rest)) (into (TI ?first) (seq $?rest)))
    (defrule done (pattern (seq)) (into))
    (defrule mid (pattern (around $?a x $?b)) (into (seq $?b $?a)))
    """
    assert run(rules, "(seq 1 2 3)") == ["TI 1", "TI 2", "TI 3"]
    assert run(rules, "(around 1 2 x 3)") == ["TI 3", "TI 1", "TI 2"]


def test_repeated_variable_must_be_equal() -> None:
    rules = """
    (defrule same (pattern (pair ?x ?x)) (into (TI 1)))
    (defrule diff (pattern (pair ?x ?y)) (into (TI 2)))
    """
    assert run(rules, "(pair 3 3)", "(pair 3 3.0)", "(pair 3 4)") == ["TI 1", "TI 1", "TI 2"]


def test_literals_match_case_insensitively_and_keep_spelling() -> None:
    rules = "(defrule t (pattern (put part ?A ON TABLE at ?x ?y)) (into (DW ?x ?y 0.0)))"
    assert run(rules, "(PUT peg green on table AT 1.25 2)") == ["DW 1.2,2.0,0.0"]


def test_one_word_part_table_is_a_part() -> None:
    rules = """
    (defclass table (part))
    (defrule t (pattern (on table ?T)) (into (DW 0.0 0.0 [?T top])))
    """
    assert run(rules, "(on TABLE)") == ["DW 0.0,0.0,0.0"]


def test_send_in_into_and_numbers_rounded_half_even_to_resolution() -> None:
    rules = """
    (defrule a (pattern (a ?x)) (into (DW ?x [?x-part width] 0.0)))
    (defrule r (pattern (r)) (into (DW 0.25 0.35 -0.04)))
    """
    assert run(rules, "(r)") == ["DW 0.2,0.3,-0.0"]


def test_command_that_is_a_primitive_is_checked_too() -> None:
    assert run("", "(GO)", "(sp 5 h)") == ["GO", "SP 5,H"]
    err = error("", "(SP 10)")
    assert str(err) == (
        "<cmd>:1:1: the command produced an invalid SP: SP argument speed = 10 is out of range 0..9"
    )


# --- derivations -----------------------------------------------------------------------


TREE_RULES = """
(defrule top (pattern (top part ?A)) (into (mid ?A) (GC)))
(defrule mid (pattern (mid part ?A)) (into (DW [?A position])))
"""


def test_derivation_tree_text_and_json() -> None:
    engine, w = make(TREE_RULES)
    exp = engine.expand(["(top peg green)"], w)
    assert exp.explain() == (
        "(top peg green)  <= top  ?A=peg green  test.vrl:2:1\n"
        "  (mid peg green)  <= mid  ?A=peg green  test.vrl:3:1\n"
        "    DW 10.0,200.0,0.0\n"
        "  GC\n"
    )
    tree = exp.derivations[0].to_json()
    assert tree["rule"] == "top"
    assert tree["span"] == {
        "file": "test.vrl",
        "line": 2,
        "column": 1,
        "end_line": 2,
        "end_column": 59,
    }
    assert tree["children"][0]["bindings"] == {"A": "peg green"}
    assert tree["children"][1] == {"primitive": "GC", "mode": None}
    json.dumps(exp.to_json())  # everything is JSON-ready


def test_every_step_is_in_the_tree_in_order_whatever_it_produced() -> None:
    # Steps that produce nothing, leaf firings (computed and remembered), a leaf of two
    # primitives, a primitive, nested rules and a command that is a primitive, with a mode.
    rules = """
    (defrule nothing (pattern (nothing part ?A)) (into))
    (defrule tap (pattern (tap part ?A)) (where (setq ?Z (+ [?A height] 100.0)))
      (into (MP 0.0 250.0 ?Z -90.0 0.0)))
    (defrule two (pattern (two part ?A)) (into (GC) (GO)))
    (defrule deep (pattern (deep part ?A)) (into (nothing ?A) (two ?A) (tap ?A)))
    (defrule mix (pattern (mix part ?A)) (mode (fz -5 5))
      (into (nothing ?A) (tap ?A) (nothing ?A) (GC) (two ?A) (tap ?A) (deep ?A) (nothing ?A)))
    """
    engine, w = make(rules)
    exp = engine.expand(["(nothing peg green)", "(mix peg green)", "(GC)"], w)
    mode = "  @mode fz=-5.0..5.0"
    tap = (
        "(tap peg green)  <= tap  ?A=peg green ?Z=160.0  test.vrl:3:5",
        "MP 0.0,250.0,160.0,-90.0,0.0",
    )
    nothing = "(nothing peg green)  <= nothing  ?A=peg green  test.vrl:2:5"
    two = "(two peg green)  <= two  ?A=peg green  test.vrl:5:5"
    assert exp.explain().splitlines() == [
        nothing,
        "(mix peg green)  <= mix  ?A=peg green  test.vrl:7:5",
        f"  {nothing}",
        f"  {tap[0]}",
        f"    {tap[1]}{mode}",
        f"  {nothing}",
        f"  GC{mode}",
        f"  {two}",
        f"    GC{mode}",
        f"    GO{mode}",
        f"  {tap[0]}",
        f"    {tap[1]}{mode}",
        "  (deep peg green)  <= deep  ?A=peg green  test.vrl:6:5",
        f"    {nothing}",
        f"    {two}",
        f"      GC{mode}",
        f"      GO{mode}",
        f"    {tap[0]}",
        f"      {tap[1]}{mode}",
        f"  {nothing}",
        "(GC)",
        "  GC",
    ]
    assert [p.origin for p in exp.program] == [
        *("2:tap", "2:mix", "2:two", "2:two", "2:tap", "2:two", "2:two", "2:tap"),
        "3:GC",
    ]
    assert exp.lines() == [p.command() for p in exp.program]


def test_primitives_carry_origin_and_rule_span() -> None:
    engine, w = make(TREE_RULES)
    program = engine.expand(["(top peg green)", "(top pole red)"], w).program
    assert [p.origin for p in program] == ["1:mid", "1:top", "2:mid", "2:top"]
    assert program[0].span is not None and program[0].span.location() == "test.vrl:3:44"


def test_expand_one_numbers_its_command_and_changes_the_world_in_place() -> None:
    engine, w = make(TREE_RULES)
    exp = engine.expand_one("(top peg green)", w, number=7)
    assert [p.origin for p in exp.program] == ["7:mid", "7:top"]
    assert exp.world is w
    assert exp.lines() == [p.to_line() for p in exp.program]


def test_commands_as_forms_text_or_items() -> None:
    engine, w = make(TREE_RULES)
    form = List((Symbol("top"), Symbol("PEG"), Symbol("GREEN")))
    texts = [engine.expand([c], w).program.to_text() for c in (form, "(top peg green)")]
    assert texts[0] == texts[1]
    # A list of words only is taken as it stands; any other item is read into a value.
    assert form.words and not List(()).words and not List((Symbol("a"), Float(1.0))).words


# --- modes -----------------------------------------------------------------------------


MODE_RULES = """
(defrule outer (pattern (outer)) (into (inner) (free) (DW 1.0 0.0 0.0)) (mode (fz -20 2) (tz -1 1)))
(defrule inner (pattern (inner)) (into (DW 0.0 0.0 -5.0)))
(defrule free (pattern (free)) (into (GO)) (mode))
(defrule own (pattern (own)) (into (outer) (DW 0.0 0.0 1.0)) (mode (fx -5 5)))
"""


def test_mode_is_inherited_and_overridden() -> None:
    guard = "  @mode fz=-20.0..2.0 tz=-1.0..1.0"
    assert run(MODE_RULES, "(outer)") == ["DW 0.0,0.0,-5.0" + guard, "GO", "DW 1.0,0.0,0.0" + guard]
    assert run(MODE_RULES, "(own)")[-1] == "DW 0.0,0.0,1.0  @mode fx=-5.0..5.0"
    engine, w = make(MODE_RULES)
    first = engine.expand(["(outer)"], w).program[0]
    assert first.mode == Mode.of({"fz": (-20.0, 2.0), "tz": (-1.0, 1.0)})
    assert first.mode is not None and first.mode.rule == "outer"


# --- effects ---------------------------------------------------------------------------


EFFECT_RULES = """
(defrule pick (pattern (pick part ?A)) (into (GC)) (effect (hold ?A)))
(defrule put (pattern (put part ?A on part ?B)) (into (GO)) (effect (rest ?A on ?B)))
(defrule where (pattern (where part ?A)) (into (DW [?A position])))
"""


def test_effects_update_the_world_for_the_next_command() -> None:
    out = run(EFFECT_RULES, "(pick ring blue)", "(put ring blue on pole red)", "(where ring blue)")
    assert out == ["GC", "GO", "DW -20.0,300.0,120.0"]


def test_expand_copies_the_world_unless_in_place() -> None:
    engine, w = make(EFFECT_RULES)
    exp = engine.expand(["(pick ring blue)"], w)
    assert w.held is None and exp.world.held is exp.world.part("ring", "blue")
    engine.expand(["(pick ring blue)"], w, in_place=True)
    assert w.held is w.part("ring", "blue")


def test_effect_error_names_the_effect_and_the_expansion() -> None:
    err = error(EFFECT_RULES, "(put ring blue on pole red)")
    assert isinstance(err, WorldError) and err.code == "world/not-held"
    assert err.render() == (
        "test.vrl:3:69: cannot put ring blue: nothing is held\n"
        "    (defrule put (pattern (put part ?A on part ?B)) (into (GO))"
        " (effect (rest ?A on ?B)))\n"
        "                                                                        ^~~~~~~~~~~~~~~\n"
        "  in expanding (put ring blue on pole red) by rule put at <cmd>:1:1\n"
        "hint: pick up ring blue first"
    )


# --- errors ----------------------------------------------------------------------------


def test_no_rule_matches_lists_candidates_and_suggests_the_closest() -> None:
    rules = """
    (defrule to_pole (pattern (put ring ?A on pole ?B)) (into (GO)))
    (defrule to_part (pattern (put part ?A on part ?B)) (into (GO)))
    """
    err = error(rules, "(put ring blue on pole purple)")
    assert isinstance(err, NoRuleError)
    assert err.code == "rule/no-match"
    assert err.render() == (
        "<cmd>:1:1: no rule matches (put ring blue on pole purple)\n"
        "    (put ring blue on pole purple)\n"
        "    ^~~~~~~~~~~~~~~~~~~~~~~~~~~~~~\n"
        "  in candidate rule to_pole: no part 'pole purple' in the world (the pattern wants a"
        " pole) at test.vrl:2:5\n"
        "  in candidate rule to_part: no part 'pole purple' in the world (the pattern wants a"
        " part) at test.vrl:3:5\n"
        "hint: the closest rule is to_pole (test.vrl:2:5): no part 'pole purple' in the world"
        " (the pattern wants a pole)"
    )
    assert err.candidates == [  # type: ignore[attr-defined]
        ("to_pole", "no part 'pole purple' in the world (the pattern wants a pole)"),
        ("to_part", "no part 'pole purple' in the world (the pattern wants a part)"),
    ]


def test_no_rule_inside_an_expansion_points_at_the_into_template() -> None:
    err = error(
        "(defrule a (pattern (a)) (into (approch)))\n(defrule b (pattern (approach)) (into))", "(a)"
    )
    assert err.render() == (
        "test.vrl:1:32: no rule matches (approch)\n"
        "    (defrule a (pattern (a)) (into (approch)))\n"
        "                                   ^~~~~~~~~\n"
        "  in expanding (a) by rule a at <cmd>:1:1\n"
        "hint: did you mean 'approach'?"
    )


def test_where_guard_reason_in_no_match() -> None:
    err = error("(defrule w (pattern (w ?x)) (where (> ?x 10)) (into (GO)))", "(w 5)")
    assert err.context[0][0] == "candidate rule w: its where expression 1 (> ?x 10) is false"


def test_primitive_out_of_range_names_rule_command_argument_and_range() -> None:
    err = error(
        "(defrule far (pattern (far ?x)) (into (MP ?x 0.0 0.0 -90.0 0.0)))", "(far 1000.06)"
    )
    assert isinstance(err, PrimitiveError) and err.code == "rule/primitive-range"
    assert err.render() == (
        "test.vrl:1:39: rule far produced an invalid MP: MP argument x = 1000.1 is out of range"
        " -1000..1000 mm\n"
        "    (defrule far (pattern (far ?x)) (into (MP ?x 0.0 0.0 -90.0 0.0)))\n"
        "                                          ^~~~~~~~~~~~~~~~~~~~~~~~~\n"
        "  in expanding (far 1000.06) by rule far at <cmd>:1:1\n"
        "hint: MP takes x (mm, -1000..1000), y (mm, -1000..1000), z (mm, -1000..1000), pitch"
        " (deg, -90..90), roll (deg, -180..180)"
    )
    # 1000.04 rounds to 1000.0, which is in range.
    assert run("(defrule far (pattern (far ?x)) (into (DW ?x 0.0 0.0)))", "(far 1000.04)") == [
        "DW 1000.0,0.0,0.0"
    ]


@pytest.mark.parametrize(
    ("into", "code", "message"),
    [
        (
            "(MP 1.0 2.0)",
            "rule/primitive-arity",
            "MP takes 5 arguments (MP x,y,z,pitch,roll), got 2",
        ),
        (
            '(DW "a" 0.0 0.0)',
            "rule/primitive-type",
            'DW argument dx must be a number, not a string ("a")',
        ),
        (
            "(SP 5 X)",
            "rule/primitive-type",
            "SP argument accel must be one of H, L, not a symbol (X)",
        ),
        (
            "(SP 2.5)",
            "rule/primitive-type",
            "SP argument speed must be an integer, not a float (2.5)",
        ),
        ("(DW [?p-less width] 0.0 0.0)", "eval/unbound", "unbound variable ?p-less"),
    ],
)
def test_primitive_argument_errors(into: str, code: str, message: str) -> None:
    err = error(f"(defrule p (pattern (p)) (into {into}))", "(p)")
    assert err.code == code
    assert message in err.message


@pytest.mark.parametrize(
    ("rule", "command", "where"),
    [
        ("(defrule u (pattern (u)) (into (goto ?nope)))", "(u)", "1:38"),
        # a child of two parts, one of them unbound
        ("(defrule u (pattern (u part ?A)) (into (goto ?A ?nope)))", "(u peg green)", "1:49"),
        ("(defrule u (pattern (u part ?A)) (into (goto ?nope ?A)))", "(u peg green)", "1:46"),
    ],
)
def test_unbound_variable_in_into(rule: str, command: str, where: str) -> None:
    err = error(rule, command)
    assert str(err) == f"test.vrl:{where}: rule u: ?nope has no value"
    assert err.code == "rule/unbound"


def test_cycle_is_reported_with_its_path() -> None:
    rules = """
    (defrule move_to (pattern (move_to part ?A)) (into (approach ?A)))
    (defrule approach (pattern (approach part ?A)) (into (move_to ?A)))
    """
    err = error(rules, "(move_to peg green)")
    assert isinstance(err, ExpansionLimitError) and err.code == "rule/cycle"
    assert str(err) == "test.vrl:3:58: rewriting cycle: move_to → approach → move_to"
    assert [c[0] for c in err.context] == [
        "(move_to peg green) by rule move_to",
        "(approach peg green) by rule approach",
    ]


def test_depth_steps_and_output_limits() -> None:
    deep = "(defrule grow (pattern (grow $?n)) (into (grow 1 $?n)))"
    err = error(deep, "(grow)", limits=ExpansionLimits(max_depth=5))
    assert err.code == "rule/depth"
    assert (
        str(err)
        == "test.vrl:1:42: expansion nested deeper than 5 levels (ExpansionLimits.max_depth)"
    )
    wide = "(defrule w (pattern (w ?n)) (where (> ?n 0)) (into (w (- ?n 1)) (w (- ?n 1)) (GO)))"
    wide += "\n(defrule w0 (pattern (w 0)) (into))"
    err = error(wide.replace("(- ?n 1)", "0"), "(w 1)", limits=ExpansionLimits(max_steps=2))
    assert err.code == "rule/steps"
    assert "more than 2 rule firings" in err.message
    err = error(
        "(defrule o (pattern (o)) (into (GO) (GO) (GO)))",
        "(o)",
        limits=ExpansionLimits(max_output=2),
    )
    assert err.code == "rule/output"
    assert (
        str(err)
        == "<cmd>:1:1: one command produced more than 2 primitives (ExpansionLimits.max_output)"
    )


def test_bad_commands() -> None:
    engine, w = make("")
    for bad in (Float(1.0), List(()), List((Float(1.0), Symbol("peg")))):
        with pytest.raises(RuleError, match="a command is a list whose head is a symbol"):
            engine.expand([bad], w)
    with pytest.raises(
        RuleError, match=r"a command holds symbols, numbers, strings and lists, not \?x"
    ):
        engine.expand(["(goto ?x)"], w)


def test_limits_must_be_positive() -> None:
    with pytest.raises(RuleError, match="max_depth must be a positive integer"):
        ExpansionLimits(max_depth=0)


def test_lines_fast_path_equals_program_text() -> None:
    exp = expand("(pick_up peg green) (put peg green into hole red)")
    assert exp.lines() == [p.command() for p in exp.program]
    assert len(exp) == len(exp.program)
    assert exp.firings == 9  # pick_up: 1 + 5 subtasks; put_into_hole, place, release


def test_a_primitive_keeps_a_bounded_number_of_lines(monkeypatch: pytest.MonkeyPatch) -> None:
    import vrteach.rules.primitives as primitives

    monkeypatch.setattr(primitives, "_MAX_LINES", 2)
    spec = load_ruleset(PRIMS).primitives["mp"]
    texts = [spec.line((float(i), 250.0, 100.0, -90.0, 0.0)) for i in (1, 2, 3, 1, 2)]
    assert texts == [f"MP {i}.0,250.0,100.0,-90.0,0.0" for i in (1, 2, 3, 1, 2)]
    assert len(spec._lines) <= 2  # type: ignore[attr-defined]


def test_world_of_shipped_rules() -> None:
    assert world().part("pole", "green").cls.name == "pole"


def test_sub_list_patterns_and_nested_templates() -> None:
    rules = """
    (defrule pair (pattern (pair (at ?x $?more) ?y)) (into (TI ?x) (again (at ?y $?more))))
    (defrule again (pattern (again (at ?x))) (into (TI ?x)))
    (defrule again2 (pattern (again (at ?x ?z))) (into (TI ?z)))
    """
    assert run(rules, "(pair (at 3) 4)", "(pair (AT 5 6) 7)") == ["TI 3", "TI 4", "TI 5", "TI 6"]


# --- leaf rules fired in place: the same answers and errors as the long way ---------

LEAVES = """
(defrule tap (pattern (tap part ?A)) (where (setq ?Z (+ [?A height] 100.0)))
  (into (MP 0.0 250.0 ?Z -90.0 0.0)))
(defrule taps (pattern (taps part ?A)) (into (tap ?A) (tap ?A) (tap ?A)))
"""


def test_leaf_children_meet_every_limit_as_the_long_way_does() -> None:
    assert run(LEAVES, "(taps peg green)") == ["MP 0.0,250.0,160.0,-90.0,0.0"] * 3
    err = error(LEAVES, "(taps peg green)", limits=ExpansionLimits(max_output=2))
    assert (err.code, str(err)) == (
        "rule/output",
        "<cmd>:1:1: one command produced more than 2 primitives (ExpansionLimits.max_output)",
    )
    assert [c[0] for c in err.context] == [
        "expanding (tap peg green) by rule tap",
        "expanding (taps peg green) by rule taps",
    ]
    err = error(LEAVES, "(taps peg green)", limits=ExpansionLimits(max_steps=3))
    assert (err.code, str(err)) == (
        "rule/steps",
        "<cmd>:1:1: expanding one command took more than 3 rule firings "
        "(ExpansionLimits.max_steps)",
    )
    err = error(LEAVES, "(taps peg green)", limits=ExpansionLimits(max_depth=1))
    assert (err.code, str(err)) == (
        "rule/depth",
        "test.vrl:4:46: expansion nested deeper than 1 levels (ExpansionLimits.max_depth)",
    )


def test_a_leaf_out_of_range_is_reported_by_its_rule() -> None:
    err = error(LEAVES.replace("100.0", "5000.0"), "(taps peg green)")
    assert (err.code, str(err)) == (
        "rule/primitive-range",
        "test.vrl:3:9: rule tap produced an invalid MP: MP argument z = 5060.0 is out of "
        "range -1000..1000 mm",
    )
    assert [c[0] for c in err.context] == [
        "expanding (tap peg green) by rule tap",
        "expanding (taps peg green) by rule taps",
    ]


def test_a_false_guard_in_a_leaf_passes_to_the_next_rule() -> None:
    rules = (
        LEAVES
        + """
    (defrule tall (pattern (tap pole ?A)) (where (> [?A height] 500)) (into (GC)))
    """
    )
    # The pole rule comes first (a deeper class) but its guard is false: tap fires.
    assert run(rules, "(taps pole red)") == ["MP 0.0,250.0,220.0,-90.0,0.0"] * 3
    assert run(rules.replace("500", "100"), "(taps pole red)") == ["GC"] * 3


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(["PQ", "PH", "SP", "GC"]),
            st.lists(
                st.sampled_from(["1", "1.0", "0.0", "-0.0", "0.05", "-0.05", "2.25"]), max_size=2
            ),
        ),
        min_size=1,
        max_size=12,
    )
)
# -0.0 equals 0.0 but prints differently: lines kept for equal arguments must not mix them up.
@example([("PQ", ["-0.0"]), ("PQ", ["0.0"]), ("PQ", ["0.0", "-0.0"]), ("PQ", ["-0.0", "0.0"])])
def test_lines_equal_the_program_text_for_any_arguments(
    commands: list[tuple[str, list[str]]],
) -> None:
    prims = """
    (defprimitive PQ "Two numbers." (x number -10 10 mm) (y number -10 10 mm optional))
    (defprimitive PH "Half steps." (resolution 0.5) (x number -10 10 mm) (y number -10 10 mm))
    (defprimitive SP "A speed." (speed int 0 9))
    (defprimitive GC "Close.")
    """
    rs = load_ruleset(("p.vrl", prims))
    texts = []
    for head, args in commands:
        if head == "SP":
            args = ["3"]
        elif head == "GC":
            args = []
        elif head == "PH":
            args = [*args, "1.3", "-0.2"][:2]
        elif not args:
            args = ["1.0"]
        texts.append(f"({head} {' '.join(args)})")
    exp = Engine(rs).expand(texts, World.from_layout(LAYOUT, rs))
    assert exp.lines() == [p.command() for p in exp.program]


def test_a_spliced_vector_answer_fires_in_place_or_is_reported() -> None:
    # (DW [?A position]) fits DW's three numbers; (MS [?A position]) does not fit MS's five.
    taps = "(defrule visits (pattern (visits part ?A)) (into (visit ?A) (visit ?A)))"
    rules = "(defrule visit (pattern (visit part ?A)) (into (DW [?A position])))\n" + taps
    assert run(rules, "(visits peg green)") == ["DW 10.0,200.0,0.0"] * 2
    err = error(rules.replace("DW", "MS"), "(visits peg green)")
    assert (err.code, str(err)) == (
        "rule/primitive-arity",
        "test.vrl:1:48: rule visit produced an invalid MS: MS takes 5 arguments "
        "(MS x,y,z,pitch,roll), got 3",
    )
    assert [c[0] for c in err.context] == [
        "expanding (visit peg green) by rule visit",
        "expanding (visits peg green) by rule visits",
    ]


# --- what a leaf computed is remembered like the answers it is made of ----------------


def test_a_leaf_is_remembered_per_part_pair_and_forgotten_when_the_world_changes() -> None:
    rules = """
    (defrule between (pattern (between part ?A part ?B))
      (where (setq ?Z (+ [?A height] [?B height])))
      (into (MP 0.0 250.0 ?Z -90.0 0.0)))
    (defrule trio (pattern (trio part ?A part ?B part ?C))
      (into (between ?A ?B) (between ?A ?C) (between ?A ?B)))
    """
    engine, w = make(rules)
    command = "(trio peg green pole red ring blue)"
    exp = engine.expand([command], w, in_place=True)
    assert exp.lines() == [f"MP 0.0,250.0,{z},-90.0,0.0" for z in ("180.0", "70.0", "180.0")]
    leaves = exp.derivations[0].children
    assert [d.bindings["Z"] for d in leaves] == [180.0, 70.0, 180.0]  # type: ignore[union-attr]
    # Firings that share what was computed still own their bindings.
    leaves[0].bindings["Z"] = 0.0  # type: ignore[union-attr]
    assert leaves[2].bindings["Z"] == 180.0  # type: ignore[union-attr]
    peg = w.part("peg", "green")
    peg.size = (20.0, 20.0, 30.0)
    w.touch()
    again = engine.expand([command], w, in_place=True)
    assert again.lines() == [f"MP 0.0,250.0,{z},-90.0,0.0" for z in ("150.0", "40.0", "150.0")]
    assert [p.to_line() for p in again.program] == [
        f"MP 0.0,250.0,{z},-90.0,0.0" for z in ("150.0", "40.0", "150.0")
    ]


class _Clock:
    """A Python part class with a volatile answer: a tick count."""

    vrteach_name = "clock"
    vrteach_parent = "timer"
    ticks: ClassVar[list[int]] = []

    @message("tick", volatile=True)
    def tick(part: Part) -> Value:
        _Clock.ticks.append(1)
        return float(len(_Clock.ticks))


@pytest.mark.parametrize("send", ["[?A tick]", "[?A later]"])
def test_a_leaf_on_a_volatile_answer_is_computed_at_every_firing(send: str) -> None:
    # [?A later] is a DSL method that sends tick: nested, the answer is just as volatile.
    rules = f"""
    (defclass timer (part) (method later () (+ [self tick] 100.0)))
    (defrule stamp (pattern (stamp part ?A)) (where (setq ?Z {send}))
      (into (MP 0.0 250.0 ?Z -90.0 0.0)))
    (defrule stamps (pattern (stamps part ?A)) (into (stamp ?A) (stamp ?A) (stamp ?A)))
    """
    rs = load_ruleset(CLASSES, PRIMS, ("t.vrl", rules), classes=[_Clock])
    layout = read_layouts("(deflayout t (part clock a (position 0 250 0) (size 10 10 10)))")[0]
    _Clock.ticks.clear()
    lines = Engine(rs).expand(["(stamps clock a)"], World.from_layout(layout, rs)).lines()
    zs = [float(line.split(",")[2]) for line in lines]
    assert len(zs) == 3 and len(set(zs)) == 3 and zs == sorted(zs)


def test_a_remembered_leaf_meets_the_depth_bound_as_the_long_way_does() -> None:
    rules = LEAVES + "(defrule deep (pattern (deep part ?A)) (into (taps ?A)))"
    limits = ExpansionLimits(max_depth=2)
    # The first command leaves tap's firing remembered; the second reaches tap one too deep.
    err = error(rules, "(taps peg green)", "(deep peg green)", limits=limits)
    alone = error(rules, "(deep peg green)", limits=limits)
    assert (err.code, str(err)) == (alone.code, str(alone))
    assert str(err) == (
        "test.vrl:4:46: expansion nested deeper than 2 levels (ExpansionLimits.max_depth)"
    )


def test_a_leaf_of_several_primitives_fires_in_place_or_meets_the_bounds() -> None:
    rules = """
    (defrule hop (pattern (hop part ?A)) (where (setq ?Z (+ [?A height] 10.0)))
      (into (MP 0.0 250.0 ?Z -90.0 0.0) (GC)))
    (defrule hops (pattern (hops part ?A)) (into (hop ?A) (hop ?A)))
    """
    engine, w = make(rules)
    exp = engine.expand(["(hops peg green)"], w)
    assert exp.lines() == ["MP 0.0,250.0,70.0,-90.0,0.0", "GC"] * 2
    assert exp.firings == 3
    tree = exp.explain().splitlines()
    assert [line.split("  <=")[0].rstrip() for line in tree] == [
        "(hops peg green)",
        "  (hop peg green)",
        "    MP 0.0,250.0,70.0,-90.0,0.0",
        "    GC",
        "  (hop peg green)",
        "    MP 0.0,250.0,70.0,-90.0,0.0",
        "    GC",
    ]
    err = error(rules, "(hops peg green)", limits=ExpansionLimits(max_output=3))
    assert (err.code, [c[0] for c in err.context]) == (
        "rule/output",
        ["expanding (hop peg green) by rule hop", "expanding (hops peg green) by rule hops"],
    )


class _Planner:
    """A Python part class whose method expands a command with the engine that asks it."""

    vrteach_name = "planner"
    vrteach_parent = "part"
    engine: ClassVar[Engine | None] = None

    @message("inner-count", volatile=True)
    def inner_count(part: Part) -> Value:
        assert _Planner.engine is not None
        inner = _Planner.engine.expand(["(GC)", "(GO)"], part.world)  # type: ignore[arg-type]
        return float(len(inner.lines()))


def test_an_expansion_inside_another_keeps_its_own_roots() -> None:
    rules = """
    (defrule count (pattern (count part ?A)) (into (TI [?A inner-count]) (GC)))
    """
    rs = load_ruleset(CLASSES, PRIMS, ("t.vrl", rules), classes=[_Planner])
    layout = read_layouts("(deflayout t (part planner a (position 0 250 0) (size 10 10 10)))")[0]
    engine = _Planner.engine = Engine(rs)
    try:
        exp = engine.expand(["(GO)", "(count planner a)", "(GO)"], World.from_layout(layout, rs))
    finally:
        _Planner.engine = None
    assert exp.lines() == ["GO", "TI 2", "GC", "GO"]
    assert [d.command[0].name for d in exp.derivations] == ["GO", "count", "GO"]  # type: ignore[union-attr]
