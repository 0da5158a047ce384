"""``vrteach check``: the static check of rule files."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``vrteach check``."""
    parser = sub.add_parser(
        "check",
        help="report what is wrong with rule files before running them",
        description="Read and compile rule files and report unexpandable heads, unbound "
        "variables, unknown messages, rules that can never be chosen and rewriting cycles. "
        "Exit status 1 when there is an error, 0 when there are only warnings.",
    )
    parser.add_argument(
        "files",
        nargs="*",
        metavar="FILE",
        help="rule files (or shipped names) checked together as one ruleset "
        "(default: the shipped rulesets)",
    )
    parser.add_argument(
        "--base",
        action="store_true",
        help="load the shipped part classes and primitives (parts.vrl, movemaster.vrl) first, "
        "as vrteach expand --rules does; only findings in FILE… are reported",
    )
    parser.add_argument(
        "--world",
        action="append",
        default=[],
        metavar="LAYOUT_FILE",
        help="a deflayout file (or shipped layout name) whose parts' attributes (e.g. (bore 22)) "
        "answer messages too; "
        "repeatable (deflayout forms in FILE… count as well)",
    )
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.set_defaults(handler=_check)


def _check(args: argparse.Namespace) -> int:
    # Imported here so that `vrteach --help` does not load the rule engine.
    from vrteach.resources import resolve_all
    from vrteach.rules.check import check_files

    files = resolve_all(args.files, "rules")
    report = check_files(files, base=args.base, worlds=resolve_all(args.world, "layout"))
    sys.stdout.write(report.dumps() if args.json else report.render())
    return report.exit_status
