"""Leaf rules compiled to Python source: the programs, derivations and errors of the closures."""

from __future__ import annotations

import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vrteach.rules.engine as engine_module
from tests.rules_cases import CELL, layout, rules
from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Limits
from vrteach.lang.reader import read
from vrteach.resources import ruleset_path
from vrteach.rules import Engine, ExpansionLimits, load_ruleset
from vrteach.rules.fastpath import compile_where
from vrteach.rules.rulecode import RuleCode, compile_leaf_rule, enabled, interpreted
from vrteach.world.layout import read_layouts
from vrteach.world.state import World

PRIMS = ("movemaster.vrl", ruleset_path("movemaster.vrl").read_text())
CLASSES = (
    "classes.vrl",
    "(defclass part (object))"
    " (defclass peg (part) (slots (f 0.5)) (method mid () (+ [self name] 1.0)))"  # fails
    " (defclass pole (part) (slots (f 2.0))"
    "   (method mid () (* [self height] 0.5))"
    "   (method pose () (vec 10.0 250.0 [self height] -90.0 0.0))"
    "   (method far () (vec 9000.0 250.0 0.0 -90.0 0.0)))",
)
LAYOUT = read_layouts(
    "(deflayout t (part peg green (position 10 200 0) (size 20 20 60))"
    " (part pole red (position -20 300 0) (size 20 20 120))"
    " (part pole blue (position 0 250 5) (size 50 50 10)))"
)[0]
COMMANDS = (
    "(trio peg green pole red pole blue)",
    "(trio pole blue peg green pole red)",
    "(trio pole red pole blue peg green)",
    "(trio pole red pole blue pole red)",
    "(pair peg green with pole blue)",
    "(pair pole blue with pole red)",
)


def between(where: str, into: str) -> str:
    """A leaf rule of two parts and a rule firing it on three pairs (one twice)."""
    return f"""
    (defrule between (pattern (between part ?A part ?B)) {where} (into {into}))
    (defrule trio (pattern (trio part ?A part ?B part ?C))
      (into (between ?A ?B) (between ?A ?C) (between ?A ?B)))
    (defrule pair (pattern (pair $?A with $?B))
      (into (between $?A $?B) (between $?B $?A)))
    """


def outcome(rules_text: str, limits: ExpansionLimits | None = None) -> list[tuple[object, ...]]:
    """Per command: its lines, derivations, program and JSON, or its error rendered."""
    rs = load_ruleset(CLASSES, PRIMS, ("test.vrl", rules_text))
    engine = Engine(rs, limits)
    w = World.from_layout(LAYOUT, rs)
    out: list[tuple[object, ...]] = []
    for command in COMMANDS:
        try:
            exp = engine.expand([command], w, in_place=True)
            out.append(("ok", exp.lines(), exp.explain(), exp.to_json()))
        except UserError as exc:
            out.append(("error", exc.code, exc.render(), [c[0] for c in exc.context]))
    return out


def both(rules_text: str, limits: ExpansionLimits | None = None) -> list[tuple[object, ...]]:
    """The outcome compiled, checked equal to the outcome through the closures."""
    compiled = outcome(rules_text, limits)
    with interpreted():
        assert not enabled()
        reference = outcome(rules_text, limits)
    assert compiled == reference
    return compiled


NUMBERS = st.sampled_from(["0.0", "2.5", "-3.0", "250.0", "1e308", "2", "-90.0"])
SENDS = st.sampled_from(
    [
        *("[?A height]", "[?B width]", "[?A f]", "[?B f]", "[?A mid]", "[?B mid]", "[?A bottom]"),
        *("(nth [?A position] 0)", "(nth [?B position] 2)", "(nth [?A position] 7)", "[?B kind]"),
    ]
)


def expressions(variables: list[str]) -> st.SearchStrategy[str]:
    leaf = st.one_of(NUMBERS, SENDS, *([st.sampled_from(variables)] if variables else []))
    return st.recursive(
        leaf,
        lambda inner: st.one_of(
            st.tuples(st.sampled_from(["+", "-", "*", "/", "max", "min"]), inner, inner).map(
                lambda t: f"({t[0]} {t[1]} {t[2]})"
            ),
            st.tuples(inner, inner, inner).map(lambda t: f"(if (< {t[0]} 50.0) {t[1]} {t[2]})"),
        ),
        max_leaves=4,
    )


@st.composite
def leaf_rules(draw: st.DrawFn) -> str:
    """A leaf rule: setq of arithmetic (or a guard), then one or two primitives."""
    first = draw(expressions([]))
    second = draw(expressions(["?Y"]))
    where = draw(
        st.sampled_from(
            [
                "",
                f"(where (setq ?Y {first}))",
                f"(where (setq ?Y {first} ?Z {second}))",
                f"(where (< {first} 100.0))",
            ]
        )
    )
    bound = ["?Y"] * ("?Y" in where) + ["?Z"] * ("?Z" in where)
    argument = st.one_of(NUMBERS, SENDS, *([st.sampled_from(bound)] if bound else []))
    args = draw(st.lists(argument, min_size=5, max_size=5))
    into = draw(
        st.sampled_from(
            [
                f"(MP {' '.join(args)})",
                f"(MP {' '.join(args)}) (GC) (MS {' '.join(args)})",
                "(MP [?B pose])",
                "(MP [?A pose])",
                "(MP [?B far])",
                "(GC) (GO)",
            ]
        )
    )
    return between(where, into)


LIMITS = st.one_of(
    st.none(),
    st.builds(
        lambda steps, depth, firings, out: ExpansionLimits(
            max_steps=firings, max_output=out, eval=Limits(max_steps=steps, max_depth=depth)
        ),
        st.sampled_from([100_000, 40, 12, 5, 2]),
        st.sampled_from([200, 8, 3]),
        st.sampled_from([10_000, 3, 2]),
        st.sampled_from([10_000, 7, 3]),
    ),
)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(leaf_rules(), LIMITS)
def test_compiled_leaf_rules_fire_exactly_as_the_closures(
    rules_text: str, limits: ExpansionLimits | None
) -> None:
    rs = load_ruleset(CLASSES, PRIMS, ("test.vrl", rules_text))
    rule = rs.index["between"][0]
    plan = engine_module._plan(rule, {})
    closures = engine_module._leaf(compile_where(rule.where), rule.where, plan)
    code = compile_leaf_rule(rule.name, rule.where, plan, ("A", "B"))
    assert (code is None) == (closures is None)  # compiled whenever the closures fire it in place
    both(rules_text, limits)


def test_the_agreement_test_reaches_compiled_code_and_every_kind_of_outcome(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    made: list[RuleCode | None] = []

    def counting(*args: object) -> RuleCode | None:
        code = compile_leaf_rule(*args)  # type: ignore[arg-type]
        made.append(code)
        return code

    monkeypatch.setattr(engine_module, "compile_leaf_rule", counting)
    matched: list[bool] = []
    fire_matched = engine_module.Engine._fire_matched

    def recording(self: Engine, *args: object) -> bool:
        fired = fire_matched(self, *args)  # type: ignore[arg-type]
        matched.append(fired)
        return fired

    monkeypatch.setattr(engine_module.Engine, "_fire_matched", recording)
    ok = both(between("(where (setq ?Y (+ [?A f] [?B height])))", "(MP ?Y 250.0 ?Y -90.0 0.0)"))
    assert [o[0] for o in ok] == ["ok"] * len(COMMANDS)
    assert len(made) == 1 and made[0] is not None  # compiled once per rule and its names
    assert matched == [True] * 8  # the children of (pair …), matched and fired in place, twice
    failing = both(between("(where (setq ?Y [?A mid]))", "(MP 0.0 250.0 ?Y -90.0 0.0)"))
    assert failing[0][0] == "error" and failing[1][0] == "ok"
    out_of_range = both(between("", "(MP [?B far])"))
    assert out_of_range[0][1] == "rule/primitive-range", out_of_range[0]
    limited = both(
        between("(where (setq ?Y [?B mid]))", "(MP 0.0 250.0 ?Y -90.0 0.0)"),
        ExpansionLimits(max_steps=2),
    )
    assert limited[0][1] == "rule/steps"


def test_a_compiled_firing_answers_as_the_closures_do() -> None:
    rs = load_ruleset(CLASSES, PRIMS, ("test.vrl", between("", "(MP [?B pose])")))
    w = World.from_layout(LAYOUT, rs)
    peg, pole = w.part("peg", "green"), w.part("pole", "red")
    engine = Engine(rs)
    rule = rs.index["between"][0]
    plan = engine_module._plan(rule, {})
    code = compile_leaf_rule(rule.name, rule.where, plan, ("A", "B"))
    assert code is not None
    bindings = {"A": peg, "B": pole}
    assert code.fn(bindings, engine.evaluator) == (10.0, 250.0, 120.0, -90.0, 0.0)
    assert code.fn({"A": pole, "B": peg}, engine.evaluator) is None  # a peg has no pose


# --- rule files are data ----------------------------------------------------------------------

HOSTILE = """
(defrule between (pattern (between part ?__import__ part ?B))
  (where (setq ?os-system (+ [?__import__ __class__] 1.0)
               ?q (if (= [?B kind] "');import os;('") 2.0 3.0)
               ?r [?B exec]))
  (into (MP ?os-system 250.0 ?q -90.0 0.0)))
(defrule trio (pattern (trio part ?A part ?B part ?C))
  (into (between ?A ?B) (between ?A ?C) (between ?A ?B)))
"""
HOSTILE_CLASSES = (
    "classes.vrl",
    "(defclass part (object) (slots (__class__ 5.0) (exec 1.0)))"
    " (defclass peg (part)) (defclass pole (part))",
)


def test_hostile_names_and_strings_reach_the_source_as_constants_only() -> None:
    rs = load_ruleset(HOSTILE_CLASSES, PRIMS, ("test.vrl", HOSTILE))
    rule = rs.index["between"][0]
    plan = engine_module._plan(rule, {})
    code = compile_leaf_rule(rule.name, rule.where, plan, ("__import__", "B"))
    assert code is not None
    body = code.source.split("\n", 1)[1]  # after the comment naming the rule
    for text in ("__", "import", "exec", "os.", "system", "'", '"', "class"):
        assert text not in body, text
    assert re.fullmatch(r"# rule between", code.source.split("\n", 1)[0])

    def run() -> list[str]:
        engine = Engine(rs)
        w = World.from_layout(LAYOUT, rs)
        return engine.expand(read("(trio peg green pole red pole blue)", "<t>"), w).lines()

    compiled = run()
    with interpreted():
        assert run() == compiled
    assert compiled[0] == "MP 6.0,250.0,3.0,-90.0,0.0"


# --- the shipped rules and the paper's experiments -------------------------------------------


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_expansions_of_the_shipped_rules_with_effects_agree(data: st.DataObject) -> None:
    from vrteach.testing import scenarios

    ruleset = rules()
    world, commands = data.draw(scenarios(ruleset, max_commands=6))
    steps = data.draw(st.sampled_from([100_000, 400, 60, 25]))
    depth = data.draw(st.sampled_from([200, 12, 6]))
    limits = ExpansionLimits(eval=Limits(max_steps=steps, max_depth=depth))

    def run() -> tuple[object, ...]:
        try:
            expansion = Engine(ruleset, limits).expand(commands, world.copy())
        except UserError as exc:
            return ("error", exc.render())
        return (expansion.lines(), expansion.explain(), expansion.to_json())

    compiled = run()
    with interpreted():
        assert run() == compiled


def test_cell_experiments_agree() -> None:
    commands = read(
        "(pick_up peg green) (put peg green into hole red) (pick_up ring blue) "
        "(put ring blue on pole green) (pick_up block yellow) "
        "(put block yellow on block red and block green)",
        "<cell>",
    )
    world = World.from_layout(layout(CELL), rules())
    compiled = Engine(rules()).expand(commands, world.copy())
    with interpreted():
        reference = Engine(rules()).expand(commands, world.copy())
    assert compiled.to_json() == reference.to_json()
    assert compiled.explain() == reference.explain()
