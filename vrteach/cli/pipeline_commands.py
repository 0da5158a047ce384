"""``vrteach demo`` and ``vrteach teach``: the whole chain from the command line."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from vrteach.lang.errors import UserError
from vrteach.pipeline import STAGES, Pipeline, Stage, stage_json, stage_text
from vrteach.robot.errors import InterruptedRun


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
        description="Chain every stage for a recorded demonstration: recognise the commands "
        "over the teaching layout, find the task cell's parts in a camera image (or take a "
        "known --task-layout), bind, replan, expand into an RV-M1 program and run it, stopping "
        "at the first failing stage (or after --until STAGE). With --out DIR every stage's "
        "files go there as they are made (the program before the run sends anything), with a "
        "summary.md linking them; after Ctrl-C the same command with --resume continues the "
        "run from its journal. Files may be shipped names (vrteach list).",
    )
    teach.add_argument("--demo", required=True, help="the glove stream (*.glove.jsonl)")
    teach.add_argument(
        "--layout", required=True, help="the teaching layout (a deflayout file or shipped name)"
    )
    teach.add_argument("--camera", help="a colour image of the task cell (PNG)")
    teach.add_argument("--depth", help="a 16-bit depth image in mm (PNG; default: none)")
    teach.add_argument("--calibration", help="the camera calibration (JSON)")
    teach.add_argument(
        "--parts",
        help="the expected task parts (deflayout: kinds, colours, heights); "
        "default: the teaching layout's parts",
    )
    teach.add_argument(
        "--task-layout",
        help="a known task layout instead of a camera image (skips locating; a file or a "
        "shipped name)",
    )
    teach.add_argument(
        "--rules",
        action="append",
        default=[],
        metavar="FILE",
        help="a rule file loaded after the shipped ones; repeatable (default: the shipped only); "
        "the same as --with here (the teach pipeline always keeps the shipped task rules)",
    )
    teach.add_argument(
        "--with",
        dest="with_files",
        action="append",
        default=[],
        metavar="FILE",
        help="a rule file loaded on top of all the shipped rules, as vrteach expand --with; "
        "repeatable",
    )
    teach.add_argument(
        "--automaton",
        default="pick-and-place",
        help="task automaton: a shipped name or a .vrl file",
    )
    teach.add_argument("--recogniser", default="threshold", help="hand-shape recogniser")
    teach.add_argument("--locator", default="hsv", help="how parts are found in the camera image")
    teach.add_argument("--replanner", default="precedence", help="how the order is replanned")
    teach.add_argument("--robot-model", default="rv-m1", help="robot model for replanning")
    teach.add_argument("--robot", default="movemaster+sim://?time_scale=0", help="robot URL")
    teach.add_argument(
        "--allow-unguarded",
        action="store_true",
        help="run guarded motions without a force-torque sensor (unwatched; see vrteach run)",
    )
    teach.add_argument(
        "--out",
        metavar="DIR",
        help="write every stage's files and summary.md here, as vrteach demo does for a case "
        "(default: write nothing)",
    )
    teach.add_argument(
        "--journal", help="journal file of the run (default: DIR/journal.jsonl with --out)"
    )
    teach.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted run of the journal (--journal, or DIR/journal.jsonl)",
    )
    teach.add_argument("--seed", type=int, default=1, help="seed of the rendered cell picture")
    teach.add_argument("--until", choices=STAGES, help="stop after this stage (default: run)")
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
    from vrteach.cli.robot_commands import Progress, check_robot_url
    from vrteach.cli.task_commands import read_image
    from vrteach.demo import CaseResult, case_checks, write_result, write_stage
    from vrteach.resources import resolve, resolve_all
    from vrteach.task import Calibration
    from vrteach.teach import read_glove
    from vrteach.world.layout import load_layout

    if args.until in (None, "run"):
        check_robot_url(args.robot)
    out = Path(args.out) if args.out else None
    journal = args.journal or (str(out / "journal.jsonl") if out is not None else None)
    if args.resume and (journal is None or not Path(journal).is_file()):
        raise UserError(
            f"--resume: no journal {journal}" if journal else "--resume needs --out or --journal",
            code="cli/no-journal",
            hint="resume with the same --out DIR (or --journal FILE) as the interrupted run",
        )
    teach_layout = load_layout(resolve(args.layout, "layout"))
    stream = read_glove(args.demo)
    image: Any = None
    depth: Any = None
    calibration = None
    parts = task_layout = None
    if args.task_layout:
        task_layout = load_layout(resolve(args.task_layout, "layout"))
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
        parts = load_layout(resolve(args.parts, "layout")) if args.parts else teach_layout
    pipeline = Pipeline(
        teach_layout,
        rules=resolve_all([*args.rules, *args.with_files], "rules"),
        automaton=args.automaton,
        recogniser=args.recogniser,
        locator=args.locator,
        replanner=args.replanner,
        robot_model=args.robot_model,
        robot=args.robot,
        allow_unguarded=args.allow_unguarded,
    )
    if out is not None:
        _prepare_out(out, image, depth, calibration, task_layout, args.seed)

    def progress(stage: Stage) -> None:
        if out is not None and stage.error is None:
            write_stage(out, stage)
        if args.json:
            return
        print(f"== {stage.name} ({stage.seconds:.2f} s)", flush=True)
        if stage.error is None:
            print(stage_text(stage.name, stage.value), flush=True)
        if stage.name == "expand" and stage.error is None and args.until in (None, "run"):
            print(f"== run on {args.robot}" + (" (resumed)" if args.resume else ""), flush=True)

    started = time.perf_counter()
    result = pipeline.run(
        stream,
        image,
        calibration,
        parts=parts,
        depth=depth,
        task_layout=task_layout,
        until=args.until,
        journal=journal,
        progress=progress,
        resume=journal if args.resume else None,
        run_progress=None if args.json else Progress(sys.stderr),
    )
    err = result.error
    if isinstance(err, InterruptedRun):
        err.hint = (
            f"resume with: {_command_line(args)} --resume"
            if journal is not None
            else "the journal was kept in memory only: give --out DIR or --journal FILE to resume"
        )
    if out is not None:
        outcome = CaseResult("teach", result, case_checks(result), time.perf_counter() - started)
        write_result(out, f"vrteach teach: {Path(args.demo).name}", outcome)
        for c in outcome.checks:
            if not args.json:
                print(f"   {'ok  ' if c.ok else 'FAIL'} {c.what}: {c.detail}")
    if args.json:
        print(json.dumps(result.to_json(), indent=2, sort_keys=True, default=stage_json))
    if out is not None:
        print(f"files and summary in {out}/summary.md", file=sys.stderr)
    if err is not None:
        print(
            f"stage {result.failed_stage} failed:\n"
            + (err.render() if isinstance(err, UserError) else str(err)),
            file=sys.stderr,
        )
        return 1
    return 0


def _prepare_out(
    out: Path, image: Any, depth: Any, calibration: Any, task_layout: Any, seed: int
) -> None:
    from vrteach.demo import write_cell
    from vrteach.task import render_cell

    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{out}: cannot create: {exc.strerror}", code="cli/write") from None
    if image is not None:
        write_cell(out, image, depth, calibration)
    elif task_layout is not None:
        # No camera: a picture of the known cell, as the camera would see it.
        rendered = render_cell(task_layout, seed=seed)
        write_cell(out, rendered.image, rendered.depth, None)


def _command_line(args: argparse.Namespace) -> str:
    argv = [a for a in getattr(args, "argv", None) or sys.argv[1:] if a != "--resume"]
    return shlex.join(["vrteach", *argv])
