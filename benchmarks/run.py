"""Run every benchmark and write one markdown table (``make bench``).

Each ``benchmarks/bench_*.py`` module exposes ``run(quick: bool = False)``
returning rows ``{"benchmark", "figure", "value", "unit", "anchor",
"target"}`` (``anchor_value`` optional). The table puts each measured figure
beside its anchor and their ratio; it is printed and written to
``bench-output/bench.md`` (and ``bench.json``).

    python -m benchmarks.run [--quick] [--only NAME…] [--out DIR]
"""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import re
import sys
import time
import traceback
from pathlib import Path
from typing import Any

_NUMBER = re.compile(r"[-+]?\d[\d_,]*(?:\.\d+)?(?:[eE][-+]?\d+)?(?:k(?![A-Za-z]))?")


def _parse_number(text: str) -> float | None:
    """The anchor's value: one number, or the midpoint of a range like ``61-66k``."""
    found = [m.group().replace(",", "").replace("_", "").strip() for m in _NUMBER.finditer(text)]
    values: list[float] = []
    for token in found[:2]:
        scale = 1.0
        if token.endswith("k"):
            scale, token = 1e3, token[:-1]
        try:
            values.append(float(token) * scale)
        except ValueError:
            return None
    if not values:
        return None
    if len(values) == 2 and re.search(r"\d\s*k?\s*(?:–|-|to)\s*\d", text):
        if "k" in text and values[0] < 1e3 <= values[1]:
            values[0] *= 1e3
        return (values[0] + values[1]) / 2
    return values[0]


def _format(value: float) -> str:
    if value == 0:
        return "0"
    magnitude = abs(value)
    if magnitude >= 1e5:
        return f"{value:,.0f}"
    if magnitude >= 100:
        return f"{value:.0f}"
    if magnitude >= 1:
        return f"{value:.2f}"
    return f"{value:.3g}"


def discover() -> list[str]:
    """The benchmark module names, sorted."""
    import benchmarks

    return sorted(
        f"benchmarks.{m.name}"
        for m in pkgutil.iter_modules(benchmarks.__path__)
        if m.name.startswith("bench_")
    )


def table(rows: list[dict[str, Any]]) -> str:
    """The markdown table of every row."""
    lines = [
        "| benchmark | figure | measured | unit | anchor | ratio | target |",
        "|---|---|---:|---|---|---:|---|",
    ]
    for row in rows:
        value = row.get("value")
        anchor = row.get("anchor") or ""
        anchor_value = row.get("anchor_value")
        unit = str(row.get("unit") or "")
        # A ratio only means something when the anchor is in the figure's own unit.
        if anchor_value is None and anchor and unit and unit in str(anchor):
            anchor_value = _parse_number(str(anchor))
        ratio = ""
        if isinstance(value, (int, float)) and anchor_value:
            ratio = f"{value / anchor_value:.2f}×"
        measured = _format(float(value)) if isinstance(value, (int, float)) else str(value)
        lines.append(
            f"| {row.get('benchmark', '')} | {row.get('figure', '')} | {measured} | "
            f"{row.get('unit', '')} | {anchor} | {ratio} | {row.get('target') or ''} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks; exit 1 when one of them failed to run."""
    parser = argparse.ArgumentParser(description="Run every vrteach benchmark.")
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    parser.add_argument("--only", nargs="*", default=None, help="module names (bench_lang …)")
    parser.add_argument("--out", default="bench-output", help="folder for bench.md and bench.json")
    args = parser.parse_args(argv)
    rows: list[dict[str, Any]] = []
    failed: list[str] = []
    for name in discover():
        short = name.rsplit(".", 1)[1]
        if args.only and short not in args.only:
            continue
        print(f"running {short} …", file=sys.stderr, flush=True)
        started = time.perf_counter()
        try:
            module = importlib.import_module(name)
            rows.extend(module.run(quick=args.quick))
        except Exception:  # one broken benchmark must not hide the others' figures
            failed.append(short)
            traceback.print_exc()
        print(f"  {short}: {time.perf_counter() - started:.1f} s", file=sys.stderr, flush=True)
    text = table(rows)
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.md").write_text(text, encoding="utf-8")
    (out / "bench.json").write_text(json.dumps(rows, indent=2, sort_keys=True) + "\n", "utf-8")
    if failed:
        print(f"benchmarks that failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
