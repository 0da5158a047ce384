"""Large rulesets: read, check, expand's ruleset load and the REPL's ``:load`` by file size.

    python -m benchmarks.bench_ruleset_size [--quick] [--sizes MB…] [--stages NAME…]

The rulesets come from :mod:`benchmarks.ruleset_gen` (seeded, valid, check
clean), at 0.1, 1 and 10 MB (``--quick``: 0.1 and 1 MB). Each stage runs in a
fresh Python process, twice: once timed in CPU seconds (``time.process_time``)
with the peak resident set size (``ru_maxrss``) beside the resident size before
the stage, without ``tracemalloc`` (which slows Python several-fold); once under
``tracemalloc`` for the peak of the memory the stage allocates. Issue 19's
target: time linear in the size, at least 1 MB/s for ``read`` and ``check``,
and a peak of at most 20× the file.

The stages, as a user meets them:

* ``read`` — :func:`vrteach.lang.reader.read_file` (``vrteach read``'s reading);
* ``print`` — all of ``vrteach read FILE``: reading and pretty-printing every
  form (to ``/dev/null``);
* ``check`` — :func:`vrteach.rules.check.check_files` with ``base=True``
  (``vrteach check --base FILE``: on top of the shipped rulesets);
* ``expand`` — :func:`vrteach.cli.rules_commands.build_ruleset`, the ruleset
  load of ``vrteach expand --with FILE``;
* ``repl`` — ``:load FILE`` in a REPL session on the shipped rules.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from benchmarks.ruleset_gen import ruleset_text

SIZES_MB = (0.1, 1.0, 10.0)
QUICK_SIZES_MB = (0.1, 1.0)
STAGES = ("read", "print", "check", "expand", "repl")
TARGET_MB_S = 1.0
TARGET_PEAK = 20.0
SPEED_TARGETS = ("read", "check")
CHILD_TIMEOUT_S = 1800
"""The longest one stage may run (wall clock, a loaded machine) before the benchmark gives up."""


def _stage(name: str, path: str) -> Callable[[], object]:
    """The work of one stage on one file (imports done before timing)."""
    if name == "read":
        from vrteach.lang.reader import read_file

        return lambda: read_file(path)
    if name == "print":
        from vrteach.cli.main import main as cli

        def print_all() -> object:
            with open(os.devnull, "w", encoding="utf-8") as sink:
                saved, sys.stdout = sys.stdout, sink
                try:
                    return cli(["read", path])
                finally:
                    sys.stdout = saved

        return print_all
    if name == "check":
        from vrteach.rules.check import check_files

        def check() -> object:
            report = check_files([path], base=True)
            if report.findings:
                raise AssertionError(f"the generated ruleset has findings: {report.findings[0]}")
            return report

        return check
    if name == "expand":
        from vrteach.cli.rules_commands import build_ruleset

        return lambda: build_ruleset([], with_files=[path])
    if name == "repl":
        from vrteach.repl import Session

        # What `:load FILE` runs, without the console around it.
        session = Session.open()
        return lambda: session.load(path)
    raise ValueError(f"unknown stage {name!r}")


def _rss_now() -> int:
    """The resident set size now, in bytes (Linux; 0 elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return 0


def run_one(stage: str, path: str, traced: bool) -> dict[str, float]:
    """Run one stage once in this process; its CPU time, or its traced peak."""
    work = _stage(stage, path)
    if traced:
        tracemalloc.start()
        work()
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        return {"traced_peak": float(peak)}
    rss_before = _rss_now()
    started = time.process_time()
    work()
    seconds = time.process_time() - started
    # The kernel's high-water mark may lag the resident size by a few pages.
    maxrss = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0, _rss_now())
    return {"cpu": seconds, "rss_before": float(rss_before), "maxrss": maxrss}


def _child(stage: str, path: str, traced: bool) -> dict[str, float]:
    command = [sys.executable, "-m", "benchmarks.bench_ruleset_size", "--one", stage, path]
    if traced:
        command.append("--traced")
    try:
        done = subprocess.run(
            command, capture_output=True, text=True, check=False, timeout=CHILD_TIMEOUT_S
        )
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"{stage} on {path} took over {CHILD_TIMEOUT_S} s") from None
    if done.returncode != 0:
        raise RuntimeError(f"{stage} on {path} failed:\n{done.stderr}")
    result: dict[str, float] = json.loads(done.stdout)
    return result


def measure(sizes: Sequence[float], stages: Sequence[str]) -> list[dict[str, Any]]:
    """Rows for every stage at every size: MB/s, traced peak and max RSS over the file."""
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="vrteach-bench-") as folder:
        for mb in sizes:
            path = Path(folder) / f"ruleset-{mb:g}MB.vrl"
            path.write_text(ruleset_text(int(mb * 1e6)), encoding="utf-8")
            size = path.stat().st_size
            label = f"{size / 1e6:.2f} MB"
            for stage in stages:
                timed = _child(stage, str(path), traced=False)
                traced = _child(stage, str(path), traced=True)
                speed = size / 1e6 / max(timed["cpu"], 1e-9)
                peak = traced["traced_peak"] / size
                grown = max(timed["maxrss"] - timed["rss_before"], 0.0) / size
                speed_target = f"≥ {TARGET_MB_S:g} MB/s" if stage in SPEED_TARGETS else None
                rows += [
                    _row(f"{stage} {label}: speed", speed, "MB/s", speed_target, speed),
                    _row(
                        f"{stage} {label}: peak allocated (tracemalloc) / file size",
                        peak,
                        "×",
                        f"≤ {TARGET_PEAK:g}×",
                        None,
                        met=peak <= TARGET_PEAK,
                    ),
                    _row(f"{stage} {label}: max RSS growth / file size", grown, "×"),
                ]
    return rows


def _row(
    figure: str,
    value: float,
    unit: str,
    target: str | None = None,
    speed: float | None = None,
    *,
    met: bool | None = None,
) -> dict[str, Any]:
    if speed is not None and target is not None:
        met = speed >= TARGET_MB_S
    shown = target
    if target is not None and met is not None:
        shown = f"{target} ({'met' if met else 'NOT met'})"
    return {
        "benchmark": "ruleset_size",
        "figure": figure,
        "value": value,
        "unit": unit,
        "anchor": None,
        "target": shown,
    }


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Every stage at 0.1, 1 and 10 MB (quick: 0.1 and 1 MB)."""
    return measure(QUICK_SIZES_MB if quick else SIZES_MB, STAGES)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table (or, with ``--one``, one stage's figures as JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="0.1 and 1 MB only")
    parser.add_argument("--sizes", nargs="*", type=float, help="sizes in MB")
    parser.add_argument("--stages", nargs="*", choices=STAGES, help="stages to run")
    parser.add_argument("--one", nargs=2, metavar=("STAGE", "FILE"), help=argparse.SUPPRESS)
    parser.add_argument("--traced", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        sys.stdout.write(json.dumps(run_one(args.one[0], args.one[1], args.traced)) + "\n")
        return 0
    from benchmarks.run import table

    sizes = args.sizes or (QUICK_SIZES_MB if args.quick else SIZES_MB)
    sys.stdout.write(table(measure(sizes, args.stages or STAGES)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
