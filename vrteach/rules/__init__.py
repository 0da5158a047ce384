"""The rule engine: defrule/defprimitive compiler, matcher, rewriting, programs, checks.

::

    from vrteach.rules import default_ruleset, Engine
    from vrteach.world.layout import load_layout
    from vrteach.world.state import World

    rules = default_ruleset()
    world = World.from_layout(load_layout("cell.vrl"), rules)
    commands = ["(pick_up peg green)", "(put peg green into hole red)"]
    expansion = Engine(rules).expand(commands, world)
    print(expansion.program.to_text())
"""

from __future__ import annotations

from vrteach.resources import ruleset_path
from vrteach.rules.compiler import Rule, Ruleset, compile_forms, load_ruleset
from vrteach.rules.derivation import Derivation
from vrteach.rules.engine import Engine, Expansion, ExpansionLimits, command_items
from vrteach.rules.errors import (
    ExpansionLimitError,
    NoRuleError,
    PrimitiveError,
    RuleError,
    RuleSyntaxError,
)
from vrteach.rules.primitives import ParamSpec, PrimitiveSpec

__all__ = [
    "BASE_RULESETS",
    "DEFAULT_RULESETS",
    "Derivation",
    "Engine",
    "Expansion",
    "ExpansionLimitError",
    "ExpansionLimits",
    "NoRuleError",
    "ParamSpec",
    "PrimitiveError",
    "PrimitiveSpec",
    "Rule",
    "RuleError",
    "RuleSyntaxError",
    "Ruleset",
    "command_items",
    "compile_forms",
    "default_ruleset",
    "load_ruleset",
    "shipped_sources",
]

BASE_RULESETS = ("parts.vrl", "movemaster.vrl")
"""Shipped files every ruleset starts from unless asked not to: part classes and primitives."""

DEFAULT_RULESETS = (*BASE_RULESETS, "assembly.vrl")
"""The shipped files of :func:`default_ruleset`, in load order."""


def default_ruleset(*extra: str | object, base_only: bool = False) -> Ruleset:
    """The shipped ruleset (parts, primitives, assembly rules), plus ``extra`` sources.

    With ``base_only`` the assembly rules are left out, so ``extra`` sources
    (e.g. the paper's Figure 6) supply the task-level rules themselves.
    """
    names = BASE_RULESETS if base_only else DEFAULT_RULESETS
    return load_ruleset(*shipped_sources(names), *extra)  # type: ignore[arg-type]


def shipped_sources(names: tuple[str, ...] = DEFAULT_RULESETS) -> list[tuple[str, str]]:
    """Shipped rule files as ``(name, text)`` pairs, named by file name alone.

    Spans then read ``assembly.vrl:12:1`` wherever vrteach is installed, so
    explanations and errors are the same bytes on every machine.
    """
    return [(n, ruleset_path(n).read_text(encoding="utf-8")) for n in names]
