"""Leaf programs: the firing of a leaf rule over remembered answers, equal to the long way's."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vrteach.rules.engine as engine_module
from vrteach.lang.errors import UserError
from vrteach.resources import ruleset_path
from vrteach.rules import Engine, Ruleset, load_ruleset
from vrteach.rules.leafprogram import LeafProgram, compile_leaf
from vrteach.world.layout import read_layouts
from vrteach.world.state import World

PRIMS = ("movemaster.vrl", ruleset_path("movemaster.vrl").read_text())
CLASSES = ("classes.vrl", "(defclass part (object)) (defclass peg (part)) (defclass pole (part))")
LAYOUT = read_layouts(
    "(deflayout t (part peg green (position 10 200 0) (size 20 20 60))"
    " (part pole red (position -20 300 0) (size 20 20 120))"
    " (part pole blue (position 0 250 5) (size 50 50 10)))"
)[0]


def between(where: str, into: str) -> str:
    """A leaf rule of two parts, a rule firing it on three pairs (one twice), and ``look``."""
    return f"""
    (defrule between (pattern (between part ?A part ?B)) {where} (into {into}))
    (defrule trio (pattern (trio part ?A part ?B part ?C))
      (into (between ?A ?B) (between ?A ?C) (between ?A ?B)))
    (defrule look (pattern (look part ?A))
      (where (setq ?h [?A height] ?b [?A bottom] ?t [?A top] ?w [?A width] ?n [?A name]))
      (into (GC)))
    """


PARTS = ("peg green", "pole red", "pole blue")
COMMANDS = (
    "(trio peg green pole red pole blue)",
    "(trio pole blue peg green pole red)",
    *(f"(look {p})" for p in PARTS),
    "(trio pole red pole blue peg green)",
)
"""The last command's pairs are new, and every answer they need is remembered by then."""


def outcome(rules: str, *, programs: bool) -> list[tuple[object, ...]]:
    """Per command of COMMANDS: its lines and derivation, or its error."""
    rs = load_ruleset(CLASSES, PRIMS, ("test.vrl", rules))
    engine = Engine(rs)
    if not programs:
        engine._programs = _Never()  # type: ignore[assignment]
    w = World.from_layout(LAYOUT, rs)
    out: list[tuple[object, ...]] = []
    for command in COMMANDS:
        try:
            exp = engine.expand([command], w, in_place=True)
            out.append(("ok", exp.lines(), exp.explain(), [p.to_line() for p in exp.program]))
        except UserError as exc:
            out.append(("error", exc.code, str(exc), [c[0] for c in exc.context]))
    return out


class _Never(dict[int, object]):
    """An engine's program table that holds no program for any rule."""

    def __contains__(self, key: object) -> bool:
        return True

    def __getitem__(self, key: int) -> None:
        return None


def program_of(rules: str) -> tuple[Ruleset, LeafProgram | None]:
    """The ruleset of ``rules`` and the leaf program of its rule ``between``."""
    rs = load_ruleset(CLASSES, PRIMS, ("test.vrl", rules))
    rule = rs.index["between"][0]
    return rs, compile_leaf(rule.where, rule.into[0], ("A", "B"))


def test_a_remembered_pair_fires_through_its_program() -> None:
    rules = between("(where (setq ?Z (+ [?A height] [?B height])))", "(MP 0.0 250.0 ?Z -90.0 0.0)")
    rs, program = program_of(rules)
    assert program is not None
    w = World.from_layout(LAYOUT, rs)
    peg, red = w.part("peg", "green"), w.part("pole", "red")
    assert program(peg, red) is None  # nothing remembered yet: the closures send
    engine = Engine(rs)
    engine.expand([COMMANDS[0]], w, in_place=True)
    assert program(red, peg) == ((0.0, 250.0, 180.0, -90.0, 0.0), {"A": red, "B": peg, "Z": 180.0})
    w.touch()  # the world changed: nothing is remembered, the program cannot answer
    assert program(red, peg) is None
    exp = engine.expand([COMMANDS[1]], w, in_place=True)
    assert exp.lines() == [
        "MP 0.0,250.0,70.0,-90.0,0.0",
        "MP 0.0,250.0,130.0,-90.0,0.0",
        "MP 0.0,250.0,70.0,-90.0,0.0",
    ]
    assert [d.bindings for d in exp.derivations[0].children] == [  # type: ignore[union-attr]
        {"A": w.part("pole", "blue"), "B": peg, "Z": 70.0},
        {"A": w.part("pole", "blue"), "B": red, "Z": 130.0},
        {"A": w.part("pole", "blue"), "B": peg, "Z": 70.0},
    ]


@pytest.mark.parametrize(
    ("where", "into"),
    [
        ("(where (setq ?Z (/ [?A height] 2.0)))", "(MP 0.0 250.0 ?Z -90.0 0.0)"),
        ("(where (setq ?Z (+ [?A height] 100)))", "(MP 0.0 250.0 ?Z -90.0 0.0)"),
        ("(where (setq ?Z (+ [?A height] [?B height] 1.0)))", "(MP 0.0 250.0 ?Z -90.0 0.0)"),
        ("(where (< [?A height] 100.0))", "(MP 0.0 250.0 [?A height] -90.0 0.0)"),
        ("(where (setq ?A 1.0))", "(MP 0.0 250.0 ?A -90.0 0.0)"),
        ("", "(MP 0.0 250.0 [?A place-z ?B] -90.0 0.0)"),
        ("", "(MP 0 250.0 [?A height] -90.0 0.0)"),
        ("", "(MP ?A)"),
        ("", "(MP 0.0 250.0 ?Q -90.0 0.0)"),
        ("", "(MO 3)"),
    ],
)
def test_other_shapes_have_no_program(where: str, into: str) -> None:
    assert program_of(between(where, into))[1] is None


def test_a_literal_out_of_range_leaves_every_firing_to_the_long_way() -> None:
    rules = between("", "(MP 0.0 250.0 5000.0 -90.0 0.0)")
    rs, program = program_of(rules)
    assert program is not None
    w = World.from_layout(LAYOUT, rs)
    assert program(w.part("peg", "green"), w.part("pole", "red")) is None
    assert outcome(rules, programs=True) == outcome(rules, programs=False)


NUMBERS = st.sampled_from(["0.0", "-0.0", "1.5", "250.0", "-300.0", "1e308", "-1e308"])
SENDS = st.sampled_from(
    ["[?A height]", "[?B height]", "[?A bottom]", "[?B top]", "[?A width]", "[?B name]"]
)


def expressions(variables: list[str]) -> st.SearchStrategy[str]:
    leaf = st.one_of(NUMBERS, SENDS, *([st.sampled_from(variables)] if variables else []))
    return st.recursive(
        leaf,
        lambda inner: st.tuples(st.sampled_from("+-*"), inner, inner).map(
            lambda t: f"({t[0]} {t[1]} {t[2]})"
        ),
        max_leaves=4,
    )


@st.composite
def leaf_rules(draw: st.DrawFn) -> str:
    """A leaf rule of the shape leaf programs take: setq of arithmetic, then one MP."""
    first = draw(expressions([]))
    second = draw(expressions(["?Y"]))
    where = draw(
        st.sampled_from(
            [
                "",
                f"(where (setq ?Y {first}))",
                f"(where (setq ?Y {first} ?Z {second}))",
                f"(where (setq ?Y {first}) (setq ?Z {second}) (setq ?Y {second}))",
            ]
        )
    )
    bound = ["?Y"] * ("?Y" in where) + ["?Z"] * ("?Z" in where)
    argument = st.one_of(NUMBERS, SENDS, *([st.sampled_from(bound)] if bound else []))
    args = draw(st.lists(argument, min_size=5, max_size=5))
    return between(where, f"(MP {' '.join(args)})")


@settings(max_examples=150, deadline=None)
@given(leaf_rules())
def test_a_leaf_program_fires_exactly_as_the_long_way(rules: str) -> None:
    assert program_of(rules)[1] is not None
    assert outcome(rules, programs=True) == outcome(rules, programs=False)


def test_the_engine_compiles_a_program_once_per_rule(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[str] = []

    def counting(*args: object) -> object:
        calls.append("compiled")
        return compile_leaf(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(engine_module, "compile_leaf", counting)
    rules = between("(where (setq ?Z (+ [?A height] [?B height])))", "(MP 0.0 250.0 ?Z -90.0 0.0)")
    assert [o[0] for o in outcome(rules, programs=True)] == ["ok"] * len(COMMANDS)
    assert calls == ["compiled"]  # three class pairs, one rule
