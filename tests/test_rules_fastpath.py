"""Compiled where/into expressions agree with the evaluator; remembered answers follow the world."""

from __future__ import annotations

import math
from typing import ClassVar

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rules_cases import world

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Environment, Evaluator
from vrteach.lang.reader import read_one
from vrteach.lang.values import Value, format_value
from vrteach.rules.fastpath import Fallback, compile_expression
from vrteach.world.parts import ClassRegistry, Part, message
from vrteach.world.state import World

NUMBERS = st.sampled_from(["0", "1", "-2", "2.5", "-0.0", "1e308", "?x", "?y", "?missing"])
SENDS = st.sampled_from(["[?p height]", "[?p top]", "[?p bottom]", "[?p name]", "[?x height]"])
HEADS = st.sampled_from(["+", "-", "*", "/", "max", "min", "abs", "<", "=", "vec", "nth"])


def _compound(inner: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    """Builtin calls, ``if`` (with and without else) and ``let`` (with shadowing) of ``inner``."""
    call = st.tuples(HEADS, st.lists(inner, min_size=1, max_size=3)).map(
        lambda t: f"({t[0]} {' '.join(t[1])})"
    )
    if_ = st.lists(inner, min_size=2, max_size=3).map(lambda xs: f"(if {' '.join(xs)})")
    names = st.sampled_from(["?x", "?z", "k", "?missing"])
    let = st.tuples(st.lists(st.tuples(names, inner), max_size=2), st.lists(inner, max_size=2)).map(
        lambda t: f"(let ({' '.join(f'({n} {v})' for n, v in t[0])}) {' '.join(t[1])})"
    )
    return st.one_of(call, if_, let)


def expressions() -> st.SearchStrategy[str]:
    leaf = st.one_of(NUMBERS, SENDS, st.sampled_from(["?z", "k", "false", "nil"]))
    return st.recursive(leaf, _compound, max_leaves=6)


def outcome(fn: object) -> tuple[str, str]:
    try:
        value: Value = fn()  # type: ignore[operator]
    except UserError as exc:
        return ("error", exc.code)
    if isinstance(value, float) and math.isnan(value):
        return ("value", "nan")
    return ("value", type(value).__name__ + ":" + format_value(value))


@settings(max_examples=300, deadline=None)
@given(expressions(), st.booleans())
def test_compiled_expression_agrees_with_the_evaluator(text: str, setq: bool) -> None:
    w = world()
    part = w.part("peg", "green")
    source = f"(setq ?r {text})" if setq else text
    form = read_one(source)
    ev = Evaluator()

    def by_evaluator() -> Value:
        return ev.eval(form, Environment({"x": 3, "y": -1.5, "p": part}))

    compiled = compile_expression(form)

    def by_closure() -> Value:
        bindings: dict[str, Value] = {"x": 3, "y": -1.5, "p": part}
        assert compiled is not None
        try:
            return compiled(bindings, ev)
        except Fallback:
            env = Environment(bindings)
            return ev.eval(form, env)

    if compiled is None:
        return
    assert outcome(by_closure) == outcome(by_evaluator)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("(nth (vec 1 2.5) 1)", ("value", "float:2.5")),
        ("(nth (vec 1 2.5) 0)", ("value", "float:1.0")),
        ("(nth (vec 1) 1)", ("error", "eval/index")),
        ("(nth (vec) 0)", ("error", "eval/index")),
        ("(nth (list 1 ?p) 1)", ("value", "Part:#<peg green>")),
        ("(nth (list 1 2) 2)", ("error", "eval/index")),
        ("(nth [?p position] 2)", ("value", "float:0.0")),
        ("(nth [?p height] 0)", ("error", "eval/type")),
        ("(nth ?missing 0)", ("error", "eval/unbound")),
    ],
)
def test_nth_at_a_constant_index_is_the_builtins_answer(
    text: str, expected: tuple[str, str]
) -> None:
    part = world().part("peg", "green")
    form = read_one(text)
    compiled = compile_expression(form)
    assert compiled is not None
    ev = Evaluator()

    def by_closure() -> Value:
        bindings: dict[str, Value] = {"p": part}
        try:
            return compiled(bindings, ev)
        except Fallback:
            return ev.eval(form, Environment(bindings))

    assert outcome(by_closure) == outcome(lambda: ev.eval(form, Environment({"p": part})))
    assert outcome(by_closure) == expected


def test_remembered_answers_are_forgotten_when_the_world_changes() -> None:
    w = world()
    ring, pole = w.part("ring", "blue"), w.part("pole", "green")
    ev = Evaluator()
    send = read_one("[?pole stack-top]")
    assert ev.eval(send, Environment({"pole": pole})) == 0.0
    w.hold(ring)
    w.rest(ring, [pole])
    assert ev.eval(send, Environment({"pole": pole})) == 10.0


def test_volatile_python_methods_are_not_remembered() -> None:
    registry = ClassRegistry()
    calls: list[int] = []

    @registry.python_class("counter", parent="object")
    class Counter:
        @message("steady")
        def steady(part: Part) -> Value:
            calls.append(1)
            return len(calls)

        @message("ticks", volatile=True)
        def ticks(part: Part) -> Value:
            calls.append(1)
            return len(calls)

    from vrteach.world.layout import read_layouts

    layout = read_layouts("(deflayout t (part counter a (position 0 0 0) (size 1 1 1)))")[0]
    w = World.from_layout(layout, registry)
    ev = Evaluator()
    env = Environment({"c": w.part("counter", "a")})
    first = ev.eval(read_one("[?c steady]"), env)
    assert ev.eval(read_one("[?c steady]"), env) == first
    t1 = ev.eval(read_one("[?c ticks]"), env)
    assert ev.eval(read_one("[?c ticks]"), env) != t1
    w.touch()
    assert ev.eval(read_one("[?c steady]"), env) != first
    assert Counter is not None


class _Mover:
    """A Python part class whose one method changes the world while it answers."""

    vrteach_name = "mover"
    vrteach_parent = "jumpy"
    calls: ClassVar[list[int]] = []

    @message()
    def shifty(part: Part) -> Value:
        _Mover.calls.append(1)
        part.world.touch()  # type: ignore[attr-defined]
        return float(len(_Mover.calls))


def test_an_answer_given_while_the_world_changed_is_not_remembered() -> None:
    # hop sends shifty (which changes the world) and then height, which refreshes the part's
    # memory for the new state: hop's own answer is the old state's and must not be kept.
    from vrteach.rules import load_ruleset
    from vrteach.world.layout import read_layouts

    source = "(defclass jumpy (object) (method hop () (+ [self shifty] [self height])))"
    rs = load_ruleset(("j.vrl", source), classes=[_Mover])
    layout = read_layouts("(deflayout t (part mover a (position 0 0 0) (size 1 1 10)))")[0]
    w = World.from_layout(layout, rs)
    _Mover.calls.clear()
    ev = Evaluator()
    env = Environment({"j": w.part("mover", "a")})
    assert [ev.eval(read_one("[?j hop]"), env) for _ in range(2)] == [11.0, 12.0]
    compiled = compile_expression(read_one("[?j hop]"))
    assert compiled is not None
    bindings: dict[str, Value] = {"j": w.part("mover", "a")}
    assert [compiled(bindings, ev) for _ in range(2)] == [13.0, 14.0]


METHOD_LEAVES = st.sampled_from(
    ["0", "2.5", "-0.0", "1e308", "?k", "[self height]", "[self bottom]", "[self name]", "?nope"]
)


def method_bodies() -> st.SearchStrategy[str]:
    return st.recursive(
        METHOD_LEAVES,
        lambda inner: st.tuples(HEADS, st.lists(inner, min_size=1, max_size=3)).map(
            lambda t: f"({t[0]} {' '.join(t[1])})"
        ),
        max_leaves=6,
    )


@settings(max_examples=200, deadline=None)
@given(method_bodies(), st.booleans())
def test_compiled_method_bodies_agree_with_the_evaluator(body: str, two_forms: bool) -> None:
    from dataclasses import replace

    from vrteach.rules import default_ruleset

    text = f"(progn 1 {body})" if two_forms else body
    source = f"(defclass probe (peg) (method m (?k) {text}) (method n () (+ 1 [self m 2.5])))"
    ruleset = default_ruleset(("probe.vrl", source))
    probe = ruleset.classes.get("probe")
    assert probe is not None
    compiled = probe.methods["m"]
    layout_text = "(deflayout l (part probe one (position 0 250 0) (size 20 20 40)))"

    def answers(method: object) -> tuple[tuple[str, str], tuple[str, str]]:
        probe.methods["m"] = method  # type: ignore[index]
        try:
            w = world(layout_text, ruleset)
            part = w.part("probe", "one")
            first = outcome(lambda: part.send("m", 2.5, call=None))
            w = world(layout_text, ruleset)  # nothing remembered from the first
            second = outcome(lambda: w.part("probe", "one").send("n"))
            return first, second
        finally:
            probe.methods["m"] = compiled

    assert answers(compiled) == answers(replace(compiled, fast=None))


def test_the_shipped_methods_are_compiled() -> None:
    from vrteach.rules import default_ruleset

    classes = default_ruleset().classes
    part = classes.get("part")
    assert part is not None
    compiled = sorted(k for k, m in part.methods.items() if getattr(m, "fast", None) is not None)
    assert "approach-pose" in compiled and "grasp-point" in compiled
