"""Fuzzing every stage in-process: mutated shipped rulesets, commands, expressions and REPL
entries end in an answer or a clean error, never a traceback or a hang (the long run is
``benchmarks/bench_fuzz.py``)."""

from __future__ import annotations

import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchmarks.fuzzer import HOSTILE, STAGES, Fuzzer, mutate

_SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("seed", [1, 2])
def test_mutated_inputs_end_in_answers_or_clean_errors(seed: int) -> None:
    outcomes = Fuzzer(seed).tries(150)
    assert outcomes.tries == 150
    assert outcomes.bad == []
    assert set(outcomes.counts) <= {"ok", "error"}
    # Both kinds of ending are reached: the mutations are neither all harmless nor all fatal.
    assert outcomes.counts["ok"] > 0 and outcomes.counts["error"] > 0


def test_mutation_is_seeded() -> None:
    text = "(defrule a (pattern (f ?X)) (into (GO)))"
    assert mutate(text, random.Random(7)) == mutate(text, random.Random(7))


@_SETTINGS
@given(
    st.sampled_from(STAGES),
    st.lists(st.sampled_from(HOSTILE) | st.text(max_size=12), min_size=1, max_size=6),
)
def test_hostile_pieces_in_any_stage(stage: str, pieces: list[str]) -> None:
    fuzzer = Fuzzer(0)
    text = "(defrule r (pattern (f $?X)) (into (GO)) (where " + " ".join(pieces) + "))"
    if stage in ("eval", "repl"):
        text = " ".join(pieces)
    assert fuzzer.run(stage, text) in ("ok", "error"), fuzzer.outcomes.bad
