"""Rule firings per second: vrteach's rule engine beside CLIPS and a plain Python loop.

The workload (``benchmarks/expansion``) expands ``pick_up``, ``put … on …`` and
``insert … into …`` commands over a world of parts into MOVEMASTER
primitives. All three implementations run in this process on the same
workload; their primitive texts must be byte-identical before a figure is
reported.

    python -m benchmarks.bench_expansion [--quick] [--sizes 10000 100000] [--repeat N]
    python -m benchmarks.bench_expansion --profile 10000   # cProfile of vrteach's expand
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import sys
from collections.abc import Sequence
from typing import Any

from benchmarks.expansion.bench import (
    MAX_REPEAT,
    MIN_SECONDS,
    Factory,
    Timing,
    compare,
    versus,
)
from benchmarks.expansion.reference import Reference
from benchmarks.expansion.workload import workload

SIZES = (10_000, 100_000)
QUICK_SIZES = (2_000,)
REPEAT = 3
QUICK_REPEAT = 3

ANCHOR_LOOP = "765–819k firings/s"
ANCHOR_CLIPS = "61–66k firings/s"
TARGET_VRTEACH = "≥ 400k firings/s"
TARGET_VS_CLIPS = "≥ 6×"
TARGET_VS_LOOP = "≥ 0.5× (within 2×)"

LOOP, CLIPS, VRTEACH = "plain loop", "CLIPS (clipspy)", "vrteach"
CHANGING = "vrteach, world changed before every command"


def implementations() -> tuple[list[tuple[str, Factory]], list[str]]:
    """The implementations that can run here, and why any others cannot."""
    impls: list[tuple[str, Factory]] = [(LOOP, Reference)]
    missing: list[str] = []
    try:
        from benchmarks.expansion.clips_expand import ClipsExpansion
    except ImportError as exc:  # clipspy is only in the bench extra
        missing.append(f"{CLIPS}: {exc}")
    else:
        impls.append((CLIPS, ClipsExpansion))
    try:
        from benchmarks.expansion.vrteach_expand import VrteachChangingWorld, VrteachExpansion
    except ImportError as exc:
        missing.append(f"{VRTEACH}: {exc}")
    else:
        impls.append((VRTEACH, VrteachExpansion))
        impls.append((CHANGING, VrteachChangingWorld))
    return impls, missing


def measure_sizes(
    sizes: Sequence[int], repeat: int, min_seconds: float = MIN_SECONDS
) -> tuple[dict[int, list[Timing]], list[str]]:
    """Timings per command count ``M``, and the implementations that could not run."""
    impls, missing = implementations()
    return {m: compare(workload(m), impls, repeat, min_seconds) for m in sizes}, missing


def _size(m: int) -> str:
    return f"{m // 1000}k" if m % 1000 == 0 else str(m)


def rows(results: dict[int, list[Timing]]) -> list[dict[str, Any]]:
    """The benchmark rows (common row format) of measured timings."""
    out: list[dict[str, Any]] = []

    def row(figure: str, value: float, unit: str, anchor: str | None, target: str | None) -> None:
        out.append(
            {
                "benchmark": "expansion",
                "figure": figure,
                "value": value,
                "unit": unit,
                "anchor": anchor,
                "target": target,
            }
        )

    for m, timings in results.items():
        by = {t.name: t for t in timings}
        size = f"M={_size(m)}"
        anchors = {LOOP: ANCHOR_LOOP, CLIPS: ANCHOR_CLIPS, VRTEACH: None, CHANGING: None}
        for t in timings:
            target = TARGET_VRTEACH if t.name == VRTEACH else None
            row(f"{size} {t.name} expand", t.firings_per_s, "firings/s", anchors[t.name], target)
        if CLIPS in by and "run" in by[CLIPS].phases:
            clips_run = by[CLIPS].firings / by[CLIPS].phases["run"]
            row(f"{size} {CLIPS} (run) alone, no read-back", clips_run, "firings/s", None, None)
        if VRTEACH in by:
            v = by[VRTEACH]
            if CLIPS in by:
                ratio = versus(v, by[CLIPS])
                row(f"{size} vrteach / CLIPS", ratio, "×", None, TARGET_VS_CLIPS)
            ratio = versus(v, by[LOOP])
            row(f"{size} vrteach / plain loop", ratio, "×", None, TARGET_VS_LOOP)
        for t in timings:
            row(f"{size} {t.name} load", t.commands_per_s, "commands/s", None, None)
    return out


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Measure at M = 10k and 100k commands (quick: 2k) and return the rows."""
    if quick:
        results, _ = measure_sizes(QUICK_SIZES, QUICK_REPEAT, 0.0)
    else:
        results, _ = measure_sizes(SIZES, REPEAT)
    return rows(results)


def table(results: dict[int, list[Timing]]) -> str:
    """The markdown table: firings/s per implementation and size, and the ratios."""
    lines = [
        "| M | implementation | firings | expand s | firings/s | anchor / target "
        "| vs CLIPS | vs loop | load s |",
        "|---:|---|---:|---:|---:|---|---:|---:|---:|",
    ]
    for m, timings in results.items():
        by = {t.name: t for t in timings}
        for t in timings:
            note = {
                LOOP: ANCHOR_LOOP,
                CLIPS: ANCHOR_CLIPS,
                VRTEACH: TARGET_VRTEACH,
                CHANGING: "(no target: what assembly effects cost)",
            }[t.name]
            vs_clips = f"{versus(t, by[CLIPS]):.2f}×" if CLIPS in by else ""
            vs_loop = f"{versus(t, by[LOOP]):.2f}×"
            lines.append(
                f"| {_size(m)} | {t.name} | {t.firings} | {t.expand_s:.3f} | "
                f"{t.firings_per_s:,.0f} | {note} | {vs_clips} | {vs_loop} | {t.load_s:.3f} |"
            )
            if "run" in t.phases:
                fps = t.firings / t.phases["run"]
                lines.append(
                    f"| {_size(m)} | {t.name}: (run) alone | {t.firings} | {t.phases['run']:.3f} | "
                    f"{fps:,.0f} | | | | |"
                )
    return "\n".join(lines) + "\n"


def profile(m: int, top: int = 25) -> str:
    """cProfile's top entries (by own time) of one vrteach ``expand`` of M commands."""
    from benchmarks.expansion.vrteach_expand import VrteachExpansion

    wl = workload(m)
    runner = VrteachExpansion(wl.parts)
    runner.load(wl.commands)
    profiler = cProfile.Profile()
    profiler.enable()
    _, firings = runner.expand()
    profiler.disable()
    out = io.StringIO()
    out.write(f"vrteach expand, M={m}, {firings} firings\n")
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(top)
    return out.getvalue()


def main(argv: Sequence[str] | None = None) -> int:
    """Print the firings/s table (or, with ``--profile M``, a profile of vrteach's expand)."""
    ap = argparse.ArgumentParser(description="Rule firings per second, three implementations.")
    ap.add_argument("--quick", action="store_true", help=f"M = {QUICK_SIZES[0]} only")
    ap.add_argument("--sizes", type=int, nargs="*", help="command counts M")
    ap.add_argument("--repeat", type=int, default=None, help="repetitions (best counts)")
    ap.add_argument("--profile", type=int, metavar="M", help="profile vrteach's expand instead")
    a = ap.parse_args(argv)
    if a.profile:
        print(profile(a.profile))
        return 0
    sizes = a.sizes or (QUICK_SIZES if a.quick else SIZES)
    repeat = a.repeat or (QUICK_REPEAT if a.quick else REPEAT)
    load_before = os.getloadavg()[0]
    least = 0.0 if a.quick else MIN_SECONDS
    results, missing = measure_sizes(sizes, repeat, least)
    print(table(results))
    runs = sorted({t.runs for timings in results.values() for t in timings})
    print(
        "expand = run to quiescence + read the primitives back as lines in key order; "
        f"best of {runs[0] if len(runs) == 1 else f'{runs[0]}–{runs[-1]}'} runs (at least "
        f"{repeat}, and until an implementation's "
        f"runs add up to {least:g} s, at most {MAX_REPEAT}; the implementations take turns); "
        "a ratio compares the best runs of the rounds both implementations ran; "
        f"outputs checked byte-identical; load average "
        f"{load_before:.2f} before, {os.getloadavg()[0]:.2f} after."
    )
    for reason in missing:
        print(f"not measured: {reason}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
