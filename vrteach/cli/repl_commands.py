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
        nargs="+",
        action="extend",
        default=[],
        metavar="FILE",
        help="rule files replacing assembly.vrl (the shipped part classes and primitives stay "
        "unless --bare)",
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
        help="a layout file (deflayout) for the world (default: a built-in workbench)",
    )
    parser.add_argument("--layout", metavar="NAME", default=None, help="which layout in FILE")
    parser.set_defaults(handler=_repl)


def _repl(args: argparse.Namespace) -> int:
    # Imported here so that `vrteach --help` does not load the rule engine.
    from vrteach.repl import Session, run

    session = Session.open(args.rules, args.world, layout_name=args.layout, bare=args.bare)
    return run(session, banner=session.banner())
