"""Time the three implementations side by side on one workload, in one process.

Each implementation is a :class:`Runner` factory: building it (a fresh
engine, the rules compiled, the world loaded) is not timed; then ``load``
(the M commands asserted) and ``expand`` (run to quiescence and read the
primitives back into a list of lines in key order) are timed separately,
as SEMANTICS.md §8 defines. Every repetition starts from a fresh runner; the
implementations take turns, and the best repetition counts. Before any figure
is reported the primitive texts of all implementations must be byte-identical
and their firing counts equal.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol


class Runner(Protocol):
    """One implementation, built for one workload's world."""

    def load(self, commands: Sequence[str]) -> None:
        """Take the command texts in (assert the command facts)."""

    def expand(self) -> tuple[list[str], int]:
        """Expand to quiescence; the primitive lines in key order and the firing count."""


Factory = Callable[[Sequence[Any]], Runner]
"""A runner built from a work's parts (workload parts, or layout parts for the assembly)."""


class Work(Protocol):
    """What :func:`compare` measures on: the world's parts and the command texts."""

    @property
    def parts(self) -> Sequence[Any]:
        """The parts a runner's world is built from."""

    @property
    def commands(self) -> Sequence[str]:
        """The command texts, in order."""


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
    runs: int = 1
    """How many runs the best was taken from."""
    expand_runs: tuple[float, ...] = ()
    """Every run's expand seconds, in the order of the rounds (see :func:`compare`)."""

    @property
    def firings_per_s(self) -> float:
        """The headline: rule firings per second of ``expand``."""
        return self.firings / self.expand_s

    @property
    def commands_per_s(self) -> float:
        """Commands asserted per second by ``load``."""
        return self.commands / self.load_s


def versus(a: Timing, b: Timing) -> float:
    """How many times ``a``'s firings per second ``b``'s are, over the rounds both ran.

    An implementation that ran more often had more chances at a fast spell of
    the machine: the best of 25 runs is faster than the best of 5 of the same
    code. So the ratio takes each one's best of the first ``k`` rounds, ``k``
    the smaller run count (every implementation runs from the first round on,
    each round once, until it has run enough).
    """
    k = min(len(a.expand_runs), len(b.expand_runs))
    if k == 0:
        return a.firings_per_s / b.firings_per_s
    return (a.firings / min(a.expand_runs[:k])) / (b.firings / min(b.expand_runs[:k]))


class OutputMismatch(AssertionError):
    """Two implementations disagree on the primitive text or the firing count."""


MIN_SECONDS = 1.0
"""Each implementation's expand times add up to at least this (a few runs are too noisy)."""
MAX_REPEAT = 25
"""At most this many runs of each implementation."""


def run_once(factory: Factory, wl: Work) -> tuple[float, float, list[str], int, dict[str, float]]:
    """One run from a fresh runner: load and expand seconds, lines, firings, phases."""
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
    return t1 - t0, t2 - t1, lines, firings, dict(getattr(runner, "phases", {}))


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
    wl: Work,
    implementations: Sequence[tuple[str, Factory]],
    repeat: int,
    min_seconds: float = MIN_SECONDS,
) -> list[Timing]:
    """Measure every implementation on ``wl`` and check they agree byte for byte.

    The runs take turns, one of each implementation a round, so that a slow
    spell of the machine falls on all of them alike; each implementation runs
    at least ``repeat`` times and until its expand times add up to
    ``min_seconds`` (at most :data:`MAX_REPEAT` times). The best run counts;
    :func:`versus` compares two implementations over the rounds both ran.
    """
    count = len(implementations)
    best_load = [float("inf")] * count
    best_expand = [float("inf")] * count
    spent = [0.0] * count
    runs = [0] * count
    texts = [""] * count
    times: list[list[float]] = [[] for _ in range(count)]
    firings = [0] * count
    phases: list[dict[str, float]] = [{} for _ in range(count)]
    for _ in range(MAX_REPEAT):
        due = [i for i in range(count) if runs[i] < repeat or spent[i] < min_seconds]
        if not due:
            break
        for i in due:
            load, expand, lines, firings[i], seen = run_once(implementations[i][1], wl)
            runs[i] += 1
            spent[i] += expand
            times[i].append(expand)
            best_load[i] = min(best_load[i], load)
            best_expand[i] = min(best_expand[i], expand)
            for phase, seconds in seen.items():
                phases[i][phase] = min(phases[i].get(phase, float("inf")), seconds)
            texts[i] = "".join(line + "\n" for line in lines)
            del lines
    timings = []
    for i, (name, _) in enumerate(implementations):
        seconds = (best_load[i], best_expand[i])
        timings.append(
            Timing(
                name,
                len(wl.commands),
                firings[i],
                *seconds,
                texts[i],
                phases[i],
                runs[i],
                tuple(times[i]),
            )
        )
    check_same(timings)
    return timings
