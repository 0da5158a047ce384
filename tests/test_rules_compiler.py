"""Compiling rule files: defrule, defprimitive and mode clauses, with exact errors."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rules_cases import FIGURE6

from vrteach.lang.errors import UserError
from vrteach.resources import ruleset_path
from vrteach.rules import RuleError, default_ruleset, load_ruleset
from vrteach.rules.patterns import LIT, PART, SEG, VAR

CLASSES = ("c.vrl", "(defclass part (object)) (defclass pole (part)) (defclass ring (part))")
PRIMS = ("m.vrl", ruleset_path("movemaster.vrl").read_text())


def compile_text(text: str) -> object:
    return load_ruleset(CLASSES, PRIMS, ("r.vrl", text))


def test_figure_6_compiles_with_its_clauses() -> None:
    rs = load_ruleset(CLASSES, PRIMS, ("figure6.vrl", FIGURE6))
    rule = rs.rule("move_to_pole")
    assert [(e.op, e.value, e.var) for e in rule.pattern.elements] == [(PART, "pole", "A")]
    assert [t.key for t in rule.into] == ["mp"] and rule.into[0].primitive is rs.primitives["mp"]
    assert len(rule.where) == 1 and rule.location == "figure6.vrl:2:1"
    put = rs.rule("put_ring_to_pole")
    assert [(e.op, e.value) for e in put.pattern.elements] == [
        (PART, "ring"),
        (LIT, "to"),
        (PART, "pole"),
    ]
    assert [t.key for t in put.into] == ["move_along_down", "go", "move_along_up"]


def test_class_words_are_only_words_followed_by_a_variable() -> None:
    rs = compile_text("(defrule r (pattern (x pole red ?v $?rest part)) (into))")
    ops = [(e.op, e.value) for e in rs.rule("r").pattern.elements]  # type: ignore[attr-defined]
    assert ops == [(LIT, "pole"), (LIT, "red"), (VAR, None), (SEG, None), (LIT, "part")]


def test_specificity_tuple() -> None:
    rs = compile_text(
        "(defrule a (pattern (visit ring ?A to pole ?B)) (into))"
        "(defrule b (pattern (visit part ?A to part ?B)) (into))"
        "(defrule c (pattern (visit $?x)) (into))"
    )
    spec = {r.name: r.pattern.specificity for r in rs.rules}  # type: ignore[attr-defined]
    assert spec == {"a": (0, 1, 4), "b": (0, 1, 2), "c": (1, 0, 0)}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("(defrule)", "r.vrl:1:1: defrule needs a name: (defrule NAME (pattern …) (into …))"),
        ("(defrule r (into))", "r.vrl:1:1: rule r has no pattern clause"),
        ("(defrule r (pattern (a)))", "r.vrl:1:1: rule r has no into clause"),
        ("(defrule r (patern (a)) (into))", "r.vrl:1:13: rule r: unknown clause 'patern'"),
        (
            "(defrule r (pattern (a)) (pattern (b)) (into))",
            "r.vrl:1:26: rule r: more than one 'pattern' clause",
        ),
        (
            "(defrule r (pattern (a) (b)) (into))",
            "r.vrl:1:12: rule r: the pattern clause holds exactly one command template",
        ),
        (
            "(defrule r (pattern (?x)) (into))",
            "r.vrl:1:21: rule r: a pattern is a command template (head element…)"
            " whose head is a symbol",
        ),
        (
            "(defrule r (pattern (a [?x y])) (into))",
            "r.vrl:1:24: rule r: a pattern cannot contain a message send",
        ),
        (
            "(defrule r (pattern (a)) (into b))",
            "r.vrl:1:32: rule r: each command in 'into' is a list (head argument…)"
            " with a symbol head",
        ),
        (
            "(defrule r (pattern (a)) (into) (mode (fq 1 2)))",
            "r.vrl:1:40: rule r: unknown force-torque axis 'fq'",
        ),
        (
            "(defrule r (pattern (a)) (into) (mode (fz 2 1)))",
            "r.vrl:1:39: rule r: mode range for fz has low > high",
        ),
        (
            "(defrule r (pattern (a)) (into) (mode fz))",
            "r.vrl:1:39: rule r: a mode range is (axis low high), e.g. (fz -20 2) or "
            "(fz (- ?Lim) ?Lim)",
        ),
        (
            "(defrule r (pattern (a)) (into) (effect (fly ?A)))",
            "r.vrl:1:42: rule r: unknown effect 'fly'",
        ),
        (
            "(defrule r (pattern (a)) (into) (effect (rest ?A ?B)))",
            "r.vrl:1:41: rule r: write (rest ?A on ?B …)",
        ),
        (
            "(defrule r (pattern (mp)) (into))",
            "r.vrl:1:21: rule r rewrites MP, which is a primitive",
        ),
        (
            "(defrule r (pattern (a)) (into)) (defrule R (pattern (b)) (into))",
            "r.vrl:1:34: rule R is defined twice",
        ),
        (
            "(oops)",
            "r.vrl:1:1: a rule file holds defrule, defprimitive, defclass, extend-class and "
            "defun forms",
        ),
    ],
)
def test_defrule_errors(text: str, message: str) -> None:
    with pytest.raises(RuleError) as info:
        compile_text(text)
    assert str(info.value) == message
    assert info.value.code in ("rule/syntax", "rule/duplicate")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "(defprimitive)",
            'p.vrl:1:1: defprimitive needs a name: (defprimitive NAME ["doc"] (arg kind …) …)',
        ),
        (
            "(defprimitive X (a))",
            "p.vrl:1:17: defprimitive X: argument 'a' needs a kind: number, int or flag",
        ),
        (
            "(defprimitive X (a number 1))",
            "p.vrl:1:17: defprimitive X: argument 'a' needs its range: (a number low high [unit])",
        ),
        (
            "(defprimitive X (a number 2 1))",
            "p.vrl:1:17: defprimitive X: argument 'a' has low > high",
        ),
        (
            "(defprimitive X (a flag H))",
            "p.vrl:1:17: defprimitive X: flag 'a' lists its values: (a flag (A B))",
        ),
        (
            "(defprimitive X (a int 0 1 optional) (b int 0 1))",
            "p.vrl:1:38: defprimitive X: required argument 'b' after an optional one",
        ),
        (
            "(defprimitive X (a int 0 1) (a int 0 1))",
            "p.vrl:1:29: defprimitive X: argument 'a' appears twice",
        ),
        ("(defprimitive X) (defprimitive x)", "p.vrl:1:18: primitive X is declared twice"),
    ],
)
def test_defprimitive_errors(text: str, message: str) -> None:
    with pytest.raises(RuleError) as info:
        load_ruleset(("p.vrl", text))
    assert str(info.value) == message


def test_primitive_signatures_from_movemaster() -> None:
    rs = default_ruleset()
    assert rs.primitives["mp"].signature() == "MP x,y,z,pitch,roll"
    assert rs.primitives["sp"].signature() == "SP speed,[accel]"
    assert rs.primitives["mo"].params[0].describe() == "position (integer 1..629)"
    assert rs.primitives["gp"].signature() == "GP start,retain,time"
    assert {
        "mp",
        "ms",
        "mt",
        "mj",
        "dw",
        "mo",
        "pd",
        "go",
        "gc",
        "gp",
        "sp",
        "ti",
        "nt",
        "og",
    } <= set(rs.primitives)


def test_sources_text_path_and_missing_file(tmp_path: object) -> None:
    from pathlib import Path

    path = Path(str(tmp_path)) / "r.vrl"
    path.write_text("(defprimitive GO)")
    assert "go" in load_ruleset(str(path)).primitives
    assert "go" in load_ruleset("(defprimitive GO)").primitives
    with pytest.raises(UserError, match="no such file"):
        load_ruleset(str(path) + ".missing")


def test_foreign_top_level_forms_are_skipped() -> None:
    rs = load_ruleset("(deflayout x) (defprimitive GO)")
    assert list(rs.primitives) == ["go"]


def test_layouts_automata_and_scripts_may_share_a_rule_file() -> None:
    from vrteach.rules import load_ruleset

    rules = load_ruleset(
        "(deflayout l (part peg a (position 0 0 0) (size 1 1 1)))"
        " (defscript s (pick_up PEG A))"
        ' (defprimitive GC "Close.")'
        " (defrule grab (pattern (grab)) (into (GC)))"
    )
    assert [r.name for r in rules.rules] == ["grab"]


# --- the engine's matchers agree with the general one -----------------------------

WORDS = st.sampled_from(
    [
        "peg",
        "PEG",
        "green",
        "Green",
        "red",
        "pole",
        "ring",
        "blue",
        "block",
        "hole",
        "yellow",
        "table",
        "on",
        "ON",
        "into",
        "to",
        "and",
        "at",
        "nowhere",
        "1",
        "2.5",
    ]
)


def _case(text: str, upper: bool) -> str:
    return text.upper() if upper else text


@settings(max_examples=400, deadline=None)
@given(st.data())
def test_every_rules_matcher_agrees_with_the_general_match(data: st.DataObject) -> None:
    """Commands built to fit a rule's pattern, then mangled now and then."""
    from rules_cases import rules, world

    from vrteach.lang.forms import Symbol

    ruleset = rules()
    w = world()
    rule = data.draw(st.sampled_from(ruleset.rules))
    pattern = rule.pattern
    word = WORDS.map(lambda t: float(t) if t[0].isdigit() else Symbol(t))
    tail: list[object] = []
    for element in pattern.elements:
        how = data.draw(st.integers(0, 5))
        if how == 0:  # something else in its place
            tail.append(data.draw(st.one_of(word, st.sampled_from(w.parts))))
        elif element.op == PART:
            part = data.draw(st.sampled_from(w.parts))
            if how == 1:
                tail.append(part)
            else:
                upper = data.draw(st.booleans())
                tail += [Symbol(_case(part.kind, upper))]
                tail += [Symbol(_case(part.color, upper))] if part.color else []
        elif element.op == LIT:
            tail.append(Symbol(_case(str(element.value), data.draw(st.booleans()))))
        else:
            tail.append(data.draw(st.one_of(word, st.sampled_from(w.parts))))
    if data.draw(st.booleans()):
        tail += data.draw(st.lists(word, max_size=2))
    items = (Symbol(_case(pattern.head, data.draw(st.booleans()))), *tail)
    if pattern.min_len <= len(items) <= pattern.max_len:
        assert pattern.matcher(items, w) == pattern.match(items, w)  # type: ignore[arg-type]
        if all(type(item) is Symbol for item in items):  # a command as typed
            assert pattern.word_matcher(items, w) == pattern.match(items, w)  # type: ignore[arg-type]
