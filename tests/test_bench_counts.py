"""benchmarks.counts: callgrind's totals read, weighed and tabled (valgrind itself not needed)."""

from __future__ import annotations

import pytest

from benchmarks import counts
from benchmarks.counts import Counts, parse, table

LOG = """==1== Callgrind, a call-graph generating cache profiler
==1== Events    : Ir Dr Dw I1mr D1mr D1mw ILmr DLmr DLmw Bc Bcm Bi Bim
==1== Collected : 300 90 40 5 4 3 0 0 0 50 6 20 4
==1==
==1== I   refs:      300
"""


def test_parse_reads_the_collected_events_by_name() -> None:
    got = parse("loop", LOG)
    assert got == Counts("loop", instructions=300, l1_misses=12, mispredicts=10)
    assert got.cycles == 300 / 3 + 17 * 10 + 12 * 12


def test_parse_says_what_is_missing() -> None:
    with pytest.raises(ValueError, match="loop: no 'Events' and 'Collected' lines"):
        parse("loop", "valgrind: no such tool")
    without_branches = LOG.replace(" Bc Bcm Bi Bim", "").replace(" 50 6 20 4", "")
    with pytest.raises(ValueError, match="vrteach: callgrind did not count Bcm, Bim"):
        parse("vrteach", without_branches)


def test_table_compares_every_estimate_with_the_first() -> None:
    rows = table([Counts("loop", 3_000_000, 10_000, 50_000), Counts("vrteach", 6_000_000, 0, 0)])
    assert rows.splitlines() == [
        "| implementation | instructions | L1 misses | mispredicted branches | est. cycles "
        "| loop / this |",
        "|---|---:|---:|---:|---:|---:|",
        "| loop | 3.0M | 0.01M | 0.05M | 2.0M | 1.000 |",
        "| vrteach | 6.0M | 0.00M | 0.00M | 2.0M | 0.985 |",
    ]


def test_count_runs_the_child_under_callgrind_counting_the_timed_region() -> None:
    seen: list[list[str]] = []

    def fake(argv: list[str], env: dict[str, str]) -> str:
        seen.append(argv)
        assert env["PYTHONHASHSEED"] == "0"
        return LOG

    assert counts.count("vrteach", 200, fake).instructions == 300
    argv = seen[0]
    assert argv[:2] == ["valgrind", "--tool=callgrind"]
    assert "--toggle-collect=functools_reduce" in argv
    assert argv[-4:] == ["--child", "vrteach", "--commands", "200"]


def test_the_child_expands_the_workload_once(monkeypatch: pytest.MonkeyPatch) -> None:
    expanded: list[int] = []

    class Runner:
        def __init__(self, parts: object) -> None:
            pass

        def load(self, commands: object) -> None:
            pass

        def expand(self) -> tuple[list[str], int]:
            expanded.append(1)
            return [], 0

    monkeypatch.setattr(counts, "factory", lambda name: Runner)
    counts.child("loop", 5)
    assert expanded == [1]


def test_without_valgrind_it_says_so(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(counts.shutil, "which", lambda name: None)
    assert counts.main(["--only", "loop"]) == 2
    assert "needs valgrind on the PATH" in capsys.readouterr().err
