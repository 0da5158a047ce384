"""``vrteach recognise`` and ``vrteach simulate-demo``: the teaching environment."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from vrteach.resources import resolve
from vrteach.teach.automaton import automaton_names
from vrteach.teach.errors import AutomatonError, TeachError
from vrteach.teach.glove import Limits, read_glove
from vrteach.teach.noise import estimate_noise
from vrteach.teach.operator import OperatorParams, Script, load_script, simulate
from vrteach.teach.recogniser import recogniser_names
from vrteach.teach.session import CASES, load_case, recognise
from vrteach.world.layout import Layout, LayoutError, load_layout
from vrteach.world.scene import SceneConfig


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``vrteach recognise`` and ``vrteach simulate-demo``."""
    rec = sub.add_parser(
        "recognise",
        help="recognise a glove demonstration as task-level commands",
        description="Read a vrteach-glove/1 stream, classify hand shapes into close/open/"
        "moving events and run the task automaton over the teaching layout; print the "
        "recognised commands, one per line. Exits 1 when the stream is malformed or ends "
        "outside a final state of the automaton.",
    )
    rec.add_argument("demo", metavar="DEMO.glove.jsonl", help="the glove stream")
    rec.add_argument(
        "--layout",
        required=True,
        metavar="FILE",
        help=f"the teaching layout: a .vrl file, a shipped case ({', '.join(CASES)}) or a "
        "shipped layout name (vrteach list)",
    )
    rec.add_argument(
        "--layout-name",
        metavar="NAME",
        help="which layout, when FILE has several (default: its only one)",
    )
    rec.add_argument(
        "--automaton",
        default="pick-and-place",
        metavar="NAME",
        help=f"task automaton: {', '.join(automaton_names())} or a .vrl file "
        "(default pick-and-place)",
    )
    rec.add_argument(
        "--recogniser",
        default="threshold",
        choices=recogniser_names(),
        help="hand-shape recogniser (default threshold)",
    )
    rec.add_argument(
        "--storyboard", metavar="OUT.png", help="also write the storyboard PNG (default: none)"
    )
    rec.add_argument("--json", action="store_true", help="print a JSON report")
    rec.add_argument(
        "--drop-bad-lines",
        action="store_true",
        help="drop malformed sample lines (and count them) instead of stopping at the first",
    )
    rec.add_argument(
        "--max-gap",
        type=float,
        default=Limits().max_gap,
        metavar="S",
        help=f"longest allowed gap between samples in seconds (default {Limits().max_gap})",
    )
    rec.add_argument(
        "--grid",
        type=float,
        metavar="MM",
        help="snap table placements to this grid (default: the automaton's, 1 mm in "
        "pick-and-place: the operator's position at the tracker's resolution)",
    )
    rec.add_argument(
        "--tracker-noise",
        type=float,
        metavar="MM",
        help="the tracker's position noise (σ of one sample); the scene's geometric "
        "tolerances follow from it (default: those of 2 mm)",
    )
    rec.add_argument(
        "--tracker-drift",
        type=float,
        default=0.0,
        metavar="MM",
        help="σ of the tracker's slow drift, on top of --tracker-noise (default 0): it does "
        "not average out between a grasp and a release, so it widens the tolerances more; "
        "--estimate-noise measures both",
    )
    rec.add_argument(
        "--estimate-noise",
        action="store_true",
        help="also estimate the tracker's jitter and drift from the stream's still periods "
        "(a note on stderr; 'noise' in --json)",
    )
    rec.add_argument(
        "--allow-incomplete",
        action="store_true",
        help="exit 0 even when the stream ends outside a final state",
    )
    rec.set_defaults(handler=_recognise)

    sim = sub.add_parser(
        "simulate-demo",
        help="generate a glove stream of a scripted operator performing a task",
        description="Perform a task script (a (defscript …) form or a file of commands, or a "
        "shipped case name) over a teaching layout and write the glove stream the scripted "
        "operator produces: minimum-jerk reaches, grasp profiles, tremor and sensor noise, "
        "hesitations and re-grips, and with --operator realistic or hard calibration error, "
        "timestamp jitter, dropped samples and fidgeting, all drawn from --seed.",
    )
    sim.add_argument(
        "script", metavar="SCRIPT", help=f"a script file or a case ({', '.join(CASES)})"
    )
    sim.add_argument(
        "--layout",
        metavar="FILE",
        help="the teaching layout, a file or a shipped name (default: the one in SCRIPT)",
    )
    sim.add_argument(
        "--layout-name",
        metavar="NAME",
        help="which layout, when FILE has several (default: the script's own)",
    )
    sim.add_argument(
        "-o", "--output", required=True, metavar="DEMO.glove.jsonl", help="the glove stream out"
    )
    sim.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    defaults = OperatorParams()
    sim.add_argument(
        "--operator",
        choices=("careful", "realistic", "hard"),
        default="careful",
        help="how hostile the operator and glove are (default careful; realistic: tracker "
        "σ 1.2 mm, fingers 2.5°, re-grips, dropped samples, jitter; hard: 2 mm, 4°); the "
        "options below override single values",
    )
    sim.add_argument(
        "--noise", type=float, metavar="MM", help=f"position noise σ ({defaults.noise_mm})"
    )
    sim.add_argument(
        "--finger-noise",
        type=float,
        metavar="DEG",
        help=f"finger sensor noise σ ({defaults.noise_deg})",
    )
    sim.add_argument(
        "--tremor", type=float, metavar="MM", help=f"tremor amplitude ({defaults.tremor_mm})"
    )
    sim.add_argument("--speed", type=float, help=f"speed factor ({defaults.speed})")
    sim.add_argument("--rate", type=float, metavar="HZ", help=f"samples/s ({defaults.rate_hz})")
    sim.add_argument(
        "--regrasp", type=float, metavar="P", help=f"re-grip probability ({defaults.regrasp})"
    )
    sim.set_defaults(handler=_simulate)


def _layout(spec: str, name: str | None) -> Layout:
    if spec.lower() in CASES and not Path(spec).exists():
        return load_case(spec).layout
    return load_layout(resolve(spec, "layout"), name)


def _script_layout(path: str, name: str | None, script: Script) -> Layout:
    if name is None:
        try:
            return load_layout(path)
        except LayoutError as exc:
            if exc.code != "layout/ambiguous" or script.layout is None:
                raise
            name = script.layout
    return load_layout(path, name)


def _recognise(args: argparse.Namespace) -> int:
    layout = _layout(args.layout, args.layout_name)
    stream = read_glove(
        args.demo,
        policy="drop" if args.drop_bad_lines else "raise",
        limits=Limits(max_gap=args.max_gap),
    )
    if len(stream) == 0:
        raise TeachError(f"{args.demo}: the stream has no samples", code="teach/empty")
    config = None
    if args.tracker_noise is not None or args.tracker_drift:
        jitter = 2.0 if args.tracker_noise is None else args.tracker_noise
        config = SceneConfig.from_tracker_noise(jitter, drift=args.tracker_drift)
    result = recognise(
        stream, layout, args.automaton, args.recogniser, scene_config=config, grid=args.grid
    )
    if args.storyboard:
        result.storyboard(args.storyboard)
    noise = estimate_noise(stream) if args.estimate_noise else None
    if args.json:
        report = result.to_json()
        report["dropped"] = stream.dropped
        report["issues"] = [i.to_json() for i in stream.issues]
        if noise is not None:
            report["noise"] = noise.to_json()
        print(json.dumps(report, indent=2))
    else:
        for line in result.texts():
            print(line)
        if stream.dropped:
            print(f"note: dropped {stream.dropped} malformed line(s)", file=sys.stderr)
        for warning in result.warnings():
            print(f"note: {args.demo}: {warning}", file=sys.stderr)
        if noise is not None:
            print(f"note: {args.demo}: {noise.text()}", file=sys.stderr)
    if result.problem is not None and not args.allow_incomplete:
        raise AutomatonError(f"{args.demo}: {result.problem}", code="automaton/incomplete")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    script: Script
    if args.script.lower() in CASES and not Path(args.script).exists():
        case = load_case(args.script)
        script = case.script
        layout = _layout(args.layout, args.layout_name) if args.layout else case.layout
    else:
        path = str(resolve(args.script, "script"))
        script = load_script(path)
        layout_path = str(resolve(args.layout, "layout")) if args.layout else path
        layout = _script_layout(layout_path, args.layout_name, script)
    base = {
        "careful": OperatorParams(),
        "realistic": OperatorParams.realistic(),
        "hard": OperatorParams.hard(),
    }[args.operator]
    changes: dict[str, Any] = {
        field: value
        for field, value in (
            ("rate_hz", args.rate),
            ("noise_mm", args.noise),
            ("noise_deg", args.finger_noise),
            ("tremor_mm", args.tremor),
            ("speed", args.speed),
            ("regrasp", args.regrasp),
        )
        if value is not None
    }
    params = replace(base, **changes)
    stream = simulate(script, layout, args.seed, params)
    stream.write(args.output)
    print(
        f"wrote {len(stream)} samples ({stream.duration:.2f} s at {params.rate_hz:g} Hz) of "
        f"{script.name} over {layout.name} to {args.output}"
    )
    return 0
