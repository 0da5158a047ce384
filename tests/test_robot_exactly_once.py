"""Exactly-once under every fault: a seeded sample of the fault matrix (tests/robot_matrix.py)
on both simulators, and the oracle's own checks. The whole matrix runs in ``make bench``
(benchmarks/bench_robot.py)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
import robot_matrix as m

SAMPLE = m.sample(36, seed=17)


@pytest.fixture(scope="module")
def folder() -> Iterator[Path]:
    """Journals in memory (they are fsynced)."""
    with m.scratch() as path:
        yield path


def test_the_sample_covers_every_fault_on_both_simulators() -> None:
    assert {(c.sim, c.fault) for c in SAMPLE} == {(s, f) for s in m.SIMULATORS for f in m.FAULTS}
    assert sorted(m.demo_programs()) == [
        "block-on-blocks",
        "bridge",
        "peg-in-hole",
        "rings-on-pole",
    ]


@pytest.mark.parametrize("case", SAMPLE, ids=str)
def test_exactly_once(case: m.Case, folder: Path) -> None:
    outcome = m.run_case(case, folder)
    assert outcome.problem is None, (str(case), outcome.notes)
    if case.fault in ("jog", "other-program") and "finished before the fault" not in outcome.notes:
        assert outcome.refusals >= (1 if case.fault == "other-program" else 0)


# --- the oracle can fail ------------------------------------------------------------------------


def _reference(name: str = "bridge") -> list[m.Event]:
    return m.reference("strict", name)[0]


def test_oracle_accepts_the_reference_and_a_resume_that_nests_back() -> None:
    program = m.demo_programs()["bridge"]
    ref = _reference()
    assert m.oracle(ref, ref, program) is None
    i = next(k for k, e in enumerate(ref) if e[0] == "hand" and k > 5)
    pose = next(e[1] for e in reversed(ref[:i]) if e[0] == "motion")
    resumed = [*ref[:i], ("power", None), ("nest", None), ("motion", pose), *ref[i:]]
    assert m.oracle(resumed, ref, program) is None


def test_oracle_rejects_a_motion_done_twice() -> None:
    program = m.demo_programs()["bridge"]
    ref = _reference()
    i = next(k for k, e in enumerate(ref) if e[0] == "motion" and k > 3)
    twice = [*ref[: i + 1], ref[i], *ref[i + 1 :]]
    assert m.oracle(twice, ref, program) is not None
    # ...or an earlier one again after the hand acted (a part dropped or a collision)
    j = next(k for k, e in enumerate(ref) if e[0] == "hand" and k > i)
    again = [*ref[: j + 1], ref[i], *ref[j + 1 :]]
    assert m.oracle(again, ref, program) is not None


def test_oracle_rejects_a_pose_never_confirmed_and_a_lost_tool_length() -> None:
    program = m.demo_programs()["bridge"]
    ref = _reference()
    i = next(k for k, e in enumerate(ref) if e[0] == "motion" and k > 3)
    x, y, z, p, r = ref[i][1]
    modelled = [*ref[:i], ("nest", None), ("motion", (0.0, 160.0, 328.0, -90.0, 0.0)), *ref[i:]]
    assert m.oracle(modelled, ref, program) is not None
    shifted = [*ref[:i], ("motion", (x, y, z - 150.0, p, r)), *ref[i + 1 :]]
    assert m.oracle(shifted, ref, program) is not None
    assert m.oracle(ref[:-1], ref, program) is not None  # the last motion missing


def test_oracle_rejects_guarded_steps_going_back() -> None:
    program = m.demo_programs()["peg-in-hole"]
    ref = _reference("peg-in-hole")
    seg = m.segments(program)[2]
    steps = [k for k, e in enumerate(ref) if e[0] == "motion" and m._on(e[1], seg) is not None]
    a, b = steps[3], steps[4]
    back = [*ref[: b + 1], ref[a], *ref[b + 1 :]]
    assert m.oracle(back, ref, program) == f"guarded step back or repeated at {ref[a][1]}"
    down = [
        k for k in steps if k < next(j for j in range(steps[0], len(ref)) if ref[j][0] == "hand")
    ]
    short = [e for k, e in enumerate(ref) if k not in down[-3:]]  # the descent stops short
    assert m.oracle(short, ref, program) is not None
    assert m.oracle(ref[: steps[-2]], ref, program) == "the last guarded motion was left unfinished"
