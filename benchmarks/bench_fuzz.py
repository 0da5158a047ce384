"""The long fuzzing run: mutated inputs through read, check, expand, eval and the REPL.

    python -m benchmarks.bench_fuzz [--quick] [--tries N] [--seed S] [--stage STAGE]

Reports tries, clean errors, answers, tracebacks and hangs (time or memory
guard), and prints the first bad inputs; see :mod:`benchmarks.fuzzer`.
``--stage check`` runs only rule files through ``check`` (and those it passes
through ``expand``): the share that check passes and expand then fails.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import Any

from benchmarks.fuzzer import STAGES, Fuzzer, Outcomes

TRIES = 10_000
QUICK_TRIES = 500


def fuzz(tries: int, seed: int = 19, stages: Sequence[str] = STAGES) -> tuple[Outcomes, float]:
    """Run ``tries`` inputs; the outcomes and the seconds taken."""
    start = time.perf_counter()
    outcomes = Fuzzer(seed).tries(tries, stages)
    return outcomes, time.perf_counter() - start


def run(quick: bool = False) -> list[dict[str, Any]]:
    """The fuzzing run as benchmark rows (tracebacks and hangs: target 0)."""
    outcomes, seconds = fuzz(QUICK_TRIES if quick else TRIES)
    counts = outcomes.counts
    row = {"benchmark": "fuzz (read, check, expand, eval, REPL)", "anchor": ""}
    return [
        {**row, "figure": "tries", "value": outcomes.tries, "unit": "inputs", "target": ""},
        {**row, "figure": "clean errors", "value": counts["error"], "unit": "inputs", "target": ""},
        {**row, "figure": "answers", "value": counts["ok"], "unit": "inputs", "target": ""},
        {
            **row,
            "figure": "tracebacks",
            "value": counts["traceback"],
            "unit": "inputs",
            "target": "0",
        },
        {**row, "figure": "hangs", "value": counts["hang"], "unit": "inputs", "target": "0"},
        {
            **row,
            "figure": "check passed, expand failed",
            "value": round(100 * outcomes.checked_then_failed / max(outcomes.checked, 1), 1),
            "unit": "%",
            "target": "",
        },
        {
            **row,
            "figure": "rate",
            "value": round(outcomes.tries / seconds, 1),
            "unit": "inputs/s",
            "target": "",
        },
    ]


def main(argv: Sequence[str] | None = None) -> int:
    """Print the outcomes by stage and the first bad inputs; exit 1 when there are any."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_TRIES} tries")
    parser.add_argument("--tries", type=int, default=None, help=f"tries (default {TRIES})")
    parser.add_argument("--seed", type=int, default=19, help="the seed (default 19)")
    parser.add_argument("--stage", choices=STAGES, default=None, help="this stage only")
    args = parser.parse_args(argv)
    tries = args.tries if args.tries is not None else QUICK_TRIES if args.quick else TRIES
    outcomes, seconds = fuzz(tries, args.seed, [args.stage] if args.stage else STAGES)
    print(f"{outcomes.tries} tries in {seconds:.1f} s (seed {args.seed})")
    print("| stage | ok | error | traceback | hang |")
    print("|---|---:|---:|---:|---:|")
    for stage in STAGES:
        cells = [outcomes.by_stage[(stage, kind)] for kind in ("ok", "error", "traceback", "hang")]
        print(f"| {stage} | " + " | ".join(str(c) for c in cells) + " |")
    if outcomes.checked:
        share = outcomes.checked_then_failed / outcomes.checked
        print(
            f"\ncheck passed {outcomes.checked} rulesets; {outcomes.checked_then_failed} "
            f"({share:.1%}) then failed at expand: {dict(outcomes.failed_codes.most_common(8))}"
        )
    for stage, kind, what, text in outcomes.bad:
        print(f"\n{kind} in {stage}: {what}\n{text[:500]!r}")
    return 1 if outcomes.bad else 0


if __name__ == "__main__":
    sys.exit(main())
