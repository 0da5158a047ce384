"""The checker on many rules: the pair index finds what testing every pair finds, in linear work."""

from __future__ import annotations

import random
import re
from collections.abc import Iterator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.ruleset_gen import family, ruleset_text
from vrteach.lang.errors import UserError
from vrteach.lang.forms import Form
from vrteach.lang.reader import read
from vrteach.rules import BASE_RULESETS, check, load_ruleset, shipped_sources
from vrteach.rules.check import (
    _enclosing,
    _overlaps,
    _shadowed,
    _unconditional,
    check_sources,
    compile_collecting,
)
from vrteach.rules.check_report import Finding
from vrteach.rules.check_subsume import subsumes
from vrteach.rules.compiler import Ruleset, compile_forms

CLASSES = """
(defclass part (object))
(defclass peg (part))
(defclass ring (part))
(defclass thin (ring))
(defclass hole (object))
"""


def every_pair(rs: Ruleset, tests: list[int]) -> Iterator[Finding]:
    """The checker's shadowing test before the index: each rule against every earlier one."""
    for head in sorted(rs.index):
        rules = rs.index[head]
        for k, later in enumerate(rules):
            for earlier in rules[:k]:
                tests[0] += 1
                if _unconditional(earlier) and subsumes(earlier.pattern, later.pattern, rs.classes):
                    yield from _shadowed_alone(rs, later, earlier)
                    break
            else:
                tests[0] += k
                yield from _overlaps(rules[:k], later, rs.classes)


def _shadowed_alone(rs: Ruleset, later: object, earlier: object) -> Iterator[Finding]:
    # The finding's text is the index's own: build a two-rule head and take its finding.
    mini = Ruleset([earlier, later], rs.primitives, rs.classes)  # type: ignore[list-item]
    yield from (f for f in _shadowed(mini) if f.code == "check/shadowed-rule")


ELEMENT = st.sampled_from(
    [
        "on",
        "to",
        "12",
        "2.5",
        "?X",
        "?Y",
        "?X",
        "$?R",
        "$?S",
        "part ?A",
        "peg ?A",
        "ring ?B",
        "thin ?B",
        "hole ?C",
        "ring ?A",
        "(on ?Y)",
        "(to $?T)",
    ]
)
GUARD = st.sampled_from(["", "(where (setq ?Q 1))", "(where (> 2 1))"])
RULE = st.tuples(st.sampled_from(["h", "h", "g"]), st.lists(ELEMENT, min_size=0, max_size=4), GUARD)


def _text(rules: list[tuple[str, list[str], str]]) -> str:
    out = [CLASSES]
    for n, (head, elements, guard) in enumerate(rules):
        pattern = " ".join([head, *elements])
        out.append(f"(defrule r{n} (pattern ({pattern})) {guard} (into))\n")
    return "".join(out)


@settings(max_examples=200, deadline=None)
@given(st.lists(RULE, min_size=1, max_size=14))
def test_index_finds_the_same_shadowed_and_overlapping_rules(
    rules: list[tuple[str, list[str], str]],
) -> None:
    rs = load_ruleset(("gen.vrl", _text(rules)))
    fast: list[int] = [0]
    slow: list[int] = [0]
    assert list(_shadowed(rs, fast)) == list(every_pair(rs, slow))
    assert fast[0] <= slow[0]


def test_planted_shadowing_and_overlap_are_found_through_the_index() -> None:
    text = CLASSES + (
        "(defrule a (pattern (h ring ?A on ?X)) (into))\n"
        "(defrule b (pattern (h thin ?A on ?Y)) (where (> 2 1)) (into))\n"
        "(defrule c (pattern (h ring ?B on ?Z)) (into))\n"
        "(defrule d (pattern (h ?X 12)) (into))\n"
        "(defrule e (pattern (h on ?Y)) (into))\n"
        "(defrule f (pattern (h peg ?A $?R)) (into))\n"
        "(defrule g (pattern (h part ?A $?S)) (into))\n"
        "(defrule k (pattern (h peg ?B $?T)) (into))\n"
    )
    rs = load_ruleset(("planted.vrl", text))
    found = [(f.code, f.message) for f in _shadowed(rs)]
    assert found == [
        (
            "check/shadowed-rule",
            "rule c can never be chosen: rule a is tried first and matches every command it "
            "matches",
        ),
        (
            "check/overlapping-rules",
            "rules d and e are equally specific and can both match the same command; d wins "
            "because it comes first",
        ),
        (
            "check/shadowed-rule",
            "rule k can never be chosen: rule f is tried first and matches every command it "
            "matches",
        ),
    ]
    assert found == [(f.code, f.message) for f in every_pair(rs, [0])]


def _pair_tests(families: int) -> tuple[int, int]:
    rng = random.Random(19)
    body = "".join(family(rng, n) for n in range(families))
    rs = load_ruleset(*shipped_sources(BASE_RULESETS), ("gen.vrl", body))
    tests = [0]
    assert list(_shadowed(rs, tests)) == []
    return tests[0], len(rs)


def test_pair_tests_grow_linearly_with_the_rules() -> None:
    small, small_rules = _pair_tests(25)
    large, large_rules = _pair_tests(100)
    # Four times the rules: at most about four times the pair tests (all pairs: sixteen).
    assert large_rules > 3.5 * small_rules
    assert large <= 1.2 * small * large_rules / small_rules
    slow = [0]
    rs = load_ruleset(*shipped_sources(BASE_RULESETS), ("gen.vrl", ruleset_text(20_000)))
    list(every_pair(rs, slow))
    tests = [0]
    list(_shadowed(rs, tests))
    assert tests[0] * 10 < slow[0]


def test_generated_ruleset_checks_clean_with_the_base() -> None:
    inputs = [(name, text) for name, text in shipped_sources(BASE_RULESETS)]
    report = check_sources([*inputs, ("gen.vrl", ruleset_text(40_000, seed=3))])
    assert report.findings == ()


def collecting_by_recompiling(forms: list[Form]) -> tuple[Ruleset | None, list[Finding]]:
    """The checker's compile before the one-pass skip: compile all again after each error."""
    remaining = list(forms)
    findings: list[Finding] = []
    while True:
        try:
            return compile_forms(remaining), findings
        except UserError as exc:
            findings.append(Finding.from_error(exc))
            findings += [Finding.from_error(r) for r in exc.related]
            culprit = _enclosing(remaining, exc.span)
            if culprit is None:
                return None, findings
            remaining = [f for f in remaining if f is not culprit]


PIECES = st.sampled_from(
    [
        "(defrule ok{n} (pattern (go{n} part ?A)) (into (GO)))",
        "(defrule ok{n} (pattern (go{n} part ?A)) (where (> 1 0)) (into (GO) (go0 ?A)))",
        "(defrule badmode{n} (pattern (m{n} ?A)) (into (GO)) (mode (qq 1 2)))",
        "(defrule badeffect{n} (pattern (e{n} part ?A)) (into (GO)) (effect (fly ?A)))",
        "(defrule prim{n} (pattern (GO ?A)) (into))",
        "(defrule twice (pattern (t{n} ?A)) (into (GO)))",
        "(defrule nopattern{n} (into (GO)))",
        "(defclass c{n} (part))",
        "(defclass d{n} (nosuchclass))",
        "(defprimitive GO)",
        "(defrule r{n} (replaces ok1) (pattern (go1 part ?A)) (into (GC)))",
    ]
)


@settings(max_examples=100, deadline=None)
@given(st.lists(PIECES, min_size=1, max_size=12))
def test_one_pass_compile_collects_what_recompiling_collects(pieces: list[str]) -> None:
    text = "(defclass part (object)) (defprimitive GO) (defprimitive GC)\n" + "\n".join(
        piece.format(n=n) for n, piece in enumerate(pieces)
    )
    forms = read(text, "mixed.vrl")
    fast_rules, fast = compile_collecting(forms)
    slow_rules, slow = collecting_by_recompiling(forms)
    assert fast == slow
    assert (fast_rules is None) == (slow_rules is None)
    if fast_rules is not None and slow_rules is not None:
        assert [(r.name, r.index) for r in fast_rules.rules] == [
            (r.name, r.index) for r in slow_rules.rules
        ]


def _planted(text: str) -> str:
    # Every ninth put "onn" instead of "on", every eleventh pick_up of a fixed other part:
    # commands that no rule can match, among many families' rules for the same verbs.
    count = [0, 0]

    def put(m: re.Match[str]) -> str:
        count[0] += 1
        return m.group(0).replace(" on ", " onn ") if count[0] % 9 == 0 else m.group(0)

    def pick(m: re.Match[str]) -> str:
        count[1] += 1
        return "(pick_up widget3 ?B)" if count[1] % 11 == 0 else m.group(0)

    return re.sub(r"\(pick_up \?A\)", pick, re.sub(r"\(put \?A on \?B\)", put, text))


def test_the_rule_index_finds_what_every_rule_finds(monkeypatch: pytest.MonkeyPatch) -> None:
    inputs = [*shipped_sources(BASE_RULESETS), ("gen.vrl", _planted(ruleset_text(120_000)))]
    indexed = [f.to_json() for f in check_sources(inputs).findings]
    assert len([f for f in indexed if f["code"] == "check/no-matching-rule"]) > 10
    monkeypatch.setattr(
        check._RuleIndex, "candidates", lambda self, t, parts: list(self._rs.rules_for(t.key))
    )
    assert [f.to_json() for f in check_sources(inputs).findings] == indexed


def test_commands_are_tried_against_linearly_many_rules(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = [0]
    real = check.could_match

    def counted(*args: object) -> bool:
        calls[0] += 1
        return real(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(check, "could_match", counted)
    work = []
    for size in (40_000, 160_000):
        calls[0] = 0
        check_sources([*shipped_sources(BASE_RULESETS), ("gen.vrl", ruleset_text(size))])
        work.append(calls[0])
    # Four times the families: about four times the tries (every rule of a verb: sixteen).
    assert work[1] <= 5 * work[0], work
