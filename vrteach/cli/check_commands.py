"""``vrteach check``: the static check of rule files."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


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
    parser.add_argument(
        "--show-compiled",
        metavar="CLASS.METHOD|RULE",
        help="print the Python source a DSL method's body is compiled to (e.g. peg.grasp-point; "
        "an inherited method is found from the subclass), or a leaf rule's firing (e.g. "
        "approach), instead of checking",
    )
    parser.set_defaults(handler=_check)


def _check(args: argparse.Namespace) -> int:
    # Imported here so that `vrteach --help` does not load the rule engine.
    from vrteach.resources import resolve_all
    from vrteach.rules.check import check_files

    files = resolve_all(args.files, "rules")
    if args.show_compiled is not None:
        return _show_compiled(args.show_compiled, files, base=args.base)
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


def _show_rule(ruleset: Any, name: str) -> int:
    """Print the source a leaf rule's firing is compiled to (or why it is not compiled)."""
    from vrteach.rules.engine import leaf_code

    rule = ruleset.rule(name)
    code = leaf_code(rule, ruleset)
    if code is None:
        sys.stdout.write(
            f"# rule {rule.name} is not compiled: it is not a leaf rule of parts the engine "
            "fires in place (its into has a command that is no primitive, a mode, an effect, "
            "an argument or where expression the closures leave to the evaluator), so the "
            "engine fires it through the closures and the evaluator\n"
        )
    else:
        sys.stdout.write(code.source + "\n" + code.legend())
    return 0


def _show_compiled(target: str, files: list[Path], *, base: bool) -> int:
    from vrteach.rules import default_ruleset, load_ruleset
    from vrteach.rules.errors import RuleError
    from vrteach.world.parts import DslMethod

    if files:
        ruleset = default_ruleset(*files, base_only=True) if base else load_ruleset(*files)
    else:
        ruleset = default_ruleset()
    class_name, dot, message = target.partition(".")
    if not dot and target.lower() in ruleset.by_name:
        return _show_rule(ruleset, target)
    cls = ruleset.classes.get(class_name)
    if not dot or cls is None:
        known = ", ".join(ruleset.classes.names())
        raise RuleError(
            f"--show-compiled {target}: no class '{class_name}'"
            if dot
            else f"--show-compiled {target}: write CLASS.METHOD or the name of a rule",
            code="cli/usage",
            hint=f"the classes: {known}"
            if dot
            else f"the classes: {known}; the rules: {', '.join(r.name for r in ruleset.rules)}",
        )
    method = cls.methods.get(message.lower())
    if type(method) is not DslMethod:
        what = "a Python method" if method is not None else "no method"
        raise RuleError(
            f"--show-compiled {target}: class '{cls.name}' has {what} '{message}'",
            code="cli/usage",
            hint="its DSL methods: "
            + (
                ", ".join(sorted(k for k, m in cls.methods.items() if type(m) is DslMethod))
                or "none"
            ),
        )
    if method.code is None:
        sys.stdout.write(
            f"# method {method.name} of class {method.owner} is not compiled: the evaluator runs "
            "it (its body has a form the compiler leaves to it, e.g. setq, cond or while)\n"
        )
    else:
        sys.stdout.write(method.code.source + "\n" + method.code.legend())
    return 0
