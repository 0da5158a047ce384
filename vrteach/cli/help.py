"""What every subcommand's ``--help`` shares: its defaults stated, an example at the end.

:func:`finish` is applied by :func:`vrteach.cli.main.build_parser` to every
subcommand, so a command module only writes its options; the examples live
here, in one table, which a test walks (``tests/test_cli_help.py``).
"""

from __future__ import annotations

import argparse

EXAMPLES: dict[str, tuple[str, ...]] = {
    "vrteach": (
        "vrteach list                  # the shipped cases, layouts and rule files",
        "vrteach init my-task          # a starting project to edit",
        "vrteach teach --help          # the whole chain for your own demonstration",
    ),
    "read": ("vrteach read assembly", "vrteach read --json my-rules.vrl"),
    "eval": ('vrteach eval "(+ 1 2)"', "vrteach eval --bind 'P=(vec 1 2 3)' \"[?P x]\""),
    "expand": (
        'vrteach expand --world peg-in-hole-task "(pick_up peg green)"',
        "vrteach expand --rules assembly --rules my-rules.vrl --world task.vrl commands.vrl",
    ),
    "check": ("vrteach check", "vrteach check --base my-rules.vrl"),
    "repl": ("vrteach repl --world rings-on-pole-teach",),
    "recognise": (
        "vrteach recognise demo.glove.jsonl --layout peg-in-hole --storyboard story.png",
    ),
    "simulate-demo": (
        "vrteach simulate-demo peg-in-hole -o demo.glove.jsonl --seed 1",
        "vrteach simulate-demo teach.vrl -o demo.glove.jsonl",
    ),
    "render-cell": (
        "vrteach render-cell bridge-task -o cell.png --depth depth.png --calibration-out cal.json",
    ),
    "locate": (
        "vrteach locate cell.png --calibration cal.json --parts bridge-task --overlay overlay.png",
    ),
    "calibrate-camera": (
        "vrteach calibrate-camera board-*.png --board 9x6 --square 20 --fiducials markers.json "
        "-o intrinsics.json",
    ),
    "plan": (
        "vrteach plan bridge --layout bridge-task --teach bridge --graph network.png",
        "vrteach plan bridge --layout bridge-task --teach bridge --commands-out planned.vrl",
    ),
    "run": (
        "vrteach run program.rvm --robot movemaster+sim://?time_scale=0 --journal run.jsonl",
        "vrteach run program.rvm --robot movemaster:///dev/ttyUSB0 --resume run.jsonl",
    ),
    "robot": ("vrteach robot movemaster+sim://",),
    "demo": ("vrteach demo --out demo-output --case bridge",),
    "teach": (
        "vrteach simulate-demo teach.vrl -o demo.glove.jsonl",
        "vrteach teach --demo demo.glove.jsonl --layout teach.vrl --task-layout task.vrl "
        "--rules rules.vrl --out taught",
        "vrteach teach --demo demo.glove.jsonl --layout teach.vrl --task-layout task.vrl "
        "--rules rules.vrl --out taught --resume",
    ),
    "list": ("vrteach list", "vrteach list --json"),
    "init": ("vrteach init my-task",),
    "workspace": (
        "vrteach workspace --layout bridge",
        "vrteach workspace --layout my-teach.vrl --cell my-task.vrl --port 0",
    ),
    "workspace-run": ("vrteach workspace-run workspace-output/bridge-teach-001 --layout bridge",),
    "view": (
        "vrteach view demo-output/bridge",
        "vrteach view demo.glove.jsonl --layout peg-in-hole",
    ),
}
"""The examples each subcommand's ``--help`` ends with."""


class Formatter(argparse.HelpFormatter):
    """Keeps the examples' lines; appends ``(default X)`` where the help does not say it."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("example:"):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or default is None
            or default is False
            or default == []
            or default is argparse.SUPPRESS
            or not action.option_strings
        ):
            return text
        return f"{text} (default {default})"


def finish(name: str, parser: argparse.ArgumentParser) -> None:
    """Give ``parser`` (the subcommand ``name``) the shared formatter and its examples."""
    parser.formatter_class = Formatter
    examples = EXAMPLES.get(name)
    if examples:
        parser.epilog = "example:\n" + "\n".join(f"  {line}" for line in examples)
