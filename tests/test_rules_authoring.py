"""What rule authors reach for: mode ranges from expressions, every problem of a rule at once."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.lang.errors import UserError
from vrteach.rules import BASE_RULESETS, Engine, load_ruleset, shipped_sources
from vrteach.rules.check import check_sources
from vrteach.rules.program import Mode
from vrteach.world.layout import read_layouts
from vrteach.world.state import World

PRESS = """\
(defrule press
  (pattern (press part ?A ?Lim))
  (where (setq ?P [?A approach-pose]))
  (into (MP ?P) (GO))
  (mode (fz (- ?Lim) ?Lim) (tz -1 1)))
(defrule press_twice
  (pattern (press_twice part ?A ?Lim))
  (into (press ?A ?Lim) (GC))
  (mode (fx ?Lim (* 2 ?Lim))))
"""
CELL = "(deflayout cell (part peg green (position 100 250 0) (size 20 20 60)))"


def _setup(text: str = PRESS) -> tuple[Engine, World]:
    rules = load_ruleset(*shipped_sources(BASE_RULESETS), ("press.vrl", text))
    return Engine(rules), World.from_layout(read_layouts(CELL)[0], rules)


def _error(command: str, text: str = PRESS) -> UserError:
    engine, world = _setup(text)
    with pytest.raises(UserError) as info:
        engine.expand([command], world)
    return info.value


def test_a_mode_from_expressions_is_evaluated_with_each_firings_bindings() -> None:
    engine, world = _setup()
    expansion = engine.expand(["(press peg green 7)", "(press_twice peg green 3)"], world)
    assert expansion.program.to_text().splitlines()[1:] == [
        "MP 100.0,250.0,98.0,-90.0,21.8  @mode fz=-7.0..7.0 tz=-1.0..1.0",
        "GO  @mode fz=-7.0..7.0 tz=-1.0..1.0",
        "MP 100.0,250.0,98.0,-90.0,21.8  @mode fz=-3.0..3.0 tz=-1.0..1.0",
        "GO  @mode fz=-3.0..3.0 tz=-1.0..1.0",
        "GC  @mode fx=3.0..6.0",
    ]
    # The evaluated mode is not a binding of the derivation.
    assert list(expansion.derivations[0].bindings) == ["A", "Lim", "P"]
    assert [p.mode.rule for p in expansion.program.primitives if p.mode] == ["press"] * 4 + [
        "press_twice"
    ]


def test_a_mode_of_numbers_is_compiled_once() -> None:
    engine, _ = _setup(PRESS + "(defrule c (pattern (c)) (into (GO)) (mode (fz -1 1.5)))")
    rule = engine.ruleset.rule("c")
    assert rule.mode_expr is None and rule.mode == Mode.of({"fz": (-1.0, 1.5)}, rule="c")
    assert engine.ruleset.rule("press").mode_expr is not None


def test_a_bound_of_the_wrong_type_is_an_error_at_the_expression() -> None:
    exc = _error("(press peg green x)")
    assert exc.code == "eval/type"
    assert exc.render() == (
        "press.vrl:5:16: '-': argument 1 must be a number, not a symbol (x)\n"
        "      (mode (fz (- ?Lim) ?Lim) (tz -1 1)))\n"
        "                   ^~~~\n"
        "  in (- ?Lim) at press.vrl:5:13\n"
        "  in the mode clause of rule press at press.vrl:5:3\n"
        "  in matching (press peg green x) at <command>:1:1\n"
        "hint: write (- number number…)"
    )


def test_a_bound_that_is_no_number_names_the_axis_and_the_value() -> None:
    exc = _error('(press_twice peg green "s")')
    assert exc.code == "rule/mode"
    assert str(exc) == (
        'press.vrl:9:13: rule press_twice: a bound of the fx mode range is a string ("s"), '
        "not a finite number"
    )
    assert [d for d, _ in exc.context] == [
        "the mode clause of rule press_twice",
        'matching (press_twice peg green "s")',
    ]


def test_low_above_high_at_firing_is_an_error_at_the_range() -> None:
    exc = _error("(press_twice peg green -3)")
    assert exc.code == "rule/mode"
    assert str(exc) == "press.vrl:9:9: rule press_twice: mode range for fx has low -3.0 > high -6.0"
    assert [d for d, _ in exc.context] == [
        "the mode clause of rule press_twice",
        "matching (press_twice peg green -3)",
    ]


def test_an_error_in_a_childs_mode_names_the_parent_expansion() -> None:
    exc = _error("(press_twice peg green 0.5)", PRESS.replace("(tz -1 1)", "(tz 1 (- ?Lim))"))
    assert exc.code == "rule/mode"
    assert [d for d, _ in exc.context] == [
        "the mode clause of rule press",
        "matching (press peg green 0.5)",
        "expanding (press_twice peg green 0.5) by rule press_twice",
    ]


def test_every_problem_of_a_rule_is_reported() -> None:
    text = "(defrule r (pattern (p ?A)) (into (x ?A)) (mode (fz 1)) (effect (zap ?A)))"
    with pytest.raises(UserError) as info:
        load_ruleset(("r.vrl", text))
    exc = info.value
    assert str(exc) == (
        "r.vrl:1:49: rule r: a mode range is (axis low high), e.g. (fz -20 2) or (fz (- ?Lim) ?Lim)"
    )
    assert [str(r) for r in exc.related] == ["r.vrl:1:66: rule r: unknown effect 'zap'"]
    assert exc.render().count("\nr.vrl:1:") == 1 and "unknown effect 'zap'" in exc.render()
    assert [r["message"] for r in exc.to_json()["related"]] == ["rule r: unknown effect 'zap'"]  # type: ignore[index]
    report = check_sources([("r.vrl", text)])
    assert [(f.code, f.location()) for f in report.findings] == [
        ("rule/syntax", "r.vrl:1:49"),
        ("rule/syntax", "r.vrl:1:66"),
    ]


def test_every_bad_range_of_a_mode_is_reported() -> None:
    text = "(defrule r (pattern (p)) (into) (mode (fz 1) (qq 1 2) (tz 2 1) (fx () 1)))"
    with pytest.raises(UserError) as info:
        load_ruleset(("r.vrl", text))
    assert [str(e) for e in (info.value, *info.value.related)] == [
        "r.vrl:1:39: rule r: a mode range is (axis low high), e.g. (fz -20 2) or "
        "(fz (- ?Lim) ?Lim)",
        "r.vrl:1:47: rule r: unknown force-torque axis 'qq'",
        "r.vrl:1:68: rule r: an empty list is not a mode bound",
        "r.vrl:1:55: rule r: mode range for tz has low > high",
    ]


def test_structural_problems_are_collected_too() -> None:
    text = "(defrule r (patern (p)) (into (x)) (into (y)) (mode (qq 1 2)))"
    with pytest.raises(UserError) as info:
        load_ruleset(("r.vrl", text))
    assert [str(e) for e in (info.value, *info.value.related)] == [
        "r.vrl:1:13: rule r: unknown clause 'patern'",
        "r.vrl:1:36: rule r: more than one 'into' clause",
        "r.vrl:1:1: rule r has no pattern clause",
        "r.vrl:1:54: rule r: unknown force-torque axis 'qq'",
    ]


def test_constant_bounds_are_computed_when_the_rule_is_compiled() -> None:
    text = (
        "(defun half (x) (/ x 2))\n"
        "(defrule c (pattern (c ?L)) (into (GO)) (mode (fz (- 5) (half 9)) (tz (- ?L) ?L)))\n"
        "(defrule d (pattern (d)) (into (GO)) (mode (fz (- 5) 2)))"
    )
    engine, world = _setup(text)
    assert engine.ruleset.rule("d").mode == Mode.of({"fz": (-5.0, 2.0)}, rule="d")
    assert engine.ruleset.rule("d").mode_expr is None  # nothing left to do at firing
    program = engine.expand(["(c 2)"], world).program
    assert program.to_text().splitlines()[1:] == ["GO  @mode fz=-5.0..4.5 tz=-2.0..2.0"]


@pytest.mark.parametrize(
    ("mode", "code", "lines"),
    [
        (
            '(fz (- 1 "a") 2)',
            "eval/type",
            [
                "r.vrl:1:56: '-': argument 2 must be a number, not a string (\"a\")",
                '    (defrule r (pattern (r ?F)) (into (GO)) (mode (fz (- 1 "a") 2)))',
                "                                                           ^~~",
                '  in (- 1 "a") at r.vrl:1:51',
                "  in the fz mode range of rule r at r.vrl:1:47",
                "hint: write (- number number…)",
            ],
        ),
        (
            "(fz 1 (- 5))",
            "rule/mode",
            [
                "r.vrl:1:47: rule r: mode range for fz has low 1.0 > high -5.0",
                "    (defrule r (pattern (r ?F)) (into (GO)) (mode (fz 1 (- 5))))",
                "                                                  ^~~~~~~~~~~~",
                "hint: the first bound is the lower one",
            ],
        ),
        (
            "(fz ?F (list 1 2))",
            "rule/mode",
            [
                "r.vrl:1:54: rule r: a bound of the fz mode range is a list ((1 2)), not a "
                "finite number",
                "    (defrule r (pattern (r ?F)) (into (GO)) (mode (fz ?F (list 1 2))))",
                "                                                         ^~~~~~~~~~",
                "hint: a mode bound is a finite number of N (forces) or N·m (torques)",
            ],
        ),
    ],
)
def test_a_bad_constant_bound_is_an_error_at_compile_time_and_in_check(
    mode: str, code: str, lines: list[str]
) -> None:
    text = f"(defrule r (pattern (r ?F)) (into (GO)) (mode {mode}))"
    with pytest.raises(UserError) as info:
        load_ruleset(*shipped_sources(BASE_RULESETS), ("r.vrl", text))
    assert (info.value.code, info.value.render().splitlines()) == (code, lines)
    report = check_sources([*shipped_sources(BASE_RULESETS), ("r.vrl", text)])
    assert [(f.code, f.location()) for f in report.errors] == [(code, lines[0].split(": ")[0])]


def test_a_bound_too_costly_to_compute_now_is_left_to_the_firing() -> None:
    text = (
        "(defun spin (n) (if (<= n 0) 1 (+ (spin (- n 1)) (spin (- n 1)))))\n"
        "(defrule r (pattern (r)) (into (GO)) (mode (fz 0 (spin 30))))"
    )
    engine, world = _setup(text)
    assert engine.ruleset.rule("r").mode_expr is not None
    with pytest.raises(UserError) as info:
        engine.expand(["(r)"], world)
    assert info.value.code == "eval/too-many-steps"


def test_check_walks_mode_expressions() -> None:
    text = "(defrule s (pattern (q ?B)) (into (GO)) (mode (fz (foo ?B) ?C)))"
    report = check_sources([*shipped_sources(BASE_RULESETS[1:]), ("s.vrl", text)])
    assert [(f.code, f.location()) for f in report.findings] == [
        ("check/unknown-function", "s.vrl:1:52"),
        ("check/unbound-variable", "s.vrl:1:60"),
    ]


@settings(max_examples=40, deadline=None)
@given(
    st.floats(min_value=0, max_value=1e6, allow_nan=False),
    st.integers(min_value=-1000, max_value=1000),
)
def test_expression_bounds_equal_the_numbers_they_compute(lim: float, shift: int) -> None:
    text = "(defrule m (pattern (m ?L ?S)) (into (GO)) (mode (fz (- ?S ?L) (+ ?S ?L))))"
    engine, world = _setup(text)
    program = engine.expand([f"(m {lim!r} {shift})"], world).program
    assert program.primitives[0].mode == Mode.of({"fz": (shift - lim, shift + lim)})


# --- replacing shipped rules and extending shipped classes ----------------------------

SLOW_PICK = """\
(defrule pick_up "Take a part, slowly."
  (replaces)
  (pattern (pick_up part ?A))
  (into (SP 3) (approach ?A) (open_hand) (descend ?A) (grasp ?A) (retreat ?A))
  (effect (hold ?A)))
"""
OTHER = "(defrule wiggle (pattern (wiggle part ?A)) (into (approach ?A) (GO)))\n"
SHIPPED = shipped_sources()


def _pick_lines(*sources: tuple[str, str]) -> list[str]:
    rules = load_ruleset(*sources)
    world = World.from_layout(read_layouts(CELL)[0], rules)
    return Engine(rules).expand(["(pick_up peg green)"], world).lines()


def test_a_replacing_rule_takes_the_place_of_the_shipped_one() -> None:
    rules = load_ruleset(*SHIPPED, ("slow.vrl", SLOW_PICK))
    winner = rules.rule("pick_up")
    assert winner.location == "slow.vrl:1:1" and winner.replaces
    assert [r.name for r in rules.rules].count("pick_up") == 1
    (pair,) = rules.replaced
    assert (pair[0].location, pair[1].location) == ("slow.vrl:1:1", "assembly.vrl:15:1")
    # It sits where the replaced rule sat in file order.
    assert winner.index == [r.name for r in rules.rules].index("pick_up")
    assert _pick_lines(*SHIPPED, ("slow.vrl", SLOW_PICK))[0] == "SP 3"


@settings(max_examples=30, deadline=None)
@given(st.permutations([*SHIPPED, ("slow.vrl", SLOW_PICK), ("other.vrl", OTHER)]))
def test_the_order_of_the_files_never_decides_which_rule_wins(
    sources: list[tuple[str, str]],
) -> None:
    rules = load_ruleset(*sources)
    assert rules.rule("pick_up").location == "slow.vrl:1:1"
    assert [(a.location, b.location) for a, b in rules.replaced] == [
        ("slow.vrl:1:1", "assembly.vrl:15:1")
    ]


def _spans(exc: UserError) -> tuple[str, set[str]]:
    where = {s.location() for s in (exc.span, *(s for _, s in exc.context)) if s is not None}
    return exc.code, where


@settings(max_examples=30, deadline=None)
@given(
    st.permutations(
        [
            *SHIPPED,
            ("plain.vrl", SLOW_PICK.replace("  (replaces)\n", "")),
            ("other.vrl", OTHER),
        ]
    )
)
def test_an_undeclared_duplicate_is_the_same_error_in_any_order(
    sources: list[tuple[str, str]],
) -> None:
    with pytest.raises(UserError) as info:
        load_ruleset(*sources)
    assert _spans(info.value) == ("rule/duplicate", {"plain.vrl:1:1", "assembly.vrl:15:1"})
    assert info.value.hint == (
        "give each rule its own name, or add (replaces) to the rule that is to take the place "
        "of the other one (defrule pick_up (replaces) …)"
    )


def test_two_replacements_or_a_replacement_of_nothing_are_errors() -> None:
    with pytest.raises(UserError) as info:
        load_ruleset(*SHIPPED, ("a.vrl", SLOW_PICK), ("b.vrl", SLOW_PICK))
    assert str(info.value) == "b.vrl:1:1: rule pick_up is replaced twice"
    assert info.value.context == [("the other replacement", info.value.context[0][1])]
    assert info.value.context[0][1].location() == "a.vrl:1:1"  # type: ignore[union-attr]
    with pytest.raises(UserError) as info:
        load_ruleset(*shipped_sources(BASE_RULESETS), ("a.vrl", SLOW_PICK))
    assert info.value.code == "rule/replaces-nothing"
    assert str(info.value) == (
        "a.vrl:2:3: rule pick_up replaces no rule: no other rule is called pick_up"
    )
    assert info.value.hint == (
        "load the file of the rule it replaces first (e.g. vrteach check --base FILE loads the "
        "shipped rules), or remove (replaces)"
    )
    with pytest.raises(UserError) as info:
        load_ruleset(*SHIPPED, ("a.vrl", SLOW_PICK.replace("pick_up", "pick_upp", 1)))
    assert info.value.hint == "did you mean 'pick_up'?"
    with pytest.raises(UserError) as info:
        load_ruleset(*SHIPPED, ("a.vrl", SLOW_PICK.replace("(replaces)", "(replaces pick_up)")))
    assert str(info.value) == (
        "a.vrl:2:3: rule pick_up: (replaces) takes nothing: the rule replaced has this rule's name"
    )


def test_check_says_which_rule_wins_and_why() -> None:
    report = check_sources(
        [*((n, t) for n, t in SHIPPED), ("slow.vrl", SLOW_PICK)]  # every file reported
    )
    infos = [f for f in report.findings if f.code == "check/replaced-rule"]
    assert [f.render() for f in infos] == [
        "slow.vrl:2:3: info: rule pick_up here replaces the rule pick_up at assembly.vrl:15:1: "
        "it declares (replaces), whatever the order of the files [check/replaced-rule]\n"
        "      (replaces)\n"
        "      ^~~~~~~~~~\n"
        "  in the replaced rule at assembly.vrl:15:1\n"
        "  in rule pick_up at slow.vrl:1:1"
    ]
    assert report.exit_status == 0 and report.summary().endswith("1 note in 4 files")


EXTEND = """\
(extend-class part
  (method lift-height () (+ [self height] 10)))
(extend-class peg
  (slots (grasp-fraction 0.6) (wobble 2))
  (method grasp-offset () (vec 0 0 [self wobble])))
(defrule lift (pattern (lift part ?A)) (into (MP [?A grasp-pose]) (SP [?A lift-height])))
"""


def test_extend_class_adds_to_a_shipped_class_and_its_subclasses() -> None:
    rules = load_ruleset(*SHIPPED, ("ext.vrl", EXTEND.replace("(SP [?A lift-height])", "")))
    peg, ring = rules.classes["peg"], rules.classes["ring"]
    assert "lift-height" in peg.methods and "lift-height" in ring.methods  # inherited from part
    assert peg.slots["grasp-fraction"] == 0.6 and peg.slots["wobble"] == 2
    assert peg.own_methods["grasp-offset"].span.location() == "ext.vrl:5:3"  # type: ignore[union-attr]
    world = World.from_layout(read_layouts(CELL)[0], rules)
    (line,) = Engine(rules).expand(["(lift peg green)"], world).lines()
    assert line == "MP 100.0,250.0,2.0,-90.0,21.8"  # grasped 2 mm up: the new grasp-offset


def test_extend_class_redefinitions_are_noted_and_conflicts_are_errors() -> None:
    text = EXTEND.replace("(SP [?A lift-height])", "")
    report = check_sources([*SHIPPED, ("ext.vrl", text)])
    notes = [(f.code, f.location(), f.message) for f in report.infos]
    assert notes == [
        (
            "check/extended-class",
            "ext.vrl:4:10",
            "extend-class peg here replaces its slot grasp-fraction defined at parts.vrl:61:10",
        ),
    ]
    with pytest.raises(UserError) as info:
        load_ruleset(*SHIPPED, ("a.vrl", text), ("b.vrl", text.replace("(wobble 2)", "")))
    assert info.value.code == "part/duplicate-method"
    assert str(info.value) == (
        "b.vrl:2:3: extend-class part: method 'lift-height' is defined by two extensions"
    )
    with pytest.raises(UserError) as info:
        load_ruleset(*SHIPPED, ("a.vrl", "(extend-class pegg (slots (x 1)))"))
    assert (str(info.value), info.value.hint) == (
        "a.vrl:1:1: extend-class pegg: no class 'pegg' is defined",
        "did you mean 'peg'?",
    )


# --- one model for which files load: --with, --rules, --bare, check --base -------------

USES_SHIPPED = """\
(defrule pick_and_drop "Pick a part up and let it go where it is."
  (pattern (pick_and_drop part ?A))
  (into (pick_up ?A) (release)))
"""


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    from vrteach.cli.main import main

    status = main(list(args))
    out, err = capsys.readouterr()
    return status, out, err


def test_check_base_loads_the_shipped_task_rules(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mine = tmp_path / "mine.vrl"
    mine.write_text(USES_SHIPPED)
    assert _cli(capsys, "check", "--base", str(mine)) == (0, "no problems in 1 file\n", "")
    assert _cli(capsys, "check", "--with", str(mine)) == (0, "no problems in 1 file\n", "")
    status, out, _ = _cli(capsys, "check", "--rules", str(mine))  # as expand --rules loads it
    assert status == 1 and "nothing expands 'pick_up'" in out and out.endswith("1 file\n")
    status, out, err = _cli(
        capsys,
        "expand",
        "--with",
        str(mine),
        "--world",
        "peg-in-hole-task",
        "(pick_and_drop peg green)",
    )
    assert (status, err) == (0, "") and out.splitlines()[-1] == "GO"


def test_an_old_check_base_of_a_whole_replacement_is_told_what_to_do(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mine = tmp_path / "mine.vrl"
    mine.write_text("(defrule pick_up (pattern (pick_up part ?A)) (into (GC)))\n")
    status, out, _ = _cli(capsys, "check", "--base", str(mine))
    assert status == 1
    assert (
        out.splitlines()[0] == f"{mine}:1:1: error: rule pick_up is defined twice [rule/duplicate]"
    )
    assert out.splitlines()[4] == (
        "hint: give each rule its own name, or add (replaces) to the rule that is to take the "
        "place of the other one (defrule pick_up (replaces) …); a file meant to take the place "
        "of all of assembly.vrl is checked as expand loads it: vrteach check --rules FILE"
    )
    assert _cli(capsys, "check", "--rules", str(mine)) == (0, "no problems in 1 file\n", "")


def test_a_shipped_file_named_by_the_user_is_loaded_once(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # The old way to check the shipped task rules keeps working.
    assert _cli(capsys, "check", "--base", "assembly") == (0, "no problems in 1 file\n", "")
    status, out, _ = _cli(capsys, "expand", "--with", "assembly", "(GC)")
    assert (status, out.splitlines()[-1]) == (0, "GC")


def test_bare_and_with_contradict(capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = _cli(capsys, "expand", "--bare", "--with", "assembly", "(GO)")
    assert status != 0 and "--with adds to the shipped rules, which --bare leaves out" in err


# --- defun ---------------------------------------------------------------------------

FUNCTIONS = """\
(defun clamp (x low high) "x, kept within low..high." (min high (max low x)))
(defun fact (n) (if (<= n 1) 1 (* n (fact (- n 1)))))
(defun forever (?n) (forever (+ ?n 1)))
(extend-class peg (method safe-force () (clamp [self height] 5 20)))
(defrule press (pattern (press part ?A ?F))
  (where (setq ?L (clamp ?F 1 [?A safe-force]) ?S (clamp ?F 0 9)))
  (into (SP ?S))
  (mode (fz (- (clamp ?L 0 15)) ?L)))
(defrule fact (pattern (fact ?N)) (where (setq ?X (fact ?N))) (into (SP 1)))
(defrule forever (pattern (forever)) (where (forever 1)) (into (SP 1)))
"""


def _fn_setup() -> tuple[Engine, World]:
    rules = load_ruleset(*SHIPPED, ("fn.vrl", FUNCTIONS))
    return Engine(rules), World.from_layout(read_layouts(CELL)[0], rules)


def test_functions_are_called_from_where_methods_and_modes() -> None:
    engine, world = _fn_setup()
    assert engine.expand(["(press peg green 30)"], world).program.to_text().splitlines()[1:] == [
        "SP 9  @mode fz=-15.0..20.0"
    ]
    assert engine.expand(["(fact 10)"], world).derivations[0].bindings_text() == "?N=10 ?X=3628800"
    assert world.part("peg", "green").send("safe-force") == 20  # from Python too
    assert [f.name for f in engine.ruleset.functions] == ["clamp", "fact", "forever"]


def test_recursion_ends_in_a_clear_error_naming_the_function() -> None:
    engine, world = _fn_setup()
    with pytest.raises(UserError) as info:
        engine.expand(["(forever)"], world)
    assert info.value.code == "eval/too-deep"
    assert info.value.render() == (
        "fn.vrl:3:21: function forever: evaluation nested deeper than 200 levels "
        "(Limits.max_depth)\n"
        "    (defun forever (?n) (forever (+ ?n 1)))\n"
        "                        ^~~~~~~~~~~~~~~~~~\n"
        "  in (forever 1) at fn.vrl:10:45\n"
        "  in the where clause of rule forever at fn.vrl:10:38\n"
        "  in matching (forever) at <command>:1:1\n"
        "hint: a recursive function needs a case that answers without calling itself; does "
        "forever reach it? (deeper is allowed with Limits(max_depth=…))"
    )


def test_a_call_with_the_wrong_arity_fails_at_run_time_and_in_check() -> None:
    text = FUNCTIONS + "(defrule two (pattern (two)) (where (clamp 1 2)) (into))\n"
    engine, world = _setup(text)
    with pytest.raises(UserError) as info:
        engine.expand(["(two)"], world)
    assert (info.value.code, str(info.value)) == (
        "eval/arity",
        "press.vrl:11:37: 'clamp' takes 3 arguments, got 2",
    )
    report = check_sources(
        [*shipped_sources(BASE_RULESETS), ("f.vrl", text + "(defun g () (nope))")]
    )
    assert [(f.code, f.location(), f.message) for f in report.errors] == [
        ("check/function-arity", "f.vrl:11:37", "function clamp takes 3 arguments, not 2"),
        (
            "check/unknown-function",
            "f.vrl:12:14",
            "'nope' is not a special form, builtin or function",
        ),
    ]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("(defun)", "f.vrl:1:1: malformed defun"),
        ("(defun f)", "f.vrl:1:1: malformed defun"),
        ("(defun f (x))", "f.vrl:1:1: defun f has no body"),
        ("(defun f (1) 2)", "f.vrl:1:11: defun f: a parameter is a symbol or a ?variable"),
        ("(defun f (x x) 2)", "f.vrl:1:13: defun f: parameter 'x' appears twice"),
        (
            "(defun max (x) x)",
            "f.vrl:1:8: defun max: 'max' is a special form, builtin or constant of the language",
        ),
        ("(defun f () 1) (defun F () 2)", "f.vrl:1:16: function F is defined twice"),
    ],
)
def test_defun_errors(text: str, message: str) -> None:
    with pytest.raises(UserError) as info:
        load_ruleset(("f.vrl", text))
    assert str(info.value) == message


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=-50, max_value=50), st.integers(-50, 50), st.integers(-50, 50))
def test_a_function_answers_what_its_body_would(x: int, low: int, high: int) -> None:
    from vrteach.lang.evaluator import Environment, Evaluator
    from vrteach.lang.reader import read

    rules = load_ruleset(("f.vrl", FUNCTIONS.split("\n", 1)[0]))
    ev = Evaluator(registry=rules.classes.functions)
    (call,) = read(f"(clamp {x} {low} {high})")
    assert ev.eval(call, Environment()) == min(high, max(low, x))


def test_the_repl_loads_with_files_on_top_of_the_shipped_rules(tmp_path: Path) -> None:
    from vrteach.repl import Session

    mine = tmp_path / "mine.vrl"
    mine.write_text(USES_SHIPPED)
    session = Session.open(with_files=[mine])
    assert [name for name, _ in session.base] == ["parts.vrl", "movemaster.vrl", "assembly.vrl"]
    assert session.ruleset.rule("pick_and_drop").location == f"{mine}:1:1"
    assert session.ruleset.rule("pick_up").location == "assembly.vrl:15:1"
    with pytest.raises(UserError) as info:
        Session.open([mine], bare=True, with_files=[mine])
    assert info.value.code == "cli/bad-rules"


def test_a_function_call_in_into_is_evaluated_and_checked() -> None:
    text = FUNCTIONS + (
        "(defrule speed (pattern (speed ?F))"
        " (into (SP (clamp ?F 0 9)) (note (clamp 1 2 3) (1 2))))\n"
        "(defrule note (pattern (note ?A (?B ?C))) (into (SP ?A)))\n"
        "(defrule bad (pattern (bad)) (into (SP (clamp 1))))\n"
    )
    engine, world = _setup(text)
    assert engine.expand(["(speed 30)", "(speed -4)"], world).lines() == [
        "SP 9",
        "SP 2",
        "SP 0",
        "SP 2",
    ]
    with pytest.raises(UserError) as info:
        engine.expand(["(bad)"], world)
    assert (info.value.code, str(info.value)) == (
        "eval/arity",
        "press.vrl:13:40: 'clamp' takes 3 arguments, got 1",
    )
    report = check_sources([*shipped_sources(BASE_RULESETS), ("f.vrl", text)])
    assert [(f.code, f.location()) for f in report.errors] == [
        ("check/function-arity", "f.vrl:13:40")
    ]


def test_a_function_call_nested_in_a_data_list_of_into_is_checked_as_at_the_top() -> None:
    text = FUNCTIONS + (
        "(defun half (x) (/ x 2))\n"
        "(defrule tag (pattern (tag $?X)) (into (SP 2)))\n"
        '(defrule n1 (pattern (n1 ?F)) (into (tag (1 (clamp ?F 2)) ((half "a")) (nope ?F))))\n'
        "(defrule n2 (pattern (n2 ?F)) (into (tag (1 (clamp ?F 0 (half 8))))))\n"
    )
    engine, world = _setup(text)
    # The nested call runs when the rule fires (n2), and fails there (n1) …
    assert engine.expand(["(n2 30)"], world).derivations[0].children[0].command_text() == (
        "(tag (1 4.0))"
    )
    with pytest.raises(UserError) as info:
        engine.expand(["(n1 3)"], world)
    assert str(info.value) == "press.vrl:13:45: 'clamp' takes 3 arguments, got 2"
    # … and check sees both problems, where they are.
    report = check_sources([*shipped_sources(BASE_RULESETS), ("f.vrl", text)])
    assert [(f.code, f.location(), f.message) for f in report.errors] == [
        ("check/function-arity", "f.vrl:13:45", "function clamp takes 3 arguments, not 2"),
        (
            "check/constant-error",
            "f.vrl:13:60",
            "this always fails: '/': argument 1 must be a number, not a string (\"a\")",
        ),
    ]
    (constant,) = [f for f in report.errors if f.code == "check/constant-error"]
    assert constant.render().splitlines()[1:5] == [
        '    (defrule n1 (pattern (n1 ?F)) (into (tag (1 (clamp ?F 2)) ((half "a")) (nope ?F))))',
        "                                                               ^~~~~~~~~~",
        "  in the function body that fails at f.vrl:11:20",
        "  in rule n1 at f.vrl:13:1",
    ]


def test_a_slot_default_may_call_a_function() -> None:
    text = (
        "(defun twice (x) (* 2 x))\n"
        "(defclass widget (part) (slots (grip (twice 0.25)) (reach (twice (twice 3)))))\n"
    )
    rules = load_ruleset(*shipped_sources(BASE_RULESETS), ("w.vrl", text))
    assert rules.classes["widget"].own_slots == {"grip": 0.5, "reach": 12}
    with pytest.raises(UserError) as info:
        load_ruleset(("w.vrl", text + '(defclass bad (object) (slots (s (twice "a"))))'))
    assert info.value.render().splitlines() == [
        "w.vrl:1:23: '*': argument 2 must be a number, not a string (\"a\")",
        "    (defun twice (x) (* 2 x))",
        "                          ^",
        "  in (* 2 x) at w.vrl:1:18",
        '  in (twice "a") at w.vrl:3:34',
        "  in the default of slot 's' of bad at w.vrl:3:31",
        "hint: write (* number…)",
    ]
    with pytest.raises(UserError) as info:
        load_ruleset(("w.vrl", "(defun f (x) (f x))\n(defclass c (object) (slots (s (f 1))))"))
    assert (info.value.code, str(info.value).split(": ")[0]) == ("eval/too-deep", "w.vrl:1:14")


def test_methods_sent_from_python_know_the_rulesets_functions() -> None:
    from vrteach.lang.evaluator import Environment
    from vrteach.lang.reader import read
    from vrteach.world.parts import default_evaluator

    engine, world = _fn_setup()
    peg = world.part("peg", "green")
    assert peg.send("safe-force") == 20
    evaluator = default_evaluator(engine.ruleset.classes)
    assert evaluator.eval(read("(clamp 30 1 [?p safe-force])")[0], Environment({"p": peg})) == 20
    with pytest.raises(UserError) as info:
        default_evaluator().eval(read("(clamp 1 2 3)")[0], Environment())
    assert info.value.code == "eval/unknown-function"


@settings(max_examples=25, deadline=None)
@given(
    st.permutations(
        [
            *SHIPPED,
            ("ext.vrl", EXTEND),
            ("more.vrl", "(extend-class ring (slots (lip 1)))"),
            ("twice.vrl", "(extend-class peg (method grasp-offset () (vec 0 0 1)))"),
        ]
    )
)
def test_two_extensions_of_one_method_are_the_same_error_in_any_order(
    sources: list[tuple[str, str]],
) -> None:
    with pytest.raises(UserError) as info:
        load_ruleset(*sources)
    assert _spans(info.value) == ("part/duplicate-method", {"ext.vrl:5:3", "twice.vrl:1:19"})
