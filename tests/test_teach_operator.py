"""The scripted operator, and the round trip recognise(simulate(script)) == script."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vrteach.lang.forms import List
from vrteach.lang.reader import read
from vrteach.teach.commands import Command, same_commands
from vrteach.teach.errors import ScriptError
from vrteach.teach.operator import (
    OperatorParams,
    Script,
    ScriptedOperator,
    read_scripts,
    simulate,
)
from vrteach.teach.recogniser import closure
from vrteach.teach.session import load_case, recognise
from vrteach.world.layout import Layout, PartSpec

XS = (-140.0, -70.0, 0.0, 70.0, 140.0)
YS = (220.0, 300.0, 370.0)
SLOTS = [(x, y) for y in YS for x in XS]

KINDS = {
    "block": ((40.0, 40.0, 40.0), ()),
    "peg": ((20.0, 20.0, 60.0), ()),
    "hole": ((60.0, 60.0, 30.0), (("bore", (22.0,)),)),
    "ring": ((50.0, 50.0, 10.0), (("inner", (24.0,)),)),
    "pole": ((20.0, 20.0, 120.0), ()),
}
COLOURS = ("red", "green", "blue", "yellow", "orange", "purple")
GROUPS = (
    ("peg", "hole"),
    ("ring", "pole"),
    ("ring", "ring", "pole"),
    ("block", "block"),
    ("block",),
    ("peg", "block"),
)


@st.composite
def layouts_and_scripts(draw: st.DrawFn) -> tuple[Layout, list[List]]:
    """A random layout on a grid of slots and a random feasible script over it."""
    groups = draw(st.lists(st.sampled_from(GROUPS), min_size=1, max_size=3))
    kinds = [k for g in groups for k in g]
    slots = draw(st.permutations(range(len(SLOTS))))
    used: dict[str, int] = {}
    parts = []
    for i, kind in enumerate(kinds):
        colour = COLOURS[used.get(kind, 0)]
        used[kind] = used.get(kind, 0) + 1
        size, attrs = KINDS[kind]
        x, y = SLOTS[slots[i]]
        parts.append(PartSpec(kind, colour, (x, y, 0.0), size, 0.0, attrs))
    layout = Layout("random", tuple(parts))
    # The model: where each part is (a slot, or on/in/around another part).
    on: dict[tuple[str, str], tuple[str, str] | None] = {p.key: None for p in parts}
    slot_of: dict[tuple[str, str], int | None] = {p.key: slots[i] for i, p in enumerate(parts)}
    free_slots = [s for s in slots[len(parts) :]]
    commands: list[List] = []
    for _ in range(draw(st.integers(1, 4))):
        covered = {v for v in on.values() if v is not None}
        movable = [
            p.key
            for p in parts
            if p.kind in ("block", "peg", "ring")
            and p.key not in covered
            and not (p.kind == "ring" and on[p.key] is not None)
        ]
        if not movable:
            break
        part = draw(st.sampled_from(movable))
        table: list[tuple[str, object]] = [("table", s) for s in free_slots[:3]]
        options: list[tuple[str, object]] = []
        for q in parts:
            if q.key == part or q.key in covered:
                continue
            if part[0] == "block" and q.kind == "block" and _base_slot(q.key, on, slot_of):
                options.append(("on", q.key))
            if part[0] == "peg" and q.kind == "hole":
                options.append(("into", q.key))
            if part[0] == "ring" and q.kind == "pole":
                options.append(("around", q.key))
        # Onto or into another part as often as onto the table.
        if not options or draw(st.booleans()):
            options = table
        relation, target = draw(st.sampled_from(options))
        old_slot = slot_of[part]
        if relation == "table":
            assert isinstance(target, int)
            x, y = SLOTS[target]
            cmd = Command("table", part, (), (x, y))
            free_slots.remove(target)
            slot_of[part], on[part] = target, None
        else:
            assert isinstance(target, tuple)
            cmd = Command("into" if relation == "into" else "on", part, (target,))
            slot_of[part], on[part] = None, target
        if old_slot is not None:
            free_slots.append(old_slot)
        commands.append(Command("pick_up", part).to_form())
        commands.append(cmd.to_form())
    return layout, commands


def _base_slot(
    key: tuple[str, str],
    on: dict[tuple[str, str], tuple[str, str] | None],
    slot_of: dict[tuple[str, str], int | None],
) -> bool:
    # Blocks stack only on blocks that stand on blocks or on the table.
    below = on[key]
    return slot_of[key] is not None or (below is not None and below[0] == "block")


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    case=layouts_and_scripts(),
    seed=st.integers(0, 2**32 - 1),
    noise=st.floats(0.2, 1.0),
    tremor=st.floats(0.2, 1.0),
    speed=st.floats(0.7, 1.4),
)
def test_recognise_simulate_is_the_script(
    case: tuple[Layout, list[List]], seed: int, noise: float, tremor: float, speed: float
) -> None:
    layout, commands = case
    if not commands:
        return
    params = OperatorParams(noise_mm=noise, tremor_mm=tremor, speed=speed, noise_deg=2.0)
    operator = ScriptedOperator(layout, params, seed)
    stream = operator.perform(commands)
    result = recognise(stream, layout)
    # The same commands; table placements where the hand let the parts go (1 mm grid).
    assert same_commands(result.commands, operator.performed, xy_tolerance=3.0)
    assert same_commands(operator.performed, commands, xy_tolerance=6.0)
    assert result.complete


def test_same_seed_same_stream_other_seed_other_stream() -> None:
    case = load_case("peg-in-hole")
    a = simulate(case.script, case.layout, seed=7)
    b = simulate(case.script, case.layout, seed=7)
    c = simulate(case.script, case.layout, seed=8)
    assert a.to_jsonl() == b.to_jsonl()
    assert a.to_jsonl() != c.to_jsonl()
    assert a.header.calibration is not None
    assert dict(a.header.extra) == {"seed": 7, "layout": "peg-in-hole-teach"}


def test_the_stream_looks_like_a_hand() -> None:
    stream = simulate(load_case("rings-on-pole").script, load_case("rings-on-pole").layout, 3)
    dt = np.diff(stream.t)
    assert np.allclose(dt, 1 / 60)
    speed = np.linalg.norm(np.diff(stream.pos, axis=0), axis=1) / dt
    assert 300 < speed.max() < 2000  # reaches of a few hundred mm in about a second
    assert stream.fingers.min() > -10 and stream.fingers.max() < 100
    assert np.allclose(np.linalg.norm(stream.rot, axis=1), 1.0)


def test_scripts_read_and_print() -> None:
    (script,) = read_scripts(
        "(defscript demo (layout peg-in-hole-teach) (pick_up PEG GREEN)\n"
        " (put PEG GREEN into HOLE RED))",
        "demo.vrl",
    )
    assert script == Script(
        "demo",
        tuple(read("(pick_up PEG GREEN) (put PEG GREEN into HOLE RED)")),
        "peg-in-hole-teach",
    )  # type: ignore[arg-type]
    assert read_scripts(script.to_text()) == [script]
    (bare,) = read_scripts("(pick_up PEG GREEN)", "bare.vrl")
    assert bare.name == "bare" and bare.layout is None


@pytest.mark.parametrize(
    ("script", "message"),
    [
        (
            "(put PEG GREEN into HOLE RED)",
            "cannot perform (put PEG GREEN into HOLE RED): 'peg green' is put without being "
            "picked up first",
        ),
        (
            "(pick_up PEG GREEN) (pick_up HOLE RED)",
            "cannot perform (pick_up HOLE RED): the hand already holds 'peg green'",
        ),
        (
            "(pick_up PEG BLUE)",
            "cannot perform (pick_up PEG BLUE): the scene has no part 'peg blue' "
            "(it has: peg green, hole red)",
        ),
        (
            "(pick_up PEG GREEN) (put PEG GREEN on TABLE at 80.0 300.0)",
            "cannot perform (put PEG GREEN on TABLE at 80.0 300.0): released there, "
            "'peg green' would land into hole red",
        ),
    ],
)
def test_infeasible_scripts_name_the_command(script: str, message: str) -> None:
    case = load_case("peg-in-hole")
    with pytest.raises(ScriptError) as info:
        simulate(read(script, "s.vrl"), case.layout)
    assert info.value.message == "the scripted operator " + message
    assert str(info.value).startswith("s.vrl:1:")


def test_the_hard_operator_does_what_it_says() -> None:
    case = load_case("peg-in-hole")
    params = OperatorParams.hard(regrasp=1.0, full_regrasp=1.0)
    operator = ScriptedOperator(case.layout, params, 3)
    stream = operator.perform(case.script)
    dt = np.diff(stream.t)
    period = 1 / 60
    steady = dt[dt < 1.5 * period]
    assert 0.03 < float(np.std(steady)) / period < 0.12  # 6 % timestamp jitter
    assert 0.1 < float(dt.max()) <= 25 * period + 0.01  # dropped runs, never past 0.42 s
    # The header's calibration is off from the hand's (3° per sensor).
    exact = OperatorParams.hard(regrasp=1.0, full_regrasp=1.0, calibration_error_deg=0.0)
    real = ScriptedOperator(case.layout, exact, 3).perform(case.script).calibration
    told = stream.calibration
    off = np.array(told.open + told.closed) - np.array(real.open + real.closed)
    assert 1.0 < float(np.std(off)) < 6.0
    # The re-grip opens the hand right out between the grasp and the lift.
    c = closure(stream.fingers, real)
    first = int(np.flatnonzero(c > 0.6)[0])
    assert np.flatnonzero(c[first : first + 90] < 0.25).size > 0
    assert same_commands(operator.performed, case.script.commands)
