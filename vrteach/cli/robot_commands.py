"""``vrteach run`` (a program on a robot) and ``vrteach robot`` (a raw console at the arm)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import TextIO
from urllib.parse import urlsplit

from vrteach.resources import resolve
from vrteach.robot.backend import backends, open_robot
from vrteach.robot.check import CheckConfig
from vrteach.robot.commands import parse_command
from vrteach.robot.errors import ControllerError, InterruptedRun, ProgramRejected, RobotError
from vrteach.robot.executor import RunConfig, RunResult, run_program
from vrteach.robot.kinematics import DEFAULT_TOOL_LENGTH
from vrteach.rules.program import Program, ProgramError, parse_program, program_from_json
from vrteach.world.layout import Layout, load_layout


class RobotCliError(RobotError):
    """A command-line argument of ``vrteach run`` / ``vrteach robot`` that cannot be used."""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``vrteach run`` and ``vrteach robot``."""
    run = sub.add_parser(
        "run",
        help="run a program on a robot (real or simulated)",
        description="Check PROGRAM (an RV-M1 program file, or its JSON form) as a whole, then "
        "run it on the robot at URL: movemaster:///dev/ttyUSB0 (a real RV-M1; "
        "?baudrate=9600&bytesize=7&parity=E&stopbits=2), movemaster+sim:// (the simulated "
        "controller on a pseudo-terminal) or sim:// (in-process). Simulated URLs take "
        "?time_scale=0 to skip the motion time. Every command is journaled; --resume "
        "continues a stopped run from its journal. See docs/robot.md.",
    )
    run.add_argument(
        "program", metavar="PROGRAM", help="program file (.rvm text, as expand writes it, or .json)"
    )
    run.add_argument("--robot", required=True, metavar="URL", help="robot URL")
    run.add_argument(
        "--journal",
        metavar="FILE",
        help="write the run's journal (JSON Lines); an existing FILE is refused (it may hold "
        "an interrupted run: --resume it, or replace it with --new-journal)",
    )
    run.add_argument(
        "--new-journal",
        action="store_true",
        help="let --journal replace an existing FILE",
    )
    run.add_argument("--resume", metavar="FILE", help="continue the run journaled in FILE")
    run.add_argument(
        "--tool-length",
        type=float,
        default=DEFAULT_TOOL_LENGTH,
        metavar="MM",
        help="tool length (hand mounting surface to tool tip) the checks assume and the "
        f"run sends as TL before the program (default {DEFAULT_TOOL_LENGTH:g})",
    )
    run.add_argument(
        "--dry-run", action="store_true", help="check and print the commands; send nothing"
    )
    run.add_argument(
        "--layout",
        metavar="FILE",
        help="layout of the cell, a file or a shipped name (simulated parts, clearance check; "
        "default: none)",
    )
    run.add_argument(
        "--layout-name", metavar="NAME", help="which layout in FILE (default: its only one)"
    )
    run.add_argument(
        "--renest",
        action="store_true",
        help="on resume, nest (NT) and restore even if WH does not show a power cycle",
    )
    run.add_argument(
        "--allow-unguarded",
        action="store_true",
        help="run guarded motions on a robot without a force-torque sensor: they move in "
        "steps, unwatched, so nothing stops the arm on contact",
    )
    run.add_argument("--json", action="store_true", help="print the run result as JSON")
    run.set_defaults(handler=_run)

    console = sub.add_parser(
        "robot",
        help="interactive console: send raw RV-M1 commands, see the replies",
        description="Open the robot at URL and read commands from standard input, one a line. "
        "Each is checked, sent, and followed by ER; queries (WH, PR n, ER) print their reply. "
        "A line starting with '!' is sent as written, unchecked and without ER. "
        "'quit' or end of input leaves.",
    )
    console.add_argument("url", metavar="URL", help="robot URL")
    console.set_defaults(handler=_console)


def _program(path: str) -> Program:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise RobotCliError(f"cannot read {path!r}: {exc.strerror}", code="robot/cli") from None
    if path.endswith(".json"):
        try:
            return program_from_json(json.loads(text))
        except (json.JSONDecodeError, KeyError, TypeError):
            raise ProgramError(
                f"{path}: not a program JSON document", code="program/format"
            ) from None
    return parse_program(text, path)


class Progress:
    """``vrteach run``'s progress: a bar on a terminal, one line per command otherwise."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.tty = stream.isatty()

    def __call__(self, done: int, total: int, text: str) -> None:
        if self.tty:
            width = 30
            filled = width * done // max(total, 1)
            bar = "#" * filled + "." * (width - filled)
            self.stream.write(f"\r[{bar}] {done}/{total} {text[:40]:<40}")
            if done == total:
                self.stream.write("\n")
        elif done < total:
            self.stream.write(f"[{done + 1}/{total}] {text}\n")
        self.stream.flush()


_Progress = Progress  # the name tests and older code import


def check_robot_url(url: str) -> None:
    """Refuse a robot URL of an unknown scheme before anything else is read or checked."""
    scheme = urlsplit(url).scheme.lower()
    if scheme not in backends():
        raise RobotCliError(
            f"unknown robot URL scheme {scheme or url!r}",
            code="robot/scheme",
            hint="use movemaster:///dev/ttyUSB0, movemaster+sim:// or sim://",
        )


UNGUARDED_HINT = (
    "this robot has no force-torque sensor to watch guarded motions; --allow-unguarded runs "
    "them anyway, in steps and unwatched (nothing stops the arm on contact)"
)


def explain_rejection(exc: ProgramRejected) -> None:
    """Name ``--allow-unguarded`` in the hint when guarded motions lack a sensor."""
    if any("force-torque sensor" in v for v in exc.violations) and exc.hint is None:
        exc.hint = UNGUARDED_HINT


def _summary(result: RunResult) -> str:
    from vrteach.pipeline import run_counts

    lines = [f"completed: {run_counts(result)}"]
    if result.journal is not None:
        lines.append(f"journal: {result.journal}")
    if result.final_pose is not None:
        lines.append("pose: " + ",".join(f"{v:.1f}" for v in result.final_pose))
    if result.scene is not None:
        for part in result.scene["parts"]:
            where = ",".join(f"{v:.1f}" for v in part["position"])
            rest = part["inserted_in"] or part["around"] or " and ".join(part["support"]) or "held"
            how = "in" if part["inserted_in"] else "around" if part["around"] else "on"
            if part["held"]:
                how, rest = "held by", "the gripper"
            lines.append(f"  {part['part']}: ({where}) {how} {rest}")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    check_robot_url(args.robot)
    program = _program(args.program)
    layout: Layout | None = None
    if args.layout:
        layout = load_layout(resolve(args.layout, "layout"), args.layout_name)
    if args.resume and args.journal:
        raise RobotCliError(
            "--resume appends to its journal; leave out --journal", code="robot/cli"
        )
    if args.new_journal and not args.journal:
        raise RobotCliError("--new-journal needs --journal FILE", code="robot/cli")
    progress = None if args.json or args.dry_run else Progress(sys.stderr)
    try:
        result = _run_program(args, program, layout, progress)
    except ProgramRejected as exc:
        explain_rejection(exc)
        raise
    except InterruptedRun as exc:
        journal = args.resume or args.journal
        if journal:
            layout_args = ["--layout", args.layout] if args.layout else []
            layout_args += ["--allow-unguarded"] if args.allow_unguarded else []
            if args.tool_length != DEFAULT_TOOL_LENGTH:
                layout_args += ["--tool-length", f"{args.tool_length:g}"]
            command = ["vrteach", "run", args.program, "--robot", args.robot, *layout_args]
            exc.hint = "resume with: " + shlex.join([*command, "--resume", journal])
        else:
            exc.hint = "the journal was kept in memory only: give --journal FILE to resume"
        raise
    if args.json:
        print(json.dumps(result.to_json(), indent=2, sort_keys=True))
    elif args.dry_run:
        print(f"; {len(program)} program lines checked, nothing sent")
        for record in result.records:
            print(record["command"])
    else:
        print(_summary(result))
    return 0


def _run_program(
    args: argparse.Namespace, program: Program, layout: Layout | None, progress: Progress | None
) -> RunResult:
    options = {}
    if args.resume:
        # A simulated controller meets the resumed run in the state the journal left it.
        from vrteach.pipeline import resumed_cell

        options = resumed_cell(args.resume, args.robot, layout)
    return run_program(
        program,
        args.robot,
        layout=layout,
        journal=args.journal,
        resume=args.resume,
        new_journal=args.new_journal,
        dry_run=args.dry_run,
        progress=progress,
        config=RunConfig(
            check=CheckConfig(require_sensor=not args.allow_unguarded),
            renest=args.renest,
            tool_length=args.tool_length,
        ),
        **options,
    )


def _console(args: argparse.Namespace) -> int:
    interactive = sys.stdin.isatty()
    with open_robot(args.url) as robot:
        while True:
            if interactive:
                print("rv-m1> ", end="", flush=True)
            line = sys.stdin.readline()
            if not line:
                break
            text = line.strip()
            if not text:
                continue
            if text.lower() in ("quit", "exit"):
                break
            if text.startswith("!"):
                raw = text[1:].strip()
                reply = robot.link.raw(raw, reply=raw[:2].upper() in ("WH", "PR", "ER"))
                print(reply if reply is not None else "sent")
                continue
            try:
                command = parse_command(text)
                exchange = robot.execute(command)
            except ControllerError as exc:
                print(exc.message)
                if exc.mode == 2:
                    # Reset at once, or every later command would be ignored.
                    robot.execute(parse_command("RS"))
                    print("RS sent: Error Mode II reset")
                continue
            except RobotError as exc:
                if robot.link.closed:
                    raise
                print(exc.message)
                continue
            print(exchange.reply if exchange.reply is not None else "ok")
    return 0
