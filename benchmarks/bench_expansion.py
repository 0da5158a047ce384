"""Rule firings per second: vrteach's rule engine beside CLIPS and a plain Python loop.

Four rows, each measured side by side in one process (the implementations
take turns, outputs checked byte-identical before a figure is reported):

1. the benchmark's ruleset (``benchmarks/expansion/rules.vrl``), static world;
2. the same semantics in other rule styles (``benchmarks/expansion/styles``);
3. the world changed before every command, as assembly effects change it:
   vrteach (``World.touch``), the plain loop doing the effects' bookkeeping
   and CLIPS modifying the command's part facts;
4. the shipped rules (``parts.vrl``, ``movemaster.vrl``, ``assembly.vrl``) with
   their effects on a generated assembly of many parts
   (``benchmarks/expansion/assembly.py``), beside a hand-written loop of the
   same semantics (no CLIPS equivalent).

    python -m benchmarks.bench_expansion [--quick] [--sizes 10000 100000] [--repeat N]
    python -m benchmarks.bench_expansion --profile 10000 [--only NAME]  # cProfile
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from benchmarks.expansion.bench import (
    MAX_REPEAT,
    MIN_SECONDS,
    Factory,
    Timing,
    Work,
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
LOOP_CHANGING = "plain loop, world changed before every command"
CLIPS_CHANGING = "CLIPS, part facts modified before every command"
ASSEMBLY = "vrteach, shipped rules with effects"
LOOP_ASSEMBLY = "plain loop, shipped rules' semantics"


@dataclass(frozen=True, slots=True)
class Row:
    """Where an implementation's figures go: its row of the four, and what it is compared with."""

    row: str
    loop: str
    clips: str | None
    note: str


def _style(name: str) -> str:
    return f"vrteach, style {name}"


def placement() -> dict[str, Row]:
    """Every implementation's row, loop and CLIPS to compare with, and table note."""
    from benchmarks.expansion.styles import STYLES

    rows = {
        LOOP: Row("1", LOOP, CLIPS, ANCHOR_LOOP),
        CLIPS: Row("1", LOOP, CLIPS, ANCHOR_CLIPS),
        VRTEACH: Row("1", LOOP, CLIPS, TARGET_VRTEACH),
        LOOP_CHANGING: Row("3", LOOP_CHANGING, CLIPS_CHANGING, ""),
        CLIPS_CHANGING: Row("3", LOOP_CHANGING, CLIPS_CHANGING, ""),
        CHANGING: Row("3", LOOP_CHANGING, CLIPS_CHANGING, TARGET_VS_LOOP + " the loop"),
        LOOP_ASSEMBLY: Row("4", LOOP_ASSEMBLY, None, ""),
        ASSEMBLY: Row("4", LOOP_ASSEMBLY, None, TARGET_VS_LOOP + " the loop"),
    }
    for style in STYLES:
        rows[_style(style)] = Row("2", LOOP, CLIPS, TARGET_VS_LOOP + " the loop")
    return rows


def implementations() -> tuple[list[tuple[str, Factory]], list[str]]:
    """Rows 1–3's implementations that can run here (one workload), and why others cannot."""
    from benchmarks.expansion.changing import ChangingReference

    impls: list[tuple[str, Factory]] = [(LOOP, Reference), (LOOP_CHANGING, ChangingReference)]
    missing: list[str] = []
    try:
        from benchmarks.expansion.clips_expand import ClipsChangingWorld, ClipsExpansion
    except ImportError as exc:  # clipspy is only in the bench extra
        missing.append(f"{CLIPS}: {exc}")
    else:
        impls.append((CLIPS, ClipsExpansion))
        impls.append((CLIPS_CHANGING, ClipsChangingWorld))
    from benchmarks.expansion.styles import STYLES, factory
    from benchmarks.expansion.vrteach_expand import VrteachChangingWorld, VrteachExpansion

    impls.append((VRTEACH, VrteachExpansion))
    impls.extend((_style(style), factory(style)) for style in STYLES)
    impls.append((CHANGING, VrteachChangingWorld))
    return impls, missing


def assembly_implementations() -> list[tuple[str, Factory]]:
    """Row 4: the shipped rules and the hand-written loop of their semantics."""
    from benchmarks.expansion.assembly import VrteachAssembly
    from benchmarks.expansion.assembly_loop import AssemblyLoop

    return [(LOOP_ASSEMBLY, AssemblyLoop), (ASSEMBLY, VrteachAssembly)]


def measure_sizes(
    sizes: Sequence[int], repeat: int, min_seconds: float = MIN_SECONDS
) -> tuple[dict[int, list[Timing]], list[str]]:
    """Timings per command count ``M`` (rows 1–3, then row 4), and what could not run."""
    from benchmarks.expansion.assembly import generate

    impls, missing = implementations()
    results: dict[int, list[Timing]] = {}
    for m in sizes:
        work: Work = workload(m)
        results[m] = compare(work, impls, repeat, min_seconds)
        results[m] += compare(generate(m), assembly_implementations(), repeat, min_seconds)
    return results, missing


def _size(m: int) -> str:
    return f"{m // 1000}k" if m % 1000 == 0 else str(m)


def rows(results: dict[int, list[Timing]]) -> list[dict[str, Any]]:
    """The benchmark rows (common row format) of measured timings."""
    out: list[dict[str, Any]] = []
    place = placement()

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
        anchors = {LOOP: ANCHOR_LOOP, CLIPS: ANCHOR_CLIPS}
        for t in timings:
            at = place[t.name]
            target = TARGET_VRTEACH if t.name == VRTEACH else None
            row(
                f"{size} ({at.row}) {t.name} expand",
                t.firings_per_s,
                "firings/s",
                anchors.get(t.name),
                target,
            )
        if CLIPS in by and "run" in by[CLIPS].phases:
            clips_run = by[CLIPS].firings / by[CLIPS].phases["run"]
            row(f"{size} (1) {CLIPS} (run) alone, no read-back", clips_run, "firings/s", None, None)
        for t in timings:
            at = place[t.name]
            if not t.name.startswith("vrteach"):
                continue
            if at.clips is not None and at.clips in by:
                target = TARGET_VS_CLIPS if t.name == VRTEACH else None
                row(
                    f"{size} ({at.row}) {t.name} / CLIPS",
                    versus(t, by[at.clips]),
                    "×",
                    None,
                    target,
                )
            row(
                f"{size} ({at.row}) {t.name} / plain loop",
                versus(t, by[at.loop]),
                "×",
                None,
                TARGET_VS_LOOP,
            )
        for t in timings:
            at = place[t.name]
            row(f"{size} ({at.row}) {t.name} load", t.commands_per_s, "commands/s", None, None)
    return out


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Measure at M = 10k and 100k commands (quick: 2k) and return the rows."""
    if quick:
        results, _ = measure_sizes(QUICK_SIZES, QUICK_REPEAT, 0.0)
    else:
        results, _ = measure_sizes(SIZES, REPEAT)
    return rows(results)


def _spread(t: Timing) -> str:
    """The slowest and fastest run's firings per second."""
    if not t.expand_runs:
        return ""
    return f"{t.firings / max(t.expand_runs):,.0f}–{t.firings / min(t.expand_runs):,.0f}"


def table(results: dict[int, list[Timing]]) -> str:
    """The markdown table: firings/s per implementation and size, and the ratios."""
    place = placement()
    lines = [
        "| M | row | implementation | firings | expand s | firings/s | runs' range "
        "| anchor / target | vs CLIPS | vs loop | load s |",
        "|---:|---|---|---:|---:|---:|---|---|---:|---:|---:|",
    ]
    for m, timings in results.items():
        by = {t.name: t for t in timings}
        for t in sorted(timings, key=lambda t: place[t.name].row):
            at = place[t.name]
            clips = by.get(at.clips) if at.clips else None
            vs_clips = f"{versus(t, clips):.2f}×" if clips is not None else ""
            vs_loop = f"{versus(t, by[at.loop]):.2f}×"
            lines.append(
                f"| {_size(m)} | {at.row} | {t.name} | {t.firings} | {t.expand_s:.3f} | "
                f"{t.firings_per_s:,.0f} | {_spread(t)} | {at.note} | {vs_clips} | {vs_loop} | "
                f"{t.load_s:.3f} |"
            )
            if "run" in t.phases:
                fps = t.firings / t.phases["run"]
                lines.append(
                    f"| {_size(m)} | {at.row} | {t.name}: (run) alone | {t.firings} | "
                    f"{t.phases['run']:.3f} | {fps:,.0f} | | | | | |"
                )
    return "\n".join(lines) + "\n"


def profile(m: int, name: str = VRTEACH, top: int = 25, sort: str = "tottime") -> str:
    """cProfile's top entries of one ``expand`` of M commands by the implementation ``name``."""
    from benchmarks.expansion.assembly import generate

    impls, _ = implementations()
    found = dict(impls)
    work: Work = workload(m)
    if name not in found:
        found = dict(assembly_implementations())
        work = generate(m)
    if name not in found:
        known = ", ".join([n for n, _ in impls] + [n for n, _ in assembly_implementations()])
        raise SystemExit(f"no implementation {name!r}: one of {known}")
    runner = found[name](work.parts)
    runner.load(work.commands)
    profiler = cProfile.Profile()
    profiler.enable()
    _, firings = runner.expand()
    profiler.disable()
    out = io.StringIO()
    out.write(f"{name} expand, M={m}, {firings} firings\n")
    pstats.Stats(profiler, stream=out).sort_stats(sort).print_stats(top)
    return out.getvalue()


def main(argv: Sequence[str] | None = None) -> int:
    """Print the firings/s table (or, with ``--profile M``, a profile of vrteach's expand)."""
    ap = argparse.ArgumentParser(
        description="Rule firings per second: vrteach, CLIPS and plain loops."
    )
    ap.add_argument("--quick", action="store_true", help=f"M = {QUICK_SIZES[0]} only")
    ap.add_argument("--sizes", type=int, nargs="*", help="command counts M")
    ap.add_argument("--repeat", type=int, default=None, help="repetitions (best counts)")
    ap.add_argument("--profile", type=int, metavar="M", help="profile one expand instead")
    ap.add_argument("--only", default=VRTEACH, help="the implementation --profile runs")
    ap.add_argument("--sort", default="tottime", help="--profile's order (tottime, cumulative)")
    a = ap.parse_args(argv)
    if a.profile:
        print(profile(a.profile, a.only, sort=a.sort))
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
