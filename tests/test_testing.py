"""vrteach.testing: its strategies and properties, and the project's own rules checked with them."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from vrteach import testing
from vrteach.lang.forms import List, Symbol
from vrteach.rules import (
    BASE_RULESETS,
    Engine,
    Ruleset,
    default_ruleset,
    load_ruleset,
    shipped_sources,
)
from vrteach.rules.program import Primitive, Program, parse_program, program_from_json
from vrteach.testing import (
    KIND_SHAPES,
    accepts,
    assert_deterministic,
    assert_only_declared_primitives,
    assert_primitives_in_range,
    assert_terminates,
    candidate_commands,
    check_expansion,
    commands,
    layouts,
    scenarios,
)
from vrteach.world.layout import Layout, read_layouts
from vrteach.world.state import World

SMALL = Path(__file__).parent / "data" / "repl" / "rules.vrl"
FAST = settings(max_examples=40, deadline=None)


@cache
def rules() -> Ruleset:
    """The shipped ruleset (compiled once for the module)."""
    return default_ruleset()


@cache
def small() -> Ruleset:
    return load_ruleset(SMALL)


# --- the strategies ------------------------------------------------------------------------


@FAST
@given(layouts())
def test_layouts_are_valid_and_round_trip(layout: Layout) -> None:
    keys = [p.key for p in layout]
    assert len(keys) == len(set(keys))
    for p in layout:
        assert p.kind in KIND_SHAPES
        assert abs(p.position[0]) <= 155 and 195 <= p.position[1] <= 385
        assert p.position[2] == 0.0
        assert all(round(v, 1) == v for v in (*p.position, *p.size))
    for a in layout:
        for b in layout:
            if a is not b:  # footprints (at most 70 mm wide) on distinct 80 x 80 mm cells
                dx = abs(a.position[0] - b.position[0])
                dy = abs(a.position[1] - b.position[1])
                assert dx >= (a.size[0] + b.size[0]) / 2 or dy >= (a.size[1] + b.size[1]) / 2
    assert read_layouts(layout.to_text())[0] == layout


def test_cells_leave_room_for_the_widest_parts_off_centre() -> None:
    # The property above found two 59 and 68 mm holes 63 mm apart on the old 70 mm rows.
    from vrteach.testing import _CELLS

    widest = max(shape.width[1] for shape in KIND_SHAPES.values())
    for i, (ax, ay) in enumerate(_CELLS):
        for bx, by in _CELLS[i + 1 :]:
            assert max(abs(ax - bx), abs(ay - by)) - 2 * 5.0 >= widest


def test_layouts_reject_unknown_kinds() -> None:
    with pytest.raises(ValueError, match="no generated shape for kinds"):
        layouts(("gear",))


def test_candidate_commands_follow_the_world() -> None:
    layout = read_layouts(
        "(deflayout t (part pole green (position 0 300 0) (size 20 20 120))"
        " (part ring blue (position -100 240 0) (size 50 50 10)))"
    )[0]
    world = World.from_layout(layout, small())
    texts = [str(c) for c in candidate_commands(world)]
    assert [c.items for c in candidate_commands(world)] == [
        (Symbol("pick_up"), Symbol("POLE"), Symbol("GREEN")),
        (Symbol("pick_up"), Symbol("RING"), Symbol("BLUE")),
    ], texts
    world = Engine(small()).expand(["(pick_up ring blue)"], world).world
    puts = candidate_commands(world, (40.0, 220.0))
    assert [" ".join(s.name for s in c.items if isinstance(s, Symbol)) for c in puts] == [
        "put RING BLUE on POLE GREEN",
        "put RING BLUE into POLE GREEN",
        "put RING BLUE on TABLE at",
    ]
    # the small ruleset only knows how to put a ring on a pole
    assert [accepts(small(), c, world) for c in puts] == [True, False, False]


@FAST
@given(st.data())
def test_generated_commands_are_accepted_one_after_the_other(data: st.DataObject) -> None:
    world, cmds = data.draw(scenarios(small(), layouts(("pole", "ring"), max_parts=4)))
    engine = Engine(small())
    state = world.copy()
    for command in cmds:
        assert accepts(small(), command, state)
        state = engine.expand([command], state).world
    assert world.held is None  # the strategy followed a copy


# --- the properties can fail -------------------------------------------------------------------


def test_properties_catch_cycles_undeclared_primitives_and_ranges() -> None:
    looping = load_ruleset(
        (
            "loop.vrl",
            "(defclass part (object)) (defprimitive GO)"
            "(defrule a (pattern (visit part ?A)) (into (come ?A)))"
            "(defrule b (pattern (come part ?A)) (into (visit ?A)))",
        )
    )
    layout = read_layouts("(deflayout t (part peg red (position 0 300 0) (size 20 20 60)))")[0]
    world = World.from_layout(layout, looping)
    with pytest.raises(AssertionError, match=r"^expanding \(visit peg red\) does not terminate:"):
        assert_terminates(looping, world, [List((Symbol("visit"), Symbol("peg"), Symbol("red")))])
    with pytest.raises(AssertionError, match=r"^command 2 \(ZZ 1\) is not a declared primitive"):
        assert_only_declared_primitives(looping, Program((Primitive("GO"), Primitive("ZZ", (1,)))))
    movemaster = small()
    with pytest.raises(AssertionError, match=r"MP argument x = 2000\.0 is out of range"):
        assert_primitives_in_range(movemaster, Program((Primitive("MP", (2000.0, 0.0, 0.0)),)))
    with pytest.raises(AssertionError, match=r"not at MP's resolution 0\.1"):
        assert_primitives_in_range(movemaster, Program((Primitive("MP", (1.25, 0.0, 0.0)),)))


# --- the project's own rules, through vrteach.testing -------------------------------------------


@FAST
@given(st.data())
def test_shipped_rules_terminate_deterministically_within_range(data: st.DataObject) -> None:
    world, cmds = data.draw(scenarios(rules()))
    check_expansion(rules(), world, cmds)


@FAST
@given(st.data())
def test_expanding_a_concatenation_is_concatenating_the_expansions(data: st.DataObject) -> None:
    world, cmds = data.draw(scenarios(rules(), min_commands=2, max_commands=6))
    cut = data.draw(st.integers(0, len(cmds)))
    engine = Engine(rules())
    whole = engine.expand(cmds, world)
    first = engine.expand(cmds[:cut], world)
    second = engine.expand(cmds[cut:], first.world)  # the world is threaded through
    assert whole.program.to_text() == (first.program + second.program).to_text()
    assert whole.world.to_json() == second.world.to_json()


@FAST
@given(st.data())
def test_a_printed_program_reads_back_to_the_same_program(data: st.DataObject) -> None:
    world, cmds = data.draw(scenarios(rules()))
    program = assert_deterministic(rules(), world, cmds).program
    again = parse_program(program.to_text())
    assert [(p.name, p.args, p.mode) for p in again] == [(p.name, p.args, p.mode) for p in program]
    assert again.to_text() == program.to_text()
    from_json = program_from_json(program.to_json())
    assert from_json.to_text() == program.to_text()


class WorldFollowsCommands(RuleBasedStateMachine):
    """The engine's world, expanded one command at a time, against a plain model (dicts)."""

    def __init__(self) -> None:
        super().__init__()
        self.world: World | None = None
        self.engine = Engine(rules())
        self.held: str | None = None
        self.on: dict[str, set[str]] = {}

    @precondition(lambda self: self.world is None)
    @rule(data=st.data())
    def start(self, data: st.DataObject) -> None:
        layout = data.draw(layouts(min_parts=2, max_parts=5))
        self.world = World.from_layout(layout, rules())
        self.on = {p.name: set() for p in layout}  # standing on the table as laid out

    @precondition(lambda self: self.world is not None)
    @rule(data=st.data())
    def step(self, data: st.DataObject) -> None:
        assert self.world is not None
        cmds = data.draw(commands(rules(), self.world, min_commands=1, max_commands=1))
        command = cmds[0]
        self.world = self.engine.expand(cmds, self.world).world
        words = [s.name.lower() for s in command.items if isinstance(s, Symbol)]
        part = f"{words[1]} {words[2]}"
        if words[0] == "pick_up":
            self.held = part
            self.on[part] = set()
        else:
            self.held = None
            rest = words[4:]
            if rest[0] == "table":
                self.on[part] = {"table"}
            else:
                names = [f"{rest[k]} {rest[k + 1]}" for k in range(0, len(rest), 3)]
                self.on[part] = set(names) if words[3] == "on" else set()

    @invariant()
    def world_matches_the_model(self) -> None:
        if self.world is None:
            return
        assert (self.world.held.name if self.world.held else None) == self.held
        for p in self.world:
            if p.color and p.inserted_in is None:
                assert {s.name for s in p.supports} == self.on[p.name]


WorldFollowsCommands.TestCase.settings = settings(
    max_examples=15, stateful_step_count=8, deadline=None
)
test_world_follows_commands = WorldFollowsCommands.TestCase


@settings(max_examples=10, deadline=None)
@given(st.data())
def test_a_proposer_of_your_own_verbs(data: st.DataObject) -> None:
    waving = default_ruleset(Path(__file__).parent / "data" / "repl" / "more.vrl", base_only=True)

    def propose(world: World, spot: tuple[float, float] | None) -> list[List]:
        return [List((Symbol("wave"),)), List((Symbol("dance"),))]  # no rule for dance

    world, cmds = data.draw(scenarios(waving, min_commands=2, propose=propose))
    assert {c.items[0] for c in cmds} == {Symbol("wave")}
    program = check_expansion(waving, world, cmds).program
    assert program.to_text().count("GO\nGC\n") == len(cmds)


@settings(max_examples=20, deadline=None)
@given(
    testing.layouts(
        ["widget", "peg"],
        shapes={"widget": testing.KindShape((20.0, 30.0), (10.0, 20.0)), **testing.KIND_SHAPES},
        min_parts=2,
        max_parts=4,
    )
)
def test_layouts_of_a_part_kind_of_ones_own(layout: object) -> None:
    rules = load_ruleset(
        *shipped_sources(BASE_RULESETS), ("widget.vrl", "(defclass widget (part))")
    )
    world = World.from_layout(layout, rules)  # type: ignore[arg-type]
    widths = [p.size[0] for p in layout.parts if p.kind == "widget"]  # type: ignore[attr-defined]
    assert all(20.0 <= w <= 30.0 for w in widths)
    names = {f"{s.kind} {s.color}" for s in layout.parts}  # type: ignore[attr-defined]
    assert names <= {part.name for part in world}
    assert any(part.cls.is_a("widget") for part in world) == bool(widths)


def test_an_unknown_kind_names_the_way_to_give_its_shape() -> None:
    with pytest.raises(ValueError, match=r"give shapes=\{kind: KindShape"):
        testing.layouts(["widget"])
