"""Teaching benchmark: recogniser + automaton throughput, streaming latency, accuracy.

* batch throughput: glove samples per second through ``vrteach.teach.recognise``
  (the recogniser, the pick-and-place automaton and the scene that follows the
  hand) on one core, over long scripted demonstrations; target ≥ 200k samples/s
  (the glove itself delivers 60–160 samples/s);
* streaming latency: time to push one sample through the online recogniser and
  the automaton, p50 / p99 / max; target p99 ≤ 0.2 ms;
* times are this process's CPU time (``time.process_time``), so other work on a shared
  machine does not count against the figures;
* accuracy: the share of scripted demonstrations (the four cases × 50 seeds per
  condition) recognised exactly — the same commands as the operator performed, each
  table position within :func:`position_tolerance` of where the part was let go —
  for a careful, a realistic and a hard operator (re-grips, dropped samples,
  timestamp jitter, calibration error, hesitations, fidgeting; fast and slow), and
  the table position error; ``--curve`` prints the grid over tracker noise and
  tremor (:func:`accuracy_curve`);
* the same on recordings of ``tests/indep_glove.py``, a generator that shares no code
  with the scripted operator, on held-out seeds: with visual feedback (the VR workspace:
  the operator steers the tracked hand, the truth is where the virtual scene had the
  part) and open loop (the tracker's drift is an error; also counted within
  :func:`drift_tolerance`), and with a tracker whose noise is all white.

    python -m benchmarks.bench_teach [--quick] [--curve]
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.run import table
from vrteach.lang.forms import List
from vrteach.teach.automaton import Runner, get_automaton
from vrteach.teach.commands import Command, parse_command, same_commands
from vrteach.teach.glove import GloveStream
from vrteach.teach.operator import OperatorParams, ScriptedOperator, simulate
from vrteach.teach.recogniser import get_recogniser
from vrteach.teach.session import CASES, load_case, recognise
from vrteach.world.layout import Layout
from vrteach.world.scene import Scene, SceneConfig, equivalent_noise

# Table spots the long demonstration shuttles the bridge's blocks between.
_SPOTS = [
    (-120.0, 220.0),
    (-40.0, 220.0),
    (40.0, 220.0),
    (120.0, 220.0),
    (-80.0, 300.0),
    (80.0, 300.0),
]


def long_script(moves: int) -> tuple[Layout, list[List]]:
    """A long demonstration over the bridge layout: blocks moved about the table."""
    layout = load_case("bridge").layout
    blocks = [p.key for p in layout.parts if p.size == (40.0, 40.0, 40.0)]
    free = list(_SPOTS)
    where: dict[tuple[str, str], tuple[float, float] | None] = {b: None for b in blocks}
    commands: list[List] = []
    for i in range(moves):
        block = blocks[i % len(blocks)]
        spot = free.pop(0)
        old = where[block]
        if old is not None:
            free.append(old)
        where[block] = spot
        commands.append(Command("pick_up", block).to_form())
        commands.append(Command("table", block, (), spot).to_form())
    return layout, commands


def _row(figure: str, value: float, unit: str, target: str | None = None) -> dict[str, Any]:
    return {
        "benchmark": "teach",
        "figure": figure,
        "value": float(value),
        "unit": unit,
        "anchor": None,
        "target": target,
    }


def measure_batch(moves: int, repeat: int, rate: float = 60.0) -> list[dict[str, Any]]:
    """Samples/s of recognise() (recogniser + automaton + scene) and of the recogniser alone."""
    layout, commands = long_script(moves)
    stream = simulate(commands, layout, seed=1, params=OperatorParams(rate_hz=rate))
    result = recognise(stream, layout)
    if len(result.commands) != len(commands):
        raise RuntimeError("the benchmark demonstration was not recognised")
    recogniser = get_recogniser()
    best_all, best_rec = float("inf"), float("inf")
    gc.collect()
    for _ in range(repeat):
        t0 = time.process_time()
        recognise(stream, layout)
        t1 = time.process_time()
        recogniser.recognise(stream)
        t2 = time.process_time()
        best_all, best_rec = min(best_all, t1 - t0), min(best_rec, t2 - t1)
    n = len(stream)
    events = len(result.events)
    return [
        _row(
            f"recogniser + automaton, batch, {rate:g} Hz glove ({n} samples, {events} events)",
            n / best_all,
            "samples/s",
            ">= 200k samples/s",
        ),
        _row(f"recogniser alone, batch, {rate:g} Hz ({n} samples)", n / best_rec, "samples/s"),
    ]


def measure_streaming(moves: int) -> list[dict[str, Any]]:
    """Per-sample latency of the online recogniser + automaton (ms): p50, p99, max."""
    layout, commands = long_script(moves)
    stream = simulate(commands, layout, seed=2)
    online = get_recogniser().online(stream.header)
    runner = Runner(get_automaton(), Scene.from_layout(layout))
    t, pos = stream.t.tolist(), stream.pos.tolist()
    rot, fingers = stream.rot.tolist(), stream.fingers.tolist()
    # Warm up (imports, caches) on a throwaway run first.
    warm_online = get_recogniser().online(stream.header)
    warm = Runner(get_automaton(), Scene.from_layout(layout))
    for i in range(min(len(stream), 2000)):
        for event in warm_online.push(t[i], pos[i], rot[i], fingers[i]):
            warm.feed(event)
    times = np.empty(len(stream))
    emitted = 0
    clock = time.process_time_ns
    gc.collect()
    gc.disable()
    try:
        for i in range(len(stream)):
            start = clock()
            for event in online.push(t[i], pos[i], rot[i], fingers[i]):
                emitted += len(runner.feed(event))
            times[i] = clock() - start
        for event in online.finish():
            emitted += len(runner.feed(event))
    finally:
        gc.enable()
    if emitted != len(commands):
        raise RuntimeError("the streamed demonstration was not recognised")
    ms = times / 1e6
    p50, p99 = float(np.percentile(ms, 50)), float(np.percentile(ms, 99))
    return [
        _row(f"streaming latency per sample, p50 ({len(stream)} samples)", p50, "ms"),
        _row("streaming latency per sample, p99", p99, "ms", "<= 0.2 ms"),
        _row("streaming latency per sample, max", float(ms.max()), "ms"),
    ]


def position_tolerance(noise_mm: float) -> float:
    """How far a recognised table position may be from where the part was let go and
    still count as exact: 2 mm + 1.5 σ of the tracker — about 3σ of a position
    estimated from two 0.1 s pose means (the grasp and the release), plus the 1 mm
    resolution of the command."""
    return 2.0 + 1.5 * noise_mm


@dataclass(frozen=True, slots=True)
class Score:
    """How one condition went: demonstrations, exact ones, and table position errors."""

    demos: int
    exact: int
    structure: int
    """Recognised as the right commands, whatever their table positions."""
    errors: tuple[float, ...]
    """mm between each recognised table position and where the part was let go."""

    @property
    def accuracy(self) -> float:
        """The share of demonstrations recognised exactly."""
        return self.exact / self.demos if self.demos else 0.0


def score(
    params: OperatorParams, seeds: Sequence[int], scene_config: SceneConfig | None = None
) -> Score:
    """The four shipped demonstrations × ``seeds`` performed by an operator with ``params``
    and recognised by the default recogniser and automaton; each compared with what the
    operator really did (:attr:`ScriptedOperator.performed`)."""
    demos = exact = structure = 0
    errors: list[float] = []
    tolerance = position_tolerance(params.noise_mm)
    for name in CASES:
        case = load_case(name)
        for seed in seeds:
            operator = ScriptedOperator(case.layout, params, seed)
            stream: GloveStream = operator.perform(case.script)
            result = recognise(stream, case.layout, scene_config=scene_config)
            demos += 1
            exact += same_commands(result.commands, operator.performed, tolerance)
            structure += same_commands(result.commands, operator.performed, 1e9)
            if len(result.commands) == len(operator.performed):
                for got, want in zip(result.commands, operator.performed, strict=True):
                    a, b = parse_command(got), parse_command(want)
                    if a.xy is not None and b.xy is not None:
                        errors.append(math.hypot(a.xy[0] - b.xy[0], a.xy[1] - b.xy[1]))
    return Score(demos, exact, structure, tuple(errors))


_TESTS = Path(__file__).resolve().parent.parent / "tests"
INDEPENDENT_SEEDS = range(1000, 1050)
"""Held out: the recogniser's fixes and the tests used seeds below 100."""


def _independent() -> Any:
    """``tests/indep_glove.py``, the generator that shares no code with the operator."""
    if str(_TESTS) not in sys.path:
        sys.path.insert(0, str(_TESTS))
    import indep_glove

    return indep_glove


def drift_tolerance(cond: Any) -> float:
    """The exact tolerance of an open-loop recording whose tracker drifts: 2 mm + 1.5 σ as in
    :func:`position_tolerance`, with σ the white noise equivalent to its jitter and drift
    (:func:`vrteach.world.scene.equivalent_noise`): the drift between a grasp and a release
    is an error no estimate removes."""
    share = cond.drift_share
    sigma = cond.tracker_mm
    return position_tolerance(
        equivalent_noise(sigma * math.sqrt(1.0 - share), sigma * math.sqrt(share))
    )


def score_independent(
    base: Any, seeds: Sequence[int], tolerance: Any = None
) -> tuple[Score, Score, int]:
    """The independent generator's recordings under conditions ``base`` (an
    ``indep_glove.Conditions``; each seed at one of 30/60/90/120 Hz and a speed of
    0.6–1.8): the four paper cases, and a random pick-and-place sequence over a random
    layout, per seed; each compared with what its operator really did, table positions
    within ``tolerance(cond)`` mm (default :func:`position_tolerance` of the tracker's σ).
    The third value counts the demonstrations exact within :func:`drift_tolerance`."""
    g = _independent()
    out = []
    within_drift = 0
    for group in ("cases", "random"):
        demos = exact = structure = 0
        errors: list[float] = []
        for seed in seeds:
            cond = g.varied(base, seed)
            limit = position_tolerance(cond.tracker_mm) if tolerance is None else tolerance(cond)
            if group == "cases":
                tasks = [(load_case(n).layout, load_case(n).script.commands) for n in CASES]
            else:
                tasks = [g.random_task(seed)]
            for layout, script in tasks:
                rec = g.record(layout, script, seed, cond)
                result = recognise(rec.stream, layout)
                demos += 1
                exact += same_commands(result.commands, rec.truth, limit)
                within_drift += same_commands(result.commands, rec.truth, drift_tolerance(cond))
                right = same_commands(result.commands, rec.truth, 1e9)
                structure += right
                if right:
                    for got, want in zip(result.commands, rec.truth, strict=True):
                        a, b = parse_command(got), parse_command(want)
                        if a.xy is not None and b.xy is not None:
                            errors.append(math.hypot(a.xy[0] - b.xy[0], a.xy[1] - b.xy[1]))
        out.append(Score(demos, exact, structure, tuple(errors)))
    return out[0], out[1], within_drift


def independent_rows(seeds: Sequence[int]) -> list[dict[str, Any]]:
    """The "independent generator" rows: exact share with visual feedback (the VR
    workspace: the operator steers the tracked hand, so what counts is where the virtual
    scene had the part) and open loop (no display: the tracker's drift is an error), at
    the realistic and the hard end, and with a tracker whose noise is all white; and the
    table position error. Open-loop rows also count exact within :func:`drift_tolerance`."""
    g = _independent()
    visual = {"feedback": "visual"}
    conditions = (
        (
            "realistic, visual feedback (tracker 1.2 mm, half of it slow drift, fingers 2.5°)",
            dataclasses.replace(g.REALISTIC, **visual),
            "100%",
        ),
        (
            "hard, visual feedback (tracker 2 mm, half of it slow drift, fingers 4°)",
            dataclasses.replace(g.HARD, **visual),
            ">= 98%",
        ),
        (
            "realistic, open loop (tracker 1.2 mm, half of it slow drift, fingers 2.5°)",
            g.REALISTIC,
            None,
        ),
        ("hard, open loop (tracker 2 mm, half of it slow drift, fingers 4°)", g.HARD, None),
        (
            "realistic, open loop, tracker noise all white (no drift)",
            dataclasses.replace(g.REALISTIC, drift_share=0.0),
            None,
        ),
        (
            "hard, open loop, tracker noise all white",
            dataclasses.replace(g.HARD, drift_share=0.0),
            None,
        ),
    )
    rows = []
    for what, base, target in conditions:
        cases, sequences, within_drift = score_independent(base, seeds)
        demos = cases.demos + sequences.demos
        exact = cases.exact + sequences.exact
        structure = cases.structure + sequences.structure
        rows.append(
            _row(
                f"exactly recognised: independent generator, {what} ({demos} demonstrations: "
                f"paper cases {100 * cases.accuracy:.1f}%, random sequences "
                f"{100 * sequences.accuracy:.0f}%; right commands {100 * structure / demos:.1f}%)",
                100 * exact / demos,
                "%",
                target,
            )
        )
        short = what.split(" (")[0]
        if "open loop (" in what:
            rows.append(
                _row(
                    f"exactly recognised: independent generator, {short}, table positions "
                    f"within the drift's tolerance ({drift_tolerance(base):.1f} mm)",
                    100 * within_drift / demos,
                    "%",
                )
            )
        if "white" not in what:
            e = np.array(cases.errors + sequences.errors)
            rows.append(
                _row(
                    f"table position error, independent generator, {short}: p99 "
                    f"(max {e.max():.1f} mm over {e.size} placements; counted exact within "
                    f"{position_tolerance(base.tracker_mm):.1f} mm)",
                    float(np.percentile(e, 99)),
                    "mm",
                )
            )
    return rows


def accuracy(noise: float, tremor: float, seeds: Sequence[int]) -> float:
    """Share of the four demonstrations × ``seeds`` recognised exactly by a realistic
    operator with tracker noise σ ``noise`` mm (finger noise 2°/mm of it, at least 1.5°)
    and tremor amplitude ``tremor`` mm."""
    params = OperatorParams.realistic(
        noise_mm=noise, noise_deg=max(1.5, 2.0 * noise), tremor_mm=tremor
    )
    return score(params, seeds).accuracy


CONDITIONS: tuple[tuple[str, OperatorParams, str | None], ...] = (
    ("careful operator (tracker σ 0.5 mm, fingers 1.5°)", OperatorParams(), None),
    (
        "realistic (tracker 1.2 mm, fingers 2.5°, calibration 2°, re-grips, gaps, jitter)",
        OperatorParams.realistic(),
        "100%",
    ),
    ("realistic, fast operator (×1.8)", OperatorParams.realistic(speed=1.8), "100%"),
    ("realistic, slow operator (×0.6)", OperatorParams.realistic(speed=0.6), "100%"),
    (
        "realistic, every grasp re-gripped with the hand fully open",
        OperatorParams.realistic(regrasp=1.0, full_regrasp=1.0),
        "100%",
    ),
    ("realistic, 120 Hz glove", OperatorParams.realistic(rate_hz=120.0), "100%"),
    (
        "hard (tracker 2 mm, fingers 4°, calibration 3°, tremor 1.5 mm, more gaps)",
        OperatorParams.hard(),
        ">= 98%",
    ),
    ("hard, fast operator (×1.8)", OperatorParams.hard(speed=1.8), ">= 98%"),
    ("hard, slow operator (×0.6)", OperatorParams.hard(speed=0.6), ">= 98%"),
    (
        "hard, every grasp re-gripped with the hand fully open",
        OperatorParams.hard(regrasp=1.0, full_regrasp=1.0),
        ">= 98%",
    ),
    ("beyond: tracker 3 mm, fingers 6°", OperatorParams.hard(noise_mm=3.0, noise_deg=6.0), None),
    ("beyond: tracker 4 mm, fingers 8°", OperatorParams.hard(noise_mm=4.0, noise_deg=8.0), None),
)
"""The conditions of the accuracy table: (what, operator, target)."""


def accuracy_rows(seeds: Sequence[int]) -> list[dict[str, Any]]:
    """One row per condition (exact share), and the table position error at each end."""
    rows = []
    conditions = [(w, p, t, None) for w, p, t in CONDITIONS]
    conditions.append(
        (
            "beyond: tracker 4 mm, fingers 8°, tolerances for it (--tracker-noise 4)",
            OperatorParams.hard(noise_mm=4.0, noise_deg=8.0),
            None,
            SceneConfig.from_tracker_noise(4.0),
        )
    )
    for what, params, target, config in conditions:
        got = score(params, seeds, config)
        rows.append(
            _row(
                f"exactly recognised: {what} ({got.demos} demonstrations; right commands "
                f"{100 * got.structure / got.demos:.0f}%)",
                100 * got.accuracy,
                "%",
                target,
            )
        )
        if what.startswith(("realistic (", "hard (")) and got.errors:
            e = np.array(got.errors)
            rows.append(
                _row(
                    f"table position error, {what.split(' (')[0]}: p99 (max "
                    f"{e.max():.1f} mm over {e.size} placements; counted exact within "
                    f"{position_tolerance(params.noise_mm):.1f} mm)",
                    float(np.percentile(e, 99)),
                    "mm",
                )
            )
    return rows


def accuracy_curve(
    noise_levels: Sequence[float] = (0.5, 1.2, 2.0, 3.0, 4.0),
    tremor_levels: Sequence[float] = (0.6, 1.0, 1.5, 3.0),
    seeds: Sequence[int] = tuple(range(10)),
) -> list[tuple[float, float, float]]:
    """``(noise mm, tremor mm, accuracy)`` over the grid (realistic operator otherwise);
    printed as a table by ``--curve``."""
    return [(n, t, accuracy(n, t, seeds)) for n in noise_levels for t in tremor_levels]


def curve_table(curve: Sequence[tuple[float, float, float]]) -> str:
    """The accuracy grid as markdown: rows noise σ, columns tremor amplitude."""
    noises = sorted({n for n, _, _ in curve})
    tremors = sorted({t for _, t, _ in curve})
    cell = {(n, t): a for n, t, a in curve}
    lines = [
        "| tracker σ (mm) \\ tremor (mm) | " + " | ".join(f"{t:g}" for t in tremors) + " |",
        "|---" * (len(tremors) + 1) + "|",
    ]
    for n in noises:
        lines.append(f"| {n:g} | " + " | ".join(f"{100 * cell[n, t]:.0f}%" for t in tremors) + " |")
    return "\n".join(lines) + "\n"


def run(quick: bool = False) -> list[dict[str, Any]]:
    """The benchmark rows (see the module documentation)."""
    moves = 20 if quick else 150
    rows = measure_batch(moves, 2 if quick else 5)
    if not quick:
        rows += measure_batch(moves, 3, rate=120.0)[:1]
    rows += measure_streaming(moves)
    rows += accuracy_rows(tuple(range(3 if quick else 50)))
    rows += independent_rows(INDEPENDENT_SEEDS[: 3 if quick else None])
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table (``--curve``: the accuracy grid as well)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="shorter streams, fewer seeds")
    parser.add_argument("--curve", action="store_true", help="print the accuracy grid")
    args = parser.parse_args(argv)
    sys.stdout.write(table(run(quick=args.quick)))
    if args.curve:
        seeds = tuple(range(3 if args.quick else 10))
        sys.stdout.write("\n" + curve_table(accuracy_curve(seeds=seeds)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
