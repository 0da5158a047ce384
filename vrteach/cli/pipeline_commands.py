"""``vrteach demo`` and ``vrteach teach``: the whole chain from the command line."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from vrteach.lang.errors import UserError
from vrteach.pipeline import STAGES, Pipeline, Stage, stage_json, stage_text


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``demo`` and ``teach``."""
    from vrteach.teach import CASES

    demo = sub.add_parser(
        "demo",
        help="run the paper's experiments end to end (what `make demo` runs)",
        description="The paper's three experiments and its replanning case, end to end on "
        "built-in defaults: demonstration, recognition, camera, binding, replanning, "
        "interpretation and execution on the simulated RV-M1 controller.",
    )
    demo.add_argument(
        "--out", default="demo-output", help="folder for pictures, programs, journals"
    )
    demo.add_argument("--case", action="append", choices=CASES, help="run only these cases")
    demo.add_argument("--seed", type=int, default=1, help="seed of the operator and the camera")
    demo.add_argument(
        "--robot", default="movemaster+sim://?time_scale=0", help="robot URL (simulated by default)"
    )
    demo.add_argument("--json", action="store_true", help="print the summary as JSON at the end")
    demo.set_defaults(handler=_demo)

    teach = sub.add_parser(
        "teach",
        help="recognise → locate → bind → plan → expand → run, for your own demonstration",
        description="Chain every stage for a recorded demonstration and a camera image of the "
        "task cell, stopping at the first failing stage (or after --until STAGE).",
    )
    teach.add_argument("--demo", required=True, help="the glove stream (*.glove.jsonl)")
    teach.add_argument("--layout", required=True, help="the teaching layout (deflayout file)")
    teach.add_argument("--camera", help="a colour image of the task cell (PNG)")
    teach.add_argument("--depth", help="a 16-bit depth image in mm (PNG)")
    teach.add_argument("--calibration", help="the camera calibration (JSON)")
    teach.add_argument(
        "--parts",
        help="the expected task parts (deflayout: kinds, colours, heights); "
        "default: the teaching layout's parts",
    )
    teach.add_argument(
        "--task-layout", help="a known task layout instead of a camera image (skips locating)"
    )
    teach.add_argument("--rules", nargs="*", default=None, help="rule files (default: shipped)")
    teach.add_argument("--automaton", default="pick-and-place")
    teach.add_argument("--recogniser", default="threshold")
    teach.add_argument("--robot-model", default="rv-m1")
    teach.add_argument("--robot", default="movemaster+sim://?time_scale=0", help="robot URL")
    teach.add_argument("--journal", help="journal file of the run")
    teach.add_argument("--until", choices=STAGES, help="stop after this stage")
    teach.add_argument("--json", action="store_true", help="print every stage as JSON")
    teach.set_defaults(handler=_teach)


def _demo(args: argparse.Namespace) -> int:
    from vrteach.demo import run_demo
    from vrteach.teach import CASES

    out = Path(args.out)
    results = run_demo(out, args.case or CASES, seed=args.seed, robot=args.robot)
    if args.json:
        print(json.dumps([r.to_json() for r in results], indent=2, sort_keys=True, default=str))
    return 0 if all(r.ok for r in results) else 1


def _teach(args: argparse.Namespace) -> int:
    from vrteach.cli.task_commands import read_image
    from vrteach.task import Calibration
    from vrteach.teach import read_glove
    from vrteach.world.layout import load_layout

    teach_layout = load_layout(args.layout)
    stream = read_glove(args.demo)
    image: Any = None
    depth: Any = None
    calibration = None
    parts = task_layout = None
    if args.task_layout:
        task_layout = load_layout(args.task_layout)
    elif args.until != "recognise":
        if not (args.camera and args.calibration):
            raise UserError(
                "vrteach teach needs --camera and --calibration (or --task-layout)",
                code="cli/missing-input",
                hint="or stop early with --until recognise",
            )
        image = read_image(args.camera)
        calibration = Calibration.load(args.calibration)
        if args.depth:
            depth = read_image(args.depth, depth=True)
        parts = load_layout(args.parts) if args.parts else teach_layout
    pipeline = Pipeline(
        teach_layout,
        rules=args.rules,
        automaton=args.automaton,
        recogniser=args.recogniser,
        robot_model=args.robot_model,
        robot=args.robot,
    )

    def progress(stage: Stage) -> None:
        if args.json:
            return
        print(f"== {stage.name} ({stage.seconds:.2f} s)", flush=True)
        if stage.error is None:
            print(stage_text(stage.name, stage.value), flush=True)

    result = pipeline.run(
        stream,
        image,
        calibration,
        parts=parts,
        depth=depth,
        task_layout=task_layout,
        until=args.until,
        journal=args.journal,
        progress=progress,
    )
    if args.json:
        print(json.dumps(result.to_json(), indent=2, sort_keys=True, default=stage_json))
    if result.error is not None:
        err = result.error
        print(
            f"stage {result.failed_stage} failed:\n"
            + (err.render() if isinstance(err, UserError) else str(err)),
            file=sys.stderr,
        )
        return 1
    return 0
