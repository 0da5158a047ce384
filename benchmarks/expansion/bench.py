"""Time the three implementations side by side on one workload, in one process.

Each implementation is a :class:`Runner` factory: building it (a fresh
engine, the rules compiled, the world loaded) is not timed; then ``load``
(the M commands asserted) and ``expand`` (run to quiescence and read the
primitives back into a list of lines in key order) are timed separately,
as SEMANTICS.md §8 defines. Every repetition starts from a fresh runner; the
best repetition counts. Before any figure is reported the primitive texts of
all implementations must be byte-identical and their firing counts equal.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from benchmarks.expansion.workload import Part, Workload


class Runner(Protocol):
    """One implementation, built for one workload's world."""

    def load(self, commands: Sequence[str]) -> None:
        """Take the command texts in (assert the command facts)."""

    def expand(self) -> tuple[list[str], int]:
        """Expand to quiescence; the primitive lines in key order and the firing count."""


Factory = Callable[[Sequence[Part]], Runner]


@dataclass(frozen=True, slots=True)
class Timing:
    """The best load and expand times of one implementation over the repetitions."""

    name: str
    commands: int
    firings: int
    load_s: float
    expand_s: float
    text: str
    phases: dict[str, float]
    """Best times of the parts of ``expand`` a runner reports (its ``phases`` attribute)."""

    @property
    def firings_per_s(self) -> float:
        """The headline: rule firings per second of ``expand``."""
        return self.firings / self.expand_s

    @property
    def commands_per_s(self) -> float:
        """Commands asserted per second by ``load``."""
        return self.commands / self.load_s


class OutputMismatch(AssertionError):
    """Two implementations disagree on the primitive text or the firing count."""


def measure(name: str, factory: Factory, wl: Workload, repeat: int) -> Timing:
    """Best-of-``repeat`` load and expand times of one implementation."""
    best_load = best_expand = float("inf")
    text = ""
    firings = 0
    phases: dict[str, float] = {}
    for _ in range(repeat):
        runner = factory(wl.parts)
        # The collector stays on (an engine's garbage is its own cost), but what existed
        # before the run (the workload, earlier results) is frozen out of its scans.
        gc.collect()
        gc.freeze()
        try:
            t0 = time.perf_counter()
            runner.load(wl.commands)
            t1 = time.perf_counter()
            lines, firings = runner.expand()
            t2 = time.perf_counter()
        finally:
            gc.unfreeze()
        best_load = min(best_load, t1 - t0)
        best_expand = min(best_expand, t2 - t1)
        for phase, seconds in getattr(runner, "phases", {}).items():
            phases[phase] = min(phases.get(phase, float("inf")), seconds)
        text = "".join(line + "\n" for line in lines)
        del runner, lines
    return Timing(name, len(wl.commands), firings, best_load, best_expand, text, phases)


def check_same(timings: Sequence[Timing]) -> None:
    """Raise :class:`OutputMismatch` unless every timing has the first one's output."""
    first = timings[0]
    for other in timings[1:]:
        if other.firings != first.firings:
            raise OutputMismatch(
                f"{other.name} fired {other.firings} rules, {first.name} {first.firings}"
            )
        if other.text != first.text:
            a, b = first.text.splitlines(), other.text.splitlines()
            at = next((i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y), None)
            where = (
                f"line {at + 1}: {first.name} {a[at]!r}, {other.name} {b[at]!r}"
                if at is not None
                else f"{first.name} has {len(a)} lines, {other.name} {len(b)}"
            )
            raise OutputMismatch(f"{other.name}'s primitives differ from {first.name}'s: {where}")


def compare(
    wl: Workload, implementations: Sequence[tuple[str, Factory]], repeat: int
) -> list[Timing]:
    """Measure every implementation on ``wl`` and check they agree byte for byte."""
    timings = [measure(name, factory, wl, repeat) for name, factory in implementations]
    check_same(timings)
    return timings
