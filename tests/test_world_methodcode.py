"""DSL methods compiled to Python source: same answers, steps and errors as the evaluator."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rules_cases import CELL, layout, rules

from vrteach.lang.errors import InternalError, UserError
from vrteach.lang.evaluator import Environment, Evaluator, Limits
from vrteach.lang.pysource import Namespace, comment, compile_function, identifier, literal
from vrteach.lang.reader import read
from vrteach.lang.span import Span
from vrteach.lang.values import format_value
from vrteach.rules import Engine, ExpansionLimits, load_ruleset
from vrteach.rules.compiler import Ruleset
from vrteach.world.methodcode import compile_method, interpreted
from vrteach.world.parts import Part
from vrteach.world.state import World

# --- the safe emitter ------------------------------------------------------------------


def test_identifiers_are_generated_names_only() -> None:
    assert identifier("v12") == "v12"
    for bad in ("__import__", "os.system", "a b", "x\ny", "Part", "if", "_k1", "a__b"):
        with pytest.raises(InternalError):
            identifier(bad)


def test_literals_are_numbers_booleans_and_nil_only() -> None:
    assert [literal(v) for v in (1, -2, 0.5, -0.0, True, None)] == [
        "1",
        "(-2)",
        "0.5",
        "(-0.0)",
        "True",
        "None",
    ]
    for bad in ("x", float("inf"), float("nan"), b"x", (1,)):
        with pytest.raises(InternalError):
            literal(bad)


def test_a_comment_cannot_end_its_line() -> None:
    text = comment("peg\n__import__('os').system('x')")
    assert "\n" not in text and text.startswith("# ")


@pytest.mark.parametrize(
    "source",
    [
        "def method(ev):\n    return __import__\n",
        "def method(ev):\n    return 'text'\n",
        "def method(ev):\n    return open\n",
        "def method(ev):\n    return ev.__class__\n",
    ],
)
def test_compile_function_rejects_what_the_generator_never_writes(source: str) -> None:
    with pytest.raises(InternalError):
        compile_function(source, "method", Namespace())


def _part(world: World, kind: str) -> Part:
    return next(p for p in world.parts if p.kind == kind)


# --- hostile rule files ------------------------------------------------------------------

HOSTILE = r"""
(defclass evil (object)
  "'''\n__import__('os').system('echo owned')\n'''"
  (slots (__class__ 1.0) (q 2.0))
  (method __import__ (__globals__ ?os)
    "\"); __import__('os'); (\""
    (if (<= [self __class__] 1.0)
        (let ((?__builtins__ "');import os;('") (exec [self q]))
          (list ?__builtins__ exec __globals__ ?os "\n\t\"'" quote))
        nil))
  (method __init__ () [self __import__ 1 2]))
"""


def test_hostile_names_and_strings_reach_the_source_as_constants_only() -> None:
    ruleset = load_ruleset(HOSTILE)
    cls = ruleset.classes["evil"]
    for name in ("__import__", "__init__"):
        method = cls.own_methods[name]
        code = method.code  # type: ignore[union-attr]
        assert code is not None
        body = code.source.split("\n", 1)[1]  # after the comment naming the method
        for text in ("__", "import", "exec", "os", "'", '"', "quote", "system"):
            assert text not in body, (name, text)
        assert re.fullmatch(r"# method [^\n]*", code.source.split("\n", 1)[0])
    world = World.from_layout(
        layout("(deflayout l (part evil e (position 0 300 0) (size 10 10 10)))"), ruleset
    )
    compiled = format_value(_part(world, "evil").send("__init__"))
    with interpreted():
        fresh = World.from_layout(world.layout, ruleset)
        assert format_value(_part(fresh, "evil").send("__init__")) == compiled
    assert compiled == '("\');import os;(\'" 2.0 1 2 "\\n\\t\\"\'" quote)'


# --- agreement: compiled and interpreted methods -------------------------------------------

SENDS = ("width", "height", "yaw", "bottom", "top", "position", "kind", "f", "held?", "frob")


LEAVES = (
    ["0", "2", "-3", "0.5", "-2.0", "90.0", "1e308", '"a"', "true", "nil"]
    + ["red", "pi", "a", "?a", "?zz", "self", "[self g]", "[super top]"]
    + [f"[self {m}]" for m in SENDS]
    + ["[?a height]", "[a kind]", "[0 height]"]
)
SHAPES = (
    "(+ {0} {1})",
    "(- {0} {1})",
    "(* {0} {1})",
    "(/ {0} {1})",
    "(nth {0} {1})",
    "(vec {0} {1} 1.5)",
    "(v+ {0} {1})",
    "(max {0} {1})",
    "(<= {0} {1})",
    "(if {0} {1} {2})",
    "(if {0} {1})",
    "(let ((?t {0}) (u ?t)) (+ u {1}))",
    "(and {0} {1})",
    "(or {0} {1} {2})",
    "(not {0})",
    "(progn {0} {1})",
    "[self m1 {0}]",
    "[{0} height]",
    "(k {0})",
    "(h {0} {1})",
    "(tall {0})",
)


@st.composite
def _expression(draw: st.DrawFn, depth: int = 3) -> str:
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        return draw(st.sampled_from(LEAVES))
    shape = draw(st.sampled_from(SHAPES))
    return shape.format(*(draw(_expression(depth - 1)) for _ in range(3)))


FUNCTIONS = """
(defun k (a) (+ a 1))
(defun h (x ?y) (if (<= x 0) ?y (h (- x 1) (+ ?y x))))
(defun tall (p) (* 2 [p height]))
"""
"""Functions the bodies call (recursive, sending): their calls are compiled too."""


def _ruleset(body1: str, body2: str, functions: bool = True) -> Ruleset:
    return load_ruleset(
        (FUNCTIONS if functions else "")
        + f"""
(defclass widget (object)
  (slots (f 0.25))
  (method m1 (?a) {body1})
  (method g () {body2})
  (method m2 (a) (+ [self m1 a] 1)))
(defclass gadget (widget) (method top () (* 2 [super top])))
"""
    )


WORLD = "(deflayout l (part gadget g1 (position 10 300 0) (size 20 30 40) (yaw 15)))"


def _where(span: Span | None) -> tuple[str, int, int] | None:
    return (span.source.name, span.start, span.end) if span is not None else None


def _outcome(ruleset: Ruleset, send: str, limits: Limits) -> tuple[object, ...]:
    world = World.from_layout(layout(WORLD), ruleset)
    evaluator = Evaluator(limits, registry=ruleset.classes.functions)
    env = Environment({"w": _part(world, "gadget")})
    try:
        value = evaluator.eval(read(send, "<send>")[0], env)
    except UserError as exc:
        context = tuple((text, _where(span)) for text, span in exc.context)
        return ("error", exc.code, str(exc), _where(exc.span), context, exc.render())
    except RecursionError:
        return ("recursion",)
    return ("value", format_value(value), evaluator.steps, evaluator.depth)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    _expression(),
    _expression(),
    st.sampled_from(["[?w m1 2.5]", "[?w m2 ?w]", "[?w g]", "[?w m1 nil]", "[?w top]"]),
    st.integers(min_value=3, max_value=120),
    st.integers(min_value=2, max_value=40),
    st.booleans(),
)
def test_compiled_methods_agree_with_the_evaluator(
    body1: str, body2: str, send: str, steps: int, depth: int, functions: bool
) -> None:
    try:
        ruleset = _ruleset(body1, body2, functions)
    except UserError:
        return
    limits = Limits(max_depth=depth, max_steps=steps)
    compiled = _outcome(ruleset, send, limits)
    with interpreted():
        reference = _outcome(ruleset, send, limits)
    assert compiled == reference


def test_the_agreement_test_reaches_compiled_code_and_every_kind_of_outcome() -> None:
    """The property above is not vacuous: its kinds of bodies compile and fail as meant."""
    ruleset = _ruleset("(+ [self height] (* ?a [self f]))", "(nth [self position] 1)")
    methods = ruleset.classes["widget"].own_methods
    assert all(m.code is not None for m in methods.values())  # type: ignore[union-attr]
    assert _outcome(ruleset, "[?w m1 2.5]", Limits())[:2] == ("value", "40.625")
    too_few = _outcome(ruleset, "[?w m1 2.5]", Limits(max_steps=6))
    assert too_few[1] == "eval/too-many-steps"
    wrong = _outcome(ruleset, '[?w m1 "x"]', Limits())
    assert wrong[1] == "eval/type"
    assert [c[0] for c in wrong[4]][-2] == "method 'm1' of class 'widget'"  # type: ignore[index]
    with interpreted():
        assert _outcome(ruleset, '[?w m1 "x"]', Limits()) == wrong


def test_calls_of_functions_are_compiled_and_fail_as_the_evaluator_does() -> None:
    """With functions, the property above reaches compiled calls, their limits and errors."""
    ruleset = _ruleset("(h (k ?a) (tall self))", "(+ (tall self) 1)")
    methods = ruleset.classes["widget"].own_methods
    code = [m.code for m in methods.values()]  # type: ignore[union-attr]
    assert all(c is not None and not c.core for c in code[:2])  # they call functions
    assert code[2] is not None and code[2].core  # m2 calls none: it runs in the core too
    ok = _outcome(ruleset, "[?w m1 2.5]", Limits())
    assert ok[:2] == ("value", "88.0")  # (tall self) = 80, then + 3.5 + 2.5 + 1.5 + 0.5
    outcomes = {
        _outcome(ruleset, "[?w m1 2.5]", Limits(max_depth=7))[1],  # h recurses too deep
        _outcome(ruleset, "[?w m1 2.5]", Limits(max_steps=30))[1],
        _outcome(ruleset, '[?w m1 "x"]', Limits())[1],
    }
    assert outcomes == {"eval/too-deep", "eval/too-many-steps", "eval/type"}
    deep = _outcome(ruleset, "[?w m1 2.5]", Limits(max_depth=7))
    assert str(deep[2]).startswith("<rules 1>:3:33: function h: evaluation nested deeper than 7")
    for send, limits in (("[?w m1 2.5]", Limits(max_depth=7)), ("[?w g]", Limits(max_steps=9))):
        compiled = _outcome(ruleset, send, limits)
        with interpreted():
            assert _outcome(ruleset, send, limits) == compiled


def test_show_the_generated_source_is_deterministic() -> None:
    forms = read("(+ [self bottom] (* [self grasp-f] [self height]))", "<m>")
    first = compile_method("grasp-z", "part", (), forms)
    second = compile_method(
        "grasp-z", "part", (), read("(+ [self bottom] (* [self grasp-f] [self height]))", "<m>")
    )
    assert first is not None and second is not None
    assert first.source == second.source
    assert first.reach == 2  # (* …) in (+ …), and the sends in it


def test_bodies_the_compiler_leaves_to_the_evaluator() -> None:
    for body in ("(setq ?x 1)", "(cond (true 1))", "(while false)", "?unbound", "(frob 1)"):
        assert compile_method("m", "c", (), read(body, "<m>")) is None, body


# --- agreement at the engine: the shipped rules with effects ---------------------------------


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_expansions_with_effects_agree(data: st.DataObject) -> None:
    from vrteach.testing import scenarios

    ruleset = rules()
    world, commands = data.draw(scenarios(ruleset, max_commands=6))
    # Tight evaluation limits too, so that the steps counted inside methods decide errors.
    steps = data.draw(st.sampled_from([100_000, 400, 150, 60, 25]))
    depth = data.draw(st.sampled_from([200, 12, 6, 3]))
    limits = ExpansionLimits(eval=Limits(max_steps=steps, max_depth=depth))

    def run() -> tuple[object, ...]:
        try:
            expansion = Engine(ruleset, limits).expand(commands, world.copy())
        except UserError as exc:
            return ("error", exc.render())
        return (expansion.lines(), expansion.explain(), expansion.to_json())

    compiled = run()
    with interpreted():
        assert run() == compiled


def test_cell_experiments_agree() -> None:
    commands = read(
        "(pick_up peg green) (put peg green into hole red) (pick_up ring blue) "
        "(put ring blue on pole green) (pick_up block yellow) "
        "(put block yellow on block red and block green)",
        "<cell>",
    )
    world = World.from_layout(layout(CELL), rules())
    compiled = Engine(rules()).expand(commands, world.copy())
    with interpreted():
        reference = Engine(rules()).expand(commands, world.copy())
    assert compiled.to_json() == reference.to_json()
    assert compiled.explain() == reference.explain()


# --- vrteach check --show-compiled -----------------------------------------------------------


def test_show_compiled_prints_the_source_and_its_legend(capsys: pytest.CaptureFixture[str]) -> None:
    from vrteach.cli.main import main

    assert main(["check", "--show-compiled", "peg.grasp-point"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# method grasp-point of class part\ndef method(ev, s, cls):\n")
    assert "# _m11 = 'position'" in out.splitlines()
    assert main(["check", "--show-compiled", "peg.grasp-point"]) == 0
    assert capsys.readouterr().out == out  # deterministic


@pytest.mark.parametrize(
    ("target", "message"),
    [
        ("peg", "--show-compiled peg: write CLASS.METHOD"),
        ("pig.x", "--show-compiled pig.x: no class 'pig'"),
        ("peg.position", "--show-compiled peg.position: class 'peg' has a Python method"),
        ("peg.frob", "--show-compiled peg.frob: class 'peg' has no method 'frob'"),
    ],
)
def test_show_compiled_says_what_is_not_there(
    target: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from vrteach.cli.main import main

    assert main(["check", "--show-compiled", target]) == 1
    assert capsys.readouterr().err.startswith(message)


def test_show_compiled_says_when_the_evaluator_runs_a_method(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from vrteach.cli.main import main

    rules = tmp_path / "w.vrl"
    rules.write_text("(defclass w (object) (method m () (setq ?x 1) ?x))\n", encoding="utf-8")
    assert main(["check", "--show-compiled", "w.m", str(rules)]) == 0
    assert capsys.readouterr().out.startswith("# method m of class w is not compiled")


@pytest.mark.parametrize(
    ("steps", "depth", "first_line"),
    [
        (10, 4, "parts.vrl:45:14: evaluation took more than 10 steps (Limits.max_steps)"),
        (20, 3, "parts.vrl:23:26: evaluation nested deeper than 3 levels (Limits.max_depth)"),
        (60, 200, "assembly.vrl:29:13: evaluation took more than 60 steps (Limits.max_steps)"),
    ],
)
def test_limits_reached_inside_methods_are_the_evaluators(
    steps: int, depth: int, first_line: str
) -> None:
    commands = read(
        "(pick_up peg green) (put peg green into hole red) (pick_up ring blue) "
        "(put ring blue on pole green)",
        "<cell>",
    )
    limits = ExpansionLimits(eval=Limits(max_steps=steps, max_depth=depth))

    def error() -> str:
        world = World.from_layout(layout(CELL), rules())
        with pytest.raises(UserError) as caught:
            Engine(rules(), limits).expand(commands, world)
        return caught.value.render()

    compiled = error()
    assert compiled.splitlines()[0] == first_line
    with interpreted():
        assert error() == compiled
