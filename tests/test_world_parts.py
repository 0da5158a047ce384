"""Part classes: DSL defclass and Python classes in one registry with one dispatch."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Environment, Evaluator
from vrteach.lang.reader import read_one
from vrteach.lang.values import Value
from vrteach.rules import Engine, load_ruleset
from vrteach.world.layout import read_layouts
from vrteach.world.parts import ClassRegistry, Part, PartError, message
from vrteach.world.state import World

CLASSES = """
(defclass part (object)
  (slots (grasp-fraction 0.5) (label "part"))
  (method grasp-height () (* [self height] [self grasp-fraction]))
  (method describe () [self label])
  (method lift (dz) (+ [self grasp-height] dz)))
(defclass peg (part)
  (slots (grasp-fraction 0.8) (label "peg"))
  (method describe () (list [super describe] [self kind])))
(defclass tall-peg (peg)
  (method grasp-height () (+ [super grasp-height] 1)))
"""

LAYOUT = read_layouts(
    "(deflayout t (part peg green (position 0 200 0) (size 20 20 60))"
    " (part tall-peg red (position 0 250 0) (size 20 20 100) (grasp-fraction 0.5))"
    " (part hole blue (position 50 250 0) (size 60 60 30) (bore 22))"
    " (part widget gold (position 10 20 5) (size 10 10 10)))"
)[0]


def make_world(*pyclasses: type) -> World:
    rs = load_ruleset(("classes.vrl", CLASSES), classes=pyclasses)
    return World.from_layout(LAYOUT, rs)


def send(part: Part, text: str) -> Value:
    """Evaluate a send expression with ?p bound to the part."""
    return Evaluator().eval(read_one(text), Environment({"p": part}))


def test_slots_inherit_and_are_overridden_by_subclasses_and_layout_attributes() -> None:
    w = make_world()
    assert w.part("peg", "green").send("grasp-height") == 48.0
    # the layout's (grasp-fraction 0.5) overrides the class default 0.8
    assert w.part("tall-peg", "red").send("grasp-fraction") == 0.5
    assert w.part("hole", "blue").send("bore") == 22.0


def test_super_calls_the_parent_method_on_self() -> None:
    w = make_world()
    assert w.part("peg", "green").send("describe") == ("peg", w.part("peg", "green").send("kind"))
    assert w.part("tall-peg", "red").send("grasp-height") == 51.0


def test_method_arguments_and_sends_through_the_evaluator() -> None:
    w = make_world()
    assert send(w.part("peg", "green"), "[?p lift 2]") == 50.0
    with pytest.raises(UserError, match="method 'lift' of class 'part' takes 1 argument, got 0"):
        send(w.part("peg", "green"), "[?p lift]")
    with pytest.raises(UserError, match="does not understand 'fly'"):
        send(w.part("peg", "green"), "[?p fly]")


def test_root_messages_in_robot_frame() -> None:
    w = make_world()
    peg = w.part("peg", "green")
    assert list(send(peg, "[?p position]")) == [0.0, 200.0, 0.0]  # type: ignore[arg-type]
    assert send(peg, "[?p top]") == 60.0
    assert send(peg, "[?p is-a? part]") is True
    assert send(peg, "[?p is-a? tall-peg]") is False
    assert send(peg, "[?p name]") == "peg green"


def test_unknown_kind_falls_back_to_part() -> None:
    w = make_world()
    assert w.part("widget", "gold").cls.name == "part"


class Widget:
    """A Python part class."""

    vrteach_name = "widget"
    vrteach_parent = "peg"
    vrteach_slots: ClassVar[dict[str, tuple[float, ...]]] = {"offset": (1.0, 2.0, 3.0)}

    @message()
    def grasp_height(part: Part) -> Value:
        """A widget is held at its top, plus what the parent class says."""
        parent = part.send_super("widget", "grasp-height")
        return part.size[2] + float(parent)  # type: ignore[arg-type]

    @message("twice")
    def twice(part: Part, x: Value) -> Value:
        return 2 * float(x)  # type: ignore[arg-type]


def test_python_class_registered_into_the_same_hierarchy() -> None:
    w = make_world(Widget)
    widget = w.part("widget", "gold")
    assert widget.cls.name == "widget" and widget.cls.is_a("peg") and widget.cls.origin == "python"
    # Python method calling the DSL parent's method: 10 + 0.8 * 10
    assert widget.send("grasp-height") == 18.0
    assert send(widget, "[?p twice 4]") == 8.0
    # the DSL method of the grandparent calls the Python override through self
    assert send(widget, "[?p lift 1]") == 19.0
    assert np.array_equal(widget.send("offset"), [1.0, 2.0, 3.0])  # type: ignore[arg-type]
    assert send(widget, "[?p describe]") == ("peg", send(widget, "[?p kind]"))


def test_python_class_name_is_a_class_word_in_patterns() -> None:
    rs = load_ruleset(
        ("classes.vrl", CLASSES),
        ("m.vrl", "(defprimitive TI (t int 0 255))"),
        ("r.vrl", "(defrule w (pattern (wait widget ?W)) (into (TI [?W twice 3])))"),
        classes=[Widget],
    )
    exp = Engine(rs).expand(["(wait widget gold)"], World.from_layout(LAYOUT, rs))
    assert exp.program.to_text().splitlines()[1] == "TI 6"


def test_decorator_registration() -> None:
    registry = ClassRegistry()

    @registry.python_class("gadget", parent="object")
    class Gadget:
        @message("size-sum")
        def size_sum(part: Part) -> Value:
            return sum(part.size)

    assert registry["gadget"].parent is registry["object"]
    assert "size-sum" in registry["gadget"].messages
    assert Gadget is not None


@pytest.mark.parametrize(
    ("text", "code", "message_text"),
    [
        (
            "(defclass a (nothing))",
            "part/no-parent",
            "part class 'a': its parent class 'nothing' is not defined",
        ),
        (
            "(defclass a (b)) (defclass b (a))",
            "part/no-parent",
            "the classes form a cycle of parents",
        ),
        (
            "(defclass a (object)) (defclass a (object))",
            "part/duplicate-class",
            "part class 'a' is defined twice",
        ),
        ("(defclass a (object) (method m ()))", "rule/syntax", "method 'm' has no body"),
        ("(defclass a (object b))", "rule/syntax", "one parent class (single inheritance)"),
        ("(defclass a (object) (method m (1) 2))", "rule/syntax", "a method parameter is a symbol"),
        (
            "(defclass a (object) (method m () 1) (method m () 2))",
            "part/duplicate-method",
            "defines method 'm' twice",
        ),
        ("(defclass a (object) (slots (s 1 2)))", "rule/syntax", "slot 's' has one default value"),
        ("(defclass a (object) (stuff))", "rule/syntax", "expected (slots …) or (method …)"),
    ],
)
def test_defclass_errors(text: str, code: str, message_text: str) -> None:
    with pytest.raises(UserError) as info:
        load_ruleset(("c.vrl", text))
    assert info.value.code == code
    assert message_text in info.value.message
    assert info.value.span is not None and info.value.span.file == "c.vrl"


def test_class_defined_after_its_child_in_the_text() -> None:
    rs = load_ruleset(("c.vrl", "(defclass b (a)) (defclass a (object) (slots (x 1)))"))
    assert rs.classes["b"].slots["x"] == 1
    assert rs.classes["b"].depth == 2


def test_dsl_method_errors_carry_the_method_context() -> None:
    rs = load_ruleset(("c.vrl", '(defclass part (object) (method bad () (+ 1 "a")))'))
    w = World.from_layout(LAYOUT, rs)
    with pytest.raises(UserError) as info:
        w.part("peg", "green").send("bad")
    assert any("method 'bad' of class 'part'" in d for d, _ in info.value.context)


def test_part_error_is_a_user_error() -> None:
    assert issubclass(PartError, UserError)


def test_slots_answer_from_memory_unless_a_method_or_attribute_hides_them() -> None:
    # Sends through the evaluator read the part's memory, which starts from its plain
    # slots; a method or a layout attribute of the same name must still win.
    classes = """
    (defclass knob (object) (slots (reach 1.0) (turn 5.0)))
    (defclass long-knob (knob) (method reach () (+ 1.0 1.0)))
    """
    rs = load_ruleset(("k.vrl", classes))
    layout = read_layouts(
        "(deflayout k (part knob a (position 0 200 0) (size 10 10 10))"
        " (part long-knob b (position 0 250 0) (size 10 10 10) (turn 7)))"
    )[0]
    w = World.from_layout(layout, rs)
    a, b = w.part("knob", "a"), w.part("long-knob", "b")
    for _ in range(2):  # computed, then remembered
        assert [send(a, "[?p reach]"), send(a, "[?p turn]")] == [1.0, 5.0]
        assert [send(b, "[?p reach]"), send(b, "[?p turn]")] == [2.0, 7.0]
    w.touch()
    assert [send(b, "[?p reach]"), send(b, "[?p turn]")] == [2.0, 7.0]
