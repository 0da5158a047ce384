"""The robot benchmark's rows have the shape benchmarks/run.py collects."""

from __future__ import annotations

import pytest

from benchmarks import bench_robot


def test_quick_rows() -> None:
    rows = bench_robot.overhead_rows(quick=True)
    assert [r["unit"] for r in rows] == ["ms", "ms", "%", "ms", "ms", "ms"]
    assert rows[0]["anchor"] == "872.7 chars/s (9600 / 11 bits)"
    assert rows[2]["target"] == "<= 2 %"
    line, cpu, ratio = rows[0]["value"], rows[1]["value"], rows[2]["value"]
    assert ratio == pytest.approx(cpu / line * 100.0)
    # Each command moves at least "GO\r", "ER\r" and "0\r\n" over the wire.
    assert line >= 9 / 872.7 * 1e3
