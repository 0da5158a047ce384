"""Robot backend: host-side overhead per command against the RV-M1's line time, and the
exhaustive exactly-once fault matrix.

    python -m benchmarks.bench_robot [--quick] [--matrix-only] [--jobs N] [--pty-stride S]

The matrix (tests/robot_matrix.py) runs every fault at every command position of the four
demo programs on both simulators — in-process (the same link, executor and journal without
a pty's latency) for every position, and over real pseudo-terminals for every ``S``-th one —
and reports its size, its time and every case the oracle rejects. ``--quick`` runs every
50th position only.

A program of unguarded moves, hand and setting commands runs on the
simulated controller over a real pseudo-terminal (``movemaster+sim://``,
``time_scale=0``, so the arm never makes the host wait). The host's CPU time
— the executor's thread (formatting, validation, model, journal JSON,
parsing) plus the serial reader thread — is measured with per-thread CPU
clocks, so the simulated controller's own thread does not count. It is
compared with the time the same bytes take on the wire at 9600 baud 7E2
(11 bits a character, 872.7 characters/s): each command's text and CR, the
``ER`` and CR after it, and the reply lines with CR LF. The journal's
``fsync`` is wall time (I/O), reported on its own.
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing
import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from vrteach.robot.backend import Robot, open_robot
from vrteach.robot.check import check_program
from vrteach.robot.executor import Executor
from vrteach.robot.journal import Journal
from vrteach.robot.link import LineSettings, SerialTransport
from vrteach.rules.program import Program, parse_program

TARGET = 0.02


def _program(cycles: int) -> Program:
    lines = ["; vrteach program/1", "NT", "SP 9", "TL 150.0"]
    for i in range(cycles):
        x = float(-100 + (i * 37) % 200)
        y = float(260 + (i * 53) % 120)
        lines += [
            f"MP {x:.1f},{y:.1f},120.0,-90.0,0.0",
            f"MS {x:.1f},{y:.1f},40.0,-90.0,0.0",
            "GC",
            f"MS {x:.1f},{y:.1f},120.0,-90.0,0.0",
            "GO",
        ]
    return parse_program("\n".join(lines) + "\n", "bench.prog")


def _thread_cpu(ident: int | None) -> float:
    if ident is None:
        return 0.0
    return time.clock_gettime(time.pthread_getcpuclockid(ident))


def _measure(cycles: int) -> dict[str, float]:
    program = _program(cycles)
    t0 = time.perf_counter()
    assert check_program(program) == []
    check_time = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        journal = Journal(Path(tmp) / "bench.jsonl", {"program": program.to_json()})
        fsync_wall = 0.0
        write = journal.write

        def timed(record: dict[str, Any], *, sync: bool = True) -> None:
            nonlocal fsync_wall
            start = time.perf_counter()
            write(record, sync=sync)
            fsync_wall += time.perf_counter() - start

        journal.write = timed  # type: ignore[method-assign]
        robot: Robot = open_robot("movemaster+sim://", time_scale=0.0)
        transport = robot.link.transport
        assert isinstance(transport, SerialTransport)
        reader = transport._reader.ident
        main = threading.get_ident()
        cpu0 = _thread_cpu(main) + _thread_cpu(reader)
        wall0 = time.perf_counter()
        result = Executor(robot, program, journal).run()
        wall = time.perf_counter() - wall0
        cpu = _thread_cpu(main) + _thread_cpu(reader) - cpu0
        controller = robot.controller
        assert controller is not None
        robot.close()
        journal.close()
    records = result.records
    commands = len(records)
    wire = 0
    for r in records:
        wire += len(r["command"]) + 1 + len("ER") + 1 + len("0\r\n")
        if r.get("reply") is not None:
            wire += len(r["reply"]) + 2
    line_time = wire / LineSettings().chars_per_second()
    return {
        "commands": commands,
        "line_time": line_time / commands,
        "host_cpu": cpu / commands,
        "fsync_wall": fsync_wall / commands,
        "wall": wall / commands,
        "check": check_time / len(program),
    }


_TESTS = Path(__file__).resolve().parent.parent / "tests"


def _matrix_module() -> Any:
    if str(_TESTS) not in sys.path:
        sys.path.insert(0, str(_TESTS))
    import robot_matrix

    return robot_matrix


def _run_cases(batch: list[Any]) -> list[tuple[str, str | None, int]]:
    logging.disable(logging.WARNING)  # the resynchronisations are expected here
    m = _matrix_module()
    out = []
    with m.scratch() as folder:
        for case in batch:
            try:
                outcome = m.run_case(case, folder)
                out.append((str(case), outcome.problem, outcome.runs))
            except Exception as exc:  # a crash is a failed case, reported with the rest
                out.append((str(case), f"crashed: {exc!r}", 0))
    return out


def matrix(
    stride: int = 1, pty_stride: int = 25, jobs: int = 2, offset: int = 0, progress: bool = False
) -> dict[str, Any]:
    """Run the fault matrix; its size, time, runs and the cases the oracle rejected."""
    m = _matrix_module()
    logging.disable(logging.WARNING)
    m.demo_programs()
    for sim in m.SIMULATORS:
        for program in m.demo_programs():
            m.reference(sim, program)
            m.reference(sim, program, True)
    loop = m.cases(stride=stride, loop=True, offset=offset)
    pty = m.cases(stride=pty_stride)
    everything = loop + pty
    # Interleaved small batches: progress shows early, every program and fault mixed.
    size = 20
    order = [everything[i] for k in range(size) for i in range(k, len(everything), size)]
    batches = [order[i : i + size] for i in range(0, len(order), size)]
    start = time.perf_counter()
    results: list[tuple[str, str | None, int]] = []
    with multiprocessing.get_context("fork").Pool(jobs) as pool:
        for part in pool.imap_unordered(_run_cases, batches):
            results.extend(part)
            bad = sum(1 for _, problem, _ in results if problem is not None)
            for name, problem, _ in part:
                if problem is not None:
                    print(f"matrix: {name}: {problem}", file=sys.stderr, flush=True)
            if progress:
                print(
                    f"matrix: {len(results)}/{len(everything)} cases, {bad} rejected, "
                    f"{time.perf_counter() - start:.0f} s",
                    file=sys.stderr,
                    flush=True,
                )
    seconds = time.perf_counter() - start
    failed = [(name, problem) for name, problem, _ in results if problem is not None]
    return {
        "cases": len(loop),
        "pty_cases": len(pty),
        "seconds": seconds,
        "runs": sum(runs for _, _, runs in results),
        "failed": failed,
        "jobs": jobs,
        "full": len(m.cases(loop=True)),
    }


def matrix_rows(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The matrix as rows for ``benchmarks/run.py``."""
    name = "robot: exactly-once fault matrix (13 faults, every position, 4 programs, 2 sims)"
    total = result["cases"] + result["pty_cases"]

    def row(figure: str, value: float, unit: str, target: str | None = None) -> dict[str, Any]:
        return {
            "benchmark": name,
            "figure": figure,
            "value": value,
            "unit": unit,
            "anchor": None,
            "target": target,
        }

    return [
        row("cases in the whole matrix (in-process)", float(result["full"]), "cases"),
        row("cases run in-process", float(result["cases"]), "cases"),
        row("cases over pseudo-terminals (a stride)", float(result["pty_cases"]), "cases"),
        row("runs (first run + resumes)", float(result["runs"]), "runs"),
        row(f"wall time ({result['jobs']} workers)", result["seconds"], "s"),
        row("wall time per case", result["seconds"] / max(total, 1) * 1e3, "ms"),
        row("cases the oracle rejected", float(len(result["failed"])), "cases", "0"),
    ]


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Rows for ``benchmarks/run.py``: per-command line time, host CPU, their ratio, and
    the fault matrix (every 50th position with ``quick``)."""
    rows = overhead_rows(quick)
    jobs = max(1, min(4, (os.cpu_count() or 1)))
    result = matrix(stride=50 if quick else 1, pty_stride=500 if quick else 25, jobs=jobs)
    return rows + matrix_rows(result)


def overhead_rows(quick: bool = False) -> list[dict[str, Any]]:
    """Per-command line time, host CPU and their ratio (the overhead benchmark's rows)."""
    best: dict[str, float] | None = None
    for _ in range(1 if quick else 3):
        m = _measure(20 if quick else 100)
        if best is None or m["host_cpu"] < best["host_cpu"]:
            best = m
    assert best is not None
    ratio = best["host_cpu"] / best["line_time"]
    name = "robot: host overhead per command (movemaster+sim over a pty, time_scale=0)"
    return [
        {
            "benchmark": name,
            "figure": "line time per command at 9600 baud 7E2",
            "value": best["line_time"] * 1e3,
            "unit": "ms",
            "anchor": "872.7 chars/s (9600 / 11 bits)",
            "target": None,
        },
        {
            "benchmark": name,
            "figure": "host CPU per command (format, check, journal, parse, reader thread)",
            "value": best["host_cpu"] * 1e3,
            "unit": "ms",
            "anchor": None,
            "target": None,
        },
        {
            "benchmark": name,
            "figure": "host CPU / line time",
            "value": ratio * 100.0,
            "unit": "%",
            "anchor": None,
            "target": f"<= {TARGET * 100:g} %",
        },
        {
            "benchmark": name,
            "figure": "journal writes + fsync per command (wall)",
            "value": best["fsync_wall"] * 1e3,
            "unit": "ms",
            "anchor": None,
            "target": None,
        },
        {
            "benchmark": name,
            "figure": "wall time per command with the simulated arm not moving",
            "value": best["wall"] * 1e3,
            "unit": "ms",
            "anchor": None,
            "target": None,
        },
        {
            "benchmark": name,
            "figure": "whole-program check per primitive (no layout)",
            "value": best["check"] * 1e3,
            "unit": "ms",
            "anchor": None,
            "target": None,
        },
    ]


def main(argv: list[str] | None = None) -> int:
    """Print the rows as a markdown table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--matrix-only", action="store_true", help="only the fault matrix")
    parser.add_argument("--jobs", type=int, default=2, help="matrix worker processes")
    parser.add_argument("--stride", type=int, default=1, help="every Nth position in-process")
    parser.add_argument("--pty-stride", type=int, default=25, help="every Nth over a pty")
    parser.add_argument("--offset", type=int, default=0, help="first in-process position")
    args = parser.parse_args(argv)
    if args.matrix_only:
        result = matrix(args.stride, args.pty_stride, args.jobs, args.offset, progress=True)
        rows = matrix_rows(result)
    else:
        rows = run(quick=args.quick)
    print("| figure | value | unit | target |")
    print("|---|---|---|---|")
    for row in rows:
        print(f"| {row['figure']} | {row['value']:.3f} | {row['unit']} | {row['target'] or ''} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
