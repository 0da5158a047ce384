"""The world model: look-up, effects (hold, release, rest, insert), copies and output."""

from __future__ import annotations

from typing import Any

import pytest
from rules_cases import world

from vrteach.lang.evaluator import Call, Environment
from vrteach.lang.values import vector
from vrteach.world.parts import FORGOTTEN
from vrteach.world.state import WorldError, forgetting_everything


def test_lookup_by_kind_and_colour_and_the_table() -> None:
    w = world()
    assert w.lookup("peg", "green") is w.part("PEG", "Green")
    assert w.lookup("peg", "purple") is None
    assert w.lookup_single("table") is w.table
    assert w.table.cls.name == "table" and w.table.send("top") == 0.0
    with pytest.raises(WorldError, match="the world has no part 'peg purple'"):
        w.part("peg", "purple")


def test_hold_and_rest_on_one_part() -> None:
    w = world()
    ring, pole = w.part("ring", "blue"), w.part("pole", "green")
    w.hold(ring)
    assert w.held is ring and ring.send("held?") is True
    w.rest(ring, [pole])
    assert w.held is None
    assert ring.position == (0.0, 300.0, 0.0)  # the pole's rest-position: its stack top
    assert ring.supports == (pole,)
    assert w.resting_on(pole) == (ring,)


def test_rest_on_two_parts_takes_the_midpoint_and_the_highest_top() -> None:
    w = world()
    c, a, b = w.part("block", "yellow"), w.part("block", "red"), w.part("block", "green")
    w.hold(c)
    w.rest(c, [a, b])
    assert c.position == (0.0, 350.0, 40.0)
    assert c.supports == (a, b)


def test_rest_at_an_explicit_point_and_insert() -> None:
    w = world()
    peg, hole = w.part("peg", "green"), w.part("hole", "red")
    w.hold(peg)
    w.insert(peg, hole)
    assert peg.position == (-100.0, 300.0, 6.0)
    assert peg.inserted_in is hole and w.inserted_into(hole) == (peg,)
    w.hold(peg)
    assert peg.inserted_in is None and peg.supports == ()
    w.rest(peg, [w.table], vector([1.0, 2.0, 0.0]))
    assert peg.position == (1.0, 2.0, 0.0)


@pytest.mark.parametrize(
    ("action", "code", "text"),
    [
        (
            "hold-two",
            "world/already-holding",
            "cannot pick up peg green: the gripper already holds ring blue",
        ),
        ("rest-unheld", "world/not-held", "cannot put peg green: nothing is held"),
        ("hold-table", "world/not-movable", "the table cannot be picked up"),
        ("rest-self", "world/self-support", "peg green cannot rest on itself"),
        (
            "bad-point",
            "world/point",
            "the effect's 'at' point must be a vector (x y z), not an integer (3)",
        ),
    ],
)
def test_effect_errors(action: str, code: str, text: str) -> None:
    w = world()
    peg, ring = w.part("peg", "green"), w.part("ring", "blue")
    with pytest.raises(WorldError) as info:
        if action == "hold-two":
            w.hold(ring)
            w.hold(peg)
        elif action == "rest-unheld":
            w.rest(peg, [ring])
        elif action == "hold-table":
            w.hold(w.table)
        elif action == "rest-self":
            w.hold(peg)
            w.rest(peg, [peg])
        else:
            w.hold(peg)
            w.rest(peg, [ring], 3)
    assert info.value.code == code
    assert info.value.message == text


def test_copy_is_independent_and_keeps_relations() -> None:
    w = world()
    ring, pole = w.part("ring", "blue"), w.part("pole", "green")
    w.hold(ring)
    w.rest(ring, [pole])
    other = w.copy()
    other_ring = other.part("ring", "blue")
    assert other_ring is not ring and other_ring.supports == (other.part("pole", "green"),)
    other.hold(other_ring)
    assert w.held is None and ring.supports == (pole,)
    with pytest.raises(WorldError, match="belongs to another world"):
        other.hold(ring)
    with pytest.raises(WorldError, match="ring blue belongs to another world"):
        other.touch(other_ring, ring)


@pytest.mark.parametrize(
    ("change", "forgets_pole"),
    [
        (lambda w, ring, pole: w.hold(ring), False),
        (lambda w, ring, pole: (w.hold(ring), w.release()), False),
        # rest asks the pole's rest-position, which reads the parts resting on it.
        (lambda w, ring, pole: (w.hold(ring), w.rest(ring, [pole])), True),
        (lambda w, ring, pole: w.touch(), True),
        (lambda w, ring, pole: w.touch(ring), False),
        (lambda w, ring, pole: w.touch(pole), True),
    ],
    ids=["hold", "release", "rest", "touch", "touch-ring", "touch-pole"],
)
def test_a_change_forgets_what_it_may_make_untrue(change: Any, forgets_pole: bool) -> None:
    """A moved part's memory is emptied; another part's answers from its own state stay."""
    w = world()
    ring, pole = w.part("ring", "blue"), w.part("pole", "green")
    assert ring._cache is FORGOTTEN and pole._cache is FORGOTTEN  # nothing asked yet
    call = Call(w.evaluator, Environment(), None)
    top = pole.send("top", call=call)
    ring.send("height", call=call)
    assert pole._cache["top"] == top and pole._cache is not FORGOTTEN
    assert pole._memory() is pole._cache  # the same memory while nothing changes
    change(w, ring, pole)
    assert ring._cache is FORGOTTEN or "height" in ring._cache
    assert (pole._cache is FORGOTTEN) is forgets_pole
    if forgets_pole:
        assert pole._memory() is not FORGOTTEN and "top" not in pole._cache
    else:
        assert pole._cache["top"] == top
    copy = w.copy()
    assert all(p._cache is FORGOTTEN for p in copy.parts)  # a copy's parts remember nothing


def test_a_moved_part_forgets_its_answers() -> None:
    w = world()
    ring = w.part("ring", "blue")
    call = Call(w.evaluator, Environment(), None)
    ring.send("top", call=call)
    w.hold(ring)
    assert ring._cache is FORGOTTEN


def test_an_answer_that_reads_other_parts_is_forgotten_at_any_change() -> None:
    """stack-top reads the parts resting on the pole: any change may move one of them."""
    w = world()
    ring, pole, peg = w.part("ring", "blue"), w.part("pole", "green"), w.part("peg", "green")
    call = Call(w.evaluator, Environment(), None)
    pole.send("stack-top", call=call)
    peg.send("top", call=call)
    w.hold(ring)
    assert pole._cache is FORGOTTEN  # its memory held an answer about other parts
    assert "top" in peg._cache  # the peg's own answers stay


def test_a_moved_part_starts_afresh_from_its_shape() -> None:
    """Answers of the part's shape alone (slots, size, methods of them) survive a move."""
    w = world()
    peg = w.part("peg", "green")
    call = Call(w.evaluator, Environment(), None)
    offset = peg.send(
        "grasp-offset", call=call
    )  # (vec 0 0 (* [self height] [self grasp-fraction]))
    peg.send("grasp-point", call=call)  # from its position: not its shape
    w.hold(peg)
    assert peg._cache is FORGOTTEN
    memory = peg._memory()
    assert memory["grasp-offset"] == offset and "grasp-point" not in memory
    w.touch()  # anything may have changed, the parts' shapes too
    assert "grasp-offset" not in peg._memory()


def test_forgetting_everything_is_the_reference() -> None:
    w = world()
    peg, ring = w.part("peg", "green"), w.part("ring", "blue")
    peg.send("top", call=Call(w.evaluator, Environment(), None))
    with forgetting_everything():
        w.hold(ring)
    assert peg._cache is FORGOTTEN


def test_the_forgotten_memory_cannot_be_written() -> None:
    with pytest.raises(RuntimeError, match=r"written through Part\._memory\(\)"):
        FORGOTTEN["top"] = 1.0
    assert not FORGOTTEN


def test_text_and_json() -> None:
    w = world()
    w.hold(w.part("peg", "green"))
    w.insert(w.part("peg", "green"), w.part("hole", "red"))
    assert "  peg green (peg) at -100.0 300.0 6.0 in hole red\n" in w.to_text()
    data = w.to_json()
    assert data["held"] is None
    assert data["parts"][0] == {
        "name": "peg green",
        "class": "peg",
        "position": [-100.0, 300.0, 6.0],
        "on": ["hole red"],
        "in": "hole red",
    }
