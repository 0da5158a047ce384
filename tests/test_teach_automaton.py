"""Task automata: the shipped pick-and-place, the four demonstrations, and defautomaton."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.lang.printer import to_text
from vrteach.lang.reader import read
from vrteach.teach.automaton import (
    Runner,
    automaton_names,
    get_automaton,
    read_automata,
)
from vrteach.teach.commands import same_commands
from vrteach.teach.errors import AutomatonError
from vrteach.teach.glove import GloveStream, read_glove_text
from vrteach.teach.operator import OperatorParams, ScriptedOperator, simulate
from vrteach.teach.recogniser import Event, Sigma
from vrteach.teach.session import CASES, demonstrate, load_case, recognise
from vrteach.world.layout import read_layouts
from vrteach.world.scene import Scene, SupportKind

EXPECTED = {
    "peg-in-hole": ["(pick_up PEG GREEN)", "(put PEG GREEN into HOLE RED)"],
    "rings-on-pole": [
        "(pick_up RING BLUE)",
        "(put RING BLUE on POLE GREEN)",
        "(pick_up RING RED)",
        "(put RING RED on POLE GREEN)",
    ],
    "block-on-blocks": [
        "(pick_up BLOCK YELLOW)",
        "(put BLOCK YELLOW on BLOCK RED and BLOCK GREEN)",
    ],
    "bridge": [
        "(pick_up BLOCK BLUE)",
        "(put BLOCK BLUE on TABLE at -60.0 300.0)",
        "(pick_up BLOCK RED)",
        "(put BLOCK RED on TABLE at 60.0 300.0)",
        "(pick_up BLOCK GREEN)",
        "(put BLOCK GREEN on BLOCK BLUE and BLOCK RED)",
        "(pick_up BLOCK YELLOW)",
        "(put BLOCK YELLOW on TABLE at 0.0 300.0)",
    ],
}


@pytest.mark.parametrize("recogniser", ["threshold", "centroid"])
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("case", CASES)
def test_the_four_demonstrations_are_recognised_exactly(
    case: str, seed: int, recogniser: str
) -> None:
    layout = load_case(case).layout
    result = recognise(demonstrate(case, seed=seed), layout, recogniser=recogniser)
    # Table placements keep the operator's position (1 mm): within the aim of the hand.
    assert same_commands(result.commands, read(" ".join(EXPECTED[case])), xy_tolerance=4.0)
    assert result.complete and result.problem is None
    # The emitted forms are the script's forms (symbols compare case-insensitively by key).
    assert [to_text(c) for c in load_case(case).script.commands] == EXPECTED[case]


def test_commands_are_forms_of_symbols_and_floats() -> None:
    result = recognise(demonstrate("bridge", seed=3), load_case("bridge").layout)
    last = result.commands[-1]
    assert [type(i).__name__ for i in last.items] == [
        "Symbol", "Symbol", "Symbol", "Symbol", "Symbol", "Symbol", "Float", "Float",
    ]  # fmt: skip

    # Blocks blue and red are released about 30 mm from block green (the nearness
    # distance: q3 for one, q2 for the other with this seed); D slides in among
    # A, B and C (q3) and still lands on the table. Each pick_up is made at its grasp
    # (q1 > q4) and emitted once the part has moved (q4 > q2 or q3).
    def arrow(i: int) -> str:
        return result.steps[i].source + ">" + result.steps[i].target

    assert [arrow(e.step) for e in result.emissions] == [
        "q1>q4", "q3>q1", "q1>q4", "q2>q1", "q1>q4", "q3>q1", "q1>q4", "q3>q1",
    ]  # fmt: skip
    assert [arrow(e.emitted_step) for e in result.emissions] == [
        "q4>q3", "q3>q1", "q4>q2", "q2>q1", "q4>q2", "q3>q1", "q4>q2", "q3>q1",
    ]  # fmt: skip
    assert [arrow(i) for i, s in enumerate(result.steps) if s.emitted][:2] == ["q4>q3", "q3>q1"]


def test_the_scene_follows_the_demonstration() -> None:
    result = recognise(demonstrate("rings-on-pole", seed=1), load_case("rings-on-pole").layout)
    final = result.emissions[-1].after
    blue, red = final.part("ring blue"), final.part("ring red")
    assert blue.around == ("pole", "green") and red.around == ("pole", "green")
    assert red.support == (("ring", "blue"),)
    assert (blue.position[2], red.position[2]) == (0.0, 10.0)


def test_a_stream_that_ends_holding_a_part_is_reported_with_time_and_state() -> None:
    case = load_case("peg-in-hole")
    full = demonstrate("peg-in-hole", seed=1)
    result = recognise(full, case.layout)
    pick = result.emissions[0].event
    cut = int(pick.index + 2 * 60)  # two seconds after the grasp
    short = GloveStream(
        full.header, full.t[:cut], full.pos[:cut], full.rot[:cut], full.fingers[:cut]
    )
    partial = recognise(short, case.layout)
    assert partial.texts() == ["(pick_up PEG GREEN)"]
    assert not partial.complete
    t_end = float(short.t[-1])
    held = {"q2": "holding a part in open space", "q3": "holding a part near objects"}
    expected = (
        f"the demonstration ends at t = {t_end:.2f} s in state {partial.final_state} "
        f"({held[partial.final_state]}), not in a final state (q0, q1)"
    )
    assert partial.problem == expected
    with pytest.raises(AutomatonError) as info:
        recognise(short, case.layout, strict=True)
    assert info.value.message == expected and info.value.code == "automaton/incomplete"


def test_shipped_automaton_is_the_papers_m() -> None:
    m = get_automaton("pick-and-place")
    assert [s for s, _ in m.states] == ["q0", "q1", "q2", "q3", "q4"]
    assert (
        m.describe("q4")
        == "holding a part that has not moved yet (its pick_up waits until it does)"
    )
    assert m.describe("q0") == "empty hand in open space"
    assert m.alphabet == ("close", "open", "moving")
    assert (m.initial, m.final) == ("q0", ("q0", "q1"))
    assert "pick-and-place" in automaton_names()
    # The paper's δ(q1, close) = q2 goes through q4 (held, not moved yet).
    assert {(t.source, t.symbol, t.target) for t in m.transitions} >= {
        ("q1", "close", "q4"),
        ("q4", "moving", "q2"),
        ("q4", "open", "q1"),
        ("q2", "open", "q1"),
        ("q3", "open", "q1"),
    }


TOGGLE = """
(defautomaton toggle
  (states (empty "nothing held") (full "something held"))
  (alphabet close open)
  (initial empty)
  (final empty)
  (near 500)
  (transition empty close full
    (when [scene near?])
    (bind ?P [scene nearest])
    (do [scene grasp ?P])
    (emit (grab $?P at ?N)))
  (transition full open empty
    (bind ?L [scene landing])
    (do [scene release])
    (emit (drop ?L))))
"""


def event(symbol: Sigma, t: float, pos: tuple[float, float, float]) -> Event:
    return Event(symbol, t, int(t * 60), pos, 0.0)


def test_a_custom_automaton_over_the_scene() -> None:
    (toggle,) = read_automata(TOGGLE, "toggle.vrl")
    scene = Scene.from_layout(load_case("peg-in-hole").layout)
    runner = Runner(toggle, scene)
    runner.globals.define("N", 3)
    out = runner.feed_all(
        [
            event(Sigma.MOVING, 0.5, (0.0, 0.0, 300.0)),  # not in the alphabet's transitions
            event(Sigma.CLOSE, 1.0, (-80.0, 260.0, 45.0)),
            event(Sigma.OPEN, 2.0, (80.0, 300.0, 80.0)),
        ]
    )
    assert [to_text(c) for c in out] == ["(grab PEG GREEN at 3)", "(drop into)"]
    assert [s.transition for s in runner.steps] == [None, 0, 1]
    assert runner.complete


@pytest.mark.parametrize(
    ("text", "message", "where"),
    [
        ("(defautomaton a (states q) (initial r))", "unknown initial state 'r'", "1:1"),
        (
            "(defautomaton a (states q) (alphabet wave) (initial q))",
            "'wave' is not a recogniser event",
            "1:38",
        ),
        (
            "(defautomaton a (states q) (alphabet open) (initial q)\n  (transition q close q))",
            "'close' is not in the alphabet",
            "2:3",
        ),
        (
            "(defautomaton a (states q) (alphabet open) (initial q)\n"
            "  (transition q open q (do [scene release]) (when true)))",
            "(when …) must come before (do …): a failed guard must change nothing",
            "2:45",
        ),
        (
            "(defautomaton a (states q) (alphabet open) (initial q)\n"
            "  (transition q open q (commit now)))",
            "(commit) takes nothing",
            "2:24",
        ),
        (
            "(defautomaton a (states q) (alphabet open) (initial q)\n"
            "  (transition q open q (defer pick_up)))",
            "(defer (COMMAND …)) takes one command template",
            "2:24",
        ),
        ("(defautomaton a (state q))", "unknown defautomaton clause 'state'", "1:17"),
        ("(defautomaton a (states q))", "automaton 'a' has no (initial STATE)", "1:1"),
    ],
)
def test_malformed_automata_are_errors_at_their_span(text: str, message: str, where: str) -> None:
    with pytest.raises(AutomatonError) as info:
        read_automata(text, "m.vrl")
    assert info.value.message == message
    assert str(info.value) == f"m.vrl:{where}: {message}"


DEFERRING = """
(defautomaton d (states idle busy) (alphabet close open moving) (initial idle) (final idle)
  (transition idle close busy (defer (first)) (defer (second)))
  (transition busy moving busy (when [scene holding?]) (commit) (emit (third)))
  (transition busy open idle (discard) (emit (dropped))))
"""


def test_deferred_commands_are_emitted_on_commit_as_of_their_event_or_discarded() -> None:
    (machine,) = read_automata(DEFERRING, "d.vrl")
    assert [to_text(t) for t in machine.transitions[0].emits] == ["(first)", "(second)"]
    runner = Runner(machine, Scene.from_layout(load_case("peg-in-hole").layout))
    assert runner.feed(event(Sigma.CLOSE, 1.0, (0.0, 0.0, 100.0))) == []
    assert [to_text(e.command) for e in runner.deferred] == ["(first)", "(second)"]
    # The guard fails (nothing is held): nothing is committed.
    assert runner.feed(event(Sigma.MOVING, 1.5, (0.0, 0.0, 100.0))) == []
    assert runner.feed(event(Sigma.OPEN, 2.0, (0.0, 0.0, 100.0))) == [read("(dropped)")[0]]
    assert runner.deferred == [] and [to_text(e.command) for e in runner.emissions] == ["(dropped)"]
    runner.feed(event(Sigma.CLOSE, 3.0, (0.0, 0.0, 100.0)))
    runner.scene.move_gripper((-80.0, 260.0, 45.0))
    runner.scene.grasp()
    out = runner.feed(event(Sigma.MOVING, 4.0, (0.0, 0.0, 100.0)))
    assert [to_text(c) for c in out] == ["(first)", "(second)", "(third)"]
    first, second, third = runner.emissions[1:]
    assert (first.event.t, first.step, first.emitted_step) == (3.0, 3, 4)
    assert (second.event.t, third.event.t, third.step, third.emitted_step) == (3.0, 4.0, 4, 4)
    assert runner.steps[4].emitted == tuple(read("(first) (second) (third)"))


def test_errors_inside_a_guard_name_the_transition() -> None:
    (bad,) = read_automata(
        "(defautomaton b (states q) (alphabet close) (initial q)\n"
        "  (transition q close q (when [scene fly])))",
        "b.vrl",
    )
    runner = Runner(bad, Scene.from_layout(load_case("peg-in-hole").layout))
    with pytest.raises(Exception) as info:
        runner.feed(event(Sigma.CLOSE, 1.0, (0.0, 0.0, 100.0)))
    rendered = info.value.render()  # type: ignore[attr-defined]
    assert "does not understand 'fly'" in rendered
    assert "in transition q --close--> q at b.vrl:2:3" in rendered


def test_unknown_automaton_name() -> None:
    with pytest.raises(AutomatonError, match="unknown automaton 'juggle'") as info:
        get_automaton("juggle")
    assert info.value.hint is not None and "pick-and-place" in info.value.hint


MIXED = read_layouts(
    """
(deflayout mixed
  (part peg green (position -120 230 0) (size 20 20 60))
  (part hole red (position -40 300 0) (size 60 60 30) (bore 22))
  (part pole green (position 60 300 0) (size 20 20 120))
  (part ring blue (position 130 230 0) (size 50 50 10) (inner 24))
  (part block red (position -60 370 0) (size 40 40 40))
  (part block blue (position 20 370 0) (size 40 40 40)))
"""
)[0]


def model(events: list[Event]) -> tuple[list[str], list[str]]:
    """The paper's pick-and-place δ written out in Python over the same scene, with the
    pick_up held back (q4) until the part has moved."""
    scene = Scene.from_layout(MIXED)
    state, states, out = "q0", [], []
    pending: str | None = None

    def put(held: tuple[str, str]) -> str:
        s = scene.release()
        part = _up(held)
        names = " and ".join(_up(k) for k in s.targets)
        if s.kind is SupportKind.TABLE:
            x, y = (round(v) + 0.0 for v in s.position[:2])
            return f"(put {part} on TABLE at {x:.1f} {y:.1f})"
        if s.kind is SupportKind.INTO:
            return f"(put {part} into {names})"
        return f"(put {part} on {names})"

    for e in events:
        scene.move_gripper(e.pos, e.yaw)
        held = scene.holding
        near = bool(scene.near_held(30.0) if held else scene.near_gripper(30.0))
        if state == "q4":
            assert held is not None and pending is not None
            if e.symbol is Sigma.OPEN and scene.unmoved():
                scene.put_back()
                pending, state = None, "q1"
            elif e.symbol is Sigma.OPEN:
                out.extend((pending, put(held)))
                pending, state = None, "q1"
            elif e.symbol is Sigma.MOVING and not scene.unmoved():
                out.append(pending)
                pending, state = None, ("q3" if near else "q2")
        elif e.symbol is Sigma.MOVING:
            state = ("q3" if near else "q2") if held else ("q1" if near else "q0")
        elif e.symbol is Sigma.CLOSE and held is None and near:
            key = scene.near_gripper(30.0)[0]
            scene.grasp(key)
            pending, state = f"(pick_up {_up(key)})", "q4"
        elif e.symbol is Sigma.OPEN and held is not None:
            out.append(put(held))
            state = "q1"
        states.append(state)
    return states, out


def _up(key: tuple[str, str]) -> str:
    return f"{key[0].upper()} {key[1].upper()}"


spots = st.one_of(
    st.sampled_from([p.position for p in MIXED.parts]).map(lambda p: (p[0], p[1], p[2] + 20.0)),
    st.sampled_from([p.position for p in MIXED.parts]).map(lambda p: (p[0], p[1], p[2] + 140.0)),
    st.tuples(st.floats(-200, 200), st.floats(150, 400), st.floats(0, 250)),
)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(list(Sigma)), spots), max_size=25))
def test_the_dsl_automaton_behaves_as_the_plain_model(
    steps: list[tuple[Sigma, tuple[float, float, float]]],
) -> None:
    events = [Event(sym, i * 0.5, i * 30, pos, 0.0) for i, (sym, pos) in enumerate(steps)]
    runner = Runner(get_automaton("pick-and-place"), Scene.from_layout(MIXED))
    commands = [to_text(c) for c in runner.feed_all(events)]
    states, expected = model(events)
    assert [s.target for s in runner.steps] == states
    assert commands == expected


# --- re-grips: letting go without moving the part is no put -------------------------------

PEG = load_case("peg-in-hole").layout


def _run(events: list[tuple[Sigma, tuple[float, float, float]]]) -> Runner:
    runner = Runner(get_automaton("pick-and-place"), Scene.from_layout(PEG))
    runner.feed_all(Event(sym, i * 0.3, i * 18, pos, 0.0) for i, (sym, pos) in enumerate(events))
    return runner


AT_PEG = (-80.0, 260.0, 45.0)
HOLE_ABOVE = (80.0, 300.0, 95.0)


def test_a_regrip_right_after_the_grasp_is_no_operation() -> None:
    # The hand opens over the peg, shifts 3 mm (the peg stays), and closes again.
    runner = _run(
        [
            (Sigma.MOVING, AT_PEG),
            (Sigma.CLOSE, AT_PEG),
            (Sigma.OPEN, (-79.0, 261.0, 45.5)),
            (Sigma.MOVING, (-78.0, 262.0, 45.0)),
            (Sigma.CLOSE, (-77.5, 262.0, 45.0)),
            (Sigma.MOVING, HOLE_ABOVE),
            (Sigma.OPEN, HOLE_ABOVE),
        ]
    )
    commands = [to_text(c) for s in runner.steps for c in s.emitted]
    assert commands == ["(pick_up PEG GREEN)", "(put PEG GREEN into HOLE RED)"]
    assert [s.target for s in runner.steps] == ["q1", "q4", "q1", "q1", "q4", "q3", "q1"]
    # The pick_up is the second grasp's, emitted when the peg had moved (over the hole).
    (pick, put) = runner.emissions
    assert (pick.event.index, pick.step, pick.emitted_step) == (72, 4, 5)
    assert (put.event.index, put.step, put.emitted_step) == (108, 6, 6)
    assert runner.complete


def test_a_part_let_go_where_it_was_keeps_its_exact_pose_and_the_run_is_complete() -> None:
    # The stream ends right after the re-grip's release: nothing was done, nothing is owed.
    runner = _run([(Sigma.CLOSE, AT_PEG), (Sigma.OPEN, (-76.0, 257.0, 46.0))])
    peg = runner.scene.part("peg green")
    assert peg.position == (-80.0, 260.0, 0.0) and peg.support == (("table", ""),)
    assert not peg.held and runner.state == "q1" and runner.complete
    assert runner.emissions == [] and runner.deferred == []


def test_gripped_and_let_go_where_it_was_is_no_command() -> None:
    runner = _run(
        [(Sigma.CLOSE, AT_PEG), (Sigma.OPEN, AT_PEG), (Sigma.MOVING, (-80.0, 260.0, 120.0))]
    )
    assert [to_text(c) for s in runner.steps for c in s.emitted] == []
    assert runner.state == "q0" and runner.complete


def test_a_just_placed_part_gripped_and_let_go_again_gives_no_more_commands() -> None:
    placed = (20.0, 240.0, 45.0)
    runner = _run(
        [
            (Sigma.CLOSE, AT_PEG),
            (Sigma.MOVING, (-30.0, 250.0, 120.0)),
            (Sigma.OPEN, placed),
            (Sigma.CLOSE, (21.0, 241.0, 45.0)),  # fingers the peg just placed
            (Sigma.MOVING, (22.0, 241.0, 47.0)),
            (Sigma.OPEN, (22.0, 242.0, 46.0)),
            (Sigma.MOVING, (60.0, 200.0, 150.0)),
        ]
    )
    assert [to_text(c) for s in runner.steps for c in s.emitted] == [
        "(pick_up PEG GREEN)",
        "(put PEG GREEN on TABLE at 20.0 240.0)",
    ]
    assert runner.scene.part("peg green").position == (20.0, 240.0, 0.0)
    assert runner.state == "q0" and runner.complete


def test_set_back_down_then_another_part_grasped_puts_the_first_back() -> None:
    layout = read_layouts(
        "(deflayout two (part block red (position 0 300 0) (size 40 40 40))"
        " (part block blue (position 45 300 0) (size 40 40 40)))"
    )[0]
    runner = Runner(get_automaton("pick-and-place"), Scene.from_layout(layout))
    steps = [
        (Sigma.CLOSE, (0.0, 300.0, 30.0)),
        (Sigma.OPEN, (1.0, 300.0, 30.0)),
        (Sigma.CLOSE, (45.0, 300.0, 30.0)),  # the hand went to the blue block
        (Sigma.MOVING, (45.0, 200.0, 80.0)),
    ]
    runner.feed_all(Event(sym, i * 0.3, i * 18, p, 0.0) for i, (sym, p) in enumerate(steps))
    assert [to_text(c) for s in runner.steps for c in s.emitted] == ["(pick_up BLOCK BLUE)"]
    assert runner.scene.holding == ("block", "blue")
    assert runner.scene.part("block red").position == (0.0, 300.0, 0.0)


@pytest.mark.parametrize(
    ("shift", "regrip"),
    [(5.9, True), (6.1, False)],  # the scene's still_distance: 6 mm
)
def test_a_part_that_moved_more_than_the_still_distance_is_put(shift: float, regrip: bool) -> None:
    runner = _run([(Sigma.CLOSE, AT_PEG), (Sigma.OPEN, (-80.0 + shift, 260.0, 45.0))])
    emitted = [to_text(c) for s in runner.steps for c in s.emitted]
    if regrip:
        assert emitted == [] and runner.state == "q1"
    else:
        assert emitted == ["(pick_up PEG GREEN)", "(put PEG GREEN on TABLE at -74.0 260.0)"]


def test_the_grid_is_an_option() -> None:
    events = [(Sigma.CLOSE, AT_PEG), (Sigma.OPEN, (-33.4, 236.6, 45.0))]
    fine = _run(events)
    assert to_text(fine.steps[-1].emitted[-1]) == "(put PEG GREEN on TABLE at -33.0 237.0)"
    runner = Runner(get_automaton(), Scene.from_layout(PEG), grid=10.0)
    runner.feed_all(Event(sym, i * 0.3, i * 18, p, 0.0) for i, (sym, p) in enumerate(events))
    assert to_text(runner.steps[-1].emitted[-1]) == "(put PEG GREEN on TABLE at -30.0 240.0)"
    with pytest.raises(AutomatonError, match="the grid must be a non-negative number"):
        Runner(get_automaton(), Scene.from_layout(PEG), grid=-1.0)


@pytest.mark.parametrize("case", CASES)
def test_demonstrations_full_of_regrips_are_recognised(case: str) -> None:
    # Every grasp is followed by a re-grip that opens the hand right out.
    params = OperatorParams.realistic(regrasp=1.0, full_regrasp=1.0)
    layout = load_case(case).layout
    for seed in range(3):
        operator = ScriptedOperator(layout, params, seed)
        result = recognise(operator.perform(load_case(case).script), layout)
        assert same_commands(result.commands, operator.performed, xy_tolerance=4.0)
        # The re-grips were seen (an open while holding, the part not moved) and were no
        # operation.
        assert any(s.source == "q4" and s.target == "q1" and not s.emitted for s in result.steps)


def test_decisions_by_tolerance_and_regrips_are_noted() -> None:
    layout = load_case("rings-on-pole").layout
    runner = Runner(get_automaton(), Scene.from_layout(layout))
    steps = [
        (Sigma.CLOSE, (-100.0, 240.0, 5.0)),
        (Sigma.OPEN, (-101.0, 241.0, 5.0)),
        (Sigma.CLOSE, (-99.0, 242.0, 5.0)),
        # Re-gripped 1 mm right and 2 mm further: the ring 13.5 mm off the pole's axis.
        (Sigma.MOVING, (14.5, 322.0, 130.0)),
        (Sigma.OPEN, (14.5, 322.0, 130.0)),
    ]
    runner.feed_all(Event(sym, i * 0.5, i * 30, p, 0.0) for i, (sym, p) in enumerate(steps))
    assert [to_text(c) for s in runner.steps for c in s.emitted] == [
        "(pick_up RING BLUE)",
        "(put RING BLUE on POLE GREEN)",
    ]
    assert [(n.index, n.code, n.message) for n in runner.notes] == [
        (
            30,
            "teach/let-go-in-place",
            "ring blue let go where it was grasped (within 6 mm): no command",
        ),
        (60, "teach/regrip", "ring blue gripped again: a re-grip, no command"),
        (
            120,
            "scene/tolerance",
            "ring blue let go 13.5 mm from the axis of pole green, beyond its hole's 12 mm "
            "but within the 3 mm tolerance: threaded on",
        ),
    ]


def test_recognition_warnings_name_the_stream_line() -> None:
    case = load_case("peg-in-hole")
    params = OperatorParams(regrasp=1.0, full_regrasp=1.0)
    text = simulate(case.script, case.layout, 5, params).to_jsonl()
    result = recognise(read_glove_text(text, "p.glove.jsonl"), case.layout)
    assert result.texts() == EXPECTED["peg-in-hole"]
    warnings = result.warnings()
    assert [w.split(": ", 1)[1] for w in warnings] == [
        "peg green let go where it was grasped (within 6 mm): no command",
        "peg green gripped again: a re-grip, no command",
    ]
    for w, note in zip(warnings, result.notes, strict=True):
        line = note.index + 2  # the header is line 1
        assert w.startswith(f"line {line} (t = {note.t:.2f} s): ")
    assert [n["line"] for n in result.to_json()["notes"]] == [n.index + 2 for n in result.notes]


def test_gaps_where_a_grip_change_could_hide_are_noted() -> None:
    case = load_case("peg-in-hole")
    stream = simulate(case.script, case.layout, 1)
    result = recognise(stream, case.layout)
    close = result.emissions[0].event
    # Cut 0.2 s of samples out just before the grasp's onset, and 0.3 s somewhere idle.
    keep = np.ones(len(stream), dtype=bool)
    keep[close.index - 12 : close.index] = False
    keep[20:38] = False
    cut = GloveStream(
        stream.header, stream.t[keep], stream.pos[keep], stream.rot[keep], stream.fingers[keep]
    )
    got = recognise(cut, case.layout)
    assert got.texts() == EXPECTED["peg-in-hole"]
    assert [(n.code, n.message) for n in got.notes] == [
        (
            "glove/gap",
            "a 0.32 s gap in the stream before this sample: a re-grip or a release inside "
            "it cannot be seen",
        ),
        (
            "glove/gap-at-event",
            "the hand closed during a 0.22 s gap in the stream: where it did is uncertain",
        ),
    ]
    assert got.warnings()[0].startswith("sample 20 (t = 0.63 s): a 0.32 s gap")
