"""``vrteach expand``: task-level commands to an RV-M1 program, from the command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from vrteach.lang.errors import UserError
from vrteach.lang.forms import Form
from vrteach.lang.reader import read, read_file
from vrteach.resources import resolve, resolve_all
from vrteach.rules import (
    BASE_RULESETS,
    DEFAULT_RULESETS,
    Engine,
    ExpansionLimits,
    Ruleset,
    load_ruleset,
)
from vrteach.rules.selection import RuleChoice
from vrteach.world.layout import Layout, load_layout
from vrteach.world.state import World


class ExpandError(UserError):
    """A ``vrteach expand`` argument that cannot be used."""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``vrteach expand``."""
    expand = sub.add_parser(
        "expand",
        help="expand task-level commands into an RV-M1 program",
        description="Expand task-level commands such as (pick_up PEG GREEN) with the rule "
        "files into MOVEMASTER RV-M1 primitives, interpreting them in order over the world "
        f"of a layout. By default the shipped rules are used ({', '.join(DEFAULT_RULESETS)}); "
        f"--with FILE (repeatable) adds FILE on top of them; "
        f"--rules FILE (repeatable) replaces {DEFAULT_RULESETS[-1]} (the part classes and "
        f"primitives of {' and '.join(BASE_RULESETS)} stay unless --bare is given).",
    )
    expand.add_argument(
        "source",
        metavar="COMMAND|FILE",
        help="a command such as '(pick_up peg green)', or a file of commands ('-': stdin)",
    )
    expand.add_argument(
        "--rules",
        action="append",
        default=[],
        metavar="FILE",
        help="a rule file or a shipped name (see vrteach list); repeat for more "
        "(default: the shipped rules)",
    )
    expand.add_argument(
        "--with",
        dest="with_files",
        action="append",
        default=[],
        metavar="FILE",
        help="a rule file loaded on top of all the shipped rules (new verbs, (replaces) rules, "
        "extend-class); repeatable",
    )
    expand.add_argument(
        "--bare",
        action="store_true",
        help=f"do not load {' and '.join(BASE_RULESETS)} before the --rules files",
    )
    expand.add_argument(
        "--world",
        metavar="LAYOUT_FILE",
        help="a deflayout file or a shipped layout name (default: an empty table)",
    )
    expand.add_argument(
        "--layout", metavar="NAME", help="which layout of the file to use (default: its only one)"
    )
    expand.add_argument(
        "--explain", action="store_true", help="print the derivation tree before the program"
    )
    expand.add_argument(
        "--json", action="store_true", help="print program, derivations and final world as JSON"
    )
    defaults = ExpansionLimits()
    expand.add_argument(
        "--max-depth",
        type=int,
        default=defaults.max_depth,
        help=f"nesting depth limit (default {defaults.max_depth})",
    )
    expand.add_argument(
        "--max-steps",
        type=int,
        default=defaults.max_steps,
        help=f"rule firings per command (default {defaults.max_steps})",
    )
    expand.add_argument(
        "--max-output",
        type=int,
        default=defaults.max_output,
        help=f"primitives per command (default {defaults.max_output})",
    )
    expand.set_defaults(handler=_expand)


def build_ruleset(
    rules: list[str], *, bare: bool = False, with_files: Sequence[str] = ()
) -> Ruleset:
    """The ruleset ``vrteach expand`` uses for ``--rules``, ``--with`` and ``--bare``."""
    choice = RuleChoice.of(
        resolve_all(rules, "rules"), resolve_all(list(with_files), "rules"), bare=bare
    )
    if not choice.files():
        return load_ruleset(*choice.sources())
    # Imported here so that `vrteach --help` does not load the checker.
    from vrteach.rules.check import load_ruleset_counting

    return load_ruleset_counting(*choice.sources())


def _commands(source: str) -> list[Form]:
    if source.lstrip().startswith("("):
        return read(source, "<command>")
    if source == "-":
        return read(sys.stdin.read(), "<stdin>")
    path = Path(source)
    if not path.is_file():
        raise ExpandError(
            f"{source!r} is neither a command (it does not start with '(') nor a file",
            code="cli/no-file",
        )
    return read_file(path)


def _layout(args: argparse.Namespace) -> Layout:
    if args.world is None:
        if args.layout is not None:
            raise ExpandError("--layout needs --world LAYOUT_FILE", code="cli/no-world")
        return Layout("empty", ())
    return load_layout(resolve(args.world, "layout"), args.layout)


def _expand(args: argparse.Namespace) -> int:
    limits = ExpansionLimits(
        max_depth=args.max_depth, max_steps=args.max_steps, max_output=args.max_output
    )
    ruleset = build_ruleset(args.rules, bare=args.bare, with_files=args.with_files)
    world = World.from_layout(_layout(args), ruleset)
    commands = _commands(args.source)
    expansion = Engine(ruleset, limits).expand(commands, world)
    if args.json:
        sys.stdout.write(json.dumps(expansion.to_json(), indent=2, sort_keys=True) + "\n")
        return 0
    if args.explain:
        sys.stdout.write(expansion.explain())
    sys.stdout.write(expansion.program.to_text())
    return 0
