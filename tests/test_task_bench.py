"""The task benchmark's pieces give the figures ``benchmarks/run.py`` collects."""

from __future__ import annotations

import pytest

from benchmarks import bench_task


def test_localisation_figures() -> None:
    loc = bench_task.localisation(cells=2, repeat=1)
    assert list(loc) == ["colour only", "colour + depth"]
    for m in loc.values():
        assert set(m) == {"median_ms", "cpu_ms", "mean_mm", "max_mm", "parts"}
        assert m["parts"] == 12.0
        assert 0.0 <= m["mean_mm"] <= m["max_mm"] <= 2.0


def test_replanning_figures() -> None:
    rows = bench_task.replanning([10, 40], repeat=1)
    assert [r["ops"] for r in rows] == [10.0, 40.0]
    for r in rows:
        assert r["us_per_op"] == pytest.approx(r["ms"] * 1e3 / r["ops"])
        assert r["edges"] > 0


def test_robustness_figures() -> None:
    rob = bench_task.robustness(1, repeat=1, conditions=("ordinary", "touching"))
    assert list(rob) == ["ordinary", "touching", "all", "time"]
    for cond in ("ordinary", "touching"):
        m = rob[cond]
        assert m["cells"] == 1.0 and m["parts"] == 8.0
        assert m["misses"] + m["false"] + m["silent"] == 0.0
        assert 0.0 <= m["full_mean_mm"] <= m["full_max_mm"]
    assert rob["all"]["parts"] == 16.0
    t = rob["time"]
    assert t["one_thread_ms"] > 0.0
    assert t["one_thread_cpu_lo_ms"] <= t["one_thread_cpu_ms"] <= t["one_thread_cpu_hi_ms"]
    assert t["one_thread_faults"] >= 0.0


def test_independent_renderer_figures() -> None:
    m = bench_task.independent(1)
    assert m["cells"] == 1.0
    assert m["parts"] + m["hidden_n"] == 8.0
    assert m["misses"] <= m["parts"]
    assert m["partial_flagged"] <= m["partial_n"]
    assert 0.0 <= m["full_mean_mm"] <= m["full_max_mm"]


def test_targets_name_what_a_condition_misses() -> None:
    met = {
        "misses": 0.0,
        "cells": 6.0,
        "cells_complete": 6.0,
        "false": 0.0,
        "silent": 0.0,
        "full_mean_mm": 0.5,
        "full_max_mm": 2.0,
        "partial_max_mm": 5.0,
    }
    assert bench_task.targets(met) == []
    worse = {**met, "misses": 1.0, "cells_complete": 5.0, "full_mean_mm": 0.51}
    worse |= {"full_max_mm": 2.1, "partial_max_mm": 7.0, "silent": 1.0}
    assert bench_task.targets(worse) == [
        "every part found",
        "full mean ≤ 0.5",
        "full max ≤ 2",
        "≥60 % max ≤ 5",
        "no silent > 5 mm",
    ]


def test_robustness_takes_the_seeds_themselves() -> None:
    rob = bench_task.robustness([100], repeat=1, conditions=("ordinary",))
    assert rob["ordinary"]["cells"] == 1.0 and rob["ordinary"]["parts"] == 8.0


def test_frame_time_is_judged_against_its_target() -> None:
    assert bench_task.frame_verdict({"one_thread_ms": 12.34, "one_thread_cpu_ms": 10.0}) == (
        "hostile frame on one thread, target ≤ 10 ms: NOT met on wall time (12.3 ms), "
        "met on CPU time (10.0 ms)"
    )
    assert bench_task._frame_target(10.01) == "≤ 10 ms (NOT met)"


def test_frame_spread_gives_deciles_faults_and_load() -> None:
    assert bench_task._spread([5.0]) == (5.0, 5.0)
    lo, hi = bench_task._spread([float(v) for v in range(11)])
    assert (lo, hi) == pytest.approx((1.0, 9.0))
    line = bench_task.frame_spread(
        {
            "one_thread_cpu_ms": 9.04,
            "one_thread_cpu_lo_ms": 8.0,
            "one_thread_cpu_hi_ms": 12.96,
            "one_thread_faults": 2021.0,
        }
    )
    assert line.startswith(
        "one thread, CPU ms a frame: median 9.0, 10-90 % 8.0-13.0; "
        "2021 minor page faults a frame (median); load average "
    )
