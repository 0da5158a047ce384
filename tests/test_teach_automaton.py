"""Task automata: the shipped pick-and-place, the four demonstrations, and defautomaton."""

from __future__ import annotations

import pytest

from vrteach.lang.printer import to_text
from vrteach.teach.automaton import (
    Runner,
    automaton_names,
    get_automaton,
    read_automata,
)
from vrteach.teach.errors import AutomatonError
from vrteach.teach.glove import GloveStream
from vrteach.teach.recogniser import Event, Sigma
from vrteach.teach.session import CASES, demonstrate, load_case, recognise
from vrteach.world.scene import Scene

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
    assert result.texts() == EXPECTED[case]
    assert result.complete and result.problem is None
    # The emitted forms are the script's forms (symbols compare case-insensitively by key).
    assert [to_text(c) for c in load_case(case).script.commands] == EXPECTED[case]


def test_commands_are_forms_of_symbols_and_floats() -> None:
    result = recognise(demonstrate("bridge", seed=4), load_case("bridge").layout)
    last = result.commands[-1]
    assert [type(i).__name__ for i in last.items] == [
        "Symbol", "Symbol", "Symbol", "Symbol", "Symbol", "Symbol", "Float", "Float",
    ]  # fmt: skip
    # Blocks blue and red are released about 30 mm from block green (the nearness
    # distance: q3 for one, q2 for the other with this seed); D slides in among
    # A, B and C (q3) and still lands on the table.
    assert [s.to_json()["from"] + ">" + s.to_json()["to"] for s in result.steps if s.emitted] == [
        "q1>q2", "q3>q1", "q1>q2", "q2>q1", "q1>q2", "q3>q1", "q1>q2", "q3>q1",
    ]  # fmt: skip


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
    pick = next(s for s in result.steps if s.emitted).event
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
    assert [s for s, _ in m.states] == ["q0", "q1", "q2", "q3"]
    assert m.describe("q0") == "empty hand in open space"
    assert m.alphabet == ("close", "open", "moving")
    assert (m.initial, m.final) == ("q0", ("q0", "q1"))
    assert "pick-and-place" in automaton_names()
    assert {(t.source, t.symbol, t.target) for t in m.transitions} >= {
        ("q1", "close", "q2"),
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
        ("(defautomaton a (state q))", "unknown defautomaton clause 'state'", "1:17"),
        ("(defautomaton a (states q))", "automaton 'a' has no (initial STATE)", "1:1"),
    ],
)
def test_malformed_automata_are_errors_at_their_span(text: str, message: str, where: str) -> None:
    with pytest.raises(AutomatonError) as info:
        read_automata(text, "m.vrl")
    assert info.value.message == message
    assert str(info.value) == f"m.vrl:{where}: {message}"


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
