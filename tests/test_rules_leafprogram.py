"""Leaf programs: the firing of a leaf rule over remembered answers, equal to the long way's."""

from __future__ import annotations

from collections.abc import Iterator
from typing import ClassVar

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vrteach.rules.engine as engine_module
from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Evaluator
from vrteach.lang.values import Value
from vrteach.resources import ruleset_path
from vrteach.rules import Engine, Ruleset, load_ruleset
from vrteach.rules.leafprogram import LeafProgram, compile_leaf
from vrteach.rules.rulecode import interpreted
from vrteach.world.layout import read_layouts
from vrteach.world.parts import Part, message
from vrteach.world.state import World

PRIMS = ("movemaster.vrl", ruleset_path("movemaster.vrl").read_text())
CLASSES = (
    "classes.vrl",
    "(defclass part (object))"
    " (defclass peg (part) (method mid () (+ [self name] 1.0)))"  # fails when asked
    " (defclass pole (part) (method mid () (* [self height] 0.5)))",
)
LAYOUT = read_layouts(
    "(deflayout t (part peg green (position 10 200 0) (size 20 20 60))"
    " (part pole red (position -20 300 0) (size 20 20 120))"
    " (part pole blue (position 0 250 5) (size 50 50 10)))"
)[0]


@pytest.fixture(autouse=True, scope="module")
def _leaf_programs() -> Iterator[None]:
    """Engines fire leaf programs only where leaf rules are not compiled (rulecode)."""
    with interpreted():
        yield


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


def fire(program: LeafProgram, x: Part, y: object, ev: Evaluator) -> object:
    """A program's arguments and bindings (made by its binder when it has one), or None."""
    got = program(x, y, ev)
    if got is None:
        return None
    args, bound = got
    return args, bound if type(bound) is dict else bound(x, y, args)  # type: ignore[operator]


@pytest.mark.parametrize(
    ("where", "into", "shared", "bindings"),
    [
        # every value set is an argument: one binder for every firing
        ("(where (setq ?Z (+ [?A height] [?B height])))", "(MP 0.0 250.0 ?Z -90.0 0.0)", True,
         {"Z": 180.0}),
        # set twice: first place, last value
        ("(where (setq ?Z 1.0 ?Y (+ [?A height] 1.0) ?Z (+ ?Y 2.0)))",
         "(MP ?Y 250.0 ?Z -90.0 0.0)", True, {"Z": 63.0, "Y": 61.0}),
        # ?Y is no argument: the program makes the bindings
        ("(where (setq ?Y [?A height] ?Z (+ ?Y 1.0)))", "(MP 0.0 250.0 ?Z -90.0 0.0)", False,
         {"Y": 60.0, "Z": 61.0}),
    ],
)  # fmt: skip
def test_a_programs_bindings(where: str, into: str, shared: bool, bindings: object) -> None:
    rs, program = program_of(between(where, into))
    assert program is not None
    w = World.from_layout(LAYOUT, rs)
    peg, red = w.part("peg", "green"), w.part("pole", "red")
    ev = Engine(rs).evaluator
    first, second = program(peg, red, ev), program(peg, red, ev)
    assert first is not None and second is not None
    assert (first[1] is second[1]) is shared  # a binder is the program's, a dict the firing's
    assert fire(program, peg, red, ev)[1] == {"A": peg, "B": red, **bindings}  # type: ignore[index,dict-item]


def test_a_pair_fires_through_its_program_asking_what_is_not_remembered() -> None:
    rules = between("(where (setq ?Z (+ [?A height] [?B height])))", "(MP 0.0 250.0 ?Z -90.0 0.0)")
    rs, program = program_of(rules)
    assert program is not None
    w = World.from_layout(LAYOUT, rs)
    peg, red = w.part("peg", "green"), w.part("pole", "red")
    engine = Engine(rs)
    ev = engine.evaluator
    # height is quiet (the root class's geometry): the program asks for it and remembers it.
    assert fire(program, peg, red, ev) == (
        (0.0, 250.0, 180.0, -90.0, 0.0),
        {"A": peg, "B": red, "Z": 180.0},
    )
    assert peg._cache["height"] == 60.0 and red._cache["height"] == 120.0
    assert fire(program, red, peg, ev) == (
        (0.0, 250.0, 180.0, -90.0, 0.0),
        {"A": red, "B": peg, "Z": 180.0},
    )
    red.size = (20.0, 20.0, 100.0)
    w.touch()  # the world changed: what was remembered is forgotten and asked again
    assert fire(program, red, peg, ev) == (
        (0.0, 250.0, 160.0, -90.0, 0.0),
        {"A": red, "B": peg, "Z": 160.0},
    )
    exp = engine.expand([COMMANDS[1]], w, in_place=True)
    assert exp.lines() == [
        "MP 0.0,250.0,70.0,-90.0,0.0",
        "MP 0.0,250.0,110.0,-90.0,0.0",
        "MP 0.0,250.0,70.0,-90.0,0.0",
    ]
    assert [d.bindings for d in exp.derivations[0].children] == [  # type: ignore[union-attr]
        {"A": w.part("pole", "blue"), "B": peg, "Z": 70.0},
        {"A": w.part("pole", "blue"), "B": red, "Z": 110.0},
        {"A": w.part("pole", "blue"), "B": peg, "Z": 70.0},
    ]


class _Gauge:
    """A Python part class: a volatile reading and a plain Python method, both counted."""

    vrteach_name = "gauge"
    vrteach_parent = "dial"
    asked: ClassVar[list[str]] = []

    @message("reading", volatile=True)
    def reading(part: Part) -> Value:
        _Gauge.asked.append("reading")
        return 10.0 * len(_Gauge.asked)

    @message("offset")
    def offset(part: Part) -> Value:
        _Gauge.asked.append("offset")
        return 5.0


@pytest.mark.parametrize(
    ("send", "asked"),
    [
        ("[?A reading]", ["reading"] * 3),  # volatile: asked at every firing, once
        ("[?A offset]", ["offset"]),  # a user's Python method: asked by the closures, once
        ("[?A later]", ["reading"] * 3),  # a DSL method sending to the volatile one
    ],
)
def test_a_message_not_known_quiet_is_asked_only_where_the_rule_asks(
    send: str, asked: list[str]
) -> None:
    rules = f"""
    (defclass dial (part) (method later () (+ [self reading] 1.0)))
    (defrule stamp (pattern (stamp part ?A)) (where (setq ?Z (+ {send} [?A height])))
      (into (MP 0.0 250.0 ?Z -90.0 0.0)))
    (defrule stamps (pattern (stamps part ?A)) (into (stamp ?A) (stamp ?A) (stamp ?A)))
    """
    rs = load_ruleset(CLASSES, PRIMS, ("t.vrl", rules), classes=[_Gauge])
    layout = read_layouts("(deflayout t (part gauge a (position 0 250 0) (size 10 10 10)))")[0]
    w = World.from_layout(layout, rs)
    rule = rs.index["stamp"][0]
    program = compile_leaf(rule.where, rule.into[0], ("A",))
    assert program is not None
    _Gauge.asked.clear()
    assert program(w.part("gauge", "a"), None, Engine(rs).evaluator) is None  # nothing asked
    assert _Gauge.asked == []
    Engine(rs).expand(["(stamps gauge a)"], w)
    assert _Gauge.asked == asked


def test_an_answer_that_fails_is_reported_as_the_rule_asks_it() -> None:
    # The program asks A's group first, the rule asks [?B broken] first: B's error is reported.
    classes = CLASSES[1] + " (defclass bent (part) (method broken () (+ [self name] 1.0)))"
    rules = between("(where (setq ?Z (+ [?B broken] [?A broken])))", "(MP 0.0 250.0 ?Z -90.0 0.0)")
    layout = read_layouts(
        "(deflayout t (part bent a (position 0 250 0) (size 10 10 10))"
        " (part bent b (position 0 250 0) (size 10 10 10)))"
    )[0]
    errors = []
    for programs in (True, False):
        rs = load_ruleset(("classes.vrl", classes), PRIMS, ("test.vrl", rules))
        engine = Engine(rs)
        if not programs:
            engine._programs = _Never()  # type: ignore[assignment]
        w = World.from_layout(layout, rs)
        with pytest.raises(UserError) as caught:
            engine.expand(["(trio bent a bent b bent a)"], w)
        exc = caught.value
        errors.append(
            (exc.code, str(exc), [(c[0], c[1] and (c[1].start, c[1].end)) for c in exc.context])
        )
        assert "broken" not in w.part("bent", "a")._cache
    assert errors[0] == errors[1]
    assert '"bent b"' in errors[0][1]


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
    assert program(w.part("peg", "green"), w.part("pole", "red"), Engine(rs).evaluator) is None
    assert outcome(rules, programs=True) == outcome(rules, programs=False)


NUMBERS = st.sampled_from(["0.0", "-0.0", "1.5", "250.0", "-300.0", "1e308", "-1e308"])
SENDS = st.sampled_from(
    [
        *("[?A height]", "[?B height]", "[?A bottom]", "[?B top]", "[?A width]", "[?B name]"),
        *("[?A mid]", "[?B mid]"),  # a DSL method, quiet: 0.5 × height, or an error for a peg
    ]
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
