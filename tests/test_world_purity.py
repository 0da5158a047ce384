"""Quiet messages: which answers can be asked early without anything else coming of it."""

from __future__ import annotations

import pytest

from vrteach.lang.values import Value
from vrteach.rules import load_ruleset
from vrteach.world.parts import OWN_STATE, READS_MORE, SHAPE, Part, message

CLASSES = """
(defclass part (object) (slots (grip 0.5)))
(defclass probe (part)
  (slots (offset 2.0))
  (method low () (* [self height] [self grip]))
  (method mid () (+ [self low] (nth [self position] 2)))
  (method choice ()
    (if (< [self low] 10.0) [self mid] (cond ((> [self width] 5.0) 1.0) (true 2.0))))
  (method logic () (and (not [self held?]) (or [self low] 1.0)))
  (method scaled (k) (* k [self low]))
  (method via-arg () [self scaled 2.0])
  (method other () [[self gripper-part] height])
  (method bound () (let ((h [self height])) h))
  (method setting () (setq ?h 1.0))
  (method looping () (while false 1.0))
  (method parent () [super grip])
  (method again () (+ [self again] 1.0))
  (method reads () (+ [self gadget-reading] [self python-plain]))
  (method unknown () [self no-such-message]))
"""


class _Gadget:
    """A user's Python class: its methods are not known to be quiet."""

    vrteach_name = "gadget"
    vrteach_parent = "probe"

    @message("gadget-reading", volatile=True)
    def reading(part: Part) -> Value:
        return 1.0

    @message("python-plain")
    def plain(part: Part) -> Value:
        return 2.0


@pytest.fixture(scope="module")
def classes() -> object:
    return load_ruleset(("c.vrl", CLASSES), classes=[_Gadget]).classes


@pytest.mark.parametrize(
    "name",
    [
        "grip",
        "offset",
        "height",
        "position",
        "held?",
        "gripper-part",
        "low",
        "mid",
        "choice",
        "logic",
    ],
)
def test_slots_root_methods_and_dsl_methods_made_of_them_are_quiet(
    classes: object, name: str
) -> None:
    assert classes["gadget"].quiet(name) is True  # type: ignore[index]


@pytest.mark.parametrize(
    ("name", "why"),
    [
        ("scaled", "takes an argument"),
        ("via-arg", "sends with an argument"),
        ("other", "sends to another receiver"),
        ("bound", "let may rebind self"),
        ("setting", "setq"),
        ("looping", "while"),
        ("parent", "a super send"),
        ("again", "sends to itself"),
        ("gadget-reading", "volatile"),
        ("python-plain", "a user's Python method"),
        ("reads", "sends to those"),
        ("unknown", "no such message"),
        ("no-such-message", "no such message"),
        ("rest-position", "a root method with an argument"),
    ],
)
def test_anything_else_is_not_known_to_be_quiet(classes: object, name: str, why: str) -> None:
    assert classes["gadget"].quiet(name) is False, why  # type: ignore[index]


def test_a_message_is_quiet_per_class(classes: object) -> None:
    # probe's reads sends to messages its subclass gadget answers in Python; for probe they
    # are unknown: not quiet either way, and each class's answer is its own.
    assert classes["probe"].quiet("low") is True  # type: ignore[index]
    assert classes["part"].quiet("low") is False  # type: ignore[index]
    assert classes["part"].quiet("grip") is True  # type: ignore[index]


# --- what an answer reads: its shape, its part's own state, or more ---------------------


@pytest.mark.parametrize(
    ("cls", "key", "reads"),
    [
        ("part", "grip", SHAPE),  # a slot
        ("probe", "low", SHAPE),  # height and a slot
        ("probe", "mid", OWN_STATE),  # the position: changed by a move
        ("probe", "choice", OWN_STATE),
        ("probe", "logic", READS_MORE),  # held? reads the gripper
        ("probe", "scaled", SHAPE),  # a parameter, used by builtins only
        ("probe", "via-arg", SHAPE),
        ("probe", "other", READS_MORE),  # a send to another part
        ("probe", "bound", SHAPE),  # let, of local expressions
        ("probe", "setting", READS_MORE),
        ("probe", "looping", READS_MORE),
        ("probe", "parent", READS_MORE),  # super is not self
        ("probe", "again", READS_MORE),
        ("probe", "unknown", READS_MORE),
        ("probe", "height", SHAPE),
        ("probe", "position", OWN_STATE),
        ("probe", "supports", READS_MORE),  # other parts, which a caller may go on to ask
        ("probe", "stack-top", READS_MORE),
    ],
)
def test_what_an_answer_reads(cls: str, key: str, reads: int) -> None:
    classes = load_ruleset(CLASSES).classes
    assert classes[cls].reads(key) == reads


def test_a_parameter_called_self_hides_the_part() -> None:
    classes = load_ruleset(
        "(defclass part (object))\n(defclass odd (part) (method m (self) [self height]))"
    ).classes
    assert classes["odd"].reads("m") == READS_MORE
    assert classes["odd"].local("height") and not classes["odd"].local("m")


def test_the_shipped_methods() -> None:
    from vrteach.rules import default_ruleset

    classes = default_ruleset().classes
    assert classes["peg"].reads("grasp-offset") == SHAPE
    assert classes["peg"].reads("place-pose") == SHAPE  # of its argument and its shape
    assert classes["peg"].reads("approach-pose") == OWN_STATE
    assert classes["hole"].reads("insert-position") == OWN_STATE
    assert classes["pole"].reads("rest-position") == READS_MORE  # the rings on it
