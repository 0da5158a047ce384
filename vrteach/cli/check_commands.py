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
        help="load the shipped rules (parts.vrl, movemaster.vrl, assembly.vrl) first, as "
        "vrteach expand --with FILE does; only findings in FILE… are reported",
    )
    parser.add_argument(
        "--rules",
        action="append",
        default=[],
        metavar="FILE",
        help="a rule file taking the place of assembly.vrl, as vrteach expand --rules FILE "
        "loads it (parts.vrl and movemaster.vrl first unless --bare); repeatable",
    )
    parser.add_argument(
        "--with",
        dest="with_files",
        action="append",
        default=[],
        metavar="FILE",
        help="a rule file on top of all the shipped rules, as vrteach expand --with FILE "
        "loads it; repeatable",
    )
    parser.add_argument(
        "--bare", action="store_true", help="with --rules: load no shipped file at all"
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
    report = check_files(
        files,
        base=args.base,
        worlds=resolve_all(args.world, "layout"),
        rules=resolve_all(args.rules, "rules"),
        with_files=resolve_all(args.with_files, "rules"),
        bare=args.bare,
    )
    sys.stdout.write(report.dumps() if args.json else report.render())
    return report.exit_status
