"""Entry point of the ``vrteach`` command.

Each group of subcommands lives in its own module under ``vrteach.cli`` and
exposes ``register(subparsers)``; this module only assembles them, runs the
chosen one and turns every :class:`VrteachError` into a rendered message on
stderr and a non-zero exit status (1 for errors in input, 2 for usage,
3 for internal errors), never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

from vrteach import __version__
from vrteach.lang.errors import InternalError, UserError, VrteachError

# Subcommand modules, in the order their commands appear in --help.
COMMAND_MODULES = (
    "vrteach.cli.lang_commands",
    "vrteach.cli.rules_commands",
    "vrteach.cli.check_commands",
    "vrteach.cli.repl_commands",
    "vrteach.cli.teach_commands",
    "vrteach.cli.task_commands",
    "vrteach.cli.robot_commands",
    "vrteach.cli.pipeline_commands",
    "vrteach.cli.project_commands",
)

Handler = Callable[[argparse.Namespace], int]


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="vrteach",
        description="Teach an assembly robot by demonstration in a virtual workspace.",
    )
    parser.add_argument("--version", action="version", version=f"vrteach {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue  # a group not built yet
            raise
        module.register(sub)
    from vrteach.cli.help import finish

    for command, subparser in sub.choices.items():
        finish(command, subparser)
    finish("vrteach", parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``vrteach`` with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv  # the command line as given, e.g. for a "resume with: …" hint
    handler: Handler | None = getattr(args, "handler", None)
    if handler is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return handler(args)
    except UserError as exc:
        print(exc.render(), file=sys.stderr)
        return 1
    except InternalError as exc:
        print(str(exc), file=sys.stderr)
        return 3
    except VrteachError as exc:
        print(f"error: {exc.render()}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
