"""Task environment: localisation time and accuracy per frame, replanning time per operation.

Localisation runs the default HSV locator on a seeded set of rendered cells
(640×480, ordinary cell geometry: the camera 700–900 mm up, 20–40° off
vertical, 12 parts of different kinds and heights), with and without the
depth image; the time is the median per frame (rendering not counted, the
debug overlay not drawn), the error the distance between located and true
footprint centres. The CPU time beside it counts OpenCV's worker threads too
(so it can exceed the wall time); it shows what the frame costs when the
machine is busy with other work.

Robustness runs the locator on seeded hostile cells
(:func:`vrteach.task.cells.hostile_cell`: eight parts of eight colours, each
condition's parameters randomised per seed — casts, gain, vignetting, soft
shadows, grain, JPEG; oblique cameras 45–70° below the horizontal from any
side with lens distortion; touching parts; parts 60–95 % visible behind
poles; look-alike and off-palette distractors; ArUco fiducials) and reports
per condition: fully visible parts' mean and max error, partly visible
parts' max error and how many were flagged, misses (parts not located),
false parts (located more than 10 mm from the truth without a warning) and
silent errors (a part more than 5 mm off without a warning). The time per
frame (640×480, 8 parts, balancing and undistortion included) is measured on
the hostile cells, wall and CPU, with OpenCV on one thread and on its
default threads.

The "independent renderer" row gives the same columns on cells drawn by
``tests/indep_render.py``, a second renderer that shares no code with the
project's (ray-cast cylinders, rings and bores, area-lamp shadows, a Bayer
sensor, auto white balance, JPEG, fiducial or given pose); parts under 60 %
visible are outside the targets and counted apart.

Replanning runs the precedence replanner (network, stable order,
feasibility simulation) on random stacking tasks of 10 to 2000 operations
and prints the time per operation, which stays near constant: growth is
near-linear.

    python -m benchmarks.bench_task [--quick | --held-out | --profile]

Every row of the robustness table says which of the issue's camera targets it
misses (every part found, no false part, fully visible ≤ 0.5 mm mean and ≤ 2 mm
max, ≥ 60 % visible ≤ 5 mm max, no silent error). ``--held-out`` prints that
table alone on seeds 100..111, which the locator was not developed on.

The frame time is printed beside its target (:data:`FRAME_TARGET_MS`) with
whether it is met, and with its spread over the frames (10th to 90th
percentile of the CPU time), the minor page faults a frame and the load.
``--profile`` instead profiles the locator on the hostile frames (one OpenCV
thread, CPU time) and prints where the time goes, by function, largest first.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import resource
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vrteach.task import HsvLocator, render_cell, replan
from vrteach.task.camera import random_camera, random_layout
from vrteach.task.cells import CONDITIONS, hostile_cell
from vrteach.task.workload import random_workload

FULL = 0.97
"""A part at least this visible counts as fully visible."""
HIDDEN = 0.6
"""Below this visible fraction a part is outside the targets (reported, not judged)."""

FRAME_TARGET_MS = 10.0
"""Issue 16's target per hostile 640×480 frame (8 parts, balancing and undistortion)."""

CELLS, QUICK_CELLS = 20, 5
HOSTILE_CELLS, QUICK_HOSTILE_CELLS = 6, 2
INDEPENDENT_CELLS, QUICK_INDEPENDENT_CELLS = 24, 4
HELD_OUT = tuple(range(100, 112))
"""Seeds the locator was never developed on (``--held-out``): development used 0..5."""
REPEAT, QUICK_REPEAT = 15, 5
SIZES = (10, 30, 100, 300, 1000, 2000)
QUICK_SIZES = (10, 100, 500)


def localisation(cells: int, repeat: int) -> dict[str, dict[str, float]]:
    """Median ms per frame, mean and max position error (mm), with and without depth."""
    locator = HsvLocator()
    out: dict[str, dict[str, float]] = {}
    rendered = []
    for seed in range(cells):
        rng = np.random.default_rng(1000 + seed)
        cam = random_camera(rng)
        lay = random_layout(rng, 12, cam)
        rendered.append((lay, render_cell(lay, cam, seed=seed)))
    for mode in ("colour only", "colour + depth"):
        times: list[float] = []
        cpu: list[float] = []
        errors: list[float] = []
        parts = 0
        for lay, r in rendered:
            depth = r.depth if mode == "colour + depth" else None
            for _ in range(repeat):
                t0, c0 = time.perf_counter(), time.process_time()
                loc = locator.locate(r.image, r.calibration, lay, depth)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            parts = max(parts, len(lay.parts))
            for a, b in zip(loc.layout.parts, lay.parts, strict=True):
                errors.append(
                    float(np.hypot(a.position[0] - b.position[0], a.position[1] - b.position[1]))
                )
        out[mode] = {
            "median_ms": statistics.median(times) * 1e3,
            "cpu_ms": statistics.median(cpu) * 1e3,
            "mean_mm": statistics.fmean(errors),
            "max_mm": max(errors),
            "parts": float(parts),
        }
    return out


def targets(m: dict[str, float]) -> list[str]:
    """The issue's camera targets a condition's figures miss (empty: all met)."""
    out = []
    if m["misses"] or m["cells_complete"] < m["cells"]:
        out.append("every part found")
    if m["false"]:
        out.append("no false part")
    if m["full_mean_mm"] > 0.5:
        out.append("full mean ≤ 0.5")
    if m["full_max_mm"] > 2.0:
        out.append("full max ≤ 2")
    if m["partial_max_mm"] > 5.0:
        out.append("≥60 % max ≤ 5")
    if m["silent"]:
        out.append("no silent > 5 mm")
    return out


def robustness(
    cells: int | Sequence[int],
    repeat: int = 3,
    conditions: Sequence[str] = CONDITIONS,
) -> dict[str, dict[str, float]]:
    """Per condition (and ``"all"``): accuracy, misses, false parts, flags; ms per frame
    (on the ``hostile`` cells, else on the last condition's). ``cells`` is a number of
    seeds from 0, or the seeds themselves."""
    seeds = range(cells) if isinstance(cells, int) else list(cells)
    locator = HsvLocator()
    out: dict[str, dict[str, float]] = {}
    totals: dict[str, list[float]] = {k: [] for k in ("full", "partial")}
    counts = {"parts": 0, "misses": 0, "false": 0, "silent": 0, "flagged": 0, "partial_n": 0}
    counts["partial_flagged"] = 0
    counts["cells_complete"] = 0
    counts["cells"] = 0
    hostile_frames = []
    timed = "hostile" if "hostile" in conditions else conditions[-1]
    for condition in conditions:
        full: list[float] = []
        partial: list[float] = []
        c = {k: 0 for k in counts}
        for seed in seeds:
            cell = hostile_cell(seed, condition, depth=False)
            r = cell.rendered
            if condition == timed:
                hostile_frames.append(cell)
            loc = locator.locate(r.image, r.calibration, cell.expected)
            c["cells"] += 1
            c["cells_complete"] += int(all(rep.found for rep in loc.reports))
            for rep, truth in zip(loc.reports, cell.expected.parts, strict=True):
                seen = r.visible.get(truth.name, 1.0)
                c["parts"] += 1
                if not rep.found:
                    c["misses"] += 1
                    continue
                err = float(
                    np.hypot(
                        rep.part.position[0] - truth.position[0],
                        rep.part.position[1] - truth.position[1],
                    )
                )
                flagged = rep.warning is not None
                c["flagged"] += int(flagged)
                c["false"] += int(err > 10.0 and not flagged)
                c["silent"] += int(err > 5.0 and not flagged)
                if seen >= FULL:
                    full.append(err)
                elif seen >= HIDDEN:
                    partial.append(err)
                    c["partial_n"] += 1
                    c["partial_flagged"] += int(flagged)
        out[condition] = {
            **{k: float(v) for k, v in c.items()},
            "full_mean_mm": statistics.fmean(full) if full else 0.0,
            "full_max_mm": max(full, default=0.0),
            "partial_max_mm": max(partial, default=0.0),
        }
        totals["full"] += full
        totals["partial"] += partial
        for k in counts:
            counts[k] += c[k]
    out["all"] = {
        **{k: float(v) for k, v in counts.items()},
        "full_mean_mm": statistics.fmean(totals["full"]) if totals["full"] else 0.0,
        "full_max_mm": max(totals["full"], default=0.0),
        "partial_max_mm": max(totals["partial"], default=0.0),
    }
    out["time"] = frame_time(hostile_frames, repeat)
    return out


_TESTS = Path(__file__).resolve().parent.parent / "tests"


def independent(cells: int) -> dict[str, float]:
    """The robustness columns on cells from the independent renderer (tests/indep_render.py,
    which shares no code with the project's): parts under 60 % visible are counted apart."""
    if str(_TESTS) not in sys.path:
        sys.path.insert(0, str(_TESTS))
    import indep_render

    locator = HsvLocator()
    c = {k: 0 for k in ("cells", "cells_complete", "parts", "misses", "false", "silent")}
    c.update(flagged=0, partial_n=0, partial_flagged=0, hidden_n=0, hidden_found=0)
    full: list[float] = []
    partial: list[float] = []
    for seed in range(cells):
        cell = indep_render.render(seed)
        loc = locator.locate(cell.image, cell.calibration, cell.layout)
        verdicts = indep_render.judge(cell, loc)
        c["cells"] += 1
        c["cells_complete"] += int(all(v.found for v in verdicts if v.judged))
        for v in verdicts:
            if not v.judged:
                c["hidden_n"] += 1
                c["hidden_found"] += int(v.found)
                continue
            c["parts"] += 1
            if not v.found:
                c["misses"] += 1
                continue
            c["flagged"] += int(v.flagged)
            c["false"] += int(v.false)
            c["silent"] += int(v.silent)
            if v.visible >= FULL:
                full.append(v.error_mm)
            else:
                partial.append(v.error_mm)
                c["partial_n"] += 1
                c["partial_flagged"] += int(v.flagged)
    return {
        **{k: float(v) for k, v in c.items()},
        "full_mean_mm": statistics.fmean(full) if full else 0.0,
        "full_max_mm": max(full, default=0.0),
        "partial_max_mm": max(partial, default=0.0),
    }


def _spread(values: Sequence[float]) -> tuple[float, float]:
    """The 10th and 90th percentiles (both the value itself when there is one)."""
    if len(values) < 2:
        return (values[0], values[0]) if values else (0.0, 0.0)
    deciles = statistics.quantiles(values, n=10, method="inclusive")
    return deciles[0], deciles[-1]


def frame_time(frames: Sequence[Any], repeat: int) -> dict[str, float]:
    """Median wall and CPU ms per frame, OpenCV on one thread and on its default threads;
    the CPU time's spread over the frames (10th and 90th percentiles, ``_cpu_lo_ms`` and
    ``_cpu_hi_ms``) and the median minor page faults a frame (``_faults``)."""
    locator = HsvLocator()
    result: dict[str, float] = {}
    default = cv2.getNumThreads()
    for label, threads in (("one_thread", 1), ("threads", default)):
        cv2.setNumThreads(threads)
        wall: list[float] = []
        cpu: list[float] = []
        faults: list[float] = []
        for cell in frames:
            r = cell.rendered
            locator.locate(r.image, r.calibration, cell.expected)
            for _ in range(repeat):
                f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
                t0, c0 = time.perf_counter(), time.process_time()
                locator.locate(r.image, r.calibration, cell.expected)
                wall.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
                faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
        result[f"{label}_ms"] = statistics.median(wall) * 1e3 if wall else 0.0
        result[f"{label}_cpu_ms"] = statistics.median(cpu) * 1e3 if cpu else 0.0
        lo, hi = _spread(cpu)
        result[f"{label}_cpu_lo_ms"], result[f"{label}_cpu_hi_ms"] = lo * 1e3, hi * 1e3
        result[f"{label}_faults"] = statistics.median(faults) if faults else 0.0
    cv2.setNumThreads(default)
    return result


def _met(ms: float) -> str:
    return "met" if ms <= FRAME_TARGET_MS else "NOT met"


def _frame_target(ms: float) -> str:
    return f"≤ {FRAME_TARGET_MS:.0f} ms ({_met(ms)})"


def frame_verdict(t: dict[str, float]) -> str:
    """One line: the hostile frame's time on one thread against :data:`FRAME_TARGET_MS`."""
    wall, cpu = t["one_thread_ms"], t["one_thread_cpu_ms"]
    return (
        f"hostile frame on one thread, target ≤ {FRAME_TARGET_MS:.0f} ms: "
        f"{_met(wall)} on wall time ({wall:.1f} ms), {_met(cpu)} on CPU time ({cpu:.1f} ms)"
    )


def frame_spread(t: dict[str, float]) -> str:
    """One line: the one-thread CPU time's median and spread, page faults and the load."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"one thread, CPU ms a frame: median {t['one_thread_cpu_ms']:.1f}, 10-90 % "
        f"{t['one_thread_cpu_lo_ms']:.1f}-{t['one_thread_cpu_hi_ms']:.1f}; "
        f"{t['one_thread_faults']:.0f} minor page faults a frame (median); "
        f"load average {load:.2f} on {os.cpu_count()} CPUs"
    )


def profile(cells: int, repeat: int, top: int = 30) -> str:
    """cProfile's table (CPU time, cumulative) of locating ``cells`` hostile frames."""
    frames = [hostile_cell(seed, "hostile", depth=False) for seed in range(cells)]
    locator = HsvLocator()
    default = cv2.getNumThreads()
    cv2.setNumThreads(1)
    prof = cProfile.Profile(time.process_time)
    try:
        for cell in frames:
            r = cell.rendered
            locator.locate(r.image, r.calibration, cell.expected)
            prof.enable()
            for _ in range(repeat):
                locator.locate(r.image, r.calibration, cell.expected)
            prof.disable()
    finally:
        cv2.setNumThreads(default)
    out = io.StringIO()
    stats = pstats.Stats(prof, stream=out)
    stats.sort_stats("cumulative").print_stats(top)
    return f"{cells * repeat} hostile frames, OpenCV on one thread, CPU time\n" + out.getvalue()


def replanning(sizes: Sequence[int], repeat: int = 3) -> list[dict[str, float]]:
    """Per size: operations, edges, moved operations, ms per plan, µs per operation."""
    rows = []
    for n in sizes:
        w = random_workload(n, n)
        times, cpu = [], []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            plan = replan(w.commands, w.layout)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        best = min(times)
        rows.append(
            {
                "ops": float(w.operations),
                "edges": float(len(plan.network.edges)),
                "moved": float(len(plan.moved)),
                "ms": best * 1e3,
                "us_per_op": best / w.operations * 1e6,
                "cpu_us_per_op": min(cpu) / w.operations * 1e6,
            }
        )
    return rows


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Benchmark rows for ``benchmarks.run``."""
    loc = localisation(QUICK_CELLS if quick else CELLS, QUICK_REPEAT if quick else REPEAT)
    rows: list[dict[str, Any]] = []
    for mode, m in loc.items():
        rows += [
            {
                "benchmark": "locate",
                "figure": f"median per frame, 12 parts, {mode}",
                "value": m["median_ms"],
                "unit": "ms",
                "anchor": None,
                "target": "≤ 5 ms",
            },
            {
                "benchmark": "locate",
                "figure": f"median CPU time per frame, 12 parts, {mode}",
                "value": m["cpu_ms"],
                "unit": "ms",
                "anchor": None,
                "target": None,
            },
            {
                "benchmark": "locate",
                "figure": f"mean position error, {mode}",
                "value": m["mean_mm"],
                "unit": "mm",
                "anchor": None,
                "target": "≤ 1 mm",
            },
            {
                "benchmark": "locate",
                "figure": f"max position error, {mode}",
                "value": m["max_mm"],
                "unit": "mm",
                "anchor": None,
                "target": "≤ 2 mm",
            },
        ]
    rob = robustness(QUICK_HOSTILE_CELLS if quick else HOSTILE_CELLS)
    for cond in (*CONDITIONS, "all"):
        m = rob[cond]
        rows += [
            {
                "benchmark": "locate-robust",
                "figure": f"{cond}: fully visible parts, mean error",
                "value": m["full_mean_mm"],
                "unit": "mm",
                "anchor": None,
                "target": "≤ 0.5 mm",
            },
            {
                "benchmark": "locate-robust",
                "figure": f"{cond}: fully visible parts, max error",
                "value": m["full_max_mm"],
                "unit": "mm",
                "anchor": None,
                "target": "≤ 2 mm",
            },
            {
                "benchmark": "locate-robust",
                "figure": f"{cond}: ≥ 60 % visible parts, max error",
                "value": m["partial_max_mm"],
                "unit": "mm",
                "anchor": None,
                "target": "≤ 5 mm",
            },
            {
                "benchmark": "locate-robust",
                "figure": f"{cond}: misses + false parts + silent errors of "
                f"{int(m['parts'])} parts",
                "value": m["misses"] + m["false"] + m["silent"],
                "unit": "parts",
                "anchor": None,
                "target": "0",
            },
        ]
    ind = independent(QUICK_INDEPENDENT_CELLS if quick else INDEPENDENT_CELLS)
    for figure, key, target in (
        ("fully visible parts, mean error", "full_mean_mm", "≤ 0.5 mm"),
        ("fully visible parts, max error", "full_max_mm", "≤ 2 mm"),
        ("≥ 60 % visible parts, max error", "partial_max_mm", "≤ 5 mm"),
    ):
        rows.append(
            {
                "benchmark": "locate-independent",
                "figure": f"independent renderer: {figure}",
                "value": ind[key],
                "unit": "mm",
                "anchor": None,
                "target": target,
            }
        )
    rows.append(
        {
            "benchmark": "locate-independent",
            "figure": f"independent renderer: misses + false parts + silent errors of "
            f"{int(ind['parts'])} parts ≥ 60 % visible",
            "value": ind["misses"] + ind["false"] + ind["silent"],
            "unit": "parts",
            "anchor": None,
            "target": "0",
        }
    )
    t = rob["time"]
    rows.append(
        {
            "benchmark": "locate-robust",
            "figure": "hostile 640x480 frame, 8 parts, balance + undistortion, one thread",
            "value": t["one_thread_ms"],
            "unit": "ms",
            "anchor": None,
            "target": _frame_target(t["one_thread_ms"]),
        }
    )
    rows.append(
        {
            "benchmark": "locate-robust",
            "figure": "hostile 640x480 frame, 8 parts, balance + undistortion, one thread, CPU",
            "value": t["one_thread_cpu_ms"],
            "unit": "ms",
            "anchor": None,
            "target": _frame_target(t["one_thread_cpu_ms"]),
        }
    )
    rows.append(
        {
            "benchmark": "locate-robust",
            "figure": "hostile 640x480 frame, one thread, CPU, 90th percentile of the frames",
            "value": t["one_thread_cpu_hi_ms"],
            "unit": "ms",
            "anchor": None,
            "target": _frame_target(t["one_thread_cpu_hi_ms"]),
        }
    )
    for r in replanning(QUICK_SIZES if quick else SIZES):
        rows.append(
            {
                "benchmark": "replan",
                "figure": f"{int(r['ops'])} operations ({int(r['edges'])} edges, "
                f"{r['ms']:.1f} ms a plan), per operation",
                "value": r["us_per_op"],
                "unit": "µs/op",
                "anchor": None,
                "target": "near-constant (near-linear growth)",
            }
        )
    return rows


def print_robustness(rob: dict[str, dict[str, float]], seeds: str) -> None:
    """The robustness table, one row a condition, with the targets each one misses."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"robustness on {seeds} (load average {load:.2f} on {os.cpu_count()} CPUs):")
    print(
        "| condition | cells (all found) | parts | full mean mm | full max mm "
        "| ≥60 % max mm | partly visible (flagged) | misses | false | silent >5 mm | flagged "
        "| targets |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for cond in (*CONDITIONS, "all"):
        m = rob[cond]
        missed = targets(m)
        print(
            f"| {cond} | {int(m['cells'])} ({int(m['cells_complete'])}) | {int(m['parts'])} "
            f"| {m['full_mean_mm']:.2f} | {m['full_max_mm']:.2f} | {m['partial_max_mm']:.2f} "
            f"| {int(m['partial_n'])} ({int(m['partial_flagged'])}) | {int(m['misses'])} "
            f"| {int(m['false'])} | {int(m['silent'])} | {int(m['flagged'])} "
            f"| {'met' if not missed else 'missed: ' + ', '.join(missed)} |"
        )


def main(argv: Sequence[str] | None = None) -> int:
    """Print both tables."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_task")
    parser.add_argument("--quick", action="store_true", help="fewer cells and sizes")
    parser.add_argument(
        "--held-out",
        action="store_true",
        help=f"the robustness table only, on the held-out seeds {HELD_OUT[0]}..{HELD_OUT[-1]}",
    )
    parser.add_argument(
        "--profile", action="store_true", help="only profile the locator on hostile frames"
    )
    a = parser.parse_args(argv)
    if a.held_out:
        print_robustness(robustness(HELD_OUT, repeat=1), f"seeds {HELD_OUT[0]}..{HELD_OUT[-1]}")
        return 0
    if a.profile:
        cells = QUICK_HOSTILE_CELLS if a.quick else HOSTILE_CELLS
        print(profile(cells, QUICK_REPEAT if a.quick else REPEAT))
        return 0
    loc = localisation(QUICK_CELLS if a.quick else CELLS, QUICK_REPEAT if a.quick else REPEAT)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average while measuring: {load:.2f} on {os.cpu_count()} CPUs")
    print()
    print(
        "| localisation (640x480, 12 parts) | median ms/frame | median CPU ms/frame "
        "| mean error mm | max error mm |"
    )
    print("|---|---:|---:|---:|---:|")
    for mode, m in loc.items():
        print(
            f"| {mode} | {m['median_ms']:.2f} | {m['cpu_ms']:.2f} | {m['mean_mm']:.2f} "
            f"| {m['max_mm']:.2f} |"
        )
    print()
    rob = robustness(QUICK_HOSTILE_CELLS if a.quick else HOSTILE_CELLS)
    print(
        "| condition | cells (all found) | parts | full mean mm | full max mm "
        "| ≥60 % max mm | partly visible (flagged) | misses | false | silent >5 mm | flagged |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for cond in (*CONDITIONS, "all"):
        m = rob[cond]
        print(
            f"| {cond} | {int(m['cells'])} ({int(m['cells_complete'])}) | {int(m['parts'])} "
            f"| {m['full_mean_mm']:.2f} | {m['full_max_mm']:.2f} | {m['partial_max_mm']:.2f} "
            f"| {int(m['partial_n'])} ({int(m['partial_flagged'])}) | {int(m['misses'])} "
            f"| {int(m['false'])} | {int(m['silent'])} | {int(m['flagged'])} |"
        )
    m = independent(QUICK_INDEPENDENT_CELLS if a.quick else INDEPENDENT_CELLS)
    print(
        f"| independent renderer | {int(m['cells'])} ({int(m['cells_complete'])}) "
        f"| {int(m['parts'])} | {m['full_mean_mm']:.2f} | {m['full_max_mm']:.2f} "
        f"| {m['partial_max_mm']:.2f} | {int(m['partial_n'])} ({int(m['partial_flagged'])}) "
        f"| {int(m['misses'])} | {int(m['false'])} | {int(m['silent'])} | {int(m['flagged'])} |"
    )
    print(
        f"(independent renderer: parts ≥ 60 % visible; {int(m['hidden_n'])} more under 60 % "
        f"visible, {int(m['hidden_found'])} of them located)"
    )
    n = QUICK_HOSTILE_CELLS if a.quick else HOSTILE_CELLS
    rob = robustness(n)
    print_robustness(rob, f"seeds 0..{n - 1}")
    t = rob["time"]
    print()
    print(
        f"hostile frame (640x480, 8 parts, balance + undistortion): "
        f"{t['one_thread_ms']:.1f} ms wall / {t['one_thread_cpu_ms']:.1f} ms CPU on one "
        f"thread, {t['threads_ms']:.1f} ms wall / {t['threads_cpu_ms']:.1f} ms CPU on "
        f"OpenCV's default threads"
    )
    print(frame_spread(t))
    print(frame_verdict(t))
    print()
    print("| operations | edges | moved | ms per plan | µs per operation | CPU µs per operation |")
    print("|---:|---:|---:|---:|---:|---:|")
    for r in replanning(QUICK_SIZES if a.quick else SIZES):
        print(
            f"| {int(r['ops'])} | {int(r['edges'])} | {int(r['moved'])} | {r['ms']:.1f} "
            f"| {r['us_per_op']:.1f} | {r['cpu_us_per_op']:.1f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
