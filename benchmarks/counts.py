"""The expansion benchmark in counted events instead of seconds (valgrind's callgrind).

Wall-clock time on a shared machine swings by a factor of two between one
minute and the next; what the timed region *does* does not. This runs each
implementation's ``expand`` (the benchmark's timed region, SEMANTICS.md §8)
once under callgrind, counting only inside it, and prints instructions,
first-level cache misses, mispredicted branches and an estimate of cycles
from them, so two versions of the engine can be compared to the percent.

    python -m benchmarks.counts [--commands 10000] [--only NAME…] [--json]

The estimate weighs what costs a modern x86 core most in an interpreter:

    cycles ≈ instructions / 3 + 17 × mispredicted branches + 12 × L1 misses

(three instructions a cycle when nothing stalls; a mispredicted branch
refills the pipeline; an L1 miss that hits the next level). On the machine
the benchmark's anchors come from, its ratio of vrteach to the plain loop was
within a tenth of the timed ratio, where the ratio of instructions alone
was off by half: the interpreter's indirect jumps (one per bytecode) are
what a rule engine in Python pays for beyond its instructions.

Needs ``valgrind`` on the PATH (it is not a dependency; without it the
command says so and exits 2). A run of M = 10k takes about a minute per
implementation.
"""

from __future__ import annotations

import argparse
import functools
import gc
import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

from benchmarks.expansion.bench import Factory, Work
from benchmarks.expansion.workload import workload

IMPLEMENTATIONS = (
    "loop",
    "vrteach",
    "changing",
    "where",
    "segments",
    "deep",
    "loop-changing",
    "assembly-loop",
    "assembly",
)
"""The plain loop, vrteach, and vrteach with the world changed before every command; the
other rule styles (``benchmarks/expansion/styles``); the loop with the effects' bookkeeping;
the shipped rules with effects on the generated assembly and the loop of their semantics."""

ASSEMBLY = ("assembly-loop", "assembly")
"""The implementations that run on the generated assembly, not on the benchmark's workload."""

EVENTS = ("Ir", "I1mr", "D1mr", "D1mw", "Bcm", "Bim")
"""The callgrind events read: instructions, L1 misses (code, data read, data write), and
mispredicted conditional and indirect branches."""


@dataclass(frozen=True, slots=True)
class Counts:
    """What one implementation's timed region did, counted."""

    name: str
    instructions: int
    l1_misses: int
    mispredicts: int

    @property
    def cycles(self) -> float:
        """The estimate of cycles (see the module's docstring)."""
        return self.instructions / 3 + 17 * self.mispredicts + 12 * self.l1_misses


def factory(name: str) -> Factory:
    """The runner class of an implementation."""
    if name == "loop":
        from benchmarks.expansion.reference import Reference

        return Reference
    if name == "loop-changing":
        from benchmarks.expansion.changing import ChangingReference

        return ChangingReference
    if name == "assembly-loop":
        from benchmarks.expansion.assembly_loop import AssemblyLoop

        return AssemblyLoop
    if name == "assembly":
        from benchmarks.expansion.assembly import VrteachAssembly

        return VrteachAssembly
    from benchmarks.expansion.styles import STYLES
    from benchmarks.expansion.styles import factory as style_factory

    if name in STYLES:
        return style_factory(name)
    from benchmarks.expansion.vrteach_expand import VrteachChangingWorld, VrteachExpansion

    return VrteachExpansion if name == "vrteach" else VrteachChangingWorld


def child(name: str, commands: int) -> None:
    """Build, load, then expand once inside ``functools.reduce`` (what callgrind counts)."""
    from benchmarks.expansion.assembly import generate

    wl: Work = generate(commands) if name in ASSEMBLY else workload(commands)
    runner = factory(name)(wl.parts)
    runner.load(wl.commands)
    gc.collect()

    def timed(_: int, __: int) -> int:
        runner.expand()
        return 0

    # callgrind sees C functions only: reduce is the one C frame around the timed region.
    functools.reduce(timed, [0, 0])


_COLLECTED = re.compile(r"^==\d+== Collected : ([\d ]+)$", re.MULTILINE)
_EVENTS = re.compile(r"^==\d+== Events {4}: ([\w ]+)$", re.MULTILINE)


def parse(name: str, log: str) -> Counts:
    """The counts in a callgrind log (its ``Events`` and ``Collected`` lines)."""
    events, collected = _EVENTS.search(log), _COLLECTED.search(log)
    if events is None or collected is None:
        raise ValueError(f"{name}: no 'Events' and 'Collected' lines in callgrind's output")
    values = dict(zip(events.group(1).split(), map(int, collected.group(1).split()), strict=True))
    missing = [e for e in EVENTS if e not in values]
    if missing:
        raise ValueError(f"{name}: callgrind did not count {', '.join(missing)}")
    return Counts(
        name,
        values["Ir"],
        values["I1mr"] + values["D1mr"] + values["D1mw"],
        values["Bcm"] + values["Bim"],
    )


def count(name: str, commands: int, run: Callable[..., str] | None = None) -> Counts:
    """Run the child under callgrind and read its counts."""
    argv = [
        "valgrind",
        "--tool=callgrind",
        "--cache-sim=yes",
        "--branch-sim=yes",
        "--toggle-collect=functools_reduce",
        "--callgrind-out-file=/dev/null",
        sys.executable,
        "-m",
        "benchmarks.counts",
        "--child",
        name,
        "--commands",
        str(commands),
    ]
    # Hash seeds and BLAS threads change what is counted from one run to the next.
    env = {**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"}
    if run is None:
        done = subprocess.run(argv, env=env, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"{name}: valgrind exited {done.returncode}:\n{done.stderr[-2000:]}")
        return parse(name, done.stderr)
    return parse(name, run(argv, env))


def table(counts: Sequence[Counts]) -> str:
    """The counts as a markdown table, with each one's estimate against the first's."""
    base = counts[0].cycles
    rows = [
        "| implementation | instructions | L1 misses | mispredicted branches "
        f"| est. cycles | {counts[0].name} / this |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for c in counts:
        rows.append(
            f"| {c.name} | {c.instructions / 1e6:,.1f}M | {c.l1_misses / 1e6:,.2f}M "
            f"| {c.mispredicts / 1e6:,.2f}M | {c.cycles / 1e6:,.1f}M | {base / c.cycles:.3f} |"
        )
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None) -> int:
    """Count the implementations' timed regions and print the table (or JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--commands", "-M", type=int, default=10_000)
    ap.add_argument("--only", nargs="+", choices=IMPLEMENTATIONS, default=list(IMPLEMENTATIONS))
    ap.add_argument("--json", action="store_true", help="print the counts as JSON")
    ap.add_argument("--child", choices=IMPLEMENTATIONS, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        child(a.child, a.commands)
        return 0
    if shutil.which("valgrind") is None:
        print("benchmarks.counts needs valgrind on the PATH", file=sys.stderr)
        return 2
    results = []
    for name in a.only:
        print(f"counting {name} at M = {a.commands} …", file=sys.stderr, flush=True)
        try:
            results.append(count(name, a.commands))
        except (RuntimeError, ValueError) as exc:
            print(exc, file=sys.stderr)
            return 1
    if a.json:
        print(json.dumps([{**asdict(c), "cycles": c.cycles} for c in results], indent=2))
    else:
        print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
