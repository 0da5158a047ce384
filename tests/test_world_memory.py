"""What parts remember never changes an answer: precise forgetting against remembering nothing.

A change forgets only the answers it may make untrue (the moved parts', and
those that read more than their own part). The reference is a world that
remembers nothing: every answer here is compared with the same send to a
fresh copy of the world (whose parts remember nothing yet), after random
sequences of sends, effects, touches and moves, over rulesets that
``extend-class`` the shipped parts with methods that read other parts; and
whole expansions are compared with those made while every change forgets
everything (:func:`~vrteach.world.state.forgetting_everything`).
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import cache

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rules_cases import layout

from benchmarks.expansion.assembly import generate
from benchmarks.expansion.vrteach_expand import layout as bench_layout
from benchmarks.expansion.vrteach_expand import ruleset as bench_ruleset
from benchmarks.expansion.workload import workload
from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Call, Environment
from vrteach.lang.forms import Form
from vrteach.lang.reader import read
from vrteach.lang.values import Value, format_value
from vrteach.rules import Engine, ExpansionLimits, Ruleset, default_ruleset
from vrteach.testing import layouts
from vrteach.world.layout import Layout
from vrteach.world.parts import Part
from vrteach.world.state import World, forgetting_everything

EXTENSIONS: tuple[str, ...] = (
    "",
    # Methods that read the gripper, another part, or the parts resting on this one.
    """
    (extend-class part
      (method held-top () (if [self held?] [self top] 0.0))
      (method holder-height () (let ((?g [self gripper-part])) (if ?g [?g height] 0.0)))
      (method base-top () (if [self inserted-in] [[self inserted-in] top] [self bottom]))
      (method load () (+ [self stack-top] 0.0))
      (method gap (other) (- [self top] [other bottom]))
      (method own-z () (+ [self grasp-z-off] [self bottom]))
      (method grasp-z-off () (* [self height] [self grasp-fraction])))
    """,
    # A slot replaced, and a method of a subclass replaced by one that reads another part.
    """
    (extend-class peg (slots (grasp-fraction 0.6)))
    (extend-class part
      (method clear-height () (let ((?g [self gripper-part])) (if ?g [?g top] [self top]))))
    """,
)

MESSAGES = (
    "position",
    "top",
    "grasp-pose",
    "approach-pose",
    "clear-height",
    "stack-top",
    "held?",
    "gripper-part",
    "resting",
    "contents",
    "supports",
    "inserted-in",
)
EXTENDED = ("held-top", "holder-height", "base-top", "load", "own-z")
WITH_PART = ("rest-position", "insert-position", "distance", "gap")


@cache
def _ruleset(extension: int) -> Ruleset:
    return default_ruleset(EXTENSIONS[extension]) if extension else default_ruleset()


_SEND = read("[?p message]", "<query>")[0]


def _answer(world: World, part: Part, message: str, args: tuple[Value, ...]) -> str:
    call = Call(world.evaluator, Environment(), _SEND)
    try:
        return format_value(part.vrteach_send(message, args, call))
    except UserError as exc:
        return "error: " + exc.render()


def _same_part(world: World, part: Part) -> Part:
    return world.parts[part.index]


def _check(world: World, queries: list[tuple[int, str, int | None]]) -> None:
    """Every query answers as in a fresh copy of the world, which remembers nothing."""
    fresh = world.copy()
    for index, message, other in queries:
        part = world.parts[index % len(world.parts)]
        if message not in part.vrteach_messages():
            continue
        args: tuple[Value, ...] = ()
        if other is not None:
            args = (world.parts[other % len(world.parts)],)
        want_args = tuple(_same_part(fresh, a) for a in args)  # type: ignore[arg-type]
        got = _answer(world, part, message, args)
        want = _answer(fresh, _same_part(fresh, part), message, want_args)
        assert got == want, (part.name, message, [a.name for a in args])  # type: ignore[union-attr]


_HOLD = st.tuples(st.just("hold"), st.integers(0, 5))
_OPS = st.one_of(
    _HOLD,
    _HOLD,  # twice: most effects need a part held
    st.tuples(
        st.just("rest"), st.integers(0, 5), st.lists(st.integers(0, 5), min_size=1, max_size=2)
    ),
    st.tuples(st.just("insert"), st.integers(0, 5), st.integers(0, 5)),
    st.tuples(st.just("release")),
    st.tuples(st.just("touch"), st.lists(st.integers(0, 5), max_size=2)),
    st.tuples(st.just("move"), st.integers(0, 5), st.integers(-200, 200)),
    st.tuples(st.just("ask"), st.integers(0, 5), st.sampled_from(MESSAGES + EXTENDED)),
    st.tuples(
        st.just("ask-with"), st.integers(0, 5), st.sampled_from(WITH_PART), st.integers(0, 5)
    ),
)


def _apply(world: World, op: tuple[object, ...]) -> None:
    parts = world.parts
    kind = op[0]

    def part(i: object) -> Part:
        return parts[int(i) % len(parts)]  # type: ignore[call-overload]

    try:
        if kind == "hold":
            world.hold(part(op[1]))
        elif kind == "rest":  # the part held, if any (else one that is not: an error)
            world.rest(world.held or part(op[1]), [part(i) for i in op[2]])  # type: ignore[attr-defined]
        elif kind == "insert":
            world.insert(world.held or part(op[1]), part(op[2]))
        elif kind == "release":
            world.release()
        elif kind == "touch":
            world.touch(*(part(i) for i in op[1]))  # type: ignore[attr-defined]
        elif kind == "move":  # a change outside the effects, said with touch
            moved = part(op[1])
            x, y, z = moved.position
            moved.position = (x + float(op[2]), y, z)  # type: ignore[arg-type]
            world.touch(moved)
        elif kind == "ask":
            _answer(world, part(op[1]), str(op[2]), ())
        else:
            _answer(world, part(op[1]), str(op[2]), (part(op[3]),))
    except UserError:
        pass  # an effect that cannot happen changes nothing


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(0, len(EXTENSIONS) - 1),
    st.none() | layouts(min_parts=2, max_parts=6),
    st.lists(_OPS, min_size=1, max_size=25),
    st.lists(
        st.tuples(
            st.integers(0, 5),
            st.sampled_from(MESSAGES + EXTENDED + WITH_PART),
            st.integers(0, 5),
        ),
        min_size=1,
        max_size=6,
    ),
)
def test_every_answer_is_the_answer_of_a_world_that_remembers_nothing(
    extension: int,
    generated: Layout | None,
    ops: list[tuple[object, ...]],
    asked: list[tuple[int, str, int]],
) -> None:
    """On the paper's cell or a generated layout (parts by index, modulo their number)."""
    world = World.from_layout(generated or layout(), _ruleset(extension))
    queries = [(i, m, o if m in WITH_PART else None) for i, m, o in asked]
    # And every part's answers from its own state (asking them marks no memory as reading more).
    queries += [(i, m, None) for i in range(len(world.parts)) for m in ("position", "grasp-pose")]
    for op in ops:
        _apply(world, op)
        _check(world, queries)


def test_the_property_sees_answers_forgotten_and_kept() -> None:
    """It is not vacuous: a change keeps some memories and forgets others, and they are used."""
    world = World.from_layout(layout(), _ruleset(1))
    ring, pole, peg = (
        world.part("ring", "blue"),
        world.part("pole", "green"),
        world.part("peg", "green"),
    )
    for p in (ring, pole, peg):
        _answer(world, p, "holder-height", ())
        _answer(world, p, "own-z", ())
    assert peg._global and "own-z" in peg._cache
    world.hold(ring)  # every holder-height read the gripper: all three memories go
    assert peg._cache == {} and pole._cache == {}
    _answer(world, peg, "own-z", ())
    world.touch(ring)
    assert peg._cache["own-z"] == 48.0  # an answer from the peg's own state stays
    _check(world, [(peg.index, "holder-height", None), (peg.index, "own-z", None)])


# --- whole expansions ---------------------------------------------------------------------


def _run(ruleset: Ruleset, world: World, commands: list[Form]) -> tuple[object, ...]:
    try:
        expansion = Engine(ruleset, ExpansionLimits()).expand(commands, world.copy())
    except UserError as exc:
        return ("error", exc.render())
    return (expansion.lines(), expansion.explain(), expansion.to_json())


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_expansions_with_effects_are_those_of_forgetting_everything(data: st.DataObject) -> None:
    from vrteach.testing import scenarios

    ruleset = _ruleset(data.draw(st.integers(0, len(EXTENSIONS) - 1)))
    world, commands = data.draw(scenarios(ruleset, max_commands=8))
    precise = _run(ruleset, world, list(commands))
    with forgetting_everything():
        assert _run(ruleset, world, list(commands)) == precise


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 48), st.integers(1, 3), st.integers(0, 10_000))
def test_generated_assemblies_are_those_of_forgetting_everything(
    m: int, stations: int, seed: int
) -> None:
    from benchmarks.expansion.assembly import layout as assembly_layout

    ruleset = _ruleset(0)
    assembly = generate(m, stations, seed)
    world = World.from_layout(assembly_layout(assembly.parts), ruleset)
    commands = read("\n".join(assembly.commands), "<assembly>")
    precise = _run(ruleset, world, commands)
    assert precise[0] != "error"
    with forgetting_everything():
        assert _run(ruleset, world, commands) == precise


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(1, 40),
    st.integers(0, 10_000),
    st.lists(st.tuples(st.integers(0, 9), st.integers(-30, 30)), min_size=1, max_size=40),
)
def test_rules_of_two_parts_forget_with_either_part(
    m: int, seed: int, moves: list[tuple[int, int]]
) -> None:
    """The benchmark's rules (leaf firings on two parts) over parts moved between commands."""
    wl = workload(m, 10, seed)
    ruleset = bench_ruleset()
    start = World.from_layout(bench_layout(wl.parts), ruleset)
    commands = read("\n".join(wl.commands), "<workload>")

    def run() -> tuple[object, ...]:
        world = start.copy()

        def between() -> Iterator[Form]:
            for i, command in enumerate(commands):
                index, dz = moves[i % len(moves)]
                moved = world.parts[1 + index % (len(world.parts) - 1)]
                x, y, z = moved.position
                moved.position = (x, y, z + float(dz))
                world.touch(moved)
                yield command

        expansion = Engine(ruleset, ExpansionLimits()).expand(between(), world, in_place=True)
        return (expansion.lines(), expansion.explain())

    precise = run()
    with forgetting_everything():
        assert run() == precise
