"""``vrteach check``: each planted problem found with its exact span and id; shipped rules clean."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Evaluator
from vrteach.lang.forms import List as FList
from vrteach.lang.reader import read
from vrteach.rules import BASE_RULESETS, Engine, load_ruleset, shipped_sources
from vrteach.rules.check import CheckInput, check_files, check_sources, could_match
from vrteach.rules.check_report import Finding, Report, Severity
from vrteach.rules.check_subsume import subsumes
from vrteach.rules.engine import command_items
from vrteach.rules.patterns import compile_pattern
from vrteach.world.layout import read_layouts
from vrteach.world.state import World

CELL = "(deflayout cell (part peg green (position 100 250 0) (size 20 20 60)))"
DATA = Path(__file__).parent / "data" / "check"
BASE = DATA / "base.vrl"


def run_check(*names: str) -> Report:
    return check_files([str(BASE), *(str(DATA / n) for n in names)])


def where(f: Finding) -> tuple[str, str, int, int, int, int]:
    """(code, file name, line, column, end line, end column) of a finding."""
    s = f.span
    assert s is not None
    return (f.code, Path(s.file).name, s.line, s.column, s.end_line, s.end_column)


def test_clean_file_has_no_findings() -> None:
    report = run_check("clean.vrl")
    assert report.findings == ()
    assert report.exit_status == 0
    assert report.render() == "no problems in 2 files\n"


def test_planted_cycle() -> None:
    report = run_check("cycle.vrl")
    assert [where(f) for f in report.findings] == [("check/cycle", "cycle.vrl", 3, 9, 3, 22)]
    (f,) = report.findings
    assert f.severity is Severity.ERROR
    assert f.message == (
        "rewriting cycle: move_to → approach → move_to; "
        "a command that enters it never reaches primitives"
    )
    assert [(d, s.line, s.column) for d, s in f.context if s is not None] == [
        ("rule move_to (move_to → approach)", 3, 9),
        ("rule approach (approach → move_to)", 7, 14),
    ]
    assert report.exit_status == 1


def test_planted_unexpandable_head_renders_with_a_caret() -> None:
    report = run_check("unexpandable.vrl")
    assert [where(f) for f in report.findings] == [
        ("check/unexpandable-head", "unexpandable.vrl", 4, 10, 4, 17)
    ]
    name = str(DATA / "unexpandable.vrl")
    assert report.findings[0].render() == (
        f"{name}:4:10: error: nothing expands 'aproach': no rule rewrites it and no primitive "
        "declares it [check/unexpandable-head]\n"
        "            (aproach ?A)\n"
        "             ^~~~~~~\n"
        f"  in rule pick_up at {name}:1:1\n"
        "hint: define a rule whose pattern starts with it, or declare it with defprimitive "
        "(check together with the file that does)"
    )


def test_planted_unbound_variable_suggests_the_case_slip() -> None:
    report = run_check("unbound.vrl")
    assert [where(f) for f in report.findings] == [
        ("check/unbound-variable", "unbound.vrl", 4, 13, 4, 15)
    ]
    f = report.findings[0]
    assert f.message == "?x is used but never bound"
    assert f.hint == "did you mean ?X? (variables are case-sensitive)"


def test_planted_unknown_message() -> None:
    report = run_check("message.vrl")
    assert [where(f) for f in report.findings] == [
        ("check/unknown-message", "message.vrl", 3, 17, 3, 29),
        ("check/message-arity", "message.vrl", 7, 13, 7, 35),
    ]
    f, g = report.findings
    assert f.message == "?A is a pole, which does not answer 'position-get'"
    assert f.hint == "did you mean 'position'?"
    assert g.message == "'approach-point' takes 0 arguments, this send gives 1"


def test_planted_shadowed_rule_is_a_warning() -> None:
    report = run_check("shadowed.vrl")
    assert [where(f) for f in report.findings] == [
        ("check/shadowed-rule", "shadowed.vrl", 10, 12, 10, 29),
        ("check/overlapping-rules", "shadowed.vrl", 18, 12, 18, 28),
    ]
    f, g = report.findings
    assert g.message == (
        "rules put_on and put_ring are equally specific and can both match the same command; "
        "put_on wins because it comes first"
    )
    assert f.severity is Severity.WARNING
    assert f.message == (
        "rule move_twice can never be chosen: rule move_any is tried first and matches "
        "every command it matches"
    )
    # move_again (ring ⊂ part) is more specific, so it is tried before move_any: not shadowed.
    assert report.exit_status == 0


def test_compile_errors_do_not_hide_the_other_rules() -> None:
    report = run_check("broken.vrl")
    assert [where(f) for f in report.findings] == [
        ("rule/syntax", "broken.vrl", 1, 1, 2, 31),
        ("check/unexpandable-head", "broken.vrl", 6, 10, 6, 20),
        ("rule/duplicate", "broken.vrl", 8, 1, 10, 15),
    ]


def test_read_errors_keep_the_readers_code() -> None:
    report = run_check("unreadable.vrl")
    assert [where(f) for f in report.findings] == [("read/unclosed", "unreadable.vrl", 2, 3, 2, 4)]


def test_recursion_arity_constant_arguments_and_functions() -> None:
    report = run_check("recursion.vrl")
    assert [(where(f), f.severity.value) for f in report.findings] == [
        (("check/recursion", "recursion.vrl", 7, 14, 7, 28), "warning"),
        (("check/primitive-args", "recursion.vrl", 11, 22, 11, 29), "error"),
        (("check/no-matching-rule", "recursion.vrl", 11, 30, 11, 48), "error"),
        (("check/unknown-function", "recursion.vrl", 15, 30, 15, 34), "error"),
    ]
    by_code = {f.code: f for f in report.findings}
    assert by_code["check/primitive-args"].message == "SP argument speed = 12 is out of range 0..9"
    assert by_code["check/no-matching-rule"].hint == (
        "the patterns are (move_to part ?A) in rule move_to"
    )


def test_messages_sent_to_self_and_inherited_methods() -> None:
    text = """
    (defclass part (object) (method top-point () (v+ [self position] [self lift])))
    (defclass peg (part) (slots (lift 5)))
    (defrule r (pattern (go peg ?A)) (into (go2 [?A top-point])))
    (defrule s (pattern (go2 ?P)) (into))
    """
    report = check_sources([("t.vrl", text)])
    # `lift` is a slot of peg only: a part that is not a peg cannot answer it.
    assert [(f.code, f.span.line if f.span else 0) for f in report.findings] == [
        ("check/partial-message", 2)
    ]
    assert report.findings[0].message == (
        "'lift' is answered by peg but not by part, which self can also be"
    )


def test_setq_binds_for_later_expressions_and_let_is_scoped() -> None:
    text = """
    (defrule r (pattern (go ?A))
      (where (setq ?B (+ ?A 1)) (let ((?C 2)) (+ ?C ?B)) (> ?C 0))
      (into (go2 ?B ?D) (go2 (list-of ?B ?E))))
    (defrule s (pattern (go2 $?x)) (into))
    """
    report = check_sources([("t.vrl", text)])
    assert [(f.code, f.message) for f in report.findings] == [
        ("check/unbound-variable", "?C is used but never bound"),
        ("check/unbound-variable", "?D is used but never bound"),
        ("check/unbound-variable", "?E is used but never bound"),
    ]  # (list-of …) in into is data, not a call of an unknown function


def test_base_reports_only_the_users_files(tmp_path: Path) -> None:
    user = tmp_path / "mine.vrl"
    user.write_text("(defrule lift (pattern (lift part ?A)) (into (GO) (GC) (nowhere)))\n")
    report = check_files([user], base=True)
    assert report.files == (str(user),)
    assert [(f.code, Path(f.location()).name) for f in report.findings] == [
        ("check/unexpandable-head", "mine.vrl:1:57")
    ]


def test_shipped_rulesets_check_clean() -> None:
    report = check_files([])
    names = {Path(f).name for f in report.files}
    assert {"parts.vrl", "movemaster.vrl", "assembly.vrl"} <= names
    assert report.render().endswith(f"no problems in {len(report.files)} files\n"), report.render()


# --- the building blocks -------------------------------------------------------------


CLASSES = """
(defclass part (object)) (defclass pole (part)) (defclass ring (part))
(defprimitive GO)
"""


def _rules(*patterns: str) -> list[object]:
    text = CLASSES + "".join(
        f"(defrule r{k} (pattern {p}) (into (GO)))" for k, p in enumerate(patterns)
    )
    return list(load_ruleset(("t.vrl", text)).rules)


@pytest.mark.parametrize(
    ("general", "specific", "expected"),
    [
        ("(a part ?A)", "(a pole ?B)", True),
        ("(a pole ?A)", "(a part ?B)", False),
        ("(a ?X)", "(a pole ?B)", False),  # a reference may be two words
        ("(a $?X)", "(a pole ?B on ring ?C)", True),
        ("(a ?X ?X)", "(a ?Y ?Z)", False),
        ("(a ?X ?X)", "(a ?Y ?Y)", True),
        ("(a ?X on ?Y)", "(a 1 on (x y))", True),
        ("(a ?X on ?Y)", "(a 1 onto 2)", False),
        ("(a $?X b)", "(a c d b)", True),
        ("(a (?X $?Y))", "(a (1 2 3))", True),
        ("(a ?X)", "(a $?Y)", False),
    ],
)
def test_subsumption(general: str, specific: str, expected: bool) -> None:
    g, s = _rules(general, specific)
    rs = load_ruleset(("t.vrl", CLASSES))
    assert subsumes(g.pattern, s.pattern, rs.classes) is expected  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("pattern", "command", "expected"),
    [
        ("(m part ?A)", "(m ?A)", True),
        ("(m part ?A)", "(m pole red)", True),
        ("(m ring ?A)", "(m pole red)", False),  # pole is a class that is not a ring
        ("(m part ?A)", "(m 12)", False),
        ("(m part ?A on ?B)", "(m ?A ?B on 1)", True),
        ("(m ?A on ?B)", "(m 1 into 2)", False),
        ("(m ?A)", "(m $?rest)", True),
        ("(m ?A)", "(m 1 2)", False),
        ("(m 3)", "(m 3.0)", True),
        ("(m (?x ?y))", "(m (1 2 3))", False),
    ],
)
def test_could_match(pattern: str, command: str, expected: bool) -> None:
    text = CLASSES + f"(defrule p (pattern {pattern}) (into (GO)))"
    text += f"(defrule q (pattern (q)) (into {command}))"
    rs = load_ruleset(("t.vrl", text))
    rule = rs.rule("p")
    template = rs.rule("q").into[0]
    assert could_match(rule.pattern, template, rs.classes) is expected


def test_report_json_and_order_are_deterministic() -> None:
    a = check_sources([CheckInput("t.vrl", "(defrule r (pattern (a)) (into (b) (c)))")])
    b = check_sources([("t.vrl", "(defrule r (pattern (a)) (into (b) (c)))")])
    assert a.dumps() == b.dumps()
    data = json.loads(a.dumps())
    assert data["format"] == "vrteach-check/1"
    assert [f["message"] for f in data["findings"]] == [
        "nothing expands 'b': no rule rewrites it and no primitive declares it",
        "nothing expands 'c': no rule rewrites it and no primitive declares it",
    ]
    assert data["findings"][0]["span"] == {
        "file": "t.vrl",
        "line": 1,
        "column": 33,
        "end_line": 1,
        "end_column": 34,
    }
    assert read("(x)")  # the reader is usable alongside


# --- the command ------------------------------------------------------------------------


def vrteach(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vrteach", *args], capture_output=True, text=True, check=False
    )


def test_command_exit_status_and_output() -> None:
    ok = vrteach("check", str(BASE), str(DATA / "clean.vrl"))
    assert (ok.returncode, ok.stdout, ok.stderr) == (0, "no problems in 2 files\n", "")
    warn = vrteach("check", str(BASE), str(DATA / "shadowed.vrl"))
    assert warn.returncode == 0
    assert warn.stdout.splitlines()[0] == (
        f"{DATA / 'shadowed.vrl'}:10:12: warning: rule move_twice can never be chosen: rule "
        "move_any is tried first and matches every command it matches [check/shadowed-rule]"
    )
    assert warn.stdout.endswith("\n2 warnings in 2 files\n")
    bad = vrteach("check", "--json", str(BASE), str(DATA / "cycle.vrl"))
    assert bad.returncode == 1
    data = json.loads(bad.stdout)
    assert (data["errors"], data["warnings"]) == (1, 0)
    assert data["findings"][0]["code"] == "check/cycle"
    assert data["findings"][0]["span"]["line"] == 3


def test_a_misspelt_class_word_is_a_warning() -> None:
    report = run_check("classword.vrl")
    assert [(where(f), f.severity.value) for f in report.findings] == [
        (("check/not-a-class-word", "classword.vrl", 2, 21, 2, 24), "warning")
    ]
    assert report.findings[0].hint == "did you mean the class 'pole'?"


# --- soundness, against the engine's own matcher ------------------------------------------


_SOUND = load_ruleset(("t.vrl", CLASSES))
_WORLD = World.from_layout(
    read_layouts(
        "(deflayout t (part pole green (position 0 300 0) (size 20 20 120))"
        " (part ring blue (position 90 300 0) (size 50 50 10)))"
    )[0],
    _SOUND,
)
_ELEMENTS = ["a", "b", "1", "?X", "?Y", "?X", "$?S", "$?T", "part ?P", "pole ?Q", "ring ?R"]
_ITEMS = ["a", "b", "1", "2", "pole green", "ring blue", "(a b)"]


def _pattern(words: list[str]) -> object:
    (form,) = read("(h " + " ".join(words) + ")")
    assert isinstance(form, FList)
    return compile_pattern(form, _SOUND.classes, "r")


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.sampled_from(_ELEMENTS), max_size=4),
    st.lists(st.sampled_from(_ELEMENTS), max_size=4),
    st.lists(st.lists(st.sampled_from(_ITEMS), max_size=5), min_size=1, max_size=6),
)
def test_subsumption_is_sound(
    general: list[str], specific: list[str], cmds: list[list[str]]
) -> None:
    g, s = _pattern(general), _pattern(specific)
    if not subsumes(g, s, _SOUND.classes):  # type: ignore[arg-type]
        return
    for words in cmds:
        items, _ = command_items("(h " + " ".join(words) + ")")
        if s.match(items, _WORLD) is not None:  # type: ignore[attr-defined]
            assert g.match(items, _WORLD) is not None, (general, specific, words)  # type: ignore[attr-defined]


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.sampled_from(_ELEMENTS), max_size=4),
    st.lists(st.sampled_from(_ITEMS), max_size=5),
)
def test_could_match_never_misses_a_constant_command_that_matches(
    elements: list[str], words: list[str]
) -> None:
    text = CLASSES + f"(defrule p (pattern (h {' '.join(elements)})) (into (GO)))"
    text += f"(defrule q (pattern (q)) (into (h {' '.join(words)})))"
    rs = load_ruleset(("t.vrl", text))
    template = rs.rule("q").into[0]
    items, _ = command_items("(h " + " ".join(words) + ")")
    if rs.rule("p").pattern.match(items, _WORLD) is not None:
        assert could_match(rs.rule("p").pattern, template, rs.classes)


BORE_RULE = (
    "(defrule reach (pattern (reach hole ?H)) (where (setq ?D [?H chamfer])) (into (MT 1 ?D)))\n"
)
BORE_LAYOUT = "(deflayout cell (part hole red (position 0 300 0) (size 60 60 30) (chamfer 2)))\n"


def test_a_layout_attribute_answers_a_message(tmp_path: Path) -> None:
    rules = tmp_path / "bore.vrl"
    rules.write_text(BORE_RULE)
    alone = check_files([rules], base=True)
    assert [(f.code, f.location().rsplit("/", 1)[-1]) for f in alone.findings] == [
        ("check/unknown-message", "bore.vrl:1:62")
    ]
    assert alone.findings[0].message == "?H is a hole, which does not answer 'chamfer'"
    assert alone.findings[0].hint == (
        "define the method (or a slot) in class hole; if a layout attribute answers it, "
        "name the layout with --world"
    )
    world = tmp_path / "cell.vrl"
    world.write_text(BORE_LAYOUT)
    assert check_files([rules], base=True, worlds=[world]).findings == ()
    together = tmp_path / "both.vrl"
    together.write_text(BORE_RULE + BORE_LAYOUT)  # a deflayout in the checked file counts
    assert check_files([together], base=True).findings == ()
    # Through the command line, repeatable, and a broken layout is reported, not raised.
    ok = vrteach("check", "--base", "--world", str(world), str(rules))
    assert (ok.returncode, ok.stdout) == (0, "no problems in 1 file\n")
    broken = tmp_path / "broken.vrl"
    broken.write_text("(deflayout cell (part hole red (position 0 300)))\n")
    bad = vrteach("check", "--base", "--world", str(broken), str(rules))
    assert bad.returncode == 1
    assert f"{broken}:1:" in bad.stdout


# --- what always fails, seen before anything runs -------------------------------------------

ALWAYS_FAILS = """\
(defrule a (pattern (a part ?A ?R ?n))
  (where (setq ?X (- m 1) ?Y (nth ?R e) ?Z (nth ?R [?A position-get] 1))
         (setq ?W [(sin 90) top] ?V [?A (+ 1 2)] ?U (- n 1) ?T (let ((m 2)) (- m 1))))
  (into (SP [EB top]) (GC))
  (mode (fx --0 10)))
"""


def test_what_always_fails_is_reported_where_it_is() -> None:
    report = check_sources([*shipped_sources(BASE_RULESETS), ("f.vrl", ALWAYS_FAILS)])
    assert [(f.code, f.location(), f.message) for f in report.findings] == [
        (
            "check/constant-error",
            "f.vrl:2:22",
            "this always fails: '-': argument 1 must be a number, not a symbol (m)",
        ),
        (
            "check/constant-error",
            "f.vrl:2:38",
            "this always fails: 'nth': argument 2 must be an integer, not a symbol (e)",
        ),
        ("check/function-arity", "f.vrl:2:44", "'nth' takes 2 arguments, got 3"),
        (
            "check/constant-error",
            "f.vrl:3:20",
            "this always fails: a float (1.0) does not understand 'top': it answers no messages",
        ),
        (
            "check/constant-error",
            "f.vrl:3:41",
            "this always fails: the message of a send must be a symbol, not a list ((+ 1 2))",
        ),
        (
            "check/constant-error",
            "f.vrl:4:14",
            "this always fails: a symbol (EB) does not understand 'top': it answers no messages",
        ),
        (
            "check/constant-error",
            "f.vrl:5:13",
            "this always fails: a bound of the fx mode range is a symbol (--0), not a finite "
            "number",
        ),
    ]  # n is the pattern's ?n, m in the let is bound: neither is reported
    engine = Engine(load_ruleset(*shipped_sources(BASE_RULESETS), ("f.vrl", ALWAYS_FAILS)))
    world = World.from_layout(read_layouts(CELL)[0], engine.ruleset)
    with pytest.raises(UserError) as info:
        engine.expand(["(a peg green (1 2) 3)"], world)
    assert str(info.value) == "f.vrl:2:22: '-': argument 1 must be a number, not a symbol (m)"


def test_a_part_is_one_element_and_no_word() -> None:
    text = (
        "(defrule pick (pattern (pick part ?A))\n"
        "  (into (grasp ?A) (place ?A red at 3) (place peg (1 2) at 3)))\n"
        "(defrule grasp (pattern (grasp pA)) (into (GC)))\n"
        "(defrule place (pattern (place part ?B at ?P)) (into (GO)))\n"
    )
    report = check_sources([*shipped_sources(BASE_RULESETS), ("f.vrl", text)])
    assert [(f.code, f.location(), f.message) for f in report.findings] == [
        ("check/no-matching-rule", "f.vrl:2:9", "no rule for 'grasp' can match this command"),
        ("check/no-matching-rule", "f.vrl:2:20", "no rule for 'place' can match this command"),
        ("check/no-matching-rule", "f.vrl:2:40", "no rule for 'place' can match this command"),
    ]
    # A variable assigned again in where may be anything: a word, a kind and colour; but a
    # list is never the colour of a part.
    again = text.replace("(into (grasp ?A)", "(where (setq ?A 1)) (into (grasp ?A)")
    report = check_sources([*shipped_sources(BASE_RULESETS), ("f.vrl", again)])
    assert [(f.code, f.location()) for f in report.findings] == [
        ("check/no-matching-rule", "f.vrl:2:60")
    ]


def test_a_primitives_first_arguments_are_checked_when_the_rest_is_open() -> None:
    text = "(defrule r (pattern (r part ?A)) (into (MS (round 1 2) [?A approach-pose])))"
    report = check_sources([*shipped_sources(BASE_RULESETS), ("f.vrl", text)])
    assert [(f.code, f.location(), f.message) for f in report.findings] == [
        (
            "check/primitive-args",
            "f.vrl:1:40",
            "MS argument x must be a number, not a symbol (round)",
        )
    ]


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.sampled_from(_ELEMENTS), max_size=4),
    st.lists(st.sampled_from([*_ITEMS, "?A", "?A"]), max_size=5),
    st.sampled_from([("part", "pole green"), ("pole", "pole green"), ("ring", "ring blue")]),
)
def test_could_match_never_misses_a_command_with_a_part_in_it(
    elements: list[str], words: list[str], bound: tuple[str, str]
) -> None:
    cls, name = bound
    text = CLASSES + f"(defrule p (pattern (h {' '.join(elements)})) (into (GO)))"
    text += f"(defrule q (pattern (q {cls} ?A)) (into (h {' '.join(words)})))"
    rs = load_ruleset(("t.vrl", text))
    template = rs.rule("q").into[0]
    kind, colour = name.split()
    items = template.instantiate({"A": _WORLD.part(kind, colour)}, Evaluator(), "q")
    if rs.rule("p").pattern.match(items, _WORLD) is not None:
        assert could_match(rs.rule("p").pattern, template, rs.classes, {"A": cls})
        findings = check_sources([("t.vrl", text)]).findings
        assert "check/no-matching-rule" not in {f.code for f in findings}


_LEAVES = ["1", "2.5", '"s"', "n", "e", "?x", "pi", "nil", "true", "(list 1 2)"]
_SHAPES = ["(+ {0} {1})", "(- {0})", "(nth {0} {1})", "(max {0} {1} {2})", "(list {0} {1})"]
# No if, and, or: what check says always fails, fails whenever it is evaluated, and a branch
# not taken is not (check still reports it: a mistake either way).
_SHAPES += ["[{0} top]", "(sqrt {0} {1})", "(let ((n {0})) (- n {1}))", "(progn {0} {1})"]


@st.composite
def _where_expression(draw: st.DrawFn, depth: int = 2) -> str:
    if depth == 0 or draw(st.integers(0, 2)) == 0:
        return draw(st.sampled_from(_LEAVES))
    shape = draw(st.sampled_from(_SHAPES))
    return shape.format(*(draw(_where_expression(depth - 1)) for _ in range(3)))


@settings(max_examples=60, deadline=None)
@given(_where_expression())
def test_what_check_says_always_fails_does_fail_for_every_command(expression: str) -> None:
    text = f"(defrule r (pattern (r ?x)) (where (setq ?y {expression})) (into (GO)))"
    sources = [*shipped_sources(BASE_RULESETS), ("f.vrl", text)]
    report = check_sources(sources)
    codes = {f.code for f in report.errors}
    if not codes & {"check/constant-error", "check/function-arity"}:
        return
    engine = Engine(load_ruleset(*sources))
    for command in ("(r 1)", "(r 2.5)", "(r (1 2))", "(r peg)", '(r "s")'):
        world = World.from_layout(read_layouts(CELL)[0], engine.ruleset)
        with pytest.raises(UserError):
            engine.expand([command], world)
