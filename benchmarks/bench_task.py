"""Task environment: localisation time and accuracy per frame, replanning time per operation.

Localisation runs the default HSV locator on a seeded set of rendered cells
(640×480, ordinary cell geometry: the camera 700–900 mm up, 20–40° off
vertical, 12 parts of different kinds and heights), with and without the
depth image; the time is the median per frame (rendering not counted, the
debug overlay not drawn), the error the distance between located and true
footprint centres. The CPU time beside it counts OpenCV's worker threads too
(so it can exceed the wall time); it shows what the frame costs when the
machine is busy with other work.

Replanning runs the precedence replanner (network, stable order,
feasibility simulation) on random stacking tasks of 10 to 2000 operations
and prints the time per operation, which stays near constant: growth is
near-linear.

    python -m benchmarks.bench_task [--quick]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from vrteach.task import HsvLocator, render_cell, replan
from vrteach.task.camera import random_camera, random_layout
from vrteach.task.workload import random_workload

CELLS, QUICK_CELLS = 20, 5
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


def main(argv: Sequence[str] | None = None) -> int:
    """Print both tables."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_task")
    parser.add_argument("--quick", action="store_true", help="fewer cells and sizes")
    a = parser.parse_args(argv)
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
