"""Compiled where/into expressions agree with the evaluator; remembered answers follow the world."""

from __future__ import annotations

import math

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


def expressions() -> st.SearchStrategy[str]:
    leaf = st.one_of(NUMBERS, SENDS)
    return st.recursive(
        leaf,
        lambda inner: st.tuples(HEADS, st.lists(inner, min_size=1, max_size=3)).map(
            lambda t: f"({t[0]} {' '.join(t[1])})"
        ),
        max_leaves=6,
    )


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
