"""``vrteach read`` and ``vrteach eval``: the language core on the command line."""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Sequence

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Environment, Evaluator, Limits
from vrteach.lang.forms import Form
from vrteach.lang.printer import pretty, to_json
from vrteach.lang.reader import read, read_file, read_source
from vrteach.lang.span import Source
from vrteach.lang.values import format_value, value_to_json

__all__ = ["CliError", "register", "value_to_json"]

_NEGATIVE_NUMBER = re.compile(r"-\.?[0-9]")


class CliError(UserError):
    """A command-line argument that cannot be used."""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``vrteach read`` and ``vrteach eval``."""
    reader = sub.add_parser(
        "read",
        help="read source files and print their forms",
        description="Read vrteach source files (rules, classes, layouts…) and print every "
        "form, pretty-printed, or as JSON with source spans. Comments are dropped. "
        "'-' reads standard input.",
    )
    reader.add_argument(
        "files", nargs="+", metavar="FILE", help="source files or shipped names ('-': stdin)"
    )
    reader.add_argument("--json", action="store_true", help="print the forms as JSON with spans")
    reader.add_argument(
        "--width", type=int, default=80, help="line width of the pretty printer (default 80)"
    )
    reader.set_defaults(handler=_read)

    evaluator = sub.add_parser(
        "eval",
        help="evaluate an expression",
        description="Evaluate the forms of EXPR in order (as `where` clauses are) and print "
        "the last value. See docs/language.md for the special forms and builtins.",
    )
    evaluator.add_argument("expr", metavar="EXPR", help='the expression, e.g. "(+ 1 2)"')
    evaluator.add_argument(
        "--bind",
        action="append",
        default=[],
        metavar="NAME=EXPR",
        help="bind the variable ?NAME to the value of EXPR first (repeatable)",
    )
    evaluator.add_argument(
        "--max-steps",
        type=int,
        default=Limits.max_steps,
        help=f"evaluation step limit (default {Limits.max_steps})",
    )
    evaluator.add_argument(
        "--max-depth",
        type=int,
        default=Limits.max_depth,
        help=f"nesting depth limit (default {Limits.max_depth})",
    )
    evaluator.add_argument("--json", action="store_true", help="print the value as JSON")
    evaluator.set_defaults(handler=_eval)
    # argparse takes only -1 and -.5 for negative numbers; without this `vrteach eval -1.5e3`
    # would be an unknown option. No option of eval looks like a number.
    evaluator._negative_number_matcher = _NEGATIVE_NUMBER


def _read_one_file(name: str) -> tuple[str, list[Form]]:
    if name == "-":
        return "<stdin>", read(sys.stdin.read(), "<stdin>")
    from vrteach.resources import resolve

    return name, read_file(resolve(name, "rules"))


def _read(args: argparse.Namespace) -> int:
    if args.width < 20:
        raise CliError(f"--width {args.width} is too narrow (20 at least)", code="cli/bad-width")
    files = [_read_one_file(name) for name in args.files]
    if args.json:
        payload = {
            "files": [
                {"file": name, "forms": [to_json(form) for form in forms]} for name, forms in files
            ]
        }
        sys.stdout.write(json.dumps(payload, indent=2, ensure_ascii=False) + "\n")
        return 0
    chunks: list[str] = []
    for name, forms in files:
        if len(files) > 1:
            chunks.append(f"; {name}")
        chunks.extend(pretty(form, args.width) for form in forms)
    sys.stdout.write(_join(chunks))
    return 0


def _join(chunks: Sequence[str]) -> str:
    """One chunk per line, with a blank line around chunks that span lines."""
    out: list[str] = []
    for i, chunk in enumerate(chunks):
        if i and ("\n" in chunk or "\n" in chunks[i - 1]):
            out.append("")
        out.append(chunk)
    return "".join(line + "\n" for line in out)


def _eval(args: argparse.Namespace) -> int:
    for name in ("max_steps", "max_depth"):
        if getattr(args, name) < 1:
            flag = "--" + name.replace("_", "-")
            raise CliError(f"{flag} must be at least 1", code="cli/bad-limit")
    evaluator = Evaluator(Limits(max_depth=args.max_depth, max_steps=args.max_steps))
    env = Environment()
    for number, binding in enumerate(args.bind, start=1):
        name, sep, expr = binding.partition("=")
        name = name.strip().removeprefix("?")
        if not sep or not name:
            raise CliError(
                f"--bind {binding!r}: write NAME=EXPR, e.g. --bind 'X=(vec 1 2 3)'",
                code="cli/bad-bind",
            )
        source = Source(f"<bind {number}>", expr)
        env.define(name, evaluator.eval_body(read_source(source), env))
    value = evaluator.eval_body(read(args.expr, "<expr>"), env)
    if args.json:
        payload = {"value": value_to_json(value), "text": format_value(value)}
        sys.stdout.write(json.dumps(payload, ensure_ascii=False) + "\n")
    else:
        sys.stdout.write(format_value(value) + "\n")
    return 0
