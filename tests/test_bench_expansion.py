"""The expansion benchmark's three implementations agree byte for byte on a tiny workload."""

from __future__ import annotations

import hashlib

import pytest

from benchmarks.expansion import reference
from benchmarks.expansion.bench import OutputMismatch, Timing, check_same, versus
from benchmarks.expansion.workload import generate, to_json, workload

M = 50

# The first three commands of the M=50 workload and their primitives, checked by hand
# against the semantics (e.g. hole c4: grasp z = 250.0 + 0.5 * 77.5 = 288.75 -> "288.8").
FIRST_COMMANDS = (
    "(pick_up hole c4)",
    "(insert peg c7 into hole c96)",
    "(put ring c11 on hole c48)",
)
FIRST_LINES = [
    "MP 292.3,-74.8,338.8,-90.0,45.0",
    "MS 292.3,-74.8,288.8,-90.0,45.0",
    "GC",
    "MS 292.3,-74.8,338.8,-90.0,45.0",
    "MP 182.6,434.8,92.2,-90.0,45.0",
    "MT 0.0,0.0,-10.0",
    "MS 182.6,434.8,55.2,-90.0,0.0",
    "GO",
    "MS 182.6,434.8,69.0,-90.0,45.0",
    "MP 405.7,187.5,361.9,-90.0,45.0",
]
# sha256 of the anchor generator's output for --seed 1 --commands 50 --parts 200.
WORKLOAD_SHA256 = "504653b8a5c6cc3471cd581a8fa62e260c901eef1ce370c5952aa894735c93b4"
OUTPUT_SHA256 = "1bb633ac175a9c10db0911babdb2b660e68c4d648f65c4b7ded63d19e4d87366"


def _text(lines: list[str]) -> str:
    return "".join(line + "\n" for line in lines)


def _expected_firings(commands: tuple[str, ...]) -> int:
    return sum(5 if c.startswith("(insert") else 4 for c in commands)


@pytest.fixture(scope="module")
def expected() -> tuple[str, int]:
    wl = workload(M)
    lines, firings = reference.expand(wl.parts, wl.commands)
    return _text(lines), firings


def test_workload_is_the_anchor_generators() -> None:
    text = to_json(generate(1, M, 200))
    assert hashlib.sha256(text.encode()).hexdigest() == WORKLOAD_SHA256
    assert workload(M).commands[:3] == FIRST_COMMANDS


def test_workload_needs_every_kind() -> None:
    with pytest.raises(ValueError, match=r"--parts must be >= 5"):
        generate(1, 10, 4)


def test_reference_output(expected: tuple[str, int]) -> None:
    text, firings = expected
    assert text.splitlines()[: len(FIRST_LINES)] == FIRST_LINES
    assert hashlib.sha256(text.encode()).hexdigest() == OUTPUT_SHA256
    assert firings == _expected_firings(workload(M).commands) == 207


@pytest.mark.parametrize("changing", [False, True])
def test_vrteach_matches_reference(expected: tuple[str, int], changing: bool) -> None:
    from benchmarks.expansion.vrteach_expand import VrteachChangingWorld, VrteachExpansion

    wl = workload(M)
    runner = (VrteachChangingWorld if changing else VrteachExpansion)(wl.parts)
    runner.load(wl.commands)
    lines, firings = runner.expand()
    assert (_text(lines), firings) == expected
    if changing:  # the world the runner was given is left as it was
        assert runner.world.version == VrteachExpansion(wl.parts).world.version


def test_clips_matches_reference(expected: tuple[str, int]) -> None:
    pytest.importorskip("clips")
    from benchmarks.expansion.clips_expand import ClipsExpansion

    wl = workload(M)
    runner = ClipsExpansion(wl.parts)
    runner.load(wl.commands)
    lines, firings = runner.expand()
    assert (_text(lines), firings) == expected


def test_check_same_names_the_first_differing_line() -> None:
    a = Timing("plain loop", 1, 4, 1.0, 1.0, "GC\nGO\n", {})
    b = Timing("vrteach", 1, 4, 1.0, 1.0, "GC\nMT\n", {})
    with pytest.raises(OutputMismatch, match=r"line 2: plain loop 'GO', vrteach 'MT'"):
        check_same([a, b])
    with pytest.raises(OutputMismatch, match=r"vrteach fired 5 rules, plain loop 4"):
        check_same([a, Timing("vrteach", 1, 5, 1.0, 1.0, "GC\nGO\n", {})])


def test_implementations_take_turns_until_each_has_run_long_enough(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from benchmarks.expansion import bench

    class Clock:
        """A clock that moves only when a fake runner sleeps (a loaded machine cannot skew it)."""

        now = 0.0

        def perf_counter(self) -> float:
            return self.now

        def sleep(self, seconds: float) -> None:
            self.now += seconds

    monkeypatch.setattr(bench, "time", Clock())
    order: list[str] = []

    def runner(name: str, seconds: float) -> object:
        class Fake:
            def __init__(self, parts: object) -> None:
                pass

            def load(self, commands: object) -> None:
                pass

            def expand(self) -> tuple[list[str], int]:
                order.append(name)
                bench.time.sleep(seconds)
                return ["GC"], 1

        return Fake

    wl = workload(5)
    timings = bench.compare(
        wl,
        [("slow", runner("slow", 0.02)), ("fast", runner("fast", 0.0))],
        2,
        0.05,  # type: ignore[list-item]
    )
    # slow is done after 3 runs (0.06 s); fast keeps running up to MAX_REPEAT.
    assert order[:6] == ["slow", "fast"] * 3
    assert order[6:] == ["fast"] * (bench.MAX_REPEAT - 3)
    assert [t.runs for t in timings] == [3, bench.MAX_REPEAT]
    assert [len(t.expand_runs) for t in timings] == [3, bench.MAX_REPEAT]
    assert timings[0].expand_s == pytest.approx(0.02) and timings[0].text == "GC\n"


def test_a_ratio_takes_the_best_of_the_rounds_both_ran() -> None:
    # b's one fast spell came in a round a did not run: it does not count against a.
    a = Timing("vrteach", 1, 10, 1.0, 1.0, "", {}, 3, (1.0, 1.2, 1.1))
    b = Timing("plain loop", 1, 10, 1.0, 0.25, "", {}, 4, (0.5, 0.6, 0.5, 0.25))
    assert versus(a, b) == 0.5
    assert versus(b, a) == 2.0
    assert a.firings_per_s / b.firings_per_s == 0.25  # what the best of all runs would say
    # Without the runs (a timing made by hand): the best times.
    assert versus(Timing("x", 1, 10, 1.0, 2.0, "", {}), Timing("y", 1, 10, 1.0, 1.0, "", {})) == 0.5
