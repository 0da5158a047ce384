"""``vrteach repl``: the interactive rule shell."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``vrteach repl``."""
    parser = sub.add_parser(
        "repl",
        help="expand commands interactively and see the derivation and the program",
        description="Type task-level commands such as (pick_up peg green) and see which rules "
        "rewrite them and the RV-M1 program; :help lists the REPL's commands.",
    )
    parser.add_argument(
        "--rules",
        action="append",
        default=[],
        metavar="FILE",
        help="a rule file (or shipped name) replacing assembly.vrl, repeatable (the shipped part "
        "classes and primitives stay unless --bare; default: the shipped rules)",
    )
    parser.add_argument(
        "--with",
        dest="with_files",
        action="append",
        default=[],
        metavar="FILE",
        help="a rule file loaded on top of all the shipped rules, repeatable",
    )
    parser.add_argument(
        "--bare",
        action="store_true",
        help="do not load parts.vrl and movemaster.vrl before the --rules files",
    )
    parser.add_argument(
        "--world",
        metavar="FILE",
        default=None,
        help="a layout file (deflayout) or shipped layout name for the world "
        "(default: a built-in workbench)",
    )
    parser.add_argument(
        "--layout",
        metavar="NAME",
        default=None,
        help="which layout in FILE (default: its only one)",
    )
    parser.set_defaults(handler=_repl)


def _repl(args: argparse.Namespace) -> int:
    # Imported here so that `vrteach --help` does not load the rule engine.
    from vrteach.repl import Session, run
    from vrteach.resources import resolve, resolve_all

    world = resolve(args.world, "layout") if args.world else None
    rules = resolve_all(args.rules, "rules")
    session = Session.open(
        rules,
        world,
        layout_name=args.layout,
        bare=args.bare,
        with_files=resolve_all(args.with_files, "rules"),
    )
    return run(session, banner=session.banner())
