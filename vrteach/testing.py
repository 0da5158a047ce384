"""Hypothesis strategies and ready-made properties for testing your own rules.

Strategies generate what a ruleset has to cope with — layouts of parts
(:func:`layouts`), worlds (:func:`worlds`) and task-level command sequences
that are valid for a world and a ruleset (:func:`commands`,
:func:`scenarios`) — and the ``assert_*`` functions state properties every
ruleset should have. Call them inside your own ``@given`` tests::

    from hypothesis import given, settings
    from vrteach.rules import default_ruleset
    from vrteach.testing import check_expansion, scenarios

    # the shipped part classes and RV-M1 primitives, and your task-level rules
    RULES = default_ruleset("my-rules.vrl", base_only=True)

    @settings(max_examples=50, deadline=None)
    @given(scenarios(RULES))
    def test_my_rules(scenario):
        world, commands = scenario
        check_expansion(RULES, world, commands)   # all four properties below

The properties, also usable one by one:

* :func:`assert_terminates` — expansion ends within the engine's limits (no
  rewriting cycle, no runaway recursion) and without error;
* :func:`assert_only_declared_primitives` — every command in the program is a
  primitive the ruleset declares;
* :func:`assert_primitives_in_range` — every argument fits its primitive's
  declaration (type, range, resolution);
* :func:`assert_deterministic` — expanding again from the same world gives the
  same program, derivations and final world.

A command sequence is *valid* when it follows the world: a ``pick_up`` of a
part nothing rests on while the hand is empty, then a ``put`` of the held
part (``on`` a part, ``on`` two parts ``and``, ``into`` a part, or ``on TABLE
at X Y`` a free spot), and so on; and when the ruleset accepts each command
(some rule for its head matches it and its ``where`` guards hold in the world
left by the commands before). Commands are written the paper's way
(``(pick_up PEG GREEN)``). The world is threaded through the sequence with
the engine itself; if a command's expansion fails, the sequence ends with
it, so the properties report the failure with the command that caused it.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

try:
    from hypothesis import reject
    from hypothesis import strategies as st
except ImportError as exc:  # pragma: no cover - depends on the installation
    raise ImportError("vrteach.testing needs hypothesis: pip install 'vrteach[testing]'") from exc

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Environment, Evaluator
from vrteach.lang.forms import Float, Form, List, Symbol
from vrteach.lang.printer import to_text
from vrteach.rules.compiler import Ruleset
from vrteach.rules.engine import Engine, Expansion, ExpansionLimits, command_items
from vrteach.rules.errors import ExpansionLimitError
from vrteach.rules.primitives import ArgProblem
from vrteach.rules.program import Program
from vrteach.world.layout import Layout, PartSpec
from vrteach.world.parts import Part
from vrteach.world.state import World

__all__ = [
    "DEFAULT_COLORS",
    "KIND_SHAPES",
    "KindShape",
    "Proposer",
    "accepts",
    "assert_deterministic",
    "assert_only_declared_primitives",
    "assert_primitives_in_range",
    "assert_terminates",
    "candidate_commands",
    "check_expansion",
    "commands",
    "layouts",
    "part_specs",
    "scenarios",
    "worlds",
]


@dataclass(frozen=True, slots=True)
class KindShape:
    """The size ranges a generated part of one kind may have (mm)."""

    width: tuple[float, float]
    """Footprint width and depth (square footprint)."""
    height: tuple[float, float]
    attrs: tuple[tuple[str, tuple[float, float]], ...] = ()
    """Extra attributes and their ranges (``bore``, ``inner``)."""


KIND_SHAPES: dict[str, KindShape] = {
    "peg": KindShape((16.0, 24.0), (40.0, 80.0)),
    "hole": KindShape((50.0, 70.0), (20.0, 40.0), (("bore", (26.0, 30.0)),)),
    "pole": KindShape((16.0, 24.0), (80.0, 140.0)),
    "ring": KindShape((40.0, 60.0), (8.0, 12.0), (("inner", (26.0, 32.0)),)),
    "block": KindShape((30.0, 50.0), (30.0, 50.0)),
}
"""Sizes of generated parts, around the paper's (peg 20×20×60, hole 60×60×30 bore 22…).

Bores and ring holes are wider than every generated peg and pole, so any
peg fits any hole and any ring any pole.
"""

DEFAULT_COLORS: tuple[str, ...] = ("red", "green", "blue", "yellow", "white", "black")
"""Colours generated parts may have."""

# Cells of a grid over the reachable area (|x| <= 150, y in [200, 380]), 80 mm apart both
# ways; one part a cell, off its centre by at most 5 mm, so generated footprints (at most
# 70 mm) never overlap: 80 - 2 * 5 >= 70.
_CELLS: tuple[tuple[float, float], ...] = tuple(
    (x, y) for y in (215.0, 295.0, 375.0) for x in (-120.0, -40.0, 40.0, 120.0)
)


def _tenth(value: float) -> float:
    return round(value, 1)


@st.composite
def part_specs(
    draw: st.DrawFn,
    kind: str,
    color: str,
    cell: tuple[float, float] = (0.0, 300.0),
    shapes: Mapping[str, KindShape] | None = None,
) -> PartSpec:
    """A part of ``kind`` and ``color`` standing on the table near ``cell`` (x, y);
    its size from ``shapes`` (default :data:`KIND_SHAPES`)."""
    shape = (shapes if shapes is not None else KIND_SHAPES)[kind]
    w = _tenth(draw(st.floats(*shape.width)))
    h = _tenth(draw(st.floats(*shape.height)))
    dx = _tenth(draw(st.floats(-5.0, 5.0)))
    dy = _tenth(draw(st.floats(-5.0, 5.0)))
    attrs = tuple((name, (_tenth(draw(st.floats(*rng))),)) for name, rng in shape.attrs)
    return PartSpec(kind, color, (cell[0] + dx, cell[1] + dy, 0.0), (w, w, h), 0.0, attrs)


def layouts(
    kinds: Sequence[str] = tuple(KIND_SHAPES),
    *,
    colors: Sequence[str] = DEFAULT_COLORS,
    min_parts: int = 1,
    max_parts: int = 6,
    name: str = "generated",
    shapes: Mapping[str, KindShape] | None = None,
) -> st.SearchStrategy[Layout]:
    """Layouts of ``min_parts``…``max_parts`` parts on the table, none overlapping.

    Kinds are drawn from ``kinds`` (each must be in ``shapes``: by default
    :data:`KIND_SHAPES`, the shipped kinds; for a part class of your own give its
    sizes, e.g. ``layouts(["widget"], shapes={"widget": KindShape((20, 30), (10, 20))})``,
    and the class must be in the ruleset the world is built with), colours from
    ``colors``; every (kind, colour) is unique, every part stands upright on the
    table in the RV-M1's reach, and all numbers are at the robot's 0.1 mm resolution.
    """
    table = dict(shapes) if shapes is not None else KIND_SHAPES
    unknown = [k for k in kinds if k not in table]
    if unknown:
        raise ValueError(
            f"no generated shape for kinds {unknown}; known: {sorted(table)} "
            "(give shapes={kind: KindShape(…)} for kinds of your own)"
        )
    most = min(max_parts, len(_CELLS), len(kinds) * len(colors))
    if not 0 <= min_parts <= most:
        raise ValueError(f"min_parts={min_parts} must be between 0 and {most}")
    return _layouts(tuple(kinds), tuple(colors), min_parts, most, name, table)


@st.composite
def _layouts(
    draw: st.DrawFn,
    kinds: tuple[str, ...],
    colors: tuple[str, ...],
    min_parts: int,
    max_parts: int,
    name: str,
    shapes: Mapping[str, KindShape],
) -> Layout:
    names = draw(
        st.lists(
            st.tuples(st.sampled_from(kinds), st.sampled_from(colors)),
            min_size=min_parts,
            max_size=max_parts,
            unique=True,
        )
    )
    cells = draw(st.permutations(list(_CELLS)))
    parts = [
        draw(part_specs(k, c, cell, shapes)) for (k, c), cell in zip(names, cells, strict=False)
    ]
    return Layout(name, tuple(parts))


def worlds(
    ruleset: Ruleset, layout: st.SearchStrategy[Layout] | None = None
) -> st.SearchStrategy[World]:
    """Worlds of generated layouts (default :func:`layouts`) with ``ruleset``'s part classes."""
    source = layout if layout is not None else layouts()
    return source.map(lambda lay: World.from_layout(lay, ruleset))


# --- commands -----------------------------------------------------------------------------


def _ref(part: Part) -> list[Form]:
    return [Symbol(part.kind.upper()), Symbol(part.color.upper())]


def _clear(world: World, part: Part) -> bool:
    """Nothing rests on ``part`` and nothing is inserted into it."""
    return not world.resting_on(part) and not world.inserted_into(part)


def _free_spots(world: World) -> list[tuple[float, float]]:
    """Grid cells of the reachable area at least 70 mm from every part (table frame)."""
    spots = []
    for x, y in _CELLS:
        if all(
            (p.position[0] - x) ** 2 + (p.position[1] - y) ** 2 >= 70.0**2
            for p in world
            if p.color and p is not world.held
        ):
            spots.append((x, y))
    return spots


Proposer = Callable[[World, "tuple[float, float] | None"], list[List]]
"""``propose(world, spot)``: the commands that may come next (``spot``: a free table x, y)."""


def candidate_commands(world: World, spot: tuple[float, float] | None = None) -> list[List]:
    """The task-level commands that follow ``world``'s state, in a fixed order.

    Hand empty: ``pick_up`` of every clear part. Holding a part: ``put`` it
    ``on`` / ``into`` every other clear part, ``on`` every pair ``and``, and
    ``on TABLE at`` ``spot`` (when given). Whether the ruleset accepts them
    is :func:`accepts`' business.
    """
    parts = [p for p in world if p.color]
    held = world.held
    if held is None:
        return [
            List((Symbol("pick_up"), *_ref(p)))
            for p in parts
            if p.inserted_in is None and _clear(world, p)
        ]
    targets = [p for p in parts if p is not held and _clear(world, p)]
    put = Symbol("put")
    out: list[List] = []
    for t in targets:
        out.append(List((put, *_ref(held), Symbol("on"), *_ref(t))))
        out.append(List((put, *_ref(held), Symbol("into"), *_ref(t))))
    for k, a in enumerate(targets):
        for b in targets[k + 1 :]:
            out.append(List((put, *_ref(held), Symbol("on"), *_ref(a), Symbol("and"), *_ref(b))))
    if spot is not None:
        out.append(
            List(
                (
                    put,
                    *_ref(held),
                    Symbol("on"),
                    Symbol("TABLE"),
                    Symbol("at"),
                    Float(round(spot[0], 1)),
                    Float(round(spot[1], 1)),
                )
            )
        )
    return out


def accepts(ruleset: Ruleset, command: Form, world: World) -> bool:
    """Whether a rule for the command's head matches it in ``world`` with its guards true.

    A guard that fails with an error counts as accepting: the rule means to
    handle the command, and expanding it will show the error.
    """
    items, _ = command_items(command)
    head = items[0]
    if not isinstance(head, Symbol):
        return False
    evaluator = Evaluator(registry=ruleset.classes.functions)  # with its defun functions
    for rule in ruleset.rules_for(head.key):
        bindings = rule.pattern.match(items, world)
        if bindings is None:
            continue
        env = Environment(bindings)
        try:
            # Only false and nil fail a guard (as in the engine); a vector is true.
            values = (evaluator.eval(e, env) for e in rule.where)
            if all(v is not None and v is not False for v in values):
                return True
        except UserError:
            return True
    return head.key in ruleset.primitives


@st.composite
def commands(
    draw: st.DrawFn,
    ruleset: Ruleset,
    world: World,
    *,
    min_commands: int = 1,
    max_commands: int = 6,
    limits: ExpansionLimits | None = None,
    propose: Proposer | None = None,
) -> list[List]:
    """Sequences of task-level commands valid for ``world`` and ``ruleset`` (see the module doc).

    ``propose(world, spot)`` lists the commands that could come next
    (default :func:`candidate_commands`; give your own for verbs of your
    own); each step keeps those :func:`accepts` allows. The world is not
    changed: the sequence is followed on a copy.
    """
    proposer = propose if propose is not None else candidate_commands
    engine = Engine(ruleset, limits)
    state = world.copy()
    count = draw(st.integers(min_commands, max_commands))
    out: list[List] = []
    while len(out) < count:
        spots = _free_spots(state)
        spot = draw(st.sampled_from(spots)) if spots and state.held is not None else None
        valid = [c for c in proposer(state, spot) if accepts(ruleset, c, state)]
        if not valid:
            break
        command = draw(st.sampled_from(valid))
        out.append(command)
        try:
            state = engine.expand([command], state).world
        except UserError:
            break  # the properties will report this command's failure
    if len(out) < min_commands:
        reject()
    return out


@st.composite
def scenarios(
    draw: st.DrawFn,
    ruleset: Ruleset,
    layout: st.SearchStrategy[Layout] | None = None,
    *,
    min_commands: int = 1,
    max_commands: int = 6,
    propose: Proposer | None = None,
) -> tuple[World, list[List]]:
    """A world (from ``layout``, default :func:`layouts`) and a valid command sequence for it."""
    world = draw(worlds(ruleset, layout))
    cmds = draw(
        commands(
            ruleset,
            world,
            min_commands=min_commands,
            max_commands=max_commands,
            propose=propose,
        )
    )
    return world, cmds


# --- properties ---------------------------------------------------------------------------


def _show(cmds: Sequence[Form]) -> str:
    return " ".join(to_text(c) for c in cmds)


def assert_terminates(
    ruleset: Ruleset,
    world: World,
    cmds: Sequence[Form],
    limits: ExpansionLimits | None = None,
) -> Expansion:
    """Expand ``cmds`` from ``world`` (not changed); ``AssertionError`` unless it ends cleanly."""
    try:
        return Engine(ruleset, limits).expand(list(cmds), world)
    except ExpansionLimitError as exc:
        raise AssertionError(
            f"expanding {_show(cmds)} does not terminate:\n{exc.render()}"
        ) from None
    except UserError as exc:
        raise AssertionError(f"expanding {_show(cmds)} fails:\n{exc.render()}") from None


def assert_only_declared_primitives(ruleset: Ruleset, program: Program) -> None:
    """Every command of ``program`` is a primitive ``ruleset`` declares."""
    for k, prim in enumerate(program):
        if prim.name.lower() not in ruleset.primitives:
            raise AssertionError(f"command {k + 1} ({prim.command()}) is not a declared primitive")


def assert_primitives_in_range(ruleset: Ruleset, program: Program) -> None:
    """Every primitive's arguments fit its declaration and are already at its resolution."""
    for k, prim in enumerate(program):
        spec = ruleset.primitives.get(prim.name.lower())
        if spec is None:
            raise AssertionError(f"command {k + 1} ({prim.command()}) is not a declared primitive")
        try:
            rebuilt = spec.build(list(prim.args))
        except ArgProblem as problem:
            raise AssertionError(f"command {k + 1} ({prim.command()}): {problem.message}") from None
        if rebuilt != prim.args:
            raise AssertionError(
                f"command {k + 1} ({prim.command()}) is not at {spec.name}'s resolution "
                f"{spec.resolution}: it would be sent as {rebuilt}"
            )


def assert_deterministic(
    ruleset: Ruleset,
    world: World,
    cmds: Sequence[Form],
    limits: ExpansionLimits | None = None,
) -> Expansion:
    """Two expansions from the same world give the same program, derivations and world."""
    first = assert_terminates(ruleset, world, cmds, limits)
    second = assert_terminates(ruleset, world.copy(), cmds, limits)
    a = json.dumps(first.to_json(), sort_keys=True)
    b = json.dumps(second.to_json(), sort_keys=True)
    if a != b:
        raise AssertionError(
            f"expanding {_show(cmds)} twice gave different results:\n"
            f"{first.program.to_text()}---\n{second.program.to_text()}"
        )
    return first


def check_expansion(
    ruleset: Ruleset,
    world: World,
    cmds: Sequence[Form],
    limits: ExpansionLimits | None = None,
) -> Expansion:
    """All four properties at once; the expansion, for further checks of your own."""
    expansion = assert_deterministic(ruleset, world, cmds, limits)
    assert_only_declared_primitives(ruleset, expansion.program)
    assert_primitives_in_range(ruleset, expansion.program)
    return expansion
