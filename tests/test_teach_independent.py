"""Recognition of recordings the project's own operator did not make (tests/indep_glove.py).

A bounded sample — the four paper cases and a random pick-and-place sequence per seed, at
the four glove rates, slow and fast operators — recognised by the default recogniser and
automaton, compared with what the independent operator really did, open loop (no display:
the tracker's drift is an error) and with visual feedback (the VR workspace: the operator
steers the tracked hand; the truth is where the virtual scene had the part). The benchmark
(``benchmarks/bench_teach.py``, "independent generator" rows) runs more seeds, held out
from the ones these tests and the fixes were made on.
"""

from __future__ import annotations

import dataclasses
import json
import math

import indep_glove as g
import numpy as np
import pytest

from vrteach.lang.forms import List
from vrteach.lang.printer import to_text
from vrteach.teach.commands import parse_command, same_commands
from vrteach.teach.session import CASES, load_case, recognise
from vrteach.world.layout import Layout

SEEDS = range(6)


def _tasks(seed: int) -> list[tuple[str, Layout, list[List]]]:
    out = [(n, load_case(n).layout, list(load_case(n).script.commands)) for n in CASES]
    layout, script = g.random_task(seed)
    return [*out, ("random", layout, script)]


def _run(base: g.Conditions) -> tuple[list[tuple[str, int]], list[tuple[str, int]], float]:
    """(demonstrations with wrong commands, ones with a table position beyond the
    benchmark's tolerance, the largest table position error in mm)."""
    wrong, off, worst = [], [], 0.0
    for seed in SEEDS:
        cond = g.varied(base, seed)
        for name, layout, script in _tasks(seed):
            rec = g.record(layout, script, seed, cond)
            result = recognise(rec.stream, layout)
            if not same_commands(result.commands, rec.truth, 1e9):
                wrong.append((name, seed))
                continue
            if not same_commands(result.commands, rec.truth, 2.0 + 1.5 * cond.tracker_mm):
                off.append((name, seed))
            for a, b in zip(result.commands, rec.truth, strict=True):
                ca, cb = parse_command(a), parse_command(b)
                if ca.xy is not None and cb.xy is not None:
                    worst = max(worst, math.hypot(ca.xy[0] - cb.xy[0], ca.xy[1] - cb.xy[1]))
    return wrong, off, worst


def test_realistic_independent_recordings_are_recognised_exactly() -> None:
    # Tracker 1.2 mm (half of its variance slow drift), fingers 2.5°, calibration 2°,
    # re-grips, dropped runs, jitter, fidgeting; 30, 60, 90 and 120 Hz; ×0.6 to ×1.8.
    wrong, off, worst = _run(g.REALISTIC)
    assert (wrong, off) == ([], [])
    assert worst <= 3.8


def test_hard_independent_recordings_give_the_right_commands() -> None:
    # Tracker 2 mm, fingers 4°: every demonstration's commands are right; in one random
    # sequence a block's third move is 6.3 mm off (each move's position is estimated from
    # where the last one left it: three estimates add up; 30 Hz, a fast operator).
    wrong, off, worst = _run(g.HARD)
    assert wrong == []
    assert off == [("random", 4)]
    assert 5.0 < worst < 6.5


def test_with_visual_feedback_independent_recordings_are_recognised_exactly() -> None:
    # The VR workspace: the operator steers the tracked hand, so the drift is (largely)
    # cancelled and the truth is where the virtual scene had the part.
    wrong, off, worst = _run(dataclasses.replace(g.REALISTIC, feedback="visual"))
    assert (wrong, off) == ([], [])
    assert worst <= 2.7


def test_with_visual_feedback_the_hard_end_misses_only_in_the_tail() -> None:
    # One bridge at 30 Hz, a fast operator: three samples a pose, tremor not averaged out;
    # 5.1 mm against the 5 mm of the exact tolerance.
    wrong, off, worst = _run(dataclasses.replace(g.HARD, feedback="visual"))
    assert (wrong, off) == ([], [("bridge", 4)])
    assert 5.0 < worst < 5.2


def test_the_visual_loop_cancels_drift_and_moves_only_table_truths() -> None:
    case = load_case("bridge")
    cond = g.varied(g.HARD, 2)
    blind = g.record(case.layout, case.script.commands, 2, cond)
    seen = g.record(
        case.layout, case.script.commands, 2, dataclasses.replace(cond, feedback="visual")
    )
    # Paired: the same samples at the same times; the slow error shrinks to the loop's lag.
    assert np.array_equal(blind.stream.t, seen.stream.t)
    assert float(np.std(seen.slow)) < 0.8 * float(np.std(blind.slow))
    for a, b in zip(blind.truth, seen.truth, strict=True):
        ca, cb = parse_command(a), parse_command(b)
        assert (ca.relation, ca.part, ca.targets) == (cb.relation, cb.part, cb.targets)
        if ca.xy is not None and cb.xy is not None:
            assert math.dist(ca.xy, cb.xy) < 4.0
    with pytest.raises(ValueError, match="feedback must be one of"):
        g.record(case.layout, case.script.commands, 2, dataclasses.replace(cond, feedback="x"))


def test_the_generator_is_deterministic_and_writes_the_documented_format() -> None:
    case = load_case("bridge")
    cond = g.varied(g.HARD, 3)
    one = g.record(case.layout, case.script.commands, 3, cond)
    two = g.record(case.layout, case.script.commands, 3, cond)
    assert one.text == two.text
    lines = one.text.splitlines()
    header = json.loads(lines[0])
    assert header["format"] == "vrteach-glove/1" and header["rate_hz"] == cond.rate_hz
    assert set(header["calibration"]) == {"open", "closed"}
    sample = json.loads(lines[1])
    assert set(sample) == {"t", "pos", "rot", "fingers"} and len(sample["fingers"]) == 10
    t = one.stream.t
    assert float(np.diff(t).max()) <= 0.45  # dropped runs, never a stream gap (0.5 s)
    assert float(np.diff(t).max()) > 3.0 / cond.rate_hz  # but there are some
    assert one.regrasps > 0
    # Only table positions differ from the script: where the parts were really let go.
    assert [to_text(c) for c in one.truth if "TABLE" not in to_text(c)] == [
        to_text(c) for c in case.script.commands if "TABLE" not in to_text(c)
    ]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_tasks_are_feasible_scripts(seed: int) -> None:
    layout, script = g.random_task(seed)
    assert script and [to_text(c).split()[0] for c in script[::2]] == ["(pick_up"] * (
        len(script) // 2
    )
    rec = g.record(layout, script, seed, g.Conditions(tracker_mm=0.3, fingers_deg=1.0))
    assert same_commands(recognise(rec.stream, layout).commands, rec.truth, 2.0)
